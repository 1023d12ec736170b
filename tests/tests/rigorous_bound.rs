//! The rigorous lower bound (issue #9, item 5): with `Options::rigorous_tries`, the certificate
//! matrix is factored once more with its translational floor subtracted, so that the Schur
//! complement's amplification of translational rounding is carried by the factorization instead
//! of a norm bound (`certificate::rigorous_shift_test`). On graphs of small extent it proves the
//! same gap as the (non-rigorous) `lower_bound`; the norm bound alone stays far looser.

use sesync_core::matrices::CertificateData;
use sesync_core::solver::{Options, Status};
use sesync_std::solve::solve_graph;
use sesync_std::ReadOptions;

const FIXTURES: [&str; 5] = [
    "grid2d_s8.g2o",
    "grid2d_s23.g2o",
    "grid2d_s32_k100.g2o",
    "cube3d_s4.g2o",
    "cube3d_s6.g2o",
];

#[test]
fn the_rigorous_bound_certifies_the_fixtures() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/");
    for name in FIXTURES {
        let loaded =
            sesync_std::read_graph(format!("{dir}{name}"), &ReadOptions::default()).unwrap();
        let g = loaded.graph();
        for base in [Options::default(), Options::firmware(g.d())] {
            let off = solve_graph(&g, &base).unwrap().report;
            let opts = Options {
                rigorous_tries: 6,
                ..base
            };
            let r = solve_graph(&g, &opts).unwrap().report;
            let case = format!("{name}: {r:?}");
            assert_eq!(r.status, Status::GloballyOptimal, "{case}");
            // The rigorous tries change nothing else: same estimate, same (conventional) bound.
            assert_eq!(r.cost.to_bits(), off.cost.to_bits(), "{case}");
            assert_eq!(r.lower_bound.to_bits(), off.lower_bound.to_bits(), "{case}");
            assert_eq!(off.counters.rigorous_factorizations, 0, "{case}");
            assert!(r.counters.rigorous_factorizations >= 1, "{case}");
            // A lower bound on p*_SDP <= F(Y) <= cost, within the gap tolerance of the cost.
            assert!(r.rigorous_lower_bound <= r.sdp_value, "{case}");
            assert!(r.rigorous_certified, "{case}");
            assert!(r.cost - r.rigorous_lower_bound <= r.allowed_gap, "{case}");
            // The norm bound alone does not reach the tolerance on these graphs.
            assert!(
                !off.rigorous_certified && off.rigorous_lower_bound < r.rigorous_lower_bound,
                "{name}: norm bound {} vs factorized {}",
                off.rigorous_lower_bound,
                r.rigorous_lower_bound
            );
        }
    }
}

fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let h = a * b;
    (h, a.mul_add(b, -h))
}

/// (hi, lo) += x (TwoSum into the low part).
fn dd_add(hi: &mut f64, lo: &mut f64, x: f64, xl: f64) {
    let s = *hi + x;
    let bv = s - *hi;
    *lo += (*hi - (s - bv)) + (x - bv) + xl;
    *hi = s;
}

