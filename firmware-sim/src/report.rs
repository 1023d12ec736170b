//! The per-graph report (memory, work against budgets, result, goldens) and its checks, as a human
//! table or JSON.

use std::fmt::Write as _;

use serde::Serialize;
use sesync_core::plan::Plan;
use sesync_core::solver::Report;
use sesync_core::{Buffer, GraphError, ParseErrorKind, Req};
use sesync_std::solve::{describe_solve_error, status_name};
use sesync_std::{describe_graph, describe_parse};

use crate::alloc_count::AllocStats;
use crate::budget::{Budget, GraphSpec};
use crate::firmware::{arena_bytes_for, GraphInfo, Outcome, Phases, RamLayout, Run};
use crate::source::DEFAULT_CHUNK;

/// The plan may exceed the measured high-water mark by at most this fraction.
pub const PLAN_SLACK: f64 = 0.10;

/// An element count pair.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Elements {
    /// f64 elements.
    pub f64s: usize,
    /// u32 index elements.
    pub indices: usize,
    /// Bytes.
    pub bytes: usize,
}

impl From<Req> for Elements {
    fn from(r: Req) -> Self {
        Elements {
            f64s: r.f64s,
            indices: r.idx,
            bytes: r.bytes(),
        }
    }
}

/// Allocator calls in the window.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Allocations {
    /// alloc + alloc_zeroed.
    pub allocs: u64,
    /// realloc.
    pub reallocs: u64,
    /// dealloc.
    pub frees: u64,
    /// Bytes requested.
    pub bytes: u64,
}

impl From<AllocStats> for Allocations {
    fn from(a: AllocStats) -> Self {
        Allocations {
            allocs: a.allocs,
            reallocs: a.reallocs,
            frees: a.frees,
            bytes: a.bytes,
        }
    }
}

/// Memory of one graph.
#[derive(Clone, Debug, Default, Serialize)]
pub struct MemoryReport {
    /// The arena the budget gives.
    pub arena_budget_bytes: usize,
    /// The plan of the solve (what the arena must hold while solving).
    pub plan: Option<Elements>,
    /// The planner's own scratch (held in the same arena before the solve).
    pub plan_scratch: Option<Elements>,
    /// Arena bytes needed for both phases under one split buffer.
    pub arena_needed_bytes: Option<usize>,
    /// Highest use of the arena during the solve.
    pub arena_high_water: Option<Elements>,
    /// Highest use of the arena during planning.
    pub plan_scratch_high_water: Option<Elements>,
    /// plan bytes / high-water bytes - 1.
    pub plan_over_high_water: Option<f64>,
    /// Capacities the arena was split into for the solve.
    pub arena_split: Option<Elements>,
    /// Non-zeros of the factors' L (translational, rotational, certificate).
    pub nnz_l: Option<[usize; 3]>,
    /// Buffers besides the arena.
    pub buffers: RamLayout,
    /// Their total.
    pub buffers_bytes: usize,
    /// Arena plus buffers: the static RAM of this firmware.
    pub static_total_bytes: usize,
    /// Stack budget.
    pub stack_budget_bytes: usize,
    /// Stack painted below the solve thread's entry.
    pub stack_painted_bytes: usize,
    /// Deepest stack byte written by the core.
    pub stack_high_water_bytes: usize,
    /// The work reached the bottom of the painted range (the mark is a lower bound).
    pub stack_saturated: bool,
    /// Allocator calls while the core ran (read, plan, solve): must all be zero.
    pub core_allocations: Allocations,
    /// `read` calls on the byte source.
    pub source_reads: u64,
    /// Bytes streamed through the reader.
    pub source_bytes: usize,
    /// At most this many bytes per `read` call.
    pub source_chunk: usize,
}

/// A counter against its budget (`budget: null` = unlimited).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Counter {
    /// Used (summed over components).
    pub used: u64,
    /// Budget (per component).
    pub budget: Option<u64>,
}

/// Work of one graph.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct WorkReport {
    /// Final staircase rank against r_max.
    pub rank: Counter,
    /// Trust-region iterations.
    pub rtr_iterations: Counter,
    /// Hessian-vector products.
    pub hvps: Counter,
    /// tCG iterations.
    pub cg_iterations: Counter,
    /// Eigen-solver iterations.
    pub eig_iterations: Counter,
    /// Wall time of the solve in milliseconds (the solver's phase timings).
    pub time_ms: Counter,
    /// Staircase levels visited.
    pub staircase_levels: u64,
    /// Products with Q~.
    pub q_products: u64,
}

