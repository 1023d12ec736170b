//! The proven lower bound is as tight as the gap tolerance at the SDP solution (issue #9, item 3).
//!
//! The staircase stops once lambda_min(S) >= -eta_c (1e-3) is proven, but the bound
//! F(Y) - eta d n needs eta near 1e-7 on a cube of side 8. Two things left it loose:
//! * seed 8 at 15 degrees: the trust region stops on relative decrease near a saddle
//!   (lambda_min(S) about -8e-4), and polishing rounds were cut at 10 iterations, so F(Y) stayed
//!   above the SDP optimum (the bound 0.045% below F(Y));
//! * seed 3 at 20 degrees: a converged saddle of rank 7 with lambda_min(S) about -2.6e-4 (above
//!   -eta_c, so the staircase stopped and never escaped; the bound 0.23% below F(Y)).
//!
//! Both relaxations are not exact (the rounding is worse than the bound by far), so the test is on
//! the bound of p*_SDP: F(Y) - lower_bound within the gap tolerance of F(Y).
//! The graphs go through g2o text as `sesync gen cube` writes them.

use sesync_core::solver::{Options, Status};
use sesync_std::gen::{write_cube_g2o, CubeParams};
use sesync_std::solve::solve_graph;
use sesync_std::{read_graph_from_bytes, ReadOptions};

/// (kappa, seed): kappa for 15 and 20 degrees of rotation noise (langevin_angular_sd).
const CASES: [(f64, u64); 2] = [(7.555964, 8), (4.374376, 3)];

#[test]
fn the_bound_on_the_relaxation_is_within_the_gap_tolerance() {
    for (kappa, seed) in CASES {
        let mut bytes = Vec::new();
        write_cube_g2o(
            &CubeParams {
                kappa,
                ..CubeParams::new(3, 8, seed)
            },
            &mut bytes,
        )
        .unwrap();
        let loaded = read_graph_from_bytes(&bytes, &ReadOptions::default()).unwrap();
        let opts = Options::default();
        let r = solve_graph(&loaded.graph(), &opts).unwrap().report;
        let case = format!("kappa {kappa} seed {seed}: {r:?}");
        assert!(r.sdp_certified, "{case}");
        assert!(
            r.lower_bound <= r.sdp_value && r.lower_bound <= r.cost,
            "{case}"
        );
        assert!(
            r.sdp_value - r.lower_bound <= opts.gap_tol * r.sdp_value.abs(),
            "{case}: F(Y) {} - bound {} = {:e} relative",
            r.sdp_value,
            r.lower_bound,
            (r.sdp_value - r.lower_bound) / r.sdp_value
        );
        assert_eq!(r.status, Status::RelaxationNotExact, "{case}");
    }
}

/// When the staircase's verification proves the shift the gap tolerance needs, that factorization
/// (and its floor) gives the bound: one numeric factorization of the certificate matrix in all,
/// host and firmware defaults alike, on fixtures that certify at the first level.
#[test]
fn a_first_level_certificate_takes_one_factorization() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/");
    for name in ["cube3d_s4.g2o", "grid2d_s8.g2o"] {
        let loaded =
            sesync_std::read_graph(format!("{dir}{name}"), &ReadOptions::default()).unwrap();
        let g = loaded.graph();
        for opts in [Options::default(), Options::firmware(g.d())] {
            let r = solve_graph(&g, &opts).unwrap().report;
            let case = format!("{name}: {r:?}");
            assert_eq!(r.status, Status::GloballyOptimal, "{case}");
            assert_eq!(r.counters.staircase_levels, 1, "{case}");
            assert_eq!(r.polish_rounds, 0, "{case}");
            assert_eq!(r.counters.certificate_factorizations, 1, "{case}");
        }
    }
}

/// Issue #9 item 3: a long, weakly connected trajectory with large rotational weights certifies.
/// The rounding floor used to be d n times the largest row sum of the factorization's residual
/// plus the a priori assembly bound: a few rows near the separators (where the loop closures
/// join the chain) carry most of the residual, and kappa 3e5 makes every rotation row's
/// assembly bound large, so the floor alone (2.8e-9 per unit) ate the budget (3.9e-9) and the
/// drive ended `gap_above_tolerance` at a relative gap of 3.5e-6. The floor is now the sum of
/// the rows' floors, with the assembly error computed a posteriori (2.1e-10 per unit here).
#[test]
fn a_long_weakly_connected_drive_certifies() {
    let bytes = sesync_tests::drive::drive_g2o(1, 8, 1e-2, 5e-4);
    let loaded = read_graph_from_bytes(&bytes, &ReadOptions::default()).unwrap();
    let g = loaded.graph();
    let dn = (g.d() * g.n()) as f64;
    let opts = Options::default();
    let r = solve_graph(&g, &opts).unwrap().report;
    let case = format!("{r:?}");
    assert_eq!(r.status, Status::GloballyOptimal, "{case}");
    assert!(r.certified && r.relative_gap <= opts.gap_tol, "{case}");
    assert!(
        r.lower_bound <= r.sdp_value && r.lower_bound <= r.cost,
        "{case}"
    );
    // The floor leaves most of the budget to the shift: at most a quarter of it.
    assert!(
        r.rounding_floor * dn <= 0.25 * r.allowed_gap,
        "floor {:e} x d n = {:e} against the allowed gap {:e}: {case}",
        r.rounding_floor,
        r.rounding_floor * dn,
        r.allowed_gap
    );
}

/// The same drive without the copy of the certificate matrix: the a priori rounding floor is too
/// coarse and the solve ends `gap_above_tolerance` with a true bound; the host adapter then solves
/// again with the copy (`sesync_std::solve::solve_graph`), and its result is that solve's, bit for
/// bit, in the first rank's workspace.
#[test]
fn the_host_adds_the_residual_copy_only_when_the_floor_needs_it() {
    use sesync_std::solve::plan_graph;
    let bytes = sesync_tests::drive::drive_g2o(1, 8, 1e-2, 5e-4);
    let loaded = read_graph_from_bytes(&bytes, &ReadOptions::default()).unwrap();
    let g = loaded.graph();
    let rank_d = Options {
        r_max: g.d(),
        ..Options::default()
    };
    assert!(!rank_d.residual_copy);
    // A limit makes solve_graph solve once, with the options as given.
    let once = |o: Options| Options {
        limits: sesync_core::trust_region::WorkLimits {
            hvps: 1 << 40,
            ..sesync_core::trust_region::WorkLimits::UNLIMITED
        },
        ..o
    };
    let lean = solve_graph(&g, &once(rank_d)).unwrap().report;
    assert_eq!(lean.status, Status::GapAboveTolerance, "{lean:?}");
    assert!(lean.lower_bound <= lean.cost, "{lean:?}");
    let copy = Options {
        residual_copy: true,
        ..rank_d
    };
    let with_copy = solve_graph(&g, &once(copy)).unwrap().report;
    let host = solve_graph(&g, &Options::default()).unwrap();
    let r = &host.report;
    assert_eq!(r.status, Status::GloballyOptimal, "{r:?}");
    assert_eq!(r.cost.to_bits(), with_copy.cost.to_bits());
    assert_eq!(r.lower_bound.to_bits(), with_copy.lower_bound.to_bits());
    assert_eq!(host.plan.bytes(), plan_graph(&g, &copy).unwrap().bytes());
}
