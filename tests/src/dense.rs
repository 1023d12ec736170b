//! Dense reference constructions of the data matrices of Sections 3-4, each straight from its
//! definition, for checking the sparse, allocation-free implementation against.
//!
//! Conventions: a graph is `(d, n, &[Edge])`; edge e = (i, j) is directed from its tail i to its head
//! j; block row vectors R = (R_1 ... R_n) are d x dn; translations t are stacked into dn vectors.
//! Parallel edges are allowed and simply add up (the definitions are sums over edges). The incidence
//! matrix has A[tail, e] = -1 and A[head, e] = +1, so L(W^tau) = A Omega A^T and V~ = A Omega T~.

use nalgebra::{DMatrix, DVector};
use sesync_core::graph::Edge;
use sesync_std::gen::Frame;

/// The d x d rotation of an edge or pose (column-major, leading dimension d).
pub fn mat(d: usize, r: &[f64; 9]) -> DMatrix<f64> {
    DMatrix::from_fn(d, d, |row, col| r[col * d + row])
}

/// The d-vector of an edge or pose.
pub fn vec_d(d: usize, t: &[f64; 3]) -> DVector<f64> {
    DVector::from_fn(d, |k, _| t[k])
}

fn add_block(m: &mut DMatrix<f64>, r0: usize, c0: usize, b: &DMatrix<f64>) {
    let mut view = m.view_mut((r0, c0), (b.nrows(), b.ncols()));
    view += b;
}

/// L(W^tau) of (12a): n x n, diagonal sum of incident tau, off-diagonal -tau_ij.
pub fn laplacian_tau(n: usize, edges: &[Edge]) -> DMatrix<f64> {
    weighted_laplacian(n, edges, |e| e.tau)
}

/// L(W^rho) of (12b): the same with kappa.
pub fn laplacian_kappa(n: usize, edges: &[Edge]) -> DMatrix<f64> {
    weighted_laplacian(n, edges, |e| e.kappa)
}

fn weighted_laplacian(n: usize, edges: &[Edge], w: impl Fn(&Edge) -> f64) -> DMatrix<f64> {
    let mut l = DMatrix::zeros(n, n);
    for e in edges {
        let (i, j, x) = (e.i as usize, e.j as usize, w(e));
        l[(i, i)] += x;
        l[(j, j)] += x;
        l[(i, j)] -= x;
        l[(j, i)] -= x;
    }
    l
}

/// The rotational connection Laplacian L(G~^rho) of (13): dn x dn, diagonal blocks d_i^rho I_d,
/// block (i, j) = -kappa_ij R~_ij and block (j, i) = -kappa_ij R~_ij^T for each edge (i, j).
pub fn connection_laplacian(d: usize, n: usize, edges: &[Edge]) -> DMatrix<f64> {
    let mut l = DMatrix::zeros(d * n, d * n);
    let eye = DMatrix::<f64>::identity(d, d);
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        let r = mat(d, &e.rotation(d));
        add_block(&mut l, d * i, d * i, &(&eye * e.kappa));
        add_block(&mut l, d * j, d * j, &(&eye * e.kappa));
        add_block(&mut l, d * i, d * j, &(&r * -e.kappa));
        add_block(&mut l, d * j, d * i, &(r.transpose() * -e.kappa));
    }
    l
}

/// V~ of (14): n x dn with 1 x d blocks; block (j, j) = sum over edges e leaving j of tau_e t~_e^T,
/// block (i, j) = -tau_ji t~_ji^T for each edge (j, i).
pub fn v_tilde(d: usize, n: usize, edges: &[Edge]) -> DMatrix<f64> {
    let mut v = DMatrix::zeros(n, d * n);
    for e in edges {
        let (tail, head) = (e.i as usize, e.j as usize);
        for k in 0..d {
            v[(tail, d * tail + k)] += e.tau * e.t[k];
            v[(head, d * tail + k)] -= e.tau * e.t[k];
        }
    }
    v
}

