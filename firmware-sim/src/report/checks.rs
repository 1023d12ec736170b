//! Building one graph's report from a firmware run, and the checks that decide whether it passed:
//! the core's memory (no allocations, stack, plan bounds), work against the budget's hard limits,
//! and the expectations (certification, goldens, reference cost).

use sesync_core::plan::Plan;
use sesync_core::solver::Report;
use sesync_core::{Buffer, GraphError, ParseErrorKind, Req};
use sesync_std::solve::{describe_solve_error, status_name};
use sesync_std::{describe_graph, describe_parse};

use super::{
    Check, Counter, GoldenReport, GraphResult, MemoryReport, ResultReport, StreamReport, Timings,
    WorkReport,
};
use crate::budget::{Budget, GraphSpec};
use crate::firmware::{arena_bytes_for, GraphInfo, Outcome, Phases, Run, Solved};
use crate::source::DEFAULT_CHUNK;

fn lim(x: u64) -> Option<u64> {
    (x != u64::MAX).then_some(x)
}

fn fmt_lim(x: Option<u64>) -> String {
    x.map_or("unlimited".to_string(), |v| v.to_string())
}

fn describe_read(kind: &ParseErrorKind) -> String {
    let hint = match kind {
        ParseErrorKind::Graph(GraphError::Capacity { buffer, .. }) => match buffer {
            Buffer::Edges => " (raise max_edges)",
            Buffer::Vertices | Buffer::IdTable => " (raise max_vertices)",
            _ => "",
        },
        ParseErrorKind::LineTooLong { .. } => " (raise line_bytes)",
        _ => "",
    };
    format!("{}{hint}", describe_parse(kind))
}

fn does_not_fit(what: &str, needed: usize, arena: usize) -> String {
    format!(
        "does not fit: {what} needs {needed} bytes of arena, the budget gives {arena} bytes \
         (short by {} bytes)",
        needed.saturating_sub(arena)
    )
}

/// A fatal check.
fn fatal(name: &'static str, ok: bool, detail: String) -> Check {
    Check {
        name,
        ok,
        fatal: true,
        detail,
    }
}

/// Build the report of one graph and run its checks.
pub fn build(spec: &GraphSpec, run: Result<Run, String>) -> GraphResult {
    let b = &spec.budget;
    let mut g = blank(spec);
    let run = match run {
        Ok(r) => r,
        Err(msg) => {
            g.error = Some(msg.clone());
            g.checks.push(Check {
                name: "host",
                ok: false,
                fatal: true,
                detail: msg,
            });
            return g;
        }
    };
    run_fields(&mut g, &run);
    let mut checks = resource_checks(&run, b);
    let solved = outcome_fields(&mut g, run.outcome, b);
    if let Some(e) = &g.error {
        checks.push(fatal("solved", false, e.clone()));
    }
    if let Some(s) = solved {
        solved_checks(
            &mut g,
            &mut checks,
            spec,
            b,
            &s,
            &run.components,
            &run.phases,
        );
    }
    g.pass = checks.iter().all(|c| c.ok || !c.fatal);
    g.checks = checks;
    g
}

/// The report before the run: names, budgets and expectations only.
fn blank(spec: &GraphSpec) -> GraphResult {
    let b = &spec.budget;
    GraphResult {
        name: spec.name.clone(),
        file: spec.file.clone(),
        path: spec.path.display().to_string(),
        outcome: "host_error",
        error: None,
        d: None,
        poses: None,
        edges: None,
        components: None,
        memory: MemoryReport {
            arena_budget_bytes: b.arena_bytes,
            stack_budget_bytes: b.stack_bytes,
            source_chunk: DEFAULT_CHUNK,
            ..MemoryReport::default()
        },
        work: None,
        result: None,
        golden: GoldenReport {
            cost: spec.expect.golden_cost,
            rel_tol: spec.expect.golden_rel_tol,
            status: spec.expect.golden_status.clone(),
            reference_cost: spec.expect.reference_cost,
            ..GoldenReport::default()
        },
        checks: Vec::new(),
        pass: false,
        wall_s: 0.0,
        phases: Phases::default(),
        stream: None,
    }
}

