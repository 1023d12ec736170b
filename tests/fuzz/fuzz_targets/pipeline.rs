//! The whole pipeline on small structured graphs with arbitrary numbers: graph validation, the
//! plan, and a solve in an arena of exactly the planned size, under a small work budget; for a
//! connected graph, the host's path too (analyses lent from outside the arena), bit for bit.
//!
//! Numbers come from [`Num`], which favours the dangerous ones: NaN, infinities, zero, huge and
//! tiny magnitudes, and exact copies (degenerate geometry: identical poses, repeated edges). Any
//! input must give a typed error or a report whose claims hold: budgets respected, high-water
//! mark within the plan, finite estimates, and a certificate only with a consistent bound.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use sesync_core::g2o::unit_quaternion;
use sesync_core::graph::rotation::planar_rotation;
use sesync_core::plan::Plan;
use sesync_core::solver::{
    solve, solve_lent, HeldAnalyses, Options, Report, SolveError, Status,
};
use sesync_core::trust_region::{NoClock, WorkLimits};
use sesync_core::{Arena, Edge, Graph, Pose};

/// A number that is often an edge case.
#[derive(Arbitrary, Debug, Clone, Copy)]
enum Num {
    Small(i8),
    Value(f64),
    Scaled(i8, i16),
    Zero,
    One,
    Nan,
    Inf,
    NegInf,
    Huge,
    Tiny,
}

impl Num {
    fn get(self) -> f64 {
        match self {
            Num::Small(k) => k as f64 / 8.0,
            Num::Value(x) => x,
            // mantissa k/16 at 2^e, e in about [-1100, 1100]: subnormals to overflow.
            Num::Scaled(k, e) => k as f64 / 16.0 * 2f64.powi(e as i32 % 1100),
            Num::Zero => 0.0,
            Num::One => 1.0,
            Num::Nan => f64::NAN,
            Num::Inf => f64::INFINITY,
            Num::NegInf => f64::NEG_INFINITY,
            Num::Huge => 1e300,
            Num::Tiny => 1e-300,
        }
    }
}

#[derive(Arbitrary, Debug)]
struct RawEdge {
    i: u8,
    j: u8,
    /// 2D: the angle is q[0]; 3D: the quaternion (normalised by the reader's conversion).
    q: [Num; 4],
    t: [Num; 3],
    kappa: Num,
    tau: Num,
    /// Use the rotation matrix built from `q` as given, unnormalised (tests validation).
    raw_rotation: bool,
}

#[derive(Arbitrary, Debug)]
struct Input {
    three_d: bool,
    n: u8,
    edges: Vec<RawEdge>,
    /// Initial guess: chordal (false) or random with this seed.
    random_init: Option<u8>,
    hvps: u16,
    rtr_iterations: u8,
    eig_iterations: u8,
    r_max_extra: u8,
}

/// The packed rotation of an edge: raw numbers (any four, which validation must judge) or a
/// planar angle / quaternion through the reader's conversions.
fn packed(d: usize, e: &RawEdge) -> [f64; 4] {
    let q = e.q.map(Num::get);
    if e.raw_rotation {
        q
    } else if d == 2 {
        planar_rotation(q[0])
    } else {
        unit_quaternion(q).unwrap_or([f64::NAN; 4])
    }
}

fn check(report: &Report, opts: &Options, graph: &Graph<'_>, poses: &[Pose]) {
    let c = report.counters;
    let l = opts.limits;
    // Totals over the whole solve, whatever the number of components (a disconnected graph once
    // gave every component the whole budget: found here).
    assert!(c.hvps <= l.hvps, "{c:?} over {l:?}");
    assert!(c.rtr_iterations <= l.rtr_iterations, "{c:?} over {l:?}");
    assert!(c.eig_iterations <= l.eig_iterations, "{c:?} over {l:?}");
    if report.certified {
        assert_eq!(report.status, Status::GloballyOptimal);
        assert!(report.sdp_certified);
        assert!(report.lower_bound <= report.cost, "{report:?}");
    }
    if report.rigorous_certified {
        assert!(report.sdp_certified);
        assert!(report.rigorous_lower_bound <= report.cost, "{report:?}");
    }
    if report.cost.is_finite() && report.lower_bound.is_finite() && report.sdp_certified {
        let slack = 1e-9 * report.cost.abs().max(1.0);
        assert!(report.lower_bound <= report.cost + slack, "{report:?}");
    }
    let d = graph.d();
    for p in &poses[..graph.n()] {
        assert!(
            p.rotation(d)[..d * d].iter().all(|x| x.is_finite()),
            "{p:?}"
        );
    }
}

