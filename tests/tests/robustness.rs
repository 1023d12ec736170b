//! Non-negotiable 2: no panic on any input. Graphs that pass validation but carry extreme numbers
//! must come back as a result or a typed error, never a panic, and never a false certificate.

use sesync_core::solver::{Options, SolveError};
use sesync_core::trust_region::WorkLimits;
use sesync_core::Graph;
use sesync_std::solve::solve_graph;
use sesync_tests::random::random_graph;

fn check(name: &str, d: usize, n: usize, edges: &[sesync_core::Edge], opts: &Options) {
    let g = match Graph::new(d, n, edges, &[], &[]) {
        Ok(g) => g,
        Err(e) => {
            println!("{name}: rejected by validation: {e:?}");
            return;
        }
    };
    match solve_graph(&g, opts) {
        Ok(sol) => {
            let r = sol.report;
            println!(
                "{name}: {:?} cost {:e} lb {:e}",
                r.status, r.cost, r.lower_bound
            );
            assert!(
                r.lower_bound.is_nan()
                    || r.lower_bound <= r.cost * (1.0 + 1e-9) + 1e-9
                    || r.cost.is_nan(),
                "{name}: bound above cost"
            );
            if r.certified {
                assert!(r.cost.is_finite() && r.lower_bound.is_finite());
            }
        }
        Err(e @ (SolveError::Numerical(_) | SolveError::Sparse(_) | SolveError::Graph(_))) => {
            println!("{name}: typed error {e:?}");
        }
        Err(e) => panic!("{name}: unexpected error kind {e:?}"),
    }
}

#[test]
fn extreme_weights_and_translations_do_not_panic() {
    for d in [2usize, 3] {
        let base = random_graph(d, 10, 6, 10.0, 10.0, 5 + d as u64, true);
        let variants: [(&str, f64, f64, f64); 7] = [
            ("huge kappa", 1e300, 1.0, 1.0),
            ("tiny kappa", 1e-300, 1.0, 1.0),
            ("huge tau", 1.0, 1e300, 1.0),
            ("tiny tau", 1.0, 1e-300, 1.0),
            ("huge translations", 1.0, 1.0, 1e150),
            ("tiny translations", 1.0, 1.0, 1e-300),
            ("mixed scales", 1e150, 1e-150, 1e100),
        ];
        for (name, ks, ts, tr) in variants {
            let mut edges = base.edges.clone();
            for (k, e) in edges.iter_mut().enumerate() {
                // Mix the scale in on alternate edges so the weights span many orders of magnitude.
                if k % 2 == 0 {
                    e.kappa *= ks;
                    e.tau *= ts;
                }
                for x in e.t.iter_mut() {
                    *x *= tr;
                }
            }
            check(
                &format!("d={d} {name}"),
                d,
                base.n,
                &edges,
                &Options::default(),
            );
        }
    }
}

#[test]
fn tiny_budgets_do_not_panic() {
    let g = random_graph(3, 12, 8, 16.67, 75.0, 3, false);
    for limits in [
        WorkLimits {
            rtr_iterations: 0,
            ..WorkLimits::UNLIMITED
        },
        WorkLimits {
            hvps: 0,
            ..WorkLimits::UNLIMITED
        },
        WorkLimits {
            cg_iterations: 1,
            ..WorkLimits::UNLIMITED
        },
        WorkLimits {
            time_us: 0,
            ..WorkLimits::UNLIMITED
        },
    ] {
        let opts = Options {
            limits,
            eig_max_iterations: 1,
            ..Options::default()
        };
        let graph = g.graph();
        let r = solve_graph(&graph, &opts)
            .expect("a budget stop still returns an estimate")
            .report;
        assert!(r.counters.rtr_iterations <= limits.rtr_iterations);
        assert!(r.counters.hvps <= limits.hvps);
        assert!(r.counters.cg_iterations <= limits.cg_iterations);
        assert!(r.cost.is_finite());
    }
}

