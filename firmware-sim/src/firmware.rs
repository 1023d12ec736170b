//! The simulated target: fixed RAM sized from the budget, the graph streamed in from flash through
//! the core's `embedded_io` reader, plan and solve in one fixed arena, on a fixed stack, with a
//! counting window proving that the core never touches the heap.
//!
//! Every buffer of [`Ram`] is allocated by the host *before* the counting window opens; inside the
//! window only the core runs (plus this module's byte source and clock, which allocate nothing).

use std::time::Instant;

use sesync_core::g2o::{read_g2o, ReadOptions, ReadSummary};
use sesync_core::graph::id_table_len;
use sesync_core::plan::Plan;
use sesync_core::solver::{solve_timed, Options, Report, SolveError};
use sesync_core::trust_region::WorkLimits;
use sesync_core::{Arena, Edge, GraphError, GraphStorage, ParseError, Pose, Req};

use crate::alloc_count::{self, AllocStats};
use crate::budget::Budget;
use crate::source::{ChunkedSource, DEFAULT_CHUNK};
use crate::stack::{self, StackUse};

/// The wall clock the firmware's budget runs on (a cycle counter on a real target).
pub use sesync_std::solve::WallClock as InstantClock;

/// Bytes of each statically sized buffer of the firmware.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct RamLayout {
    /// The workspace arena (f64 and index parts).
    pub arena: usize,
    /// Edge storage (`max_edges` edges).
    pub edges: usize,
    /// Vertex ids (`max_vertices`).
    pub ids: usize,
    /// The reader's id hash table.
    pub id_table: usize,
    /// The reader's line buffer.
    pub line: usize,
    /// Edge scratch for disconnected graphs.
    pub edge_scratch: usize,
    /// The estimate (`max_vertices` poses).
    pub poses: usize,
    /// Per-component reports.
    pub reports: usize,
}

impl RamLayout {
    /// Buffers for a budget.
    pub fn of(b: &Budget) -> RamLayout {
        let edge = std::mem::size_of::<Edge>();
        RamLayout {
            arena: b.arena_bytes / 8 * 8,
            edges: b.max_edges.saturating_mul(edge),
            ids: b.max_vertices.saturating_mul(8),
            id_table: id_table_len(b.max_vertices.min(1 << 30)).saturating_mul(4),
            line: b.line_bytes,
            edge_scratch: b.edge_scratch.saturating_mul(edge),
            poses: b.max_vertices.saturating_mul(std::mem::size_of::<Pose>()),
            reports: b
                .max_components
                .saturating_mul(std::mem::size_of::<Report>()),
        }
    }

    /// Everything but the arena.
    pub fn graph_buffers(&self) -> usize {
        [
            self.edges,
            self.ids,
            self.id_table,
            self.line,
            self.edge_scratch,
            self.poses,
            self.reports,
        ]
        .iter()
        .fold(0usize, |a, &b| a.saturating_add(b))
    }

    /// All of it.
    pub fn total(&self) -> usize {
        self.arena.saturating_add(self.graph_buffers())
    }
}

/// The firmware's RAM: fixed buffers, allocated once before the core runs.
pub struct Ram {
    /// The one arena; the plan decides where its f64 part ends and the index part begins.
    pub arena: Vec<f64>,
    edges: Vec<Edge>,
    ids: Vec<u64>,
    table: Vec<u32>,
    line: Vec<u8>,
    edge_scratch: Vec<Edge>,
    poses: Vec<Pose>,
    reports: Vec<Report>,
}

fn filled<T: Copy>(len: usize, value: T, what: &str) -> Result<Vec<T>, String> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| {
        format!(
            "the host cannot allocate the simulated {what} ({len} x {} bytes)",
            std::mem::size_of::<T>()
        )
    })?;
    v.resize(len, value);
    Ok(v)
}

const BLANK_EDGE: Edge = Edge::ZERO;

/// A placeholder report for the per-component slots.
pub fn blank_report() -> Report {
    Report::BLANK
}