/// Sigma~ of (15): block diagonal dn x dn, Sigma~_i = sum over edges e leaving i of tau_e t~_e t~_e^T.
pub fn sigma_tilde(d: usize, n: usize, edges: &[Edge]) -> DMatrix<f64> {
    let mut s = DMatrix::zeros(d * n, d * n);
    for e in edges {
        let i = e.i as usize;
        let t = vec_d(d, &e.t);
        add_block(&mut s, d * i, d * i, &(&t * t.transpose() * e.tau));
    }
    s
}

/// M of (17b): the (n + dn) x (n + dn) matrix [[L(W^tau), V~], [V~^T, L(G~^rho) + Sigma~]].
pub fn m_matrix(d: usize, n: usize, edges: &[Edge]) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(n + d * n, n + d * n);
    let v = v_tilde(d, n, edges);
    m.view_mut((0, 0), (n, n))
        .copy_from(&laplacian_tau(n, edges));
    m.view_mut((0, n), (n, d * n)).copy_from(&v);
    m.view_mut((n, 0), (d * n, n)).copy_from(&v.transpose());
    m.view_mut((n, n), (d * n, d * n))
        .copy_from(&(connection_laplacian(d, n, edges) + sigma_tilde(d, n, edges)));
    m
}

/// The Moore-Penrose pseudo-inverse of the Laplacian of a connected graph:
/// L^+ = (L + 11^T / n)^{-1} - 11^T / n (11^T / n is the projector onto ker L = span 1).
pub fn laplacian_pinv(l: &DMatrix<f64>) -> DMatrix<f64> {
    let n = l.nrows();
    let j = DMatrix::from_element(n, n, 1.0 / n as f64);
    let shifted = l + &j;
    let inv = shifted
        .cholesky()
        .expect("L + 11^T/n must be positive definite: is the graph connected?")
        .inverse();
    inv - j
}

/// Q~^tau by (19b): Sigma~ - V~^T L(W^tau)^+ V~.
pub fn q_tau_pinv(d: usize, n: usize, edges: &[Edge]) -> DMatrix<f64> {
    let v = v_tilde(d, n, edges);
    let lp = laplacian_pinv(&laplacian_tau(n, edges));
    sigma_tilde(d, n, edges) - v.transpose() * lp * v
}

/// Q~ by (19b): L(G~^rho) + Sigma~ - V~^T L(W^tau)^+ V~ (symmetrised against rounding).
pub fn q_tilde_pinv(d: usize, n: usize, edges: &[Edge]) -> DMatrix<f64> {
    symmetrize(connection_laplacian(d, n, edges) + q_tau_pinv(d, n, edges))
}

/// The data matrix Q~ (the (19b) construction).
pub fn q_tilde(d: usize, n: usize, edges: &[Edge]) -> DMatrix<f64> {
    q_tilde_pinv(d, n, edges)
}

/// Omega of (21): m x m diagonal of the tau_e, in edge order.
pub fn omega(edges: &[Edge]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_iterator(
        edges.len(),
        edges.iter().map(|e| e.tau),
    ))
}

/// Omega^{1/2}.
pub fn omega_sqrt(edges: &[Edge]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_iterator(
        edges.len(),
        edges.iter().map(|e| e.tau.sqrt()),
    ))
}

/// T~ of (22): m x dn with 1 x d blocks; block (e, k) = -t~_e^T when e leaves k, else 0.
pub fn t_tilde(d: usize, n: usize, edges: &[Edge]) -> DMatrix<f64> {
    let mut t = DMatrix::zeros(edges.len(), d * n);
    for (row, e) in edges.iter().enumerate() {
        for k in 0..d {
            t[(row, d * e.i as usize + k)] = -e.t[k];
        }
    }
    t
}

/// The incidence matrix A(G) (n x m): A[tail, e] = -1, A[head, e] = +1.
pub fn incidence(n: usize, edges: &[Edge]) -> DMatrix<f64> {
    let mut a = DMatrix::zeros(n, edges.len());
    for (col, e) in edges.iter().enumerate() {
        a[(e.i as usize, col)] = -1.0;
        a[(e.j as usize, col)] = 1.0;
    }
    a
}

/// The reduced incidence matrix: A(G) with its last row deleted ((n-1) x m).
pub fn reduced_incidence(n: usize, edges: &[Edge]) -> DMatrix<f64> {
    incidence(n, edges).remove_row(n - 1)
}