/// Phase timings in seconds.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Timings {
    /// Matrices, factorizations, initialization.
    pub init: f64,
    /// Staircase optimization.
    pub optimize: f64,
    /// Certificates.
    pub verify: f64,
    /// Rounding and translations.
    pub round: f64,
}

/// The solver's answer.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ResultReport {
    /// Status name.
    pub status: &'static str,
    /// Proven globally optimal within the gap tolerance.
    pub certified: bool,
    /// Relaxation proven solved (valid lower bound).
    pub sdp_certified: bool,
    /// Cost of the estimate.
    pub cost: f64,
    /// SDP value at the final point.
    pub sdp_value: f64,
    /// Proven lower bound (null: none).
    pub lower_bound: f64,
    /// cost - lower bound.
    pub gap: f64,
    /// gap / |cost|.
    pub relative_gap: f64,
    /// Final rank.
    pub rank: usize,
    /// Numerical rank of Y.
    pub solution_rank: usize,
    /// The proven shift.
    pub proven_eta: f64,
    /// Phase timings.
    pub timings: Timings,
}

/// Goldens and references.
#[derive(Clone, Debug, Default, Serialize)]
pub struct GoldenReport {
    /// Golden cost.
    pub cost: Option<f64>,
    /// |cost - golden| / |golden|.
    pub cost_rel_diff: Option<f64>,
    /// Tolerance.
    pub rel_tol: f64,
    /// Golden status.
    pub status: Option<String>,
    /// Whether it matched.
    pub status_match: Option<bool>,
    /// External reference cost (e.g. the published optimum).
    pub reference_cost: Option<f64>,
    /// (cost - reference) / |reference|.
    pub reference_rel_diff: Option<f64>,
}

/// One check.
#[derive(Clone, Debug, Serialize)]
pub struct Check {
    /// Short name.
    pub name: &'static str,
    /// Passed.
    pub ok: bool,
    /// A failed check makes the run fail (false: reported only).
    pub fatal: bool,
    /// What was compared.
    pub detail: String,
}

/// Everything about one graph.
#[derive(Clone, Debug, Serialize)]
pub struct GraphResult {
    /// Name.
    pub name: String,
    /// `file` as in the budget file.
    pub file: String,
    /// Resolved path.
    pub path: String,
    /// How far the firmware got.
    pub outcome: &'static str,
    /// The error, when it did not solve.
    pub error: Option<String>,
    /// Dimension.
    pub d: Option<usize>,
    /// Poses.
    pub poses: Option<usize>,
    /// Edges.
    pub edges: Option<usize>,
    /// Connected components.
    pub components: Option<usize>,
    /// Memory.
    pub memory: MemoryReport,
    /// Work (null when it did not solve).
    pub work: Option<WorkReport>,
    /// Result (null when it did not solve).
    pub result: Option<ResultReport>,
    /// Goldens.
    pub golden: GoldenReport,
    /// The checks.
    pub checks: Vec<Check>,
    /// Every fatal check passed.
    pub pass: bool,
    /// Wall seconds of the firmware window (read, plan, solve).
    pub wall_s: f64,
    /// The same per phase.
    pub phases: Phases,
    /// What the streaming reader saw.
    pub stream: Option<StreamReport>,
}

/// The reader's line counts.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct StreamReport {
    /// Lines.
    pub lines: usize,
    /// Edge lines stored.
    pub edge_lines: usize,
    /// Vertex lines (initial guesses; not stored by this firmware).
    pub vertex_lines: usize,
    /// Blank lines.
    pub blank_lines: usize,
    /// Comment lines.
    pub comment_lines: usize,
}

fn lim(x: u64) -> Option<u64> {
    (x != u64::MAX).then_some(x)
}