impl Ram {
    /// Allocate every buffer the budget names (host side, before any core call).
    pub fn allocate(b: &Budget) -> Result<Ram, String> {
        if b.max_vertices > (1 << 30) {
            return Err(format!(
                "max_vertices = {} exceeds the simulator's limit of 2^30",
                b.max_vertices
            ));
        }
        Ok(Ram {
            arena: filled(b.arena_bytes / 8, 0.0f64, "arena")?,
            edges: filled(b.max_edges, BLANK_EDGE, "edge storage")?,
            ids: filled(b.max_vertices, 0u64, "vertex ids")?,
            table: filled(id_table_len(b.max_vertices), 0u32, "id table")?,
            line: filled(b.line_bytes, 0u8, "line buffer")?,
            edge_scratch: filled(b.edge_scratch, BLANK_EDGE, "edge scratch")?,
            poses: filled(b.max_vertices, Pose::identity(3), "pose output")?,
            reports: filled(b.max_components, blank_report(), "report slots")?,
        })
    }
}

/// The arena itself when it holds `req` (f64s and indices share its words), else `None`.
pub fn holding(buf: &mut [f64], req: Req) -> Option<&mut [f64]> {
    (req.buffer_len() <= buf.len()).then_some(buf)
}

/// Bytes an arena needs to hold `req` (whole f64 words).
pub fn arena_bytes_for(req: Req) -> usize {
    req.buffer_len().saturating_mul(8)
}

/// What was read.
#[derive(Clone, Copy, Debug, Default)]
pub struct GraphInfo {
    /// Dimension.
    pub d: usize,
    /// Poses.
    pub n: usize,
    /// Edges.
    pub m: usize,
    /// The reader's line counts.
    pub summary: ReadSummary,
}

/// The solved case.
#[derive(Clone, Copy, Debug)]
pub struct Solved {
    /// Graph sizes.
    pub info: GraphInfo,
    /// The plan.
    pub plan: Plan,
    /// High-water mark of the planning phase (scratch).
    pub scratch_high_water: Req,
    /// High-water mark of the solve.
    pub high_water: Req,
    /// Combined report.
    pub report: Report,
    /// Connected components.
    pub components: usize,
}

/// How far the firmware got.
// Boxing the large variant would allocate inside the counting window; the value is moved once.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug)]
pub enum Outcome {
    /// The graph buffers could not be set up.
    Storage(GraphError),
    /// A line of the stream was rejected (capacity errors included).
    Read(ParseError),
    /// The stream was read but is not a usable graph.
    Graph(GraphError),
    /// The planner's scratch does not fit the arena.
    ScratchDoesNotFit { info: GraphInfo, needed: Req },
    /// Planning failed.
    Plan { info: GraphInfo, error: SolveError },
    /// The plan does not fit the arena.
    DoesNotFit {
        info: GraphInfo,
        plan: Plan,
        scratch_high_water: Req,
    },
    /// The solver failed.
    Solve {
        info: GraphInfo,
        plan: Plan,
        error: SolveError,
    },
    /// Solved (certified or not: see the report).
    Solved(Solved),
}

/// One firmware run: the outcome and what the host measured around it.
#[derive(Clone, Debug)]
pub struct Run {
    /// The outcome.
    pub outcome: Outcome,
    /// Allocator calls inside the counting window (must be zero).
    pub allocs: AllocStats,
    /// The solve thread's stack.
    pub stack: StackUse,
    /// Buffers.
    pub layout: RamLayout,
    /// Per-component reports (as many as the slots hold).
    pub components: Vec<Report>,
    /// `read` calls on the byte source.
    pub source_calls: u64,
    /// Bytes streamed.
    pub streamed: usize,
    /// Wall seconds of the window (read, plan, solve).
    pub wall_s: f64,
    /// The same, per phase.
    pub phases: Phases,
}

/// Solver options for a budget: the solver's defaults with the budget's limits as hard limits.
pub fn options(b: &Budget) -> Options {
    let mut o = Options {
        r_max: b.r_max,
        r0: b.r0(),
        ..Options::default()
    };
    o.limits = WorkLimits {
        rtr_iterations: b.rtr_iterations,
        hvps: b.hvps,
        cg_iterations: b.cg_iterations,
        eig_iterations: b.eig_iterations,
        time_us: b.time_ms.saturating_mul(1000),
    };
    o
}

/// Wall seconds per phase of the firmware.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Phases {
    /// Streaming the graph in (read and finish).
    pub read_s: f64,
    /// Planning.
    pub plan_s: f64,
    /// Solving.
    pub solve_s: f64,
}

