//! Issue 3 acceptance: every sparse object and product of the core's data matrices against a dense
//! construction of the same matrix from its definition in the paper (tests/src/dense.rs).

#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};
use sesync_core::chordal::chordal_initialization;
use sesync_core::matrices::{
    fill_certificate, fill_rotational, fill_translational, objective, CertificateData,
    DataMatrices, Factor, Kind, PIN,
};
use sesync_core::problem::regularization_shift;
use sesync_core::sparse::LPositions;
use sesync_core::stiefel::{project_tangent, Shape};
use sesync_core::Arena;
use sesync_std::gen::Frame;
use sesync_tests::dense;
use sesync_tests::random::random_graph;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

fn mat_rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / a.norm().max(b.norm()).max(1e-300)
}

/// The symmetric matrix a factor holds before it is factored: A filled in place into L's
/// storage through its positions, read back entry by entry in the original order.
fn densify(pos: &LPositions<'_>, dim: usize, values: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(dim, dim, |i, j| {
        pos.position(i, j).map_or(0.0, |k| values[k])
    })
}

struct Buffers {
    f: Vec<f64>,
}

impl Buffers {
    fn new() -> Self {
        Buffers {
            f: vec![0.0; 5_000_000],
        }
    }
}

/// Cases: (d, n, extra edges, parallel edges, seed).
fn cases() -> Vec<(usize, usize, usize, bool, u64)> {
    let mut v = vec![];
    for (k, d) in [2usize, 3].into_iter().enumerate() {
        v.push((d, 6, 4, false, 11 + k as u64));
        v.push((d, 9, 8, true, 21 + k as u64));
        v.push((d, 14, 10, true, 31 + k as u64));
        v.push((d, 2, 0, false, 41 + k as u64));
    }
    v
}

#[test]
fn q_products_match_dense_q_tilde() {
    for (d, n, extra, par, seed) in cases() {
        let g = random_graph(d, n, extra, 20.0, 50.0, seed, par);
        let graph = g.graph();
        let q = dense::q_tilde(d, n, &g.edges);
        let mut b = Buffers::new();
        let mut arena = Arena::new(&mut b.f);
        let mut dm = DataMatrices::new(&graph, 11, &mut arena).unwrap();
        // Rank 11 takes the general loops, 1 to 10 the fixed-width kernels.
        for r in [1, 2, 3, 4, 5, 6, 8, 10, 11] {
            // Y (r x dn, column-major) with deterministic pseudo-random entries.
            let y = DMatrix::from_fn(r, d * n, |i, j| {
                ((i * 31 + j * 17 + seed as usize) % 13) as f64 / 7.0 - 0.8
            });
            let mut out = vec![0.0; r * d * n];
            dm.q_product(y.as_slice(), r, &mut out).unwrap();
            let want = &y * &q;
            let got = DMatrix::from_column_slice(r, d * n, &out);
            assert!(
                mat_rel(&got, &want) < 1e-10,
                "d={d} n={n}: Q product rel err {}",
                mat_rel(&got, &want)
            );
            // F(Y) = tr(Q Y^T Y).
            let f_dense = (&y * &q * y.transpose()).trace();
            let f_ours: f64 = y.as_slice().iter().zip(&out).map(|(a, b)| a * b).sum();
            assert!(rel(f_ours, f_dense) < 1e-10);
            // The tangent projection (41), X_i - Y_i sym(Y_i^T X_i), block by block against dense.
            let mut x = out.clone();
            project_tangent(y.as_slice(), &mut x, Shape { r, d, n });
            for i in 0..n {
                let yi = y.columns(i * d, d);
                let oi = DMatrix::from_column_slice(r, d, &out[i * r * d..(i + 1) * r * d]);
                let s = yi.transpose() * &oi;
                let want = &oi - yi * (&s + s.transpose()) * 0.5;
                let got = DMatrix::from_column_slice(r, d, &x[i * r * d..(i + 1) * r * d]);
                assert!(
                    mat_rel(&got, &want) < 1e-12,
                    "d={d} r={r}: projection of block {i}: {}",
                    mat_rel(&got, &want)
                );
            }
        }
    }
}

#[test]
fn pi_product_matches_dense_projector() {
    for (d, n, extra, par, seed) in cases() {
        let g = random_graph(d, n, extra, 20.0, 50.0, seed, par);
        let graph = g.graph();
        let pi = dense::projector_pi_reduced(n, &g.edges);
        let mut b = Buffers::new();
        let mut arena = Arena::new(&mut b.f);
        let mut dm = DataMatrices::new(&graph, 3, &mut arena).unwrap();
        let m = g.edges.len();
        let w: Vec<f64> = (0..m).map(|k| ((k * 7 + 3) % 11) as f64 - 5.0).collect();
        let mut ours = w.clone();
        dm.pi_product(&mut ours).unwrap();
        let want = &pi * DVector::from_vec(w);
        let got = DVector::from_vec(ours.clone());
        assert!(
            (&got - &want).norm() <= 1e-10 * want.norm().max(1.0),
            "Pi product mismatch d={d} n={n}"
        );
        // The defining properties: Pi w lies in ker(A Omega^1/2), and Pi is idempotent.
        let x = dense::incidence(n, &g.edges) * dense::omega_sqrt(&g.edges);
        assert!((&x * &got).norm() <= 1e-10 * x.norm() * got.norm().max(1.0));
        let mut twice = ours.clone();
        dm.pi_product(&mut twice).unwrap();
        assert!((DVector::from_vec(twice) - &got).norm() <= 1e-10 * got.norm().max(1.0));
    }
}