#[test]
fn bad_options_are_typed_errors() {
    let g = random_graph(2, 6, 3, 16.67, 75.0, 1, false);
    let graph = g.graph();
    // A first rank below d is raised to d (the default r0 is 0): the same solve as r0 = d.
    let low = solve_graph(
        &graph,
        &Options {
            r0: 1,
            ..Options::default()
        },
    )
    .unwrap();
    let at_d = solve_graph(
        &graph,
        &Options {
            r0: 2,
            ..Options::default()
        },
    )
    .unwrap();
    assert_eq!(low.report.cost.to_bits(), at_d.report.cost.to_bits());
    assert_eq!(low.report.rank, at_d.report.rank);
    for opts in [
        Options {
            r_max: 1,
            ..Options::default()
        },
        Options {
            r_max: 99,
            ..Options::default()
        },
        Options {
            r0: 8,
            r_max: 6,
            ..Options::default()
        },
        Options {
            eta: f64::NAN,
            ..Options::default()
        },
        Options {
            gap_tol: -1.0,
            ..Options::default()
        },
        Options {
            eig_stall: -0.01,
            ..Options::default()
        },
        Options {
            eig_stall: f64::NAN,
            ..Options::default()
        },
    ] {
        assert!(matches!(
            solve_graph(&graph, &opts),
            Err(SolveError::BadOptions(_))
        ));
    }
}

/// The eigen-solver budget is global and hard: a high-noise graph whose staircase must climb stops
/// at the budget and says so.
#[test]
fn eigen_solver_budget_is_a_hard_limit() {
    let g = escape_instance();
    let graph = g.graph();
    let limits = WorkLimits {
        eig_iterations: 5,
        ..WorkLimits::UNLIMITED
    };
    let r = solve_graph(
        &graph,
        &Options {
            limits,
            ..Options::default()
        },
    )
    .expect("solve")
    .report;
    assert!(r.counters.eig_iterations <= 5);
    assert!(!r.certified || r.counters.eig_iterations == 0);
}

/// Block LOBPCG: any block size reaches the same proven relaxation value on a graph whose
/// staircase must climb, and out-of-range block sizes are typed errors.
#[test]
fn eigen_solver_block_sizes_agree() {
    let g = escape_instance();
    let graph = g.graph();
    let one = solve_graph(&graph, &Options::default()).unwrap().report;
    for b in [2usize, 3, 5] {
        let r = solve_graph(
            &graph,
            &Options {
                eig_block_size: b,
                ..Options::default()
            },
        )
        .unwrap()
        .report;
        assert_eq!(r.sdp_certified, one.sdp_certified, "block {b}");
        // Both bounds are true; both SDP values are within the gap tolerance of p*_SDP.
        assert!(
            (r.sdp_value - one.sdp_value).abs() <= 1e-5 * one.sdp_value.abs(),
            "block {b}: {} vs {}",
            r.sdp_value,
            one.sdp_value
        );
        assert!(
            r.lower_bound <= one.sdp_value * (1.0 + 1e-9)
                && one.lower_bound <= r.sdp_value * (1.0 + 1e-9)
        );
    }
    for b in [0usize, 6] {
        let opts = Options {
            eig_block_size: b,
            ..Options::default()
        };
        assert!(matches!(
            solve_graph(&graph, &opts),
            Err(SolveError::BadOptions(_))
        ));
    }
}

/// The first of a few high-noise graphs whose staircase needs saddle escapes.
fn escape_instance() -> sesync_tests::random::RandomGraph {
    (0..50u64)
        .map(|seed| random_graph(3, 14, 12, 0.5, 2.0, 900 + seed, false))
        .find(|g| {
            let r = solve_graph(&g.graph(), &Options::default())
                .expect("solve")
                .report;
            r.counters.eig_iterations > 5
        })
        .expect("an instance that needs saddle escapes")
}
