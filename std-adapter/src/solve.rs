//! Host-side solve: a `Vec`-backed workspace sized exactly from the core's plan (the first rank's,
//! grown only when the solve needs more: [`solve_graph_observed`]), a wall clock, and the result as
//! JSON.

use std::time::Instant;

use serde_json::{json, Value};
use sesync_core::graph::connected_components;
use sesync_core::plan::Plan;
use sesync_core::solver::{solve_lent, HeldAnalyses, Options, Report, SolveError, Status};
use sesync_core::trust_region::{Clock, SolveEvent, WorkLimits};
use sesync_core::{Arena, Edge, Graph, Pose};

/// Microseconds since construction, from `std::time::Instant`.
pub struct WallClock(Instant);

impl WallClock {
    /// A clock starting now.
    pub fn new() -> Self {
        WallClock(Instant::now())
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for WallClock {
    fn micros(&mut self) -> u64 {
        u64::try_from(self.0.elapsed().as_micros()).unwrap_or(u64::MAX)
    }
}

/// Everything a host solve produces.
#[derive(Clone, Debug)]
pub struct HostSolution {
    /// Combined report (all components).
    pub report: Report,
    /// Per-component reports.
    pub components: Vec<Report>,
    /// The estimate, one pose per dense vertex.
    pub poses: Vec<Pose>,
    /// The plan the workspace was sized from.
    pub plan: Plan,
    /// Workspace high-water mark actually used in the arena (what the solve borrowed from
    /// outside it, `plan.lent`, is in [`HostSolution::high_water_bytes`]).
    pub high_water: sesync_core::Req,
    /// Seconds spent planning.
    pub plan_s: f64,
    /// Seconds spent solving (everything after the plan).
    pub solve_s: f64,
}

impl HostSolution {
    /// Bytes of workspace the solve used: the arena's high-water mark and what it borrowed.
    pub fn high_water_bytes(&self) -> usize {
        self.high_water.and(self.plan.lent).bytes()
    }
}

/// The plan of a host solve of `graph` with `opts` (exact workspace: the arena and, for a
/// connected graph, the analyses and orders it borrows), from a scratch arena of its own.
pub fn plan_graph(graph: &Graph<'_>, opts: &Options) -> Result<Plan, SolveError> {
    let mut storage = LentStorage::default();
    planned(graph, opts, Orders::Lent, &mut storage).map(|p| p.plan)
}

/// The plan of core's own solve ([`Plan::compute`]: analyses made in the arena), which
/// [`solve_graph_as_firmware`] and any caller of `sesync_core::solver::solve` allocate.
pub fn plan_graph_as_firmware(graph: &Graph<'_>, opts: &Options) -> Result<Plan, SolveError> {
    let mut storage = LentStorage::default();
    planned(graph, opts, Orders::InArena, &mut storage).map(|p| p.plan)
}

/// Host buffers of what a solve borrows: the orders, the analyses' trees and L's rows (one
/// buffer per held analysis, sized when its tree is made).
#[derive(Default)]
pub struct LentStorage {
    orders: Vec<u32>,
    slots: Vec<f64>,
    rows: [Vec<u32>; 3],
}

impl LentStorage {
    /// The analyses `opts` holds for `graph`, made once in these buffers
    /// ([`HeldAnalyses::make`]; patterns and orderings in `scratch`), to lend to its solve.
    pub fn make<'h>(
        &'h mut self,
        graph: &'h Graph<'_>,
        opts: &Options,
        scratch: &mut Arena<'_>,
    ) -> Result<HeldAnalyses<'h>, SolveError> {
        let LentStorage {
            orders,
            slots,
            rows,
        } = self;
        *orders = vec![0u32; HeldAnalyses::orders_len(graph, opts)];
        *slots = vec![0.0f64; HeldAnalyses::slots_req(graph, opts).buffer_len()];
        let mut slot_arena = Arena::new(slots);
        let mut buffers = rows.iter_mut();
        let mut rows_for = |len: usize| {
            let buf = buffers.next()?;
            *buf = vec![0u32; len];
            Some(buf.as_mut_slice())
        };
        HeldAnalyses::make(graph, opts, orders, &mut slot_arena, scratch, &mut rows_for)
    }
}

/// A plan, the edge scratch it was computed with (the solve reuses it) and the analyses lent.
struct Planned<'h> {
    plan: Plan,
    edge_scratch: Vec<Edge>,
    lent: Option<HeldAnalyses<'h>>,
}