#[test]
fn sparse_matrices_match_dense_definitions() {
    for (d, n, extra, par, seed) in cases() {
        let g = random_graph(d, n, extra, 20.0, 50.0, seed, par);
        let e = &g.edges;
        let mut b = Buffers::new();
        let mut arena = Arena::new(&mut b.f);

        // L(W^tau) (12a), with vertex PIN pinned to the identity.
        let mut t = Factor::new(Kind::Translational, d, n, e, 1, &mut arena).unwrap();
        let (sym, vals) = t.fill_target();
        fill_translational(&sym, n, e, vals);
        let mut lw = dense::laplacian_tau(n, e);
        for k in 0..n {
            lw[(PIN, k)] = 0.0;
            lw[(k, PIN)] = 0.0;
        }
        lw[(PIN, PIN)] = 1.0;
        assert!(mat_rel(&densify(&sym, n, vals), &lw) < 1e-12);

        // L(G~rho) (13) plus a shift.
        let mut r = Factor::new(Kind::Rotational, d, n, e, 1, &mut arena).unwrap();
        let (sym, vals) = r.fill_target();
        fill_rotational(&sym, d, n, e, 0.25, vals);
        let lg = dense::connection_laplacian(d, n, e) + DMatrix::identity(d * n, d * n) * 0.25;
        assert!(mat_rel(&densify(&sym, d * n, vals), &lg) < 1e-12);

        // M (17b) with the translation of PIN pinned, minus Lambda, plus eta on the rotation block.
        let mut c = Factor::new(Kind::Certificate, d, n, e, 1, &mut arena).unwrap();
        let lambda: Vec<f64> = (0..n)
            .flat_map(|k| {
                let mut blk = [0.0; 9];
                for a in 0..d {
                    for bb in 0..d {
                        blk[bb * d + a] =
                            ((a + bb + k) % 3) as f64 * 0.1 + if a == bb { 1.0 } else { 0.0 };
                    }
                }
                blk.into_iter().take(d * d).collect::<Vec<_>>()
            })
            .collect();
        let (sym, vals) = c.fill_target();
        fill_certificate(
            &sym,
            &CertificateData {
                d,
                n,
                edges: e,
                lambda: &lambda,
            },
            0.5,
            vals,
        );
        let mut mm = dense::m_matrix(d, n, e);
        for k in 0..n + d * n {
            mm[(PIN, k)] = 0.0;
            mm[(k, PIN)] = 0.0;
        }
        mm[(PIN, PIN)] = 1.0;
        for k in 0..n {
            for a in 0..d {
                for bb in 0..d {
                    mm[(n + d * k + a, n + d * k + bb)] -= lambda[k * d * d + bb * d + a];
                }
            }
        }
        for k in 0..d * n {
            mm[(n + k, n + k)] += 0.5;
        }
        assert!(
            mat_rel(&densify(&sym, n + d * n, vals), &mm) < 1e-12,
            "certificate matrix d={d} n={n}"
        );
    }
}

#[test]
fn objective_and_translations_match_dense() {
    for (d, n, extra, par, seed) in cases() {
        let g = random_graph(d, n, extra, 20.0, 50.0, seed, par);
        let graph = g.graph();
        let q = dense::q_tilde(d, n, &g.edges);
        let mut b = Buffers::new();
        let mut arena = Arena::new(&mut b.f);
        let mut dm = DataMatrices::new(&graph, d, &mut arena).unwrap();
        // Rotations: the ground truth (any rotations will do).
        let rots = g.truth_rotations();
        let mut rot = vec![0.0; d * d * n];
        for (k, r) in rots.iter().enumerate() {
            rot[k * d * d..(k + 1) * d * d].copy_from_slice(&r[..d * d]);
        }
        let mut t = vec![0.0; d * n];
        dm.recover_translations(&rot, &mut t).unwrap();
        let want = dense::optimal_translations(d, n, &g.edges, &rots);
        for k in 0..n {
            for a in 0..d {
                // Both fix the gauge at vertex 0.
                assert!(
                    (t[k * d + a] - want[k][a]).abs() < 1e-9 * (1.0 + want[k][a].abs()),
                    "t* differs"
                );
            }
        }
        // tr(Q R^T R) = objective (11) with t*, edge by edge, both in the core and densely.
        let rr = dense::rotation_block_row(d, &rots);
        let f_q = (&rr * &q * rr.transpose()).trace();
        let f_11 = objective(d, &g.edges, &rot, &t);
        let poses: Vec<Frame> = (0..n)
            .map(|k| {
                let mut p = Frame {
                    r: rots[k],
                    t: [0.0; 3],
                };
                p.t[..d].copy_from_slice(&t[k * d..(k + 1) * d]);
                p
            })
            .collect();
        let f_dense = dense::objective_11(d, &g.edges, &poses);
        assert!(rel(f_q, f_11) < 1e-10, "tr(Q R^T R) {f_q} vs (11) {f_11}");
        assert!(rel(f_11, f_dense) < 1e-12);
    }
}

