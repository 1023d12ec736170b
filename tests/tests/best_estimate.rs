//! When the relaxation is not exact, the returned estimate is the best rounded estimate of any
//! staircase level, refined locally on SE(d)^n (the trust region at rank d), and never worse than
//! either; certified results are left as they are.

use sesync_core::solver::{Options, Status};
use sesync_core::Graph;
use sesync_std::gen::{cube, CubeParams};
use sesync_std::solve::solve_graph;

/// Cubes of side 8 at 15 and 20 degrees of rotation noise (kappa = 1 / (2 sigma^2)), where the
/// relaxation is not exact for most seeds.
const CASES: [(f64, u64); 4] = [(7.3, 1), (7.3, 3), (4.1, 1), (4.1, 2)];

#[test]
fn inexact_relaxations_return_the_best_estimate() {
    println!(
        "{:>6} {:>4} {:>22} {:>12} {:>12} {:>12} {:>5}",
        "kappa", "seed", "status", "rounded", "cost", "bound", "rank"
    );
    let mut improved = 0;
    for (kappa, seed) in CASES {
        let c = cube(&CubeParams {
            kappa,
            ..CubeParams::new(3, 8, seed)
        });
        let g = Graph::new(3, c.n, &c.edges, &[], &[]).unwrap();
        let full = solve_graph(&g, &Options::default()).unwrap().report;
        println!(
            "{kappa:>6} {seed:>4} {:>22} {:>12.6} {:>12.6} {:>12.6} {:>5}",
            format!("{:?}", full.status),
            full.rounded_cost,
            full.cost,
            full.lower_bound,
            full.rank
        );
        assert!(
            !full.certified,
            "kappa {kappa} seed {seed} is exact: pick another"
        );
        assert!(full.cost <= full.rounded_cost, "refinement made it worse");
        assert!(full.lower_bound <= full.cost);
        if full.cost < full.rounded_cost * (1.0 - 1e-9) {
            improved += 1;
        }
        // The staircase is deterministic: stopped at rank r it visits the same levels r0..r, so
        // each shorter run's rounding is one of the full run's candidates.
        for r in 5..=full.rank {
            let opts = Options {
                r_max: r,
                ..Options::default()
            };
            let part = solve_graph(&g, &opts).unwrap().report;
            assert!(
                full.rounded_cost <= part.rounded_cost,
                "kappa {kappa} seed {seed}: level {r} rounded to {} below the returned {}",
                part.rounded_cost,
                full.rounded_cost
            );
            if r < full.rank {
                assert_eq!(part.status, Status::MaxRankReached);
            }
        }
    }
    assert!(improved >= 1, "the refinement helped on none of the cases");
}

#[test]
fn certified_results_are_not_refined() {
    let c = cube(&CubeParams::new(3, 4, 1));
    let g = Graph::new(3, c.n, &c.edges, &[], &[]).unwrap();
    let r = solve_graph(&g, &Options::default()).unwrap().report;
    assert!(r.certified);
    assert_eq!(r.cost, r.rounded_cost);
}

/// Small, very noisy cubes (8 poses, 70 to 100 degrees of rotation noise) where the saddle escape
/// used to give up (eigen_solver_failed, one max_rank_reached): block size 1 LOBPCG converged to
/// a Ritz value that was not the smallest, and near saddles of small curvature no step had a
/// gradient above the trust region's tolerance. All now reach a solved relaxation.
#[test]
fn noisy_small_graphs_reach_a_solved_relaxation() {
    for (kappa, seed) in [(0.25, 8u64), (0.1, 25), (0.1, 28), (0.1, 29)] {
        let c = cube(&CubeParams {
            p_lc: 0.5,
            kappa,
            ..CubeParams::new(3, 2, seed)
        });
        let g = Graph::new(3, c.n, &c.edges, &[], &[]).unwrap();
        let r = solve_graph(&g, &Options::default()).unwrap().report;
        assert!(r.sdp_certified, "kappa {kappa} seed {seed}: {:?}", r.status);
        assert!(r.lower_bound <= r.cost && r.lower_bound >= r.sdp_value - 1e-3 * r.sdp_value.abs());
    }
}

/// `Options::stop_at_max_rank` (the host's first solve when it will climb): the staircase's end
/// as it stands, the best rounding of its levels with no bound and no refinement, which is the
/// rounding the full tail starts from, in less work.
#[test]
fn a_solve_stopped_at_max_rank_returns_its_best_rounding_unbounded() {
    let (kappa, seed) = CASES[0];
    let c = cube(&CubeParams {
        kappa,
        ..CubeParams::new(3, 8, seed)
    });
    let g = Graph::new(3, c.n, &c.edges, &[], &[]).unwrap();
    let at = |stop| Options {
        r_max: 3,
        stop_at_max_rank: stop,
        ..Options::default()
    };
    let tail = solve_graph(&g, &at(false)).unwrap().report;
    let stopped = solve_graph(&g, &at(true)).unwrap().report;
    assert_eq!(tail.status, Status::MaxRankReached, "{tail:?}");
    assert_eq!(stopped.status, Status::MaxRankReached, "{stopped:?}");
    assert!(!stopped.certified && !stopped.sdp_certified);
    assert_eq!(stopped.lower_bound, f64::NEG_INFINITY);
    assert!(tail.lower_bound.is_finite() && tail.lower_bound <= tail.cost);
    assert_eq!(stopped.cost.to_bits(), tail.rounded_cost.to_bits());
    assert_eq!(stopped.rounded_cost.to_bits(), tail.rounded_cost.to_bits());
    assert_eq!(stopped.rank, 3);
    assert_eq!(stopped.solution_rank, tail.solution_rank);
    // The tail's loose bound takes certificate factorizations; its refinement from a rank-d
    // point has nothing to refine.
    let (t, s) = (tail.counters, stopped.counters);
    assert!(
        s.certificate_factorizations < t.certificate_factorizations,
        "{t:?} {s:?}"
    );
    assert!(s.rtr_iterations <= t.rtr_iterations && s.q_products < t.q_products);
}

/// Where rounding stays above the relaxation, the bound's search below the aimed shift is left to
/// the polished point (whose search supersedes it), and polishing stops once the aimed shift is
/// proven: one polishing round, and per staircase level the verification's two factorizations,
/// plus four for the bound (the failed target, the floor's refactorization, then the polished
/// point's shift and target). Before, the unpolished point's log-bisection took six more, and a
/// second round polished a point whose shift could not shrink.
#[test]
fn an_inexact_relaxation_is_bounded_without_a_search_the_polishing_supersedes() {
    let c = cube(&CubeParams {
        kappa: 5.0,
        ..CubeParams::new(3, 8, 0)
    });
    let g = Graph::new(3, c.n, &c.edges, &[], &[]).unwrap();
    let r = solve_graph(&g, &Options::default()).unwrap().report;
    assert_eq!(r.status, Status::RelaxationNotExact, "{r:?}");
    assert!(r.sdp_certified && r.lower_bound <= r.cost);
    assert_eq!(r.polish_rounds, 1, "{r:?}");
    let levels = r.counters.staircase_levels;
    assert!(
        r.counters.certificate_factorizations <= 2 * levels + 4,
        "{:?}",
        r.counters
    );
    // The polished point's search reached the aimed shift: the bound is within the gap tolerance
    // of the SDP value (0.9 gap_tol |F(Y)| for the shift, and the floor).
    assert!(
        r.sdp_value - r.lower_bound <= 1e-6 * r.sdp_value.abs(),
        "{r:?}"
    );
}