/// Pi: the orthogonal projector onto ker(A Omega^{1/2}), as I - V_r V_r^T from an SVD of
/// A Omega^{1/2} (V_r: right singular vectors of the singular values above 1e-10 sigma_max).
pub fn projector_pi(n: usize, edges: &[Edge]) -> DMatrix<f64> {
    let x = incidence(n, edges) * omega_sqrt(edges);
    let m = edges.len();
    let svd = x.svd(false, true);
    let vt = svd.v_t.expect("SVD with V requested");
    let smax = svd.singular_values.max();
    let mut pi = DMatrix::<f64>::identity(m, m);
    for (k, &s) in svd.singular_values.iter().enumerate() {
        if s > 1e-10 * smax {
            let v = vt.row(k).transpose();
            pi -= &v * v.transpose();
        }
    }
    pi
}

/// Pi by (38b) with the reduced incidence matrix, dense: I - Omega^{1/2} A_^T (A_ Omega A_^T)^{-1}
/// A_ Omega^{1/2} (for checking the sparse LQ route).
pub fn projector_pi_reduced(n: usize, edges: &[Edge]) -> DMatrix<f64> {
    let ar = reduced_incidence(n, edges);
    let os = omega_sqrt(edges);
    let x = &ar * &os;
    let g = (&x * x.transpose())
        .cholesky()
        .expect("reduced weighted Laplacian must be positive definite: is the graph connected?");
    let m = edges.len();
    DMatrix::<f64>::identity(m, m) - x.transpose() * g.solve(&x)
}

/// Q~^tau by (23c): T~^T Omega^{1/2} Pi Omega^{1/2} T~ (Pi from [`projector_pi`]).
pub fn q_tau_projector(d: usize, n: usize, edges: &[Edge]) -> DMatrix<f64> {
    let os = omega_sqrt(edges);
    let t = t_tilde(d, n, edges);
    let w = &os * &t;
    w.transpose() * projector_pi(n, edges) * w
}

/// Q~ by (23b)-(23c): L(G~^rho) + T~^T Omega^{1/2} Pi Omega^{1/2} T~.
pub fn q_tilde_projector(d: usize, n: usize, edges: &[Edge]) -> DMatrix<f64> {
    symmetrize(connection_laplacian(d, n, edges) + q_tau_projector(d, n, edges))
}

/// (M + M^T) / 2.
pub fn symmetrize(m: DMatrix<f64>) -> DMatrix<f64> {
    (&m + m.transpose()) * 0.5
}

/// R = (R_1 ... R_n), d x dn, from column-major rotations (any d x d blocks: Stiefel/O(d) too).
pub fn rotation_block_row(d: usize, rotations: &[[f64; 9]]) -> DMatrix<f64> {
    let n = rotations.len();
    let mut r = DMatrix::zeros(d, d * n);
    for (k, rk) in rotations.iter().enumerate() {
        r.view_mut((0, d * k), (d, d)).copy_from(&mat(d, rk));
    }
    r
}

/// The blocks of a d x dn block row as column-major rotations.
pub fn block_row_rotations(d: usize, r: &DMatrix<f64>) -> Vec<[f64; 9]> {
    let n = r.ncols() / d;
    (0..n)
        .map(|k| {
            let mut out = [0.0; 9];
            for col in 0..d {
                for row in 0..d {
                    out[col * d + row] = r[(row, d * k + col)];
                }
            }
            out
        })
        .collect()
}

/// tr(Q Z) for symmetric Q, Z.
pub fn trace_product(q: &DMatrix<f64>, z: &DMatrix<f64>) -> f64 {
    q.component_mul(z).sum()
}

/// tr(Q Y^T Y) for a block row Y (r x dn): the objective of Problems 3-5 and 9.
pub fn objective_y(q: &DMatrix<f64>, y: &DMatrix<f64>) -> f64 {
    (y * q * y.transpose()).trace()
}

/// tr(Q~ R^T R) for rotations R_1..R_n.
pub fn objective_rotations(q: &DMatrix<f64>, d: usize, rotations: &[[f64; 9]]) -> f64 {
    objective_y(q, &rotation_block_row(d, rotations))
}

