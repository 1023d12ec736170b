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

/// A KITTI-like drive: three laps around a 300 m x 200 m block (0.7 m steps, 90 degree turns
/// over 8 poses, each lap 2 m further in), odometry between consecutive poses and only every
/// `every`-th of the loop closures available (the nearest pose of an earlier lap within 3 m, one
/// candidate per 10 poses). KITTI's information: kappa 3e5, tau 500, so kappa / tau = 600, as g2o
/// text. Measurement noise is far below what the weights say (as in KITTI): the cost is small
/// beside the data, and so is the gap budget per unit of shift (about 4e-9 here).
fn drive_g2o(seed: u64, every: usize, sd_t: f64, sd_rot: f64) -> Vec<u8> {
    use std::io::Write;
    let (w, h, step) = (300.0f64, 200.0f64, 0.7f64);
    let mut poses: Vec<(f64, f64, f64)> = Vec::new();
    for lap in 0..3 {
        let off = 2.0 * lap as f64;
        let (mut x, mut y, mut th) = (off, off, 0.0f64);
        for side in [w, h, w, h] {
            for _ in 0..((side - 2.0 * off) / step) as usize {
                poses.push((x, y, th));
                x += step * th.cos();
                y += step * th.sin();
            }
            for _ in 0..8 {
                poses.push((x, y, th));
                th += std::f64::consts::FRAC_PI_2 / 8.0;
                x += 0.5 * step * th.cos();
                y += 0.5 * step * th.sin();
            }
        }
    }
    let n = poses.len();
    let mut edges: Vec<(usize, usize)> = (0..n - 1).map(|i| (i, i + 1)).collect();
    let mut closures = Vec::new();
    for i in (0..n).step_by(10) {
        let near = (0..i.saturating_sub(500))
            .map(|j| {
                let (dx, dy) = (poses[i].0 - poses[j].0, poses[i].1 - poses[j].1);
                (dx * dx + dy * dy, j)
            })
            .filter(|&(d2, _)| d2 < 9.0)
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((_, j)) = near {
            closures.push((j, i));
        }
    }
    edges.extend(closures.into_iter().step_by(every));
    let mut rng = sesync_std::gen::SplitMix64::new(seed);
    let mut out = Vec::new();
    for (i, j) in edges {
        let (a, b) = (poses[i], poses[j]);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (c, s) = (a.2.cos(), a.2.sin());
        let m = [
            c * dx + s * dy + sd_t * rng.gaussian(),
            -s * dx + c * dy + sd_t * rng.gaussian(),
            b.2 - a.2 + sd_rot * rng.gaussian(),
        ];
        writeln!(
            out,
            "EDGE_SE2 {i} {j} {:.9} {:.9} {:.9} 500 0 0 500 0 300000",
            m[0], m[1], m[2]
        )
        .unwrap();
    }
    out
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
    let bytes = drive_g2o(1, 8, 1e-2, 5e-4);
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
