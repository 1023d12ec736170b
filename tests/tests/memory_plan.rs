//! Memory by phase: the plan is the maximum over the solve's phases, the high-water mark of a run
//! is exactly the plan's peak for the rank it reached, and an arena smaller than the plan shapes
//! the staircase (it climbs only as high as fits) instead of failing half-way.

use sesync_core::error::Buffer;
use sesync_core::plan::Plan;
use sesync_core::solver::{
    solve, Initialization, Options, Phase, Preconditioner, Report, SolveError, Status,
};
use sesync_core::{Arena, Graph, Pose, Req};
// Core's solve makes its orders in the arena: the plan it allocates.
use sesync_std::solve::plan_graph_as_firmware as plan_graph;
use sesync_std::{read_graph, LoadedGraph, ReadOptions};

fn fixture(name: &str) -> LoadedGraph {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("fixtures")
        .join(name);
    read_graph(path, &ReadOptions::default()).expect("fixture parses")
}

/// Solve in an arena of `words` f64 words: (report or error, high-water mark).
fn solve_in(g: &Graph<'_>, opts: &Options, words: usize) -> (Result<Report, SolveError>, Req) {
    let mut f = vec![0.0; words];
    let mut arena = Arena::new(&mut f);
    let mut poses = vec![Pose::identity(g.d()); g.n()];
    let mut edges = g.edges().to_vec();
    let out = solve(g, opts, &mut arena, &mut edges, &mut poses, &mut []).map(|(r, _)| r);
    (out, arena.high_water())
}

const FIXTURES: [&str; 4] = [
    "cube3d_s4.g2o",
    "grid2d_s8.g2o",
    "cube3d_s6_lc03.g2o",
    "grid2d_s16_lc03.g2o",
];

const PRECONDITIONERS: [Preconditioner; 3] = [
    Preconditioner::RegularizedCholesky,
    Preconditioner::Jacobi,
    Preconditioner::Identity,
];

#[test]
fn high_water_is_the_plans_peak_for_the_rank_reached() {
    for name in FIXTURES {
        let loaded = fixture(name);
        let g = loaded.graph();
        let d = g.d();
        for p in PRECONDITIONERS {
            for init in [Initialization::Chordal, Initialization::Random(7)] {
                for (r0, r_max) in [(d + 1, d + 1), (d + 1, 10), (5, 10)] {
                    // The firmware's memory choices too: no copy of the certificate matrix, its
                    // analysis made per verification (each with one preconditioner).
                    let (residual_copy, hold_certificate_analysis) = match p {
                        Preconditioner::RegularizedCholesky => (true, true),
                        Preconditioner::Jacobi => (false, false),
                        Preconditioner::Identity => (true, false),
                    };
                    let opts = Options {
                        preconditioner: p,
                        init,
                        r0,
                        r_max,
                        residual_copy,
                        hold_certificate_analysis,
                        ..Options::default()
                    };
                    let plan = plan_graph(&g, &opts).unwrap();
                    let (rep, hw) = solve_in(&g, &opts, plan.total.buffer_len());
                    let rep = rep.unwrap();
                    let case = format!("{name} {p:?} {init:?} r0 {r0} r_max {r_max}");
                    assert_eq!(rep.max_rank, r_max, "{case}: the plan's arena holds r_max");
                    let expected = plan.expected_high_water(&rep).map(Req::bytes);
                    assert_eq!(Some(hw.bytes()), expected, "{case}");
                    assert!(hw.bytes() <= plan.total.bytes(), "{case}");
                    // A staircase that ends at r_max peaks at the plan's total.
                    if rep.rank == r_max && !rep.final_escape {
                        assert_eq!(hw.bytes(), plan.total.bytes(), "{case}");
                    }
                }
            }
        }
    }
}

#[test]
fn the_plan_is_the_maximum_over_phases_not_their_sum() {
    let loaded = fixture("cube3d_s6_lc03.g2o");
    let g = loaded.graph();
    let opts = Options::default();
    let plan = plan_graph(&g, &opts).unwrap();
    let fp = plan.footprint;
    let phases = fp.phases(opts.r_max, opts.r_max, false);
    let max = phases.iter().fold(Req::EMPTY, |m, (_, r)| m.or(*r));
    assert_eq!(plan.total.bytes(), plan.bookkeeping.and(max).bytes());
    // Each phase holds the persistent part once; the sum of the phases would hold it five times.
    let persistent = fp.persistent(opts.r_max);
    let sum = [
        fp.init(),
        fp.optimize(10),
        fp.verify(10),
        fp.escape(9),
        fp.round(),
    ]
    .iter()
    .fold(persistent, |s, r| s.and(*r));
    assert!(plan.total.bytes() < sum.bytes());
    // The peak phase is the one that holds the most bytes, and the total is exactly that phase
    // (f64s and indices share one buffer).
    let peak = phases.iter().find(|(p, _)| *p == plan.peak_phase).unwrap();
    assert!(phases.iter().all(|(_, r)| r.bytes() <= peak.1.bytes()));
    assert_eq!(plan.bookkeeping.and(peak.1).bytes(), plan.total.bytes());
    assert!(Phase::ALL.contains(&plan.peak_phase));
    // Every buffer is sized for the rank in use: a plan up to r0 is smaller than one up to r_max.
    let low = plan.by_rank[opts.first_rank(g.d())];
    assert!(
        low.bytes() < plan.total.bytes(),
        "{low:?} vs {:?}",
        plan.total
    );
}