/// Plan a solve. With [`Orders::Lent`] and a connected graph, the held analyses are made here,
/// once, in `storage` ([`HeldAnalyses::make`]), and the plan is for a solve that borrows them
/// ([`Plan::compute_lent`]); otherwise core's plan ([`Plan::compute`]).
fn planned<'h>(
    graph: &'h Graph<'_>,
    opts: &Options,
    where_orders: Orders,
    storage: &'h mut LentStorage,
) -> Result<Planned<'h>, SolveError> {
    let (d, n, m) = (graph.d(), graph.n(), graph.m());
    let mut sf = vec![0.0f64; Plan::scratch_req(d, n, m).buffer_len()];
    let mut scratch = Arena::new(&mut sf);
    let mut edge_scratch: Vec<Edge> = graph.edges().to_vec();
    if where_orders == Orders::InArena || !connected(graph)? {
        let plan = Plan::compute(graph, opts, &mut scratch, &mut edge_scratch)?;
        return Ok(Planned {
            plan,
            edge_scratch,
            lent: None,
        });
    }
    let lent = storage.make(graph, opts, &mut scratch)?;
    let plan = Plan::compute_lent(graph, opts, &lent, &mut scratch)?;
    Ok(Planned {
        plan,
        edge_scratch,
        lent: Some(lent),
    })
}

/// Whether `graph` is connected.
fn connected(graph: &Graph<'_>) -> Result<bool, SolveError> {
    let (mut parent, mut label) = (vec![0u32; graph.n()], vec![0u32; graph.n()]);
    let count = connected_components(graph, &mut parent, &mut label).map_err(SolveError::Graph)?;
    Ok(count == 1)
}

/// Plan, allocate exactly, solve; plan larger and solve again only when that fell short for lack of
/// memory ([`solve_graph_observed`]).
pub fn solve_graph(graph: &Graph<'_>, opts: &Options) -> Result<HostSolution, SolveError> {
    solve_graph_observed(graph, opts, &mut |_| {})
}

/// The wall clock, forwarding the solver's events (staircase level, trust-region iteration,
/// verification) to a callback.
struct Observed<'f> {
    clock: WallClock,
    on_event: &'f mut dyn FnMut(SolveEvent),
}

impl Clock for Observed<'_> {
    fn micros(&mut self) -> u64 {
        self.clock.micros()
    }
    fn event(&mut self, event: SolveEvent) {
        (self.on_event)(event);
    }
}

/// [`solve_graph`], with the solver's events passed to `on_event` as they happen.
///
/// The workspace grows on demand when no work or memory limit is set. The first solve runs in the
/// plan for the first rank only, which is where every benchmark dataset certifies. The graph is
/// solved again, from the start, only when that solve fell short for lack of memory:
/// - it ended `max_rank_reached` (it needed a saddle escape): again in the plan for r_max (that
///   first solve stops as soon as its staircase does, [`Options::stop_at_max_rank`], since the
///   bound and refinement after it would be thrown away);
/// - it ended `gap_above_tolerance` without [`Options::residual_copy`]: again with the copy of the
///   certificate matrix, whose a posteriori rounding floor is far tighter on long trajectories.
///
/// Each solve is deterministic, so the result is the one a single solve with the final options
/// gives, bit for bit; the cost is the earlier solves' time when they do not suffice. With a
/// limit set, one solve with `opts` as given (the limits count one solve's work).
pub fn solve_graph_observed(
    graph: &Graph<'_>,
    opts: &Options,
    on_event: &mut dyn FnMut(SolveEvent),
) -> Result<HostSolution, SolveError> {
    // Bad options are the caller's error, not a reason to try a smaller workspace.
    opts.validate(graph.d())?;
    let unlimited = opts.limits == WorkLimits::UNLIMITED && opts.memory_limit == usize::MAX;
    if !unlimited {
        return solve_in_planned(graph, opts, on_event, Orders::Lent);
    }
    // A first solve that will be repeated at r_max when it ends max_rank_reached skips the tail
    // that would be thrown away ([`Options::stop_at_max_rank`]).
    let r_first = opts.first_rank(graph.d());
    let mut cur = Options {
        r_max: r_first,
        stop_at_max_rank: opts.stop_at_max_rank || r_first < opts.r_max,
        ..*opts
    };
    let (mut plan_s, mut solve_s) = (0.0, 0.0);
    loop {
        let mut sol = solve_in_planned(graph, &cur, on_event, Orders::Lent)?;
        plan_s += sol.plan_s;
        solve_s += sol.solve_s;
        let ended =
            |s: Status| sol.report.status == s || sol.components.iter().any(|c| c.status == s);
        let next = if ended(Status::MaxRankReached) && cur.r_max < opts.r_max {
            Options {
                r_max: opts.r_max,
                stop_at_max_rank: opts.stop_at_max_rank,
                ..cur
            }
        } else if ended(Status::GapAboveTolerance) && !cur.residual_copy {
            Options {
                residual_copy: true,
                ..cur
            }
        } else {
            (sol.plan_s, sol.solve_s) = (plan_s, solve_s);
            return Ok(sol);
        };
        cur = next;
    }
}