/// The firmware's main: stream, plan, solve. Runs inside the counting window; allocates nothing.
fn firmware(
    ram: &mut Ram,
    flash: &[u8],
    opts: &Options,
    phases: &mut Phases,
) -> (Outcome, u64, usize) {
    let t0 = Instant::now();
    let Ram {
        arena,
        edges,
        ids,
        table,
        line,
        edge_scratch,
        poses,
        reports,
    } = ram;
    let mut no_initial_guess: [Option<Pose>; 0] = [];
    let mut storage = match GraphStorage::new(edges, ids, &mut no_initial_guess, table) {
        Ok(s) => s,
        Err(e) => return (Outcome::Storage(e), 0, 0),
    };
    let mut src = ChunkedSource::new(flash, DEFAULT_CHUNK);
    let read = read_g2o(&mut src, line, &mut storage, &ReadOptions::default());
    let (calls, streamed) = (src.calls(), src.delivered());
    let summary = match read {
        Ok(s) => s,
        Err(e) => return (Outcome::Read(e), calls, streamed),
    };
    let graph = match storage.finish() {
        Ok(g) => g,
        Err(e) => return (Outcome::Graph(e), calls, streamed),
    };
    let info = GraphInfo {
        d: graph.d(),
        n: graph.n(),
        m: graph.m(),
        summary,
    };
    let done = |o: Outcome| (o, calls, streamed);
    let t1 = Instant::now();
    phases.read_s = (t1 - t0).as_secs_f64();

    // Plan in the arena (the planner's scratch is the same memory the solve will use).
    let scratch_req = Plan::scratch_req(info.d, info.n, info.m);
    let (plan, scratch_high_water) = {
        let Some(f) = holding(arena, scratch_req) else {
            return done(Outcome::ScratchDoesNotFit {
                info,
                needed: scratch_req,
            });
        };
        let mut scratch = Arena::new(f);
        match Plan::compute(&graph, opts, &mut scratch, edge_scratch) {
            Ok(p) => (p, scratch.high_water()),
            Err(error) => return done(Outcome::Plan { info, error }),
        }
    };

    let t2 = Instant::now();
    phases.plan_s = (t2 - t1).as_secs_f64();

    // Solve in the same arena.
    let Some(f) = holding(arena, plan.total) else {
        return done(Outcome::DoesNotFit {
            info,
            plan,
            scratch_high_water,
        });
    };
    let mut ws = Arena::new(f);
    let es = plan.edge_scratch.min(edge_scratch.len());
    let out = poses.get_mut(..info.n).unwrap_or(&mut []);
    let mut clock = InstantClock::new();
    let solved = solve_timed(
        &graph,
        opts,
        &mut ws,
        edge_scratch.get_mut(..es).unwrap_or(&mut []),
        out,
        reports,
        &mut clock,
    );
    phases.solve_s = t2.elapsed().as_secs_f64();
    match solved {
        Ok((report, components)) => done(Outcome::Solved(Solved {
            info,
            plan,
            scratch_high_water,
            high_water: ws.high_water(),
            report,
            components,
        })),
        Err(error) => done(Outcome::Solve { info, plan, error }),
    }
}

/// Run one graph on the simulated target. `Err` only when the host itself cannot set it up
/// (allocating the simulated RAM, creating the thread).
pub fn run(budget: &Budget, flash: &[u8]) -> Result<Run, String> {
    let layout = RamLayout::of(budget);
    let mut ram = Ram::allocate(budget)?;
    let opts = options(budget);
    let ram_ref = &mut ram;
    let ((result, allocs), stack) = stack::run_measured(budget.stack_bytes, move || {
        alloc_count::count(move || {
            let t0 = Instant::now();
            let mut phases = Phases::default();
            let r = firmware(ram_ref, flash, &opts, &mut phases);
            (r, t0.elapsed().as_secs_f64(), phases)
        })
    })
    .map_err(|e| format!("cannot start the simulated firmware thread: {e}"))?;
    let ((outcome, source_calls, streamed), wall_s, phases) = result;
    let components = match &outcome {
        Outcome::Solved(s) => ram.reports[..s.components.min(ram.reports.len())].to_vec(),
        _ => Vec::new(),
    };
    Ok(Run {
        outcome,
        allocs,
        stack,
        layout,
        components,
        source_calls,
        streamed,
        wall_s,
        phases,
    })
}