#[test]
fn a_smaller_arena_lowers_the_top_of_the_staircase() {
    let loaded = fixture("cube3d_s6_lc03.g2o");
    let g = loaded.graph();
    let opts = Options {
        r0: 4,
        r_max: 10,
        ..Options::default()
    };
    let plan: Plan = plan_graph(&g, &opts).unwrap();
    for r in [4usize, 6, 8] {
        // Exactly the plan for rank r: the staircase climbs to r and no further.
        let need = plan.by_rank[r];
        let (rep, hw) = solve_in(&g, &opts, need.buffer_len());
        let rep = rep.unwrap();
        assert_eq!(rep.max_rank, r);
        assert!(rep.rank <= r);
        assert!(hw.bytes() <= need.bytes());
        assert_eq!(plan.fit(need.bytes(), usize::MAX), Some(r));
    }
    // A memory limit below the arena does the same.
    let limited = Options {
        memory_limit: plan.by_rank[5].bytes(),
        ..opts
    };
    let (rep, _) = solve_in(&g, &limited, plan.total.buffer_len());
    assert_eq!(rep.unwrap().max_rank, 5);
    // Below the plan for r0: a typed error up front, before any numeric work.
    let short = plan.by_rank[4];
    let (err, hw) = solve_in(&g, &opts, short.buffer_len() - 1);
    match err {
        Err(SolveError::OutOfMemory(e)) => {
            assert_eq!(e.buffer, Buffer::Workspace);
            assert_eq!(e.requested, short.bytes() - plan.bookkeeping.bytes());
            assert_eq!(
                e.available,
                (short.buffer_len() - 1) * 8 - plan.bookkeeping.bytes()
            );
        }
        other => panic!("expected OutOfMemory, got {other:?}"),
    }
    // Only the symbolic analyses ran: no vector, no numeric factor was carved.
    assert!(hw.bytes() < short.bytes() / 2, "{hw:?} of {short:?}");
}

#[test]
fn a_staircase_stopped_by_memory_reports_max_rank_with_a_true_bound() {
    // A random start at r0 = d = 3 on a cube needs escapes: with memory for rank 3 only, the
    // staircase stops there with MaxRankReached and a loose but true bound.
    let loaded = fixture("cube3d_s4.g2o");
    let g = loaded.graph();
    let opts = Options {
        r0: 3,
        r_max: 10,
        init: Initialization::Random(11),
        ..Options::default()
    };
    let plan = plan_graph(&g, &opts).unwrap();
    let full = solve_in(&g, &opts, plan.total.buffer_len()).0.unwrap();
    assert!(full.certified, "{full:?}");
    let need = plan.by_rank[3];
    let (rep, _) = solve_in(&g, &opts, need.buffer_len());
    let rep = rep.unwrap();
    assert_eq!(rep.max_rank, 3);
    if full.rank > 3 {
        assert_eq!(rep.status, Status::MaxRankReached, "{rep:?}");
        assert!(!rep.certified);
        assert!(rep.lower_bound <= full.cost * (1.0 + 1e-9), "{rep:?}");
    }
}

