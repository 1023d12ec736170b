//! Calls into `sesync-core` shared by the two check programs: `nostd-check` (x86_64 Linux) includes
//! this file as a module, and `cortex-m7` includes it with `#[path = ...]`. Only `core` is used, all
//! memory is on the stack (kept small: the Cortex-M7 image shares 512 KiB with its static arena),
//! and inputs go through `black_box` so the calls are not folded away.
//!
//! Extend it as the core grows (g2o reader, sparse Cholesky, ...): add a step, check its result, and
//! give its failure its own `Failure` value.

use core::hint::black_box;

use sesync_core::graph::{connected_components, id_table_len, Edge, GraphStorage, Pose};
use sesync_core::plan::Plan;
use sesync_core::solver::{solve, Options};
use sesync_core::workspace::{Arena, Req};

/// f64 words of the solve's workspace (f64s and indices share them; the plan must fit: checked).
const SOLVE_WORDS: usize = 1280;

/// Vertex capacity of the test graph.
const N: usize = 8;
/// Edge capacity of the test graph.
const M: usize = 8;

/// What the exercise measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Report {
    /// Poses in the finished graph.
    pub n: usize,
    /// Edges in the finished graph.
    pub m: usize,
    /// Connected components.
    pub components: usize,
    /// Arena high-water mark (f64 elements, index elements).
    pub high_water: (usize, usize),
    /// Workspace bytes the plan asked for (and the solve used: they must agree).
    pub solve_bytes: usize,
    /// Objective (11) of the certified estimate (exact data: zero up to rounding).
    pub cost: f64,
}

/// The step that gave an unexpected result.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failure {
    /// `GraphStorage::new` refused the buffers.
    Storage,
    /// `push_edge` refused a valid edge.
    PushEdge,
    /// `push_edge` accepted an invalid edge.
    BadEdgeAccepted,
    /// `finish` failed.
    Finish,
    /// Wrong n, m, ids order or component labels.
    Graph,
    /// `connected_components` failed.
    Components,
    /// The arena handed out wrong memory or failed.
    Arena,
    /// The plan failed or does not fit the static workspace.
    Plan,
    /// The solve failed, was not certified, or used other memory than planned.
    Solve,
}

impl Failure {
    /// Process exit code for this failure (0 is success, 101 is a panic).
    pub fn code(self) -> i32 {
        10 + self as i32
    }
}

/// A quarter turn, packed as an edge stores a planar rotation (cos, sin, 0, 0).
const QUARTER_TURN: [f64; 4] = [0.0, 1.0, 0.0, 0.0];
/// No turn, packed.
const NO_TURN: [f64; 4] = [1.0, 0.0, 0.0, 0.0];

/// Build a small 2D graph (a square loop plus a separate edge), find its components, use an arena.
pub fn run() -> Result<Report, Failure> {
    let mut edges = [Edge::ZERO; M];
    let mut ids = [0u64; N];
    let mut poses = [None::<Pose>; N];
    let mut table = [0u32; id_table_len(N)];
    let mut storage = GraphStorage::new(&mut edges, &mut ids, &mut poses, &mut table)
        .map_err(|_| Failure::Storage)?;

    // A square 10 -> 20 -> 30 -> 40 -> 10 (quarter turns, unit steps) and a separate edge 7 -> 5,
    // pushed out of id order so `finish` has to renumber.
    let loop_ids: [u64; 5] = black_box([10, 20, 30, 40, 10]);
    for w in loop_ids.windows(2) {
        storage
            .push_edge(
                2,
                w[0],
                w[1],
                black_box(QUARTER_TURN),
                [1.0, 0.0, 0.0],
                10.0,
                100.0,
            )
            .map_err(|_| Failure::PushEdge)?;
    }
    storage
        .push_edge(
            2,
            black_box(7),
            black_box(5),
            NO_TURN,
            [0.5, 0.0, 0.0],
            1.0,
            1.0,
        )
        .map_err(|_| Failure::PushEdge)?;
    // A non-positive kappa must be a typed error, not a panic.
    if storage
        .push_edge(2, 1, 2, NO_TURN, [0.0; 3], black_box(-1.0), 1.0)
        .is_ok()
    {
        return Err(Failure::BadEdgeAccepted);
    }
    storage
        .set_pose(2, 5, Pose::identity(2))
        .map_err(|_| Failure::PushEdge)?;

    let graph = storage.finish().map_err(|_| Failure::Finish)?;
    let (n, m) = (graph.n(), graph.m());
    // Dense indices are ranks of ids: 5, 7, 10, 20, 30, 40.
    if n != 6 || m != 5 || graph.id(0) != 5 || graph.id(5) != 40 || graph.initial_pose(0).is_none()
    {
        return Err(Failure::Graph);
    }

    let mut parent = [0u32; N];
    let mut label = [0u32; N];
    let components =
        connected_components(&graph, &mut parent, &mut label).map_err(|_| Failure::Components)?;
    if components != 2 || label[..n] != [0, 0, 1, 1, 1, 1] {
        return Err(Failure::Graph);
    }

    // 80 f64 words: 16 f64s from the front, then 20 indices (10 words) from the back in a scope.
    let mut f = [0f64; 80];
    let mut arena = Arena::new(&mut f);
    let a = arena.f64s(black_box(16)).map_err(|_| Failure::Arena)?;
    a[15] = 1.5;
    let peak = {
        let mut scope = arena.scope();
        let b = scope.idx(black_box(20)).map_err(|_| Failure::Arena)?;
        b[19] = 3;
        if scope.f64s(black_box(1000)).is_ok()
            || scope.check(Req::f64s(54)).is_err()
            || scope.check(Req::f64s(55)).is_ok()
        {
            return Err(Failure::Arena);
        }
        scope.high_water()
    };
    arena.absorb(peak);
    if arena.available_bytes() != 64 * 8 || a[15] != 1.5 {
        return Err(Failure::Arena);
    }
    let hw = arena.high_water();
    if hw != (Req { f64s: 16, idx: 20 }) {
        return Err(Failure::Arena);
    }

    // The whole SE-Sync pipeline on this graph: plan, solve both components, certify. The data
    // are exact (a closed square of quarter turns), so the estimate must be proven optimal.
    // Staircase at its first rank only (d): every component then ends at the plan's rank, and
    // the high-water mark is the plan exactly.
    let opts = Options {
        r_max: Options::default().first_rank(graph.d()),
        ..Options::default()
    };
    let mut edge_scratch = [Edge::ZERO; M];
    let plan = {
        let mut sf = [0f64; 528];
        let mut scratch = Arena::new(&mut sf);
        Plan::compute(&graph, &opts, &mut scratch, &mut edge_scratch).map_err(|_| Failure::Plan)?
    };
    if plan.total.buffer_len() > SOLVE_WORDS {
        return Err(Failure::Plan);
    }
    let mut wf = [0f64; SOLVE_WORDS];
    let mut work = Arena::new(&mut wf);
    let mut estimate = [Pose::IDENTITY; N];
    let (rep, count) = solve(
        &graph,
        &opts,
        &mut work,
        &mut edge_scratch,
        &mut estimate,
        &mut [],
    )
    .map_err(|_| Failure::Solve)?;
    if !rep.certified
        || count != 2
        || work.high_water().bytes() != plan.total.bytes()
        || rep.cost.is_nan()
        || rep.cost >= 1e-9
    {
        return Err(Failure::Solve);
    }

    Ok(black_box(Report {
        n,
        m,
        components,
        high_water: (hw.f64s, hw.idx),
        solve_bytes: plan.bytes(),
        cost: rep.cost,
    }))
}
