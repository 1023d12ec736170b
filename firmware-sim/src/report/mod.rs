//! The per-graph report (memory, work against budgets, result, goldens) and its checks
//! (`checks`), rendered as a human table (`table`) or JSON (`json`).

mod checks;
mod json;
mod table;

pub use checks::build;
pub use json::json;
pub use table::text;

use serde::Serialize;
use sesync_core::Req;

use crate::alloc_count::AllocStats;
use crate::firmware::{Phases, RamLayout};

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
    /// Arena bytes needed for both phases (planning, then the solve, in the same buffer).
    pub arena_needed_bytes: Option<usize>,
    /// Highest use of the arena during the solve.
    pub arena_high_water: Option<Elements>,
    /// Highest use of the arena during planning.
    pub plan_scratch_high_water: Option<Elements>,
    /// plan bytes / high-water bytes - 1.
    pub plan_over_high_water: Option<f64>,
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

/// A percentage with one decimal.
fn pct(x: f64) -> String {
    format!("{:.1}%", 100.0 * x)
}