/// The certificate proves optimality at any rank r >= d (the dual bound tr(Lambda) - eta d n
/// does not depend on r), so a solve held at rank d certifies in less memory wherever its
/// rank-d critical point is the global one: on every fixture here, with the firmware options,
/// at the cost the rank-(d + 1) solve reaches.
#[test]
fn a_rank_d_solve_certifies_the_fixtures_in_less_memory() {
    for name in [
        "cube3d_s4.g2o",
        "cube3d_s6.g2o",
        "cube3d_s7.g2o",
        "cube3d_s8.g2o",
        "grid2d_s8.g2o",
        "grid2d_s23.g2o",
    ] {
        let loaded = fixture(name);
        let g = loaded.graph();
        let d = g.d();
        let at = |r: usize| {
            let opts = Options {
                r0: r,
                r_max: r,
                ..Options::firmware(d)
            };
            let plan = plan_graph(&g, &opts).unwrap();
            let (rep, hw) = solve_in(&g, &opts, plan.total.buffer_len());
            let rep = rep.unwrap();
            assert_eq!(hw.bytes(), plan.total.bytes(), "{name} r {r}");
            (rep, plan.total.bytes())
        };
        let (low, low_bytes) = at(d);
        let (high, high_bytes) = at(d + 1);
        assert_eq!(low.rank, d, "{name}");
        assert_eq!(low.status, Status::GloballyOptimal, "{name}: {low:?}");
        assert!(
            low.certified && low.lower_bound <= low.cost,
            "{name}: {low:?}"
        );
        assert!(high.certified, "{name}: {high:?}");
        let rel = (low.cost - high.cost).abs() / high.cost;
        assert!(
            rel < 1e-7,
            "{name}: {} vs {} ({rel:.1e})",
            low.cost,
            high.cost
        );
        assert!(
            low_bytes < high_bytes,
            "{name}: rank d {low_bytes} B, rank d + 1 {high_bytes} B"
        );
        println!(
            "{name}: rank d {low_bytes} B, rank d + 1 {high_bytes} B, cost rel. diff {rel:.1e}"
        );
    }
}

#[test]
fn the_held_certificate_order_gives_the_analysis_amd_gives_in_less_memory() {
    use sesync_core::matrices::{kind_dim, Analysis, Kind};
    for name in FIXTURES {
        let loaded = fixture(name);
        let g = loaded.graph();
        let (d, n, edges) = (g.d(), g.n(), g.edges());
        let dim = kind_dim(Kind::Certificate, d, n);
        let mut f = vec![0.0; 1 << 21];
        let mut arena = Arena::new(&mut f);
        let amd = Analysis::new(Kind::Certificate, d, n, edges, false, &mut arena).unwrap();
        let perm = arena.idx(dim).unwrap();
        Analysis::order(Kind::Certificate, d, n, edges, perm, &mut arena).unwrap();
        let perm: &[u32] = perm;
        let before = arena.in_use();
        let ordered =
            Analysis::new_ordered(Kind::Certificate, d, n, edges, false, perm, &mut arena).unwrap();
        let (a, b) = (amd.symbolic, ordered.symbolic);
        assert_eq!(a.perm(), b.perm(), "{name}");
        assert_eq!(a.parent(), b.parent(), "{name}");
        assert_eq!(a.l_col_ptr(), b.l_col_ptr(), "{name}");
        for j in 0..dim {
            assert_eq!(a.l_rows().col(j), b.l_rows().col(j), "{name}: column {j}");
        }
        // The ordered analysis borrows the order: n indices fewer than the AMD one keeps.
        let kept = arena.in_use().minus(before);
        let (_, measured, _) =
            Analysis::measure(Kind::Certificate, d, n, edges, false, &mut arena).unwrap();
        assert_eq!(kept.idx + dim, measured.idx, "{name}");
        // A solve that holds only the order gives the held analysis' results bit for bit.
        let held = Options::default();
        let order = Options {
            hold_certificate_analysis: false,
            ..held
        };
        let words = |o: &Options| plan_graph(&g, o).unwrap().total.buffer_len();
        let (r1, _) = solve_in(&g, &held, words(&held));
        let (r2, hw) = solve_in(&g, &order, words(&order));
        let (r1, r2) = (r1.unwrap(), r2.unwrap());
        assert_eq!(r1.cost.to_bits(), r2.cost.to_bits(), "{name}");
        assert_eq!(r1.lower_bound.to_bits(), r2.lower_bound.to_bits(), "{name}");
        assert_eq!(r1.counters.hvps, r2.counters.hvps, "{name}");
        assert!(
            hw.bytes() <= plan_graph(&g, &order).unwrap().bytes(),
            "{name}"
        );
    }
}