fn pct(x: f64) -> String {
    format!("{:.1}%", 100.0 * x)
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

/// Build the report of one graph and run its checks.
pub fn build(spec: &GraphSpec, run: Result<Run, String>) -> GraphResult {
    let b = &spec.budget;
    let mut g = GraphResult {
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
    };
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

    let mut checks = Vec::new();
    let fatal = |name, ok, detail: String| Check {
        name,
        ok,
        fatal: true,
        detail,
    };
    checks.push(fatal(
        "core_allocations",
        run.allocs.is_zero(),
        format!(
            "{} allocs, {} reallocs, {} frees while the core read, planned and solved",
            run.allocs.allocs, run.allocs.reallocs, run.allocs.frees
        ),
    ));
    checks.push(fatal(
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
    ));

    let plan_fields = |g: &mut GraphResult, plan: &Plan, scratch: Option<Req>| {
        let scratch_req = Plan::scratch_req(plan.d, plan.n, plan.m);
        g.memory.plan = Some(plan.total.into());
        g.memory.plan_scratch = Some(scratch_req.into());
        g.memory.arena_needed_bytes =
            Some(arena_bytes_for(plan.total).max(arena_bytes_for(scratch_req)));
        g.memory.plan_scratch_high_water = scratch.map(Into::into);
        g.memory.nnz_l = Some(plan.factors.map(|f| f.sizes.nnz_l));
        g.components = Some(plan.components);
    };
    let info_fields = |g: &mut GraphResult, info: &GraphInfo| {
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
    };
    let mut solved = None;
    match run.outcome {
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
            info_fields(&mut g, &info);
            g.outcome = "does_not_fit";
            g.error = Some(does_not_fit(
                "the planner's scratch",
                arena_bytes_for(needed),
                b.arena_bytes,
            ));
        }
        Outcome::Plan { info, error } => {
            info_fields(&mut g, &info);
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
            info_fields(&mut g, &info);
            plan_fields(&mut g, &plan, Some(scratch_high_water));
            g.outcome = "does_not_fit";
            g.error = Some(does_not_fit(
                "the plan",
                arena_bytes_for(plan.total),
                b.arena_bytes,
            ));
        }
        Outcome::Solve { info, plan, error } => {
            info_fields(&mut g, &info);
            plan_fields(&mut g, &plan, None);
            g.outcome = "solve_error";
            g.error = Some(describe_solve_error(&error));
        }
        Outcome::Solved(s) => {
            info_fields(&mut g, &s.info);
            plan_fields(&mut g, &s.plan, Some(s.scratch_high_water));
            g.outcome = "solved";
            g.components = Some(s.components);
            g.memory.arena_high_water = Some(s.high_water.into());
            g.memory.arena_split = Some(s.split.into());
            solved = Some(s);
        }
    }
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

fn solved_checks(
    g: &mut GraphResult,
    checks: &mut Vec<Check>,
    spec: &GraphSpec,
    b: &Budget,
    s: &crate::firmware::Solved,
    components: &[Report],
    phases: &Phases,
) {
    let fatal = |name, ok, detail: String| Check {
        name,
        ok,
        fatal: true,
        detail,
    };
    let r = &s.report;
    // Memory: the plan bounds the high-water mark and is tight.
    let (plan, hw) = (s.plan.total, s.high_water);
    let over = plan.bytes() as f64 / (hw.bytes().max(1)) as f64 - 1.0;
    g.memory.plan_over_high_water = Some(over);
    checks.push(fatal(
        "plan_bounds_high_water",
        hw.f64s <= plan.f64s && hw.idx <= plan.idx,
        format!(
            "high-water {} f64 + {} idx <= plan {} f64 + {} idx",
            hw.f64s, hw.idx, plan.f64s, plan.idx
        ),
    ));
    checks.push(fatal(
        "plan_tight",
        over <= PLAN_SLACK,
        format!(
            "plan {} bytes is {} above the high-water {} bytes (limit {})",
            plan.bytes(),
            pct(over),
            hw.bytes(),
            pct(PLAN_SLACK)
        ),
    ));
    let scratch_req = Plan::scratch_req(s.plan.d, s.plan.n, s.plan.m);
    let shw = s.scratch_high_water;
    checks.push(fatal(
        "plan_scratch_bounds_high_water",
        shw.f64s <= scratch_req.f64s && shw.idx <= scratch_req.idx,
        format!(
            "planning high-water {} bytes <= scratch requirement {} bytes",
            shw.bytes(),
            scratch_req.bytes()
        ),
    ));

    // Work: every component's counters against the per-component limits.
    let slots = components.len();
    checks.push(fatal(
        "component_reports",
        s.components <= slots,
        format!(
            "{} components, {} report slots (max_components)",
            s.components, slots
        ),
    ));
    let per = |name: &'static str, get: &dyn Fn(&Report) -> u64, limit: u64| {
        let worst = components.iter().map(get).max().unwrap_or(0);
        Check {
            name,
            ok: worst <= limit,
            fatal: true,
            detail: format!(
                "{worst} (worst component) <= {} per component",
                fmt_lim(lim(limit))
            ),
        }
    };
    checks.push(per("rank", &|c: &Report| c.rank as u64, b.r_max as u64));
    checks.push(per(
        "rtr_iterations",
        &|c: &Report| c.counters.rtr_iterations,
        b.rtr_iterations,
    ));
    checks.push(per("hvps", &|c: &Report| c.counters.hvps, b.hvps));
    checks.push(per(
        "cg_iterations",
        &|c: &Report| c.counters.cg_iterations,
        b.cg_iterations,
    ));
    checks.push(per(
        "eig_iterations",
        &|c: &Report| c.counters.eig_iterations,
        b.eig_iterations,
    ));
    // Wall time of the whole solve call (the solver's phase timings leave out some work, e.g. the
    // polishing rounds), against the per-component budget times the number of components.
    let solve_ms = phases.solve_s * 1e3;
    let allowed = b.time_ms.saturating_mul(s.components.max(1) as u64);
    checks.push(Check {
        name: "time",
        ok: b.time_ms == u64::MAX || solve_ms <= allowed as f64,
        // The solver checks the clock between iterations, and rounding and verification finish
        // after it: wall time can overshoot by one iteration plus those. Reported, not fatal.
        fatal: false,
        detail: format!(
            "solve {solve_ms:.1} ms <= {} ms ({} per component; checked by the solver between \
             iterations, so it can overshoot; not fatal)",
            fmt_lim(lim(allowed)),
            fmt_lim(lim(b.time_ms))
        ),
    });
    let c = r.counters;
    g.work = Some(WorkReport {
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
    });
    let us = |x: u64| x as f64 * 1e-6;
    g.result = Some(ResultReport {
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
    });

    // Expectations.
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

/// The whole run as JSON.
pub fn json(source: &str, results: &[GraphResult], total_s: f64) -> serde_json::Value {
    let failed: Vec<&str> = results
        .iter()
        .filter(|g| !g.pass)
        .map(|g| g.name.as_str())
        .collect();
    serde_json::json!({
        "budget_file": source,
        "graphs": results,
        "summary": {
            "graphs": results.len(),
            "passed": results.len() - failed.len(),
            "failed": failed,
            "core_allocations": results.iter().map(|g| g.memory.core_allocations.allocs
                + g.memory.core_allocations.reallocs).sum::<u64>(),
            "total_s": total_s,
        },
        "pass": failed.is_empty(),
    })
}

fn kib(bytes: usize) -> String {
    if bytes >= 10 << 20 {
        format!("{:.1} MiB", bytes as f64 / (1 << 20) as f64)
    } else {
        format!("{:.1} KiB", bytes as f64 / 1024.0)
    }
}

fn opt_kib(x: Option<usize>) -> String {
    x.map_or("-".into(), kib)
}

fn counter(c: Counter) -> String {
    match c.budget {
        Some(b) => format!("{}/{}", c.used, b),
        None => format!("{}/-", c.used),
    }
}

fn sci(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.10e}")
    } else {
        "-".into()
    }
}