/// Where a host solve's analyses live.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Orders {
    /// The held analyses (and their orders) made once by the plan, outside the arena, and lent
    /// to the solve (for a connected graph; a disconnected one's components make their own).
    Lent,
    /// Made by the solve in its arena, as on firmware ([`Plan::compute`], `solve_timed`).
    InArena,
}

/// [`solve_graph`] exactly as firmware runs it: one plan ([`Plan::compute`]), one solve whose
/// analyses make their orders in the arena, so `high_water` is what the firmware's arena reaches
/// (no growth, no retry, no lent orders).
pub fn solve_graph_as_firmware(
    graph: &Graph<'_>,
    opts: &Options,
) -> Result<HostSolution, SolveError> {
    solve_in_planned(graph, opts, &mut |_| {}, Orders::InArena)
}

/// Plan `graph` with `opts`, allocate exactly that workspace, solve.
fn solve_in_planned(
    graph: &Graph<'_>,
    opts: &Options,
    on_event: &mut dyn FnMut(SolveEvent),
    where_orders: Orders,
) -> Result<HostSolution, SolveError> {
    let t0 = Instant::now();
    let mut storage = LentStorage::default();
    let Planned {
        plan,
        mut edge_scratch,
        lent,
    } = planned(graph, opts, where_orders, &mut storage)?;
    let plan_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let mut f = vec![0.0f64; plan.total.buffer_len()];
    let mut arena = Arena::new(&mut f);
    let mut poses = vec![Pose::identity(graph.d()); graph.n()];
    let mut components = vec![empty_report(); plan.components];
    edge_scratch.truncate(plan.edge_scratch);
    let mut clock = Observed {
        clock: WallClock::new(),
        on_event,
    };
    let (report, _count) = solve_lent(
        graph,
        opts,
        &mut arena,
        &mut edge_scratch,
        &mut poses,
        &mut components,
        &mut clock,
        lent.as_ref(),
    )?;
    let high_water = arena.high_water();
    Ok(HostSolution {
        report,
        components,
        poses,
        plan,
        high_water,
        plan_s,
        solve_s: t1.elapsed().as_secs_f64(),
    })
}

fn empty_report() -> Report {
    Report::BLANK
}

/// A status in words, for people.
pub fn status_words(s: Status) -> &'static str {
    match s {
        Status::GloballyOptimal => "globally optimal (certified within the gap tolerance)",
        Status::RelaxationNotExact => {
            "not certified: rounding stays above the relaxation's value (likely not exact here)"
        }
        Status::GapAboveTolerance => "not certified: the provable gap is above the tolerance",
        Status::MaxRankReached => "not certified: the staircase reached its largest rank",
        Status::BudgetExhausted => "not certified: a work budget ran out",
        Status::EigenSolverFailed => "not certified: the eigen-solver did not converge",
    }
}

/// Snake-case name of a status.
pub fn status_name(s: Status) -> &'static str {
    match s {
        Status::GloballyOptimal => "globally_optimal",
        Status::RelaxationNotExact => "relaxation_not_exact",
        Status::GapAboveTolerance => "gap_above_tolerance",
        Status::MaxRankReached => "max_rank_reached",
        Status::BudgetExhausted => "budget_exhausted",
        Status::EigenSolverFailed => "eigen_solver_failed",
    }
}