/// The host adapter's workspace grows on demand: planned for the first rank, and for r_max only
/// when that solve ended `max_rank_reached`; either way the result is a single full solve's.
#[test]
fn the_host_workspace_is_the_first_ranks_unless_the_staircase_climbs() {
    use sesync_std::solve::solve_graph;
    let mut climbed = 0;
    for name in FIXTURES {
        let loaded = fixture(name);
        let g = loaded.graph();
        for init in [Initialization::Chordal, Initialization::Random(7)] {
            let opts = Options {
                init,
                ..Options::default()
            };
            let low = Options {
                r_max: opts.first_rank(g.d()),
                ..opts
            };
            let full = plan_graph(&g, &opts).unwrap();
            let (single, _) = solve_in(&g, &opts, full.total.buffer_len());
            let single = single.unwrap();
            let host = solve_graph(&g, &opts).unwrap();
            let case = format!("{name} {init:?}: {:?}", host.report);
            let at_first = single.rank == low.r_max && single.status != Status::MaxRankReached;
            // The host lends the plan's orders to its solve.
            let host_plan = |o: &Options| sesync_std::solve::plan_graph(&g, o).unwrap();
            let expected = if at_first {
                host_plan(&low)
            } else {
                host_plan(&opts)
            };
            assert_eq!(host.plan.bytes(), expected.bytes(), "{case}");
            climbed += usize::from(!at_first);
            assert_eq!(host.report.status, single.status, "{case}");
            assert_eq!(host.report.cost.to_bits(), single.cost.to_bits(), "{case}");
            assert_eq!(
                host.report.lower_bound.to_bits(),
                single.lower_bound.to_bits(),
                "{case}"
            );
            assert_eq!(host.report.rank, single.rank, "{case}");
        }
    }
    // Both paths were taken.
    assert!(climbed > 0 && climbed < 2 * FIXTURES.len(), "{climbed}");
}

/// A solve that borrows the held analyses a host's plan made once (`HeldAnalyses::make`,
/// `Plan::compute_lent`, `solve_lent`: what the host runs) gives core's solve's results bit for
/// bit, its arena holds none of them and reaches exactly the lent plan's peak; analyses made for
/// other edges or other options are errors, not panics.
#[test]
fn a_solve_that_borrows_the_plans_analyses_is_the_same_solve_in_a_smaller_arena() {
    use sesync_core::solver::{solve_lent, HeldAnalyses};
    use sesync_core::trust_region::NoClock;
    for name in FIXTURES {
        let loaded = fixture(name);
        let g = loaded.graph();
        let (d, n, m) = (g.d(), g.n(), g.m());
        for (p, hold) in PRECONDITIONERS.into_iter().zip([true, false, true]) {
            let opts = Options {
                preconditioner: p,
                hold_certificate_analysis: hold,
                ..Options::default()
            };
            let case = format!("{name} {p:?} hold {hold}");
            let own = plan_graph(&g, &opts).unwrap();
            let (want, _) = solve_in(&g, &opts, own.total.buffer_len());
            let want = want.unwrap();
            let mut sf = vec![0.0; Plan::scratch_req(d, n, m).buffer_len()];
            let mut scratch = Arena::new(&mut sf);
            let mut storage = sesync_std::solve::LentStorage::default();
            let lent = storage.make(&g, &opts, &mut scratch).unwrap();
            let plan = Plan::compute_lent(&g, &opts, &lent, &mut scratch).unwrap();
            assert!(
                plan.total.idx < own.total.idx,
                "{case}: {plan:?} vs {own:?}"
            );
            // What moved out of the arena is what the arena's analyses held: no more in all.
            assert_eq!(plan.lent, lent.kept(), "{case}");
            assert!(plan.bytes() <= own.bytes(), "{case}: {plan:?} vs {own:?}");
            let run = |g: &Graph<'_>, opts: &Options, lent: &HeldAnalyses<'_>| {
                let mut f = vec![0.0; plan.total.buffer_len()];
                let mut arena = Arena::new(&mut f);
                let mut poses = vec![Pose::identity(d); n];
                let out = solve_lent(
                    g,
                    opts,
                    &mut arena,
                    &mut [],
                    &mut poses,
                    &mut [],
                    &mut NoClock,
                    Some(lent),
                );
                (out.map(|(r, _)| r), arena.high_water())
            };
            let (got, hw) = run(&g, &opts, &lent);
            let got = got.unwrap();
            assert_eq!(got.cost.to_bits(), want.cost.to_bits(), "{case}");
            assert_eq!(
                got.lower_bound.to_bits(),
                want.lower_bound.to_bits(),
                "{case}"
            );
            assert_eq!(got.counters, want.counters, "{case}");
            assert_eq!(Some(hw), plan.expected_high_water(&got), "{case}");
            // The same measurements in another slice, or options that hold other analyses.
            let copy = g.edges().to_vec();
            let other = Graph::new(d, n, &copy, &[], &[]).unwrap();
            let bad = |e: Result<Report, SolveError>| matches!(e, Err(SolveError::BadOptions(_)));
            assert!(bad(run(&other, &opts, &lent).0), "{case}");
            let flipped = Options {
                hold_certificate_analysis: !hold,
                ..opts
            };
            assert!(bad(run(&g, &flipped, &lent).0), "{case}");
        }
    }
}