/// What every run measured, whatever its outcome: buffers, stack, allocations, the stream, time.
fn run_fields(g: &mut GraphResult, run: &Run) {
    let m = &mut g.memory;
    m.buffers = run.layout;
    m.buffers_bytes = run.layout.graph_buffers();
    m.static_total_bytes = run.layout.total();
    m.stack_painted_bytes = run.stack.painted;
    m.stack_high_water_bytes = run.stack.high_water;
    m.stack_saturated = run.stack.saturated;
    m.core_allocations = run.allocs.into();
    m.source_reads = run.source_calls;
    m.source_bytes = run.streamed;
    g.wall_s = run.wall_s;
    g.phases = run.phases;
}

/// No allocation by the core, and a stack within budget.
fn resource_checks(run: &Run, b: &Budget) -> Vec<Check> {
    vec![
        fatal(
            "core_allocations",
            run.allocs.is_zero(),
            format!(
                "{} allocs, {} reallocs, {} frees while the core read, planned and solved",
                run.allocs.allocs, run.allocs.reallocs, run.allocs.frees
            ),
        ),
        fatal(
            "stack",
            !run.stack.saturated && run.stack.high_water <= b.stack_bytes,
            if run.stack.saturated {
                format!(
                    "the core wrote to the bottom of the painted {} bytes of a {}-byte stack: \
                     no headroom left to measure",
                    run.stack.painted, b.stack_bytes
                )
            } else {
                format!(
                    "high-water {} of {} bytes",
                    run.stack.high_water, b.stack_bytes
                )
            },
        ),
    ]
}

fn plan_fields(g: &mut GraphResult, plan: &Plan, scratch: Option<Req>) {
    let scratch_req = Plan::scratch_req(plan.d, plan.n, plan.m);
    g.memory.plan = Some(plan.total.into());
    g.memory.plan_scratch = Some(scratch_req.into());
    g.memory.arena_needed_bytes =
        Some(arena_bytes_for(plan.total).max(arena_bytes_for(scratch_req)));
    g.memory.plan_scratch_high_water = scratch.map(Into::into);
    g.memory.nnz_l = Some(plan.factors.map(|f| f.sizes.nnz_l));
    g.components = Some(plan.components);
}

fn info_fields(g: &mut GraphResult, info: &GraphInfo) {
    g.d = Some(info.d);
    g.poses = Some(info.n);
    g.edges = Some(info.m);
    let s = info.summary;
    g.stream = Some(StreamReport {
        lines: s.lines,
        edge_lines: s.edges,
        vertex_lines: s.vertices,
        blank_lines: s.blank,
        comment_lines: s.comments,
    });
}

/// The outcome's fields and error; the solve when there was one.
fn outcome_fields(g: &mut GraphResult, outcome: Outcome, b: &Budget) -> Option<Solved> {
    match outcome {
        Outcome::Storage(e) => {
            g.outcome = "storage_error";
            g.error = Some(format!("graph buffers: {}", describe_graph(&e)));
        }
        Outcome::Read(e) => {
            g.outcome = "read_error";
            g.error = Some(format!("line {}: {}", e.line, describe_read(&e.kind)));
        }
        Outcome::Graph(e) => {
            g.outcome = "graph_error";
            g.error = Some(describe_graph(&e));
        }
        Outcome::ScratchDoesNotFit { info, needed } => {
            info_fields(g, &info);
            g.outcome = "does_not_fit";
            g.error = Some(does_not_fit(
                "the planner's scratch",
                arena_bytes_for(needed),
                b.arena_bytes,
            ));
        }
        Outcome::Plan { info, error } => {
            info_fields(g, &info);
            g.outcome = "plan_error";
            g.error = Some(match error {
                sesync_core::solver::SolveError::OutOfMemory(o) if o.buffer == Buffer::Edges => {
                    format!(
                        "the graph is disconnected: splitting it into components needs \
                         edge_scratch = {} (the budget gives {})",
                        o.requested, o.available
                    )
                }
                e => describe_solve_error(&e),
            });
        }
        Outcome::DoesNotFit {
            info,
            plan,
            scratch_high_water,
        } => {
            info_fields(g, &info);
            plan_fields(g, &plan, Some(scratch_high_water));
            g.outcome = "does_not_fit";
            g.error = Some(does_not_fit(
                "the plan",
                arena_bytes_for(plan.total),
                b.arena_bytes,
            ));
        }
        Outcome::Solve { info, plan, error } => {
            info_fields(g, &info);
            plan_fields(g, &plan, None);
            g.outcome = "solve_error";
            g.error = Some(describe_solve_error(&error));
        }
        Outcome::Solved(s) => {
            info_fields(g, &s.info);
            plan_fields(g, &s.plan, Some(s.scratch_high_water));
            g.outcome = "solved";
            g.components = Some(s.components);
            g.memory.arena_high_water = Some(s.high_water.into());
            return Some(s);
        }
    }
    None
}