/// A finite float as JSON, else null (JSON has no infinities).
fn num(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// The report as the JSON object `sesync solve --json` prints (timings in seconds).
pub fn report_json(graph: &Graph<'_>, sol: &HostSolution, read_s: f64) -> Value {
    let r = &sol.report;
    let us = |x: u64| x as f64 * 1e-6;
    json!({
        "status": status_name(r.status),
        "certified": r.certified,
        "sdp_certified": r.sdp_certified,
        "d": graph.d(),
        "poses": graph.n(),
        "edges": graph.m(),
        "components": sol.plan.components,
        "cost": num(r.cost),
        "sdp_value": num(r.sdp_value),
        "lower_bound": num(r.lower_bound),
        "gap": num(r.gap),
        "suboptimality": num(r.relative_gap),
        "proven_eta": num(r.proven_eta),
        "rounding_floor": num(r.rounding_floor),
        "rigorous_lower_bound": num(r.rigorous_lower_bound),
        "rigorous_certified": r.rigorous_certified,
        "rank": r.rank,
        "solution_rank": r.solution_rank,
        "staircase_levels": r.counters.staircase_levels,
        "rtr_iterations": r.counters.rtr_iterations,
        "rejected_steps": r.counters.rejected_steps,
        "hvps": r.counters.hvps,
        "cg_iterations": r.counters.cg_iterations,
        "eig_iterations": r.counters.eig_iterations,
        "certificate_factorizations": r.counters.certificate_factorizations,
        "rigorous_factorizations": r.counters.rigorous_factorizations,
        "polish_rounds": r.polish_rounds,
        "workspace_bytes": sol.plan.bytes(),
        "workspace_high_water_bytes": sol.high_water_bytes(),
        "nnz_l": {
            "translational": r.factors[0].nnz_l,
            "rotational": r.factors[1].nnz_l,
            "certificate": r.factors[2].nnz_l,
        },
        "time_s": read_s + sol.plan_s + sol.solve_s,
        "timings": {
            "read": read_s,
            "plan": sol.plan_s,
            "init": us(r.timings.init_us),
            "optimize": us(r.timings.optimize_us),
            "verify": us(r.timings.verify_us),
            "round": us(r.timings.round_us),
        },
        "per_component": sol.components.iter().map(|c| json!({
            "status": status_name(c.status),
            "certified": c.certified,
            "sdp_certified": c.sdp_certified,
            "cost": num(c.cost),
            "lower_bound": num(c.lower_bound),
        })).collect::<Vec<_>>(),
    })
}

/// The human summary `sesync solve` prints: `report` is [`report_json`]'s object.
pub fn summary_text(name: &str, sol: &HostSolution, report: &Value) -> String {
    let r = &sol.report;
    let t = &report["timings"];
    let secs = |x: Option<f64>| {
        let x = x.unwrap_or(0.0);
        if x < 1.0 {
            format!("{:.1} ms", 1e3 * x)
        } else {
            format!("{x:.2} s")
        }
    };
    let phase = |k: &str| secs(t[k].as_f64());
    let plural = |k: usize, one: &str| format!("{k} {one}{}", if k == 1 { "" } else { "s" });
    format!(
        "{name}: {}D, {} poses, {} edges, {}\n\
         status:       {} [{}]\n\
         cost:         {:.10}\n\
         lower bound:  {:.10} (rigorous: {:.10})\n\
         gap:          {:.3e} ({:.2e} relative)\n\
         rank:         {} (solution rank {})\n\
         iterations:   {}, {} trust-region ({} CG), {} eigen-solver\n\
         time:         {} (read {}, plan {}, init {}, optimize {}, verify {}, round {})\n\
         workspace:    {} bytes (plan), {} used\n",
        sol.plan.d,
        sol.plan.n,
        sol.plan.m,
        plural(sol.plan.components, "component"),
        status_words(r.status),
        status_name(r.status),
        r.cost,
        r.lower_bound,
        r.rigorous_lower_bound,
        r.gap,
        r.relative_gap,
        r.rank,
        r.solution_rank,
        plural(r.counters.staircase_levels as usize, "staircase level"),
        r.counters.rtr_iterations,
        r.counters.cg_iterations,
        r.counters.eig_iterations,
        secs(report["time_s"].as_f64()),
        phase("read"),
        phase("plan"),
        phase("init"),
        phase("optimize"),
        phase("verify"),
        phase("round"),
        sol.plan.bytes(),
        sol.high_water_bytes(),
    )
}

/// One-line description of a solve error for the command line.
pub fn describe_solve_error(e: &SolveError) -> String {
    match e {
        SolveError::BadOptions(what) => format!("bad options: {what}"),
        SolveError::OutOfMemory(o) => format!(
            "workspace too small: {:?} buffer needed {} more elements, {} available",
            o.buffer, o.requested, o.available
        ),
        SolveError::Sparse(s) => format!("sparse factorization failed: {s}"),
        SolveError::Graph(g) => format!("unusable graph: {g}"),
        SolveError::Numerical(n) => format!("numerical failure: {n:?}"),
        SolveError::Output { needed, found } => {
            format!("output buffer too short: need {needed}, got {found}")
        }
    }
}