fuzz_target!(|input: Input| {
    let d = if input.three_d { 3 } else { 2 };
    let n = 2 + input.n as usize % 9;
    let edges: Vec<Edge> = input
        .edges
        .iter()
        .take(24)
        .map(|e| Edge {
            i: e.i as u32 % n as u32,
            j: e.j as u32 % n as u32,
            q: packed(d, e),
            t: e.t.map(Num::get),
            kappa: e.kappa.get(),
            tau: e.tau.get(),
        })
        .collect();
    let Ok(graph) = Graph::new(d, n, &edges, &[], &[]) else {
        return;
    };
    let mut opts = Options::default();
    opts.limits = WorkLimits {
        hvps: 50 + input.hvps as u64 % 4000,
        rtr_iterations: 1 + input.rtr_iterations as u64,
        eig_iterations: 1 + input.eig_iterations as u64 * 4,
        ..WorkLimits::UNLIMITED
    };
    opts.r_max = (opts.first_rank(d) + input.r_max_extra as usize % 4).min(opts.r_max);
    if let Some(seed) = input.random_init {
        opts.init = sesync_core::solver::Initialization::Random(seed as u64);
    }
    let sreq = Plan::scratch_req(d, n, graph.m());
    let mut sf = vec![0.0; sreq.buffer_len()];
    let mut scratch = Arena::new(&mut sf);
    let mut edge_scratch = edges.clone();
    let Ok(plan) = Plan::compute(&graph, &opts, &mut scratch, &mut edge_scratch) else {
        return;
    };
    let mut f = vec![0.0; plan.total.buffer_len()];
    let mut arena = Arena::new(&mut f);
    let mut poses = vec![Pose::identity(d); n];
    let mut reports = vec![Report::BLANK; plan.components];
    edge_scratch.truncate(plan.edge_scratch);
    let result = solve(
        &graph,
        &opts,
        &mut arena,
        &mut edge_scratch,
        &mut poses,
        &mut reports,
    );
    let hw = arena.high_water();
    assert!(
        hw.bytes() <= plan.total.bytes(),
        "high water {hw:?} above the plan {:?}",
        plan.total
    );
    if let Ok((report, _)) = result {
        check(&report, &opts, &graph, &poses);
        if let Some(expected) = plan.expected_high_water(&report) {
            assert_eq!(hw.bytes(), expected.bytes(), "{report:?}");
        }
    }
    if plan.components == 1 {
        let ours = result.map(|(r, _)| (r, poses));
        lent_solve_is_the_same(&graph, &opts, &mut scratch, ours);
    }
});

/// The host's path (the held analyses made once outside the arena and lent to the solve) gives
/// core's solve's result bit for bit, in an arena of its own plan, reaching exactly its peak.
fn lent_solve_is_the_same(
    graph: &Graph<'_>,
    opts: &Options,
    scratch: &mut Arena<'_>,
    core: Result<(Report, Vec<Pose>), SolveError>,
) {
    let (d, n) = (graph.d(), graph.n());
    let mut orders = vec![0u32; HeldAnalyses::orders_len(graph, opts)];
    let mut slots = vec![0.0; HeldAnalyses::slots_req(graph, opts).buffer_len()];
    let mut slot_arena = Arena::new(&mut slots);
    let mut rows = [vec![], vec![], vec![]];
    let mut buffers = rows.iter_mut();
    let mut rows_for = |len: usize| {
        let buf = buffers.next()?;
        *buf = vec![0u32; len];
        Some(buf.as_mut_slice())
    };
    let lent = HeldAnalyses::make(
        graph,
        opts,
        &mut orders,
        &mut slot_arena,
        scratch,
        &mut rows_for,
    )
    .expect("core's plan made these analyses");
    let plan = Plan::compute_lent(graph, opts, &lent, scratch).expect("core's plan succeeded");
    let mut f = vec![0.0; plan.total.buffer_len()];
    let mut arena = Arena::new(&mut f);
    let mut poses = vec![Pose::identity(d); n];
    let out = solve_lent(
        graph,
        opts,
        &mut arena,
        &mut [],
        &mut poses,
        &mut [],
        &mut NoClock,
        Some(&lent),
    );
    match (core, out) {
        (Ok((want, want_poses)), Ok((got, _))) => {
            assert_eq!(format!("{want:?}"), format!("{got:?}"));
            assert_eq!(format!("{want_poses:?}"), format!("{poses:?}"));
            let hw = arena.high_water();
            assert_eq!(Some(hw), plan.expected_high_water(&got), "{got:?}");
        }
        (Err(a), Err(b)) => assert_eq!(format!("{a:?}"), format!("{b:?}")),
        (a, b) => panic!("core {a:?}, lent {b:?}"),
    }
}