/// Soundness of the rigorous shift test where it matters: on the long drive the Schur complement
/// amplifies the subtracted translational floor eps by the squared extent of the translations
/// (km), far beyond the shift the gap tolerance needs.
///
/// What a successful test proves on the way (`rigorous_shift_test`): M(eta) - diag(eps I, 0) >=
/// -diag(rho) for the exact matrix M(eta) of the data. So for every z = (t, x), z^T M(eta) z >=
/// eps ||t||^2 - sum_i rho_i z_i^2. The test evaluates z^T fl(M(eta)) z in double-double at z =
/// (the solution's translations, one coordinate of its rotations), where it is about eta ||x||^2
/// (t minimizes it: z is near the kernel), adds the exact assembly error of fl(M(eta)) and the
/// floors, and checks the inequality at every shift the test proved. Without the subtraction (or
/// without its check) the test would pass at the shift the gap needs, where eps ||t||^2 exceeds
/// the left side by orders of magnitude.
#[test]
fn the_rigorous_test_carries_the_schur_amplification() {
    use sesync_core::certificate::ShiftTest;
    use sesync_core::certificate::{rigorous_shift_test, rounding_floor, test_shift};
    use sesync_core::matrices::{fill_certificate_with_errors, Analysis, DataMatrices, Kind};
    use sesync_core::stiefel::sym_block;
    use sesync_core::Arena;

    let bytes = sesync_tests::drive::drive_g2o(1, 8, 1e-2, 5e-4);
    let loaded = sesync_std::read_graph_from_bytes(&bytes, &ReadOptions::default()).unwrap();
    let g = loaded.graph();
    let (d, n, edges) = (g.d(), g.n(), g.edges());
    let sol = solve_graph(&g, &Options::default()).unwrap();
    assert_eq!(sol.report.status, Status::GloballyOptimal);
    // Lambda at the rounded rotations Y = R (rank d; block i, column a, row c = R_i[c, a]).
    let mut y = vec![0.0; d * d * n];
    for (i, p) in sol.poses.iter().enumerate() {
        y[i * d * d..(i + 1) * d * d].copy_from_slice(&p.rotation(d)[..d * d]);
    }
    let mut buf = vec![0.0f64; 12_000_000];
    let mut arena = Arena::new(&mut buf);
    let mut qy = vec![0.0; d * d * n];
    DataMatrices::new(&g, d, &mut arena)
        .unwrap()
        .q_product(&y, d, &mut qy)
        .unwrap();
    let mut lambda = vec![0.0; d * d * n];
    for i in 0..n {
        let mut out = [0.0; 9];
        let b = i * d * d..(i + 1) * d * d;
        sym_block(&y[b.clone()], &qy[b.clone()], d, d, &mut out);
        lambda[b].copy_from_slice(&out[..d * d]);
    }
    let analysis = Analysis::new(Kind::Certificate, d, n, edges, true, &mut arena).unwrap();
    let mut f = analysis.factor_with(1, n, true, &mut arena).unwrap();
    let dim = n + d * n;
    // The smallest shift 2^k 1e-10 the plain test proves, and its a posteriori floors.
    let mut eta = 1e-10;
    while !matches!(
        test_shift(
            &mut f,
            &CertificateData {
                d,
                n,
                edges,
                lambda: &lambda
            },
            eta,
            None
        )
        .unwrap(),
        ShiftTest::Proven { .. }
    ) {
        eta *= 2.0;
        assert!(eta < 1e-3, "no shift proven");
    }
    let (_, _, base) = rounding_floor(
        &mut f,
        &CertificateData {
            d,
            n,
            edges,
            lambda: &lambda,
        },
        eta,
        1.0,
        0.0,
    );
    assert!(base.a_posteriori);
    let eps = 2.0 * base.trans_max;
    let mut proven = 0;
    for k in 0..8 {
        let eta_k = eta * 4f64.powi(k);
        // fl(M(eta_k)) and the exact assembly error's row sums.
        let mut asm = vec![0.0; dim];
        let values = {
            let (pos, values) = f.fill_target();
            fill_certificate_with_errors(
                &pos,
                &CertificateData {
                    d,
                    n,
                    edges,
                    lambda: &lambda,
                },
                eta_k,
                0.0,
                values,
                &mut asm,
            );
            values.to_vec()
        };
        let Some(rows) = rigorous_shift_test(
            &mut f,
            &CertificateData {
                d,
                n,
                edges,
                lambda: &lambda,
            },
            eta_k,
            eps,
            0.0,
        )
        .unwrap() else {
            continue;
        };
        proven += 1;
        assert!(rows.trans_max <= eps);
        let (lp, perm) = (f.symbolic.l_col_ptr(), f.symbolic.perm());
        let li = f.symbolic.l_rows();
        let nnz_l = li.nnz();
        for c in 0..d {
            for sign in [1.0, -1.0] {
                let mut z = vec![0.0; dim];
                for (i, p) in sol.poses.iter().enumerate().skip(1) {
                    z[i] = sign * (p.t[c] - sol.poses[0].t[c]);
                }
                for (i, p) in sol.poses.iter().enumerate() {
                    for a in 0..d {
                        z[n + d * i + a] = p.rotation(d)[a * d + c];
                    }
                }
                // z^T fl(M) z in double-double over the stored triangle (factor order slots).
                let (mut hi, mut lo, mut abs) = (0.0f64, 0.0f64, 0.0f64);
                let mut term = |v: f64, zr: f64, zc: f64| {
                    let (p1, e1) = two_prod(v, zr);
                    let (p2, e2) = two_prod(p1, zc);
                    dd_add(&mut hi, &mut lo, p2, e2 + e1 * zc);
                    abs += (v * zr * zc).abs();
                };
                for col in 0..dim {
                    let zc = z[perm[col] as usize];
                    term(values[nnz_l + col], zc, zc);
                    let rows = li.col(col);
                    for q in lp[col] as usize..lp[col + 1] as usize {
                        let zr = z[perm[rows[q - lp[col] as usize] as usize] as usize];
                        term(2.0 * values[q], zr, zc);
                    }
                }
                let terms = (nnz_l + dim) as f64;
                let u = f64::EPSILON * 0.5;
                let err = (4.0 + 4.0 * terms) * u * u * abs + 2.0 * u * (hi + lo).abs();
                let (mut tt, mut xx, mut asm_z) = (0.0, 0.0, 0.0);
                for i in 0..dim {
                    let z2 = z[i] * z[i];
                    asm_z += asm[i] * (1.0 + 1e-8) * z2;
                    if i < n {
                        tt += z2;
                    } else {
                        xx += z2;
                    }
                }
                let left = (hi + lo) + err + asm_z + rows.trans_max * tt + rows.rot_max * xx;
                let right = eps * tt * (1.0 - 1e-12);
                assert!(
                    left >= right,
                    "eta {eta_k:e}: z^T M z {:e} (+ error {err:e}, assembly {asm_z:e}, floors) \
                     = {left:e} below eps ||t||^2 = {right:e}: the test proved what the exact \
                     matrix contradicts",
                    hi + lo
                );
            }
        }
    }
    // Not vacuous: a larger shift is proven, and the one the plain test needs is not.
    assert!(proven > 0, "no shift proven up to {:e}", eta * 4f64.powi(7));
}