/// Render rows as an aligned table (first row is the header).
fn table(rows: &[Vec<String>]) -> String {
    let cols = rows.iter().map(Vec::len).max().unwrap_or(0);
    let mut w = vec![0usize; cols];
    for r in rows {
        for (k, c) in r.iter().enumerate() {
            w[k] = w[k].max(c.chars().count());
        }
    }
    let mut out = String::new();
    for (i, r) in rows.iter().enumerate() {
        let line: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(k, c)| {
                if k == 0 {
                    format!("{c:<width$}", width = w[k])
                } else {
                    format!("{c:>width$}", width = w[k])
                }
            })
            .collect();
        let _ = writeln!(out, "{}", line.join("  ").trim_end());
        if i == 0 {
            let total: usize = w.iter().sum::<usize>() + 2 * cols.saturating_sub(1);
            let _ = writeln!(out, "{}", "-".repeat(total));
        }
    }
    out
}

/// The human report.
pub fn text(source: &str, results: &[GraphResult], total_s: f64) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "firmware-sim: {} graph(s) from {source}\n",
        results.len()
    );
    let mut mem = vec![[
        "memory",
        "d",
        "poses",
        "edges",
        "arena",
        "plan",
        "scratch",
        "needed",
        "high-water",
        "plan/hw",
        "buffers",
        "stack",
        "stack hw",
        "allocs",
    ]
    .map(String::from)
    .to_vec()];
    let mut work = vec![[
        "work (used/budget)",
        "rank",
        "rtr iters",
        "HVPs",
        "CG iters",
        "eig iters",
        "time ms",
    ]
    .map(String::from)
    .to_vec()];
    let mut res = vec![[
        "result",
        "status",
        "cert",
        "sdp",
        "cost",
        "lower bound",
        "rel gap",
        "golden diff",
        "F* diff",
        "wall s",
        "check",
    ]
    .map(String::from)
    .to_vec()];
    for g in results {
        let m = &g.memory;
        let num = |x: Option<usize>| x.map_or("-".into(), |v| v.to_string());
        mem.push(vec![
            g.name.clone(),
            num(g.d),
            num(g.poses),
            num(g.edges),
            kib(m.arena_budget_bytes),
            opt_kib(m.plan.map(|p| p.bytes)),
            opt_kib(m.plan_scratch.map(|p| p.bytes)),
            opt_kib(m.arena_needed_bytes),
            opt_kib(m.arena_high_water.map(|p| p.bytes)),
            m.plan_over_high_water
                .map_or("-".into(), |x| format!("+{}", pct(x))),
            kib(m.buffers_bytes),
            kib(m.stack_budget_bytes),
            format!(
                "{}{}",
                if m.stack_saturated { ">=" } else { "" },
                kib(m.stack_high_water_bytes)
            ),
            (m.core_allocations.allocs + m.core_allocations.reallocs + m.core_allocations.frees)
                .to_string(),
        ]);
        if let Some(w) = &g.work {
            work.push(vec![
                g.name.clone(),
                counter(w.rank),
                counter(w.rtr_iterations),
                counter(w.hvps),
                counter(w.cg_iterations),
                counter(w.eig_iterations),
                counter(w.time_ms),
            ]);
        } else {
            work.push(vec![g.name.clone(), "-".into()]);
        }
        let verdict = if g.pass { "ok" } else { "FAIL" }.to_string();
        if let Some(r) = &g.result {
            res.push(vec![
                g.name.clone(),
                r.status.into(),
                if r.certified { "yes" } else { "no" }.into(),
                if r.sdp_certified { "yes" } else { "no" }.into(),
                sci(r.cost),
                sci(r.lower_bound),
                format!("{:.2e}", r.relative_gap),
                g.golden
                    .cost_rel_diff
                    .map_or("-".into(), |x| format!("{x:.1e}")),
                g.golden
                    .reference_rel_diff
                    .map_or("-".into(), |x| format!("{x:+.1e}")),
                format!("{:.3}", g.wall_s),
                verdict,
            ]);
        } else {
            res.push(vec![
                g.name.clone(),
                g.outcome.into(),
                "-".into(),
                "-".into(),
                "-".into(),
                "-".into(),
                "-".into(),
                "-".into(),
                "-".into(),
                format!("{:.3}", g.wall_s),
                verdict,
            ]);
        }
    }
    out.push_str(&table(&mem));
    out.push('\n');
    out.push_str(&table(&work));
    out.push('\n');
    out.push_str(&table(&res));
    let _ = writeln!(
        out,
        "\narena: the budget; plan: what the solve holds; scratch: what planning holds (same arena, \
         before the solve); needed: max of both; buffers: graph storage, line, poses, reports; \
         stack hw: deepest stack byte the core wrote (painted stack); allocs: allocator calls while \
         the core ran (must be 0). Work limits are hard limits inside the solver, per connected \
         component (the eigen-solver budget covers all saddle escapes together)."
    );
    let failed: Vec<&GraphResult> = results.iter().filter(|g| !g.pass).collect();
    let warned: Vec<(&GraphResult, &Check)> = results
        .iter()
        .flat_map(|g| {
            g.checks
                .iter()
                .filter(|c| !c.ok && !c.fatal)
                .map(move |c| (g, c))
        })
        .collect();
    for (g, c) in &warned {
        let _ = writeln!(out, "warning: {}: {}: {}", g.name, c.name, c.detail);
    }
    for g in &failed {
        for c in g.checks.iter().filter(|c| !c.ok && c.fatal) {
            let _ = writeln!(out, "FAIL: {}: {}: {}", g.name, c.name, c.detail);
        }
    }
    let _ = writeln!(
        out,
        "\n{} of {} graph(s) passed in {total_s:.2} s{}",
        results.len() - failed.len(),
        results.len(),
        if failed.is_empty() {
            ""
        } else {
            "; see FAIL lines"
        }
    );
    out
}