/// The objective (11) of Problem 1, edge by edge (no 1/2 factor):
/// sum_e kappa_e ||R_j - R_i R~_ij||_F^2 + tau_e ||t_j - t_i - R_i t~_ij||_2^2.
pub fn objective_11(d: usize, edges: &[Edge], poses: &[Frame]) -> f64 {
    let mut f = 0.0;
    for e in edges {
        let (pi, pj) = (&poses[e.i as usize], &poses[e.j as usize]);
        let (ri, rj) = (mat(d, &pi.r), mat(d, &pj.r));
        let rot = &rj - &ri * mat(d, &e.rotation(d));
        let tr = vec_d(d, &pj.t) - vec_d(d, &pi.t) - &ri * vec_d(d, &e.t);
        f += e.kappa * rot.norm_squared() + e.tau * tr.norm_squared();
    }
    f
}

/// The quadratic form (17a): (t; vec R)^T (M kron I_d) (t; vec R), evaluated block by block.
pub fn objective_17(d: usize, n: usize, edges: &[Edge], poses: &[Frame]) -> f64 {
    let m = m_matrix(d, n, edges);
    // x is (n + dn) blocks of d: the translations, then the columns of R.
    let mut x: Vec<DVector<f64>> = poses.iter().map(|p| vec_d(d, &p.t)).collect();
    for p in poses {
        let r = mat(d, &p.r);
        for c in 0..d {
            x.push(r.column(c).into_owned());
        }
    }
    let mut f = 0.0;
    for a in 0..x.len() {
        for b in 0..x.len() {
            if m[(a, b)] != 0.0 {
                f += m[(a, b)] * x[a].dot(&x[b]);
            }
        }
    }
    f
}

/// The translations minimising (11) for fixed rotations, by dense least squares on the residuals
/// sqrt(tau_e) (t_j - t_i - R_i t~_ij) with the gauge t_0 = 0 (SVD solve).
pub fn optimal_translations(
    d: usize,
    n: usize,
    edges: &[Edge],
    rotations: &[[f64; 9]],
) -> Vec<[f64; 3]> {
    let m = edges.len();
    let cols = d * (n - 1);
    let mut j = DMatrix::zeros(d * m, cols);
    let mut b = DVector::zeros(d * m);
    for (row, e) in edges.iter().enumerate() {
        let s = e.tau.sqrt();
        let rhs = mat(d, &rotations[e.i as usize]) * vec_d(d, &e.t) * s;
        for k in 0..d {
            if e.j > 0 {
                j[(d * row + k, d * (e.j as usize - 1) + k)] += s;
            }
            if e.i > 0 {
                j[(d * row + k, d * (e.i as usize - 1) + k)] -= s;
            }
            b[d * row + k] = rhs[k];
        }
    }
    let x = j
        .svd(true, true)
        .solve(&b, 1e-14)
        .expect("SVD least squares");
    let mut out = vec![[0.0; 3]; n];
    for (k, tk) in out.iter_mut().enumerate().skip(1) {
        for c in 0..d {
            tk[c] = x[d * (k - 1) + c];
        }
    }
    out
}

/// The translations of (20), t* = -vec(R V~^T L(W^tau)^+) (the minimum-norm, zero-mean gauge).
pub fn translations_20(
    d: usize,
    n: usize,
    edges: &[Edge],
    rotations: &[[f64; 9]],
) -> Vec<[f64; 3]> {
    let r = rotation_block_row(d, rotations);
    let v = v_tilde(d, n, edges);
    let lp = laplacian_pinv(&laplacian_tau(n, edges));
    let t = -(r * v.transpose() * lp); // d x n, column k is t_k
    (0..n)
        .map(|k| {
            let mut tk = [0.0; 3];
            for c in 0..d {
                tk[c] = t[(c, k)];
            }
            tk
        })
        .collect()
}

/// Poses from rotations and translations.
pub fn poses(rotations: &[[f64; 9]], translations: &[[f64; 3]]) -> Vec<Frame> {
    rotations
        .iter()
        .zip(translations)
        .map(|(&r, &t)| Frame { r, t })
        .collect()
}

