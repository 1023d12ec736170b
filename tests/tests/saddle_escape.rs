//! The saddle escape's eigen-solver stops on a usable direction (`EigStop::escape`: a Ritz value
//! below -eta / 2 that has stopped improving) instead of waiting for a residual tolerance relative
//! to the random start's Rayleigh quotient, which on cubes either ran hundreds of iterations or
//! stopped next to the kernel of S with a curvature too small to escape along.

use sesync_core::solver::{Options, Report, Status};
use sesync_core::Graph;
use sesync_std::gen::{cube, CubeParams};
use sesync_std::solve::solve_graph;

fn solve_cube(side: usize, seed: u64, eig_stall: f64) -> Report {
    let c = cube(&CubeParams::new(3, side, seed));
    let g = Graph::new(3, c.n, &c.edges, &[], &[]).unwrap();
    let opts = Options {
        eig_stall,
        ..Options::default()
    };
    solve_graph(&g, &opts).unwrap().report
}

/// Cubes of side 10 whose relaxation is not exact, so the staircase escapes: the stopping rule
/// needs fewer eigen-solver iterations than the residual rule alone (eig_stall = 0), and both
/// reach the same estimate within the gap tolerance, each with a true bound.
#[test]
fn escapes_stop_on_a_usable_direction() {
    for seed in [1u64, 3, 6] {
        let new = solve_cube(10, seed, Options::default().eig_stall);
        let old = solve_cube(10, seed, 0.0);
        println!(
            "seed {seed}: eig iterations {} (residual rule alone {}), cost {} ({}), bound {} ({})",
            new.counters.eig_iterations,
            old.counters.eig_iterations,
            new.cost,
            old.cost,
            new.lower_bound,
            old.lower_bound
        );
        assert!(
            new.counters.staircase_levels > 1,
            "seed {seed} does not escape"
        );
        assert!(
            new.counters.eig_iterations < old.counters.eig_iterations,
            "seed {seed}"
        );
        assert_eq!(new.status, old.status, "seed {seed}");
        assert!(
            (new.cost - old.cost).abs() <= 1e-6 * old.cost,
            "seed {seed}"
        );
        for r in [&new, &old] {
            assert!(
                r.lower_bound.is_finite() && r.lower_bound <= r.cost,
                "seed {seed}"
            );
        }
    }
}

/// Side 14, seed 4: the residual rule stopped at a Ritz value of about -5e-7, next to the kernel of
/// S, though the failed factorization had proven lambda_min(S) < -eta; its restart ran into the
/// budget and the solve ended `EigenSolverFailed` with a gap of 82. Stopping on a usable direction
/// escapes, and the bound that the next level proves is within 0.2 of the cost.
#[test]
fn an_escape_the_residual_rule_missed() {
    let r = solve_cube(14, 4, Options::default().eig_stall);
    println!("{:?} cost {} bound {}", r.status, r.cost, r.lower_bound);
    assert_eq!(r.status, Status::RelaxationNotExact);
    assert!(r.lower_bound <= r.cost && r.cost - r.lower_bound < 1.0);
}