/// The checks of a solved graph, and its work and result reports.
fn solved_checks(
    g: &mut GraphResult,
    checks: &mut Vec<Check>,
    spec: &GraphSpec,
    b: &Budget,
    s: &Solved,
    components: &[Report],
    phases: &Phases,
) {
    plan_checks(g, checks, s);
    let solve_ms = work_checks(checks, b, s, components, phases);
    g.work = Some(work_report(&s.report, b, solve_ms));
    g.result = Some(result_report(&s.report));
    expectation_checks(g, checks, spec, &s.report);
}

/// Memory: the plan bounds the high-water mark and is exact.
fn plan_checks(g: &mut GraphResult, checks: &mut Vec<Check>, s: &Solved) {
    let (plan, hw) = (s.plan.total, s.high_water);
    let over = plan.bytes() as f64 / (hw.bytes().max(1)) as f64 - 1.0;
    g.memory.plan_over_high_water = Some(over);
    checks.push(fatal(
        "plan_bounds_high_water",
        hw.bytes() <= plan.bytes(),
        format!(
            "high-water {} bytes <= plan {} bytes",
            hw.bytes(),
            plan.bytes()
        ),
    ));
    // Exact: the high-water mark is the plan's peak for the rank the staircase reached (the
    // plan's total is for r_max). Disconnected graphs: each component has its own peak.
    if let Some(want) = s.plan.expected_high_water(&s.report) {
        checks.push(fatal(
            "plan_exact",
            hw.bytes() == want.bytes(),
            format!(
                "high-water {} bytes == plan at rank {} ({} bytes; {} at r_max)",
                hw.bytes(),
                s.report.rank,
                want.bytes(),
                plan.bytes()
            ),
        ));
    }
    let scratch_req = Plan::scratch_req(s.plan.d, s.plan.n, s.plan.m);
    let shw = s.scratch_high_water;
    checks.push(fatal(
        "plan_scratch_bounds_high_water",
        shw.bytes() <= scratch_req.bytes(),
        format!(
            "planning high-water {} bytes <= scratch requirement {} bytes",
            shw.bytes(),
            scratch_req.bytes()
        ),
    ));
}

/// Work: the solve's counters (all components) against the limits, and the wall time.
/// Returns the solve's wall time in milliseconds.
fn work_checks(
    checks: &mut Vec<Check>,
    b: &Budget,
    s: &Solved,
    components: &[Report],
    phases: &Phases,
) -> f64 {
    let slots = components.len();
    checks.push(fatal(
        "component_reports",
        s.components <= slots,
        format!(
            "{} components, {} report slots (max_components)",
            s.components, slots
        ),
    ));
    // Ranks per component; work limits are totals over the whole solve (all components).
    let rank = components.iter().map(|c| c.rank as u64).max().unwrap_or(0);
    checks.push(Check {
        name: "rank",
        ok: rank <= b.r_max as u64,
        fatal: true,
        detail: format!("{rank} (highest component) <= {}", b.r_max),
    });
    let total = |name: &'static str, used: u64, limit: u64| Check {
        name,
        ok: used <= limit,
        fatal: true,
        detail: format!("{used} (all components) <= {}", fmt_lim(lim(limit))),
    };
    let c = s.report.counters;
    checks.push(total("rtr_iterations", c.rtr_iterations, b.rtr_iterations));
    checks.push(total("hvps", c.hvps, b.hvps));
    checks.push(total("cg_iterations", c.cg_iterations, b.cg_iterations));
    checks.push(total("eig_iterations", c.eig_iterations, b.eig_iterations));
    // Wall time of the whole solve call (the solver's phase timings leave out some work, e.g. the
    // polishing rounds), against the budget for the whole solve.
    let solve_ms = phases.solve_s * 1e3;
    let allowed = b.time_ms;
    checks.push(Check {
        name: "time",
        ok: b.time_ms == u64::MAX || solve_ms <= allowed as f64,
        // A hard limit: the solver checks the clock at every trust-region and tCG iteration and in
        // the eigen-solver; rounding and the bound (bounded work) still finish after it runs out.
        fatal: true,
        detail: format!("solve {solve_ms:.1} ms <= {} ms", fmt_lim(lim(allowed))),
    });
    solve_ms
}