/// SymBlockDiag_d of (5): the d x d block diagonal of (M + M^T) / 2.
pub fn sym_block_diag(d: usize, m: &DMatrix<f64>) -> DMatrix<f64> {
    let nd = m.nrows();
    let mut out = DMatrix::zeros(nd, nd);
    for k in 0..nd / d {
        let b = m.view((d * k, d * k), (d, d));
        let s = (b + b.transpose()) * 0.5;
        out.view_mut((d * k, d * k), (d, d)).copy_from(&s);
    }
    out
}

/// Lambda = SymBlockDiag_d(Q Y^T Y) of (106) for a block row Y (r x dn).
pub fn lambda_of(d: usize, q: &DMatrix<f64>, y: &DMatrix<f64>) -> DMatrix<f64> {
    sym_block_diag(d, &(q * y.transpose() * y))
}

/// The certificate matrix C = Q - SymBlockDiag_d(Q Y^T Y); Y is optimal for the SDP iff C is PSD
/// (for first-order critical Y).
pub fn certificate_matrix(d: usize, q: &DMatrix<f64>, y: &DMatrix<f64>) -> DMatrix<f64> {
    symmetrize(q - lambda_of(d, q, y))
}

/// Eigenvalues of a symmetric matrix, in increasing order.
pub fn eigenvalues(m: &DMatrix<f64>) -> Vec<f64> {
    let mut ev: Vec<f64> = m
        .clone()
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .copied()
        .collect();
    ev.sort_by(|a, b| a.total_cmp(b));
    ev
}

/// ||A - B||_F / max(||A||_F, ||B||_F) (0 when both vanish).
pub fn rel_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    let s = a.norm().max(b.norm());
    if s == 0.0 {
        0.0
    } else {
        (a - b).norm() / s
    }
}