#[test]
fn chordal_initialization_is_exact_without_noise() {
    for d in [2usize, 3] {
        let g = random_graph(d, 12, 10, f64::INFINITY, f64::INFINITY, 5 + d as u64, false);
        let e = &g.edges;
        let mut b = Buffers::new();
        let mut arena = Arena::new(&mut b.f);
        let mut f = Factor::new(Kind::Rotational, d, g.n, e, d, &mut arena).unwrap();
        let mut rot = vec![0.0; d * d * g.n];
        chordal_initialization(d, g.n, e, &mut f, &mut rot).unwrap();
        // Exact data: R_k = R_PIN^T-aligned truth, i.e. R_0^T R_k^true.
        let r0 = dense::mat(d, &g.truth[0].r);
        for k in 0..g.n {
            let want = r0.transpose() * dense::mat(d, &g.truth[k].r);
            let got = DMatrix::from_column_slice(d, d, &rot[k * d * d..(k + 1) * d * d]);
            assert!(
                (got - want).norm() < 1e-9,
                "chordal rotation {k} differs (d={d})"
            );
        }
    }
}

/// Dense matrix of a general CSC.
fn dense_csc(c: &sesync_core::sparse::CscRef<'_>) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(c.nrows, c.ncols);
    for j in 0..c.ncols {
        for k in c.col_ptr[j] as usize..c.col_ptr[j + 1] as usize {
            m[(c.row_idx[k] as usize, j)] += c.values[k];
        }
    }
    m
}

#[test]
fn incidence_t_tilde_and_omega_match_dense() {
    use sesync_core::matrices::{omega_diagonal, reduced_incidence, t_tilde};
    for (d, n, extra, par, seed) in cases() {
        let g = random_graph(d, n, extra, 20.0, 50.0, seed, par);
        let e = &g.edges;
        let mut b = Buffers::new();
        let mut arena = Arena::new(&mut b.f);
        // The reduced incidence with the row of PIN structurally zero (3.1).
        let a = reduced_incidence(n, e, &mut arena).unwrap();
        a.validate_pattern().unwrap();
        let mut want = dense::incidence(n, e);
        want.row_mut(PIN).fill(0.0);
        assert!(mat_rel(&dense_csc(&a), &want) < 1e-15);
        // T~ (22).
        let t = t_tilde(d, n, e, &mut arena).unwrap();
        t.validate_pattern().unwrap();
        assert!(mat_rel(&dense_csc(&t), &dense::t_tilde(d, n, e)) < 1e-15);
        // Omega (21), and A Omega A^T equals L(W^tau) with the row and column of PIN removed.
        let mut om = vec![0.0; e.len()];
        omega_diagonal(e, &mut om);
        assert!(
            mat_rel(
                &DMatrix::from_diagonal(&DVector::from_vec(om.clone())),
                &dense::omega(e)
            ) < 1e-15
        );
        let ad = dense_csc(&a);
        let lap = &ad * DMatrix::from_diagonal(&DVector::from_vec(om)) * ad.transpose();
        let mut lw = dense::laplacian_tau(n, e);
        lw.row_mut(PIN).fill(0.0);
        lw.column_mut(PIN).fill(0.0);
        assert!(mat_rel(&lap, &lw) < 1e-12);
    }
}

/// The preconditioner's regularization is lambda_max(L(G~rho)) / 1e6 with lambda_max from a few
/// power iterations: a lower estimate (a Rayleigh quotient), and within a factor of two of it on
/// random graphs and on cubes and grids (the datasets: 0.78-0.97).
#[test]
fn regularization_shift_is_a_fraction_of_lambda_max() {
    let mut graphs: Vec<(usize, usize, Vec<sesync_core::Edge>)> = cases()
        .into_iter()
        .map(|(d, n, extra, par, seed)| {
            (d, n, random_graph(d, n, extra, 20.0, 50.0, seed, par).edges)
        })
        .collect();
    for (d, side) in [(3usize, 6usize), (2, 16)] {
        let c = sesync_std::gen::cube(&sesync_std::gen::CubeParams::new(d, side, 1));
        graphs.push((d, c.n, c.edges));
    }
    for (d, n, e) in &graphs {
        let lam = dense::connection_laplacian(*d, *n, e)
            .symmetric_eigen()
            .eigenvalues
            .max();
        let mut scratch = vec![0.0; 2 * d * n];
        let est = regularization_shift(*d, *n, e, &mut scratch) * 1e6;
        println!(
            "d {d} n {n}: estimate {est:.6e}, lambda_max {lam:.6e} ({:.3})",
            est / lam
        );
        assert!(
            est <= lam * (1.0 + 1e-9) && est >= 0.5 * lam,
            "d {d} n {n}: {est} vs {lam}"
        );
    }
}