fn work_report(r: &Report, b: &Budget, solve_ms: f64) -> WorkReport {
    let c = r.counters;
    WorkReport {
        rank: Counter {
            used: r.rank as u64,
            budget: Some(b.r_max as u64),
        },
        rtr_iterations: Counter {
            used: c.rtr_iterations,
            budget: lim(b.rtr_iterations),
        },
        hvps: Counter {
            used: c.hvps,
            budget: lim(b.hvps),
        },
        cg_iterations: Counter {
            used: c.cg_iterations,
            budget: lim(b.cg_iterations),
        },
        eig_iterations: Counter {
            used: c.eig_iterations,
            budget: lim(b.eig_iterations),
        },
        time_ms: Counter {
            used: solve_ms.round() as u64,
            budget: lim(b.time_ms),
        },
        staircase_levels: c.staircase_levels,
        q_products: c.q_products,
    }
}

fn result_report(r: &Report) -> ResultReport {
    let us = |x: u64| x as f64 * 1e-6;
    ResultReport {
        status: status_name(r.status),
        certified: r.certified,
        sdp_certified: r.sdp_certified,
        cost: r.cost,
        sdp_value: r.sdp_value,
        lower_bound: r.lower_bound,
        gap: r.gap,
        relative_gap: r.relative_gap,
        rank: r.rank,
        solution_rank: r.solution_rank,
        proven_eta: r.proven_eta,
        timings: Timings {
            init: us(r.timings.init_us),
            optimize: us(r.timings.optimize_us),
            verify: us(r.timings.verify_us),
            round: us(r.timings.round_us),
        },
    }
}

/// The budget file's expectations: certification, gap, goldens, reference cost.
fn expectation_checks(g: &mut GraphResult, checks: &mut Vec<Check>, spec: &GraphSpec, r: &Report) {
    let e = &spec.expect;
    if e.must_certify {
        checks.push(fatal(
            "must_certify",
            r.certified,
            format!(
                "status {}, relative gap {:.3e}",
                status_name(r.status),
                r.relative_gap
            ),
        ));
    }
    if e.must_sdp_certify {
        checks.push(fatal(
            "must_sdp_certify",
            r.sdp_certified,
            format!(
                "sdp_certified = {}, lower bound {:.10e}",
                r.sdp_certified, r.lower_bound
            ),
        ));
    }
    if let Some(max) = e.max_relative_gap {
        checks.push(fatal(
            "max_relative_gap",
            r.relative_gap <= max,
            format!("relative gap {:.3e} <= {max:.3e}", r.relative_gap),
        ));
    }
    if let Some(gc) = e.golden_cost {
        let diff = (r.cost - gc).abs() / gc.abs().max(1e-300);
        g.golden.cost_rel_diff = Some(diff);
        checks.push(fatal(
            "golden_cost",
            diff <= e.golden_rel_tol,
            format!(
                "cost {:.12e} vs golden {gc:.12e}: relative difference {diff:.2e} <= {:.0e}",
                r.cost, e.golden_rel_tol
            ),
        ));
    }
    if let Some(gs) = &e.golden_status {
        let ok = gs == status_name(r.status);
        g.golden.status_match = Some(ok);
        checks.push(fatal(
            "golden_status",
            ok,
            format!("status {} vs golden {gs}", status_name(r.status)),
        ));
    }
    if let Some(rc) = e.reference_cost {
        let diff = (r.cost - rc) / rc.abs().max(1e-300);
        g.golden.reference_rel_diff = Some(diff);
        if let Some(tol) = e.reference_rel_tol {
            checks.push(fatal(
                "reference_cost",
                diff.abs() <= tol,
                format!(
                    "cost {:.10e} vs reference {rc:.10e}: relative difference {diff:.2e} (|.| <= {tol:.0e})",
                    r.cost
                ),
            ));
        }
    }
}