/// The nearest matrix in SO(d) (Frobenius) to a d x d matrix, by SVD (det correction on the smallest
/// singular direction).
pub fn project_to_so(m: &DMatrix<f64>) -> DMatrix<f64> {
    let d = m.nrows();
    let svd = m.clone().svd(true, true);
    let u = svd.u.expect("u");
    let vt = svd.v_t.expect("v_t");
    let mut s = DMatrix::<f64>::identity(d, d);
    if (&u * &vt).determinant() < 0.0 {
        // nalgebra sorts singular values in decreasing order: flip the last direction.
        s[(d - 1, d - 1)] = -1.0;
    }
    u * s * vt
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::{generate, random_graph, Spec, Tree};

    fn graphs() -> Vec<crate::random::RandomGraph> {
        let mut out = Vec::new();
        for d in [2, 3] {
            out.push(random_graph(d, 2, 0, 5.0, 3.0, 1, false));
            out.push(random_graph(d, 9, 7, 4.0, 10.0, 2, false));
            out.push(random_graph(d, 14, 20, 20.0, 0.5, 3, true));
            let mut s = Spec::new(d, 11, 15, 8.0, 30.0, 4);
            s.weight_spread = 1.5;
            s.tree = Tree::Chain;
            s.translation_scale = 5.0;
            out.push(generate(&s));
        }
        out
    }

    #[test]
    fn both_q_constructions_agree() {
        for g in graphs() {
            let (d, n) = (g.d, g.n);
            let a = q_tilde_pinv(d, n, &g.edges);
            let b = q_tilde_projector(d, n, &g.edges);
            let r = rel_diff(&a, &b);
            assert!(r < 1e-10, "d={d} n={n}: {r}");
            // Pi from the SVD and from (38b) agree, and Pi is an orthogonal projector of rank m-n+1.
            let p1 = projector_pi(n, &g.edges);
            let p2 = projector_pi_reduced(n, &g.edges);
            assert!(rel_diff(&p1, &p2) < 1e-10);
            assert!(rel_diff(&(&p1 * &p1), &p1) < 1e-10);
            let m = g.edges.len();
            assert!((p1.trace() - (m - n + 1) as f64).abs() < 1e-9);
            // Q~ is PSD with Q~ kron I annihilating nothing unexpected: min eigenvalue >= -eps.
            let ev = eigenvalues(&a);
            assert!(ev[0] > -1e-9 * ev[ev.len() - 1]);
        }
    }

    #[test]
    fn structural_identities() {
        for g in graphs() {
            let (d, n, e) = (g.d, g.n, &g.edges[..]);
            let a = incidence(n, e);
            let om = omega(e);
            let t = t_tilde(d, n, e);
            assert!(rel_diff(&(&a * &om * a.transpose()), &laplacian_tau(n, e)) < 1e-14);
            assert!(rel_diff(&(&a * &om * &t), &v_tilde(d, n, e)) < 1e-14);
            assert!(rel_diff(&(t.transpose() * &om * &t), &sigma_tilde(d, n, e)) < 1e-14);
            let lp = laplacian_pinv(&laplacian_tau(n, e));
            let l = laplacian_tau(n, e);
            assert!(rel_diff(&(&l * &lp * &l), &l) < 1e-12);
            // Columns of V~ sum to zero (Appendix B.2).
            let v = v_tilde(d, n, e);
            let scale = v.norm().max(1.0);
            for c in 0..d * n {
                assert!(v.column(c).sum().abs() < 1e-12 * scale);
            }
            // The reduced incidence matrix is the incidence matrix without its last row.
            let ar = reduced_incidence(n, e);
            assert_eq!(ar.nrows(), n - 1);
            assert_eq!(ar, a.rows(0, n - 1).into_owned());
        }
    }

    #[test]
    fn quadratic_form_17_equals_objective_11() {
        for g in graphs() {
            let (d, n) = (g.d, g.n);
            // Arbitrary (not optimal) poses: random rotations, arbitrary translations.
            let other = random_graph(d, n, 0, 1.0, 1.0, 77, false);
            for poses in [&g.truth, &other.truth] {
                let a = objective_11(d, &g.edges, poses);
                let b = objective_17(d, n, &g.edges, poses);
                assert!((a - b).abs() <= 1e-10 * a.abs().max(1.0), "{a} vs {b}");
            }
        }
    }

    #[test]
    fn rotation_objective_equals_objective_11_at_optimal_translations() {
        for g in graphs() {
            let (d, n) = (g.d, g.n);
            let q1 = q_tilde_pinv(d, n, &g.edges);
            let q2 = q_tilde_projector(d, n, &g.edges);
            let other = random_graph(d, n, 0, 1.0, 1.0, 78, false);
            for rots in [g.truth_rotations(), other.truth_rotations()] {
                let t = optimal_translations(d, n, &g.edges, &rots);
                let f11 = objective_11(d, &g.edges, &poses(&rots, &t));
                for q in [&q1, &q2] {
                    let fq = objective_rotations(q, d, &rots);
                    assert!((f11 - fq).abs() <= 1e-10 * f11.abs(), "{f11} vs {fq}");
                }
                // (20) gives the same translations up to the global gauge.
                let t20 = translations_20(d, n, &g.edges, &rots);
                let f20 = objective_11(d, &g.edges, &poses(&rots, &t20));
                assert!((f20 - f11).abs() <= 1e-10 * f11);
                for k in 0..n {
                    for c in 0..d {
                        let shifted = t20[k][c] - t20[0][c];
                        assert!((shifted - t[k][c]).abs() < 1e-9 * (1.0 + t[k][c].abs()));
                    }
                }
            }
        }
    }

    #[test]
    fn noise_free_truth_is_a_zero_of_everything() {
        for d in [2, 3] {
            let g = crate::random::noise_free_graph(d, 10, 12, 3.0, 7.0, 5);
            let q = q_tilde(d, g.n, &g.edges);
            let f = objective_rotations(&q, d, &g.truth_rotations());
            assert!(f.abs() < 1e-10 * q.norm(), "{f}");
            assert!(objective_11(d, &g.edges, &g.truth) < 1e-20);
            let y = rotation_block_row(d, &g.truth_rotations());
            // Q R^T = 0, so Lambda = 0 and the certificate is Q itself.
            assert!((&q * y.transpose()).norm() < 1e-10 * q.norm());
            let c = certificate_matrix(d, &q, &y);
            assert!(eigenvalues(&c)[0] > -1e-10 * q.norm());
        }
    }

    #[test]
    fn project_to_so_is_a_rotation() {
        let m = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        let r = project_to_so(&m);
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        assert!((r.transpose() * &r - DMatrix::<f64>::identity(3, 3)).norm() < 1e-12);
    }
}
