//! An independent interior-point solution of the semidefinite relaxation, Problem 7 (32):
//! min tr(Q Z) s.t. Z PSD (dn x dn), every d x d diagonal block of Z equal to I_d,
//! solved with Clarabel (this crate's feature `sdp`; BLAS and LAPACK from the system OpenBLAS,
//! linked by build.rs).
//!
//! Formulation: the diagonal blocks are eliminated, so the variables are the entries Z_rc (r < c) of
//! the off-diagonal blocks, and the one conic constraint is svec(Z) = svec(I) + sum_k x_k svec(E_rc)
//! in Clarabel's PSD triangle cone (upper triangle by columns, off-diagonals scaled by sqrt 2).
//! The objective tr(Q Z) = tr(Q) + sum_k 2 Q_rc x_k is scaled by 1 / max|Q_ij| for the solver.
//! Clarabel's cone dual W = Q - Lambda (scaled back) gives the multipliers Lambda of Problem 6.
//!
//! Beyond the solver's own residuals, [`SdpSolution`] carries a certified bracket for p*_SDP:
//! tr(Lambda) + dn min(0, lambda_min(Q - Lambda)) is a lower bound for every symmetric block-diagonal
//! Lambda (tr(Q Z) = tr(Lambda) + tr((Q - Lambda) Z) and tr Z = dn for feasible Z); `lower_bound` is
//! the larger of its values at the solver's Lambda and at SymBlockDiag(Q R^T R) of the rounded
//! rotations R, and `upper_bound` is tr(Q R^T R) (R^T R is feasible for (32), and R for Problem 4).
//! The rounded rotations are polished by block coordinate descent first.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::DMatrix;

use crate::dense;
use sesync_core::graph::Edge;

/// Solver options.
#[derive(Clone, Debug)]
pub struct SdpOptions {
    /// tol_gap_abs, tol_gap_rel and tol_feas (of the scaled problem).
    pub tol: f64,
    /// Iteration limit.
    pub max_iter: u32,
    /// Print Clarabel's log.
    pub verbose: bool,
    /// At most this many block-coordinate-descent sweeps polish the rounded rotations (0: none).
    pub refine_sweeps: usize,
}

impl Default for SdpOptions {
    fn default() -> Self {
        SdpOptions {
            tol: 1e-12,
            max_iter: 400,
            verbose: false,
            refine_sweeps: 20_000,
        }
    }
}

/// The solution of Problem 7 and what can be certified from it.
#[derive(Clone, Debug)]
pub struct SdpSolution {
    /// Dimension d.
    pub d: usize,
    /// Clarabel's status.
    pub status: SolverStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Primal value tr(Q Z) at the returned Z.
    pub value: f64,
    /// Dual value tr(Lambda) (Problem 6).
    pub dual_value: f64,
    /// Z (dn x dn): identity diagonal blocks exactly, off-diagonal blocks from the solver.
    pub z: DMatrix<f64>,
    /// Lambda (block diagonal, symmetric blocks) from the cone dual.
    pub lambda: DMatrix<f64>,
    /// lambda_min(Q - Lambda) (>= -eps when Lambda is dual feasible).
    pub dual_slack_min_eig: f64,
    /// lambda_min(Z) (>= -eps when Z is primal feasible).
    pub z_min_eig: f64,
    /// Certified lower bound on p*_SDP: the larger of tr(Lambda) + dn min(0, dual_slack_min_eig) and
    /// [`lower_bound_from_rotations`] at `rounded`.
    pub lower_bound: f64,
    /// The solver's own bound: tr(Lambda) + dn min(0, dual_slack_min_eig).
    pub lower_bound_solver: f64,
    /// [`lower_bound_from_rotations`] at `rounded` (the SE-Sync certificate's bound).
    pub lower_bound_rounded: f64,
    /// Block-coordinate-descent sweeps spent polishing `rounded`.
    pub refine_sweeps: usize,
    /// Rotations rounded from Z (Section 5.2), polished by block coordinate descent.
    pub rounded: Vec<[f64; 9]>,
    /// tr(Q R^T R) at `rounded`: an upper bound on p*_SDP and on p*_MLE.
    pub upper_bound: f64,
    /// Eigenvalues of Z, decreasing.
    pub z_eigenvalues: Vec<f64>,
}

impl SdpSolution {
    /// (upper_bound - lower_bound) / max(|upper_bound|, tiny): the certified relative accuracy of
    /// both bounds as estimates of p*_SDP (and, when small, a certificate that the relaxation is
    /// exact and `rounded` is globally optimal for Problem 4 to that accuracy).
    pub fn relative_bracket(&self) -> f64 {
        (self.upper_bound - self.lower_bound) / self.upper_bound.abs().max(f64::MIN_POSITIVE)
    }

    /// Whether the solver claims success (`Solved`, or `AlmostSolved` at reduced accuracy).
    pub fn solved(&self) -> bool {
        matches!(
            self.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        )
    }

    /// Numerical rank of Z: eigenvalues above `rel_tol * lambda_max`.
    pub fn rank(&self, rel_tol: f64) -> usize {
        numerical_rank(&self.z_eigenvalues, rel_tol)
    }

    /// Check a candidate optimal value `f` (e.g. an SE-Sync estimate's tr(Q R^T R)) against the
    /// certified bounds.
    pub fn check_candidate(&self, f: f64) -> CandidateCheck {
        let scale = f.abs().max(self.upper_bound.abs()).max(f64::MIN_POSITIVE);
        CandidateCheck {
            value: f,
            lower_bound: self.lower_bound,
            upper_bound: self.upper_bound,
            gap_to_lower: f - self.lower_bound,
            relative_gap_to_lower: (f - self.lower_bound) / scale,
            relative_excess_over_upper: (f - self.upper_bound) / scale,
        }
    }
}

/// How a candidate value compares with the SDP bounds.
#[derive(Clone, Copy, Debug)]
pub struct CandidateCheck {
    /// The candidate value.
    pub value: f64,
    /// Certified lower bound on p*_SDP (so also on p*_MLE).
    pub lower_bound: f64,
    /// Value of the rounded SDP solution (a feasible point of Problem 4).
    pub upper_bound: f64,
    /// value - lower_bound (negative beyond rounding would mean a bug).
    pub gap_to_lower: f64,
    /// (value - lower_bound) / scale: a certified suboptimality bound when the candidate is feasible.
    pub relative_gap_to_lower: f64,
    /// (value - upper_bound) / scale: > 0 means the rounded SDP solution is better.
    pub relative_excess_over_upper: f64,
}

/// Index of (row, col), row <= col, in the upper-triangle-by-columns vectorisation.
fn svec_index(row: usize, col: usize) -> usize {
    col * (col + 1) / 2 + row
}

/// Solve Problem 7 for the data matrix Q (dn x dn, symmetric).
pub fn solve_sdp(d: usize, q: &DMatrix<f64>, opts: &SdpOptions) -> SdpSolution {
    let nd = q.nrows();
    assert_eq!(q.ncols(), nd);
    assert!(nd.is_multiple_of(d), "Q must be dn x dn");
    let n = nd / d;
    let q = dense::symmetrize(q.clone());
    let scale = q.amax().max(f64::MIN_POSITIVE);
    let qs = &q / scale;

    // Variables: the upper-triangle entries outside the diagonal blocks, in svec order.
    let mut var_pos: Vec<(usize, usize)> = Vec::new();
    for col in 0..nd {
        for row in 0..col {
            if row / d != col / d {
                var_pos.push((row, col));
            }
        }
    }
    let nv = var_pos.len();
    let ncone = nd * (nd + 1) / 2;
    let sqrt2 = std::f64::consts::SQRT_2;
    let mut obj = vec![0.0; nv];
    // A is ncone x nv with one -sqrt2 per column: s = b - A x = svec(I) + sqrt2 x at position p.
    let mut colptr = Vec::with_capacity(nv + 1);
    let mut rowval = Vec::with_capacity(nv);
    let mut nzval = Vec::with_capacity(nv);
    colptr.push(0);
    for (k, &(row, col)) in var_pos.iter().enumerate() {
        obj[k] = 2.0 * qs[(row, col)];
        rowval.push(svec_index(row, col));
        nzval.push(-sqrt2);
        colptr.push(k + 1);
    }
    let a = CscMatrix::new(ncone, nv, colptr, rowval, nzval);
    let mut b = vec![0.0; ncone];
    for i in 0..nd {
        b[svec_index(i, i)] = 1.0;
    }
    let p = CscMatrix::zeros((nv, nv));
    let cones = [SupportedConeT::PSDTriangleConeT(nd)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(opts.verbose)
        .max_iter(opts.max_iter)
        .tol_gap_abs(opts.tol)
        .tol_gap_rel(opts.tol)
        .tol_feas(opts.tol)
        .tol_ktratio(opts.tol.min(1e-6))
        .build()
        .expect("Clarabel settings");
    let mut solver =
        DefaultSolver::new(&p, &obj, &a, &b, &cones, settings).expect("Clarabel problem setup");
    solver.solve();
    let sol = &solver.solution;

    let mut z = DMatrix::<f64>::identity(nd, nd);
    for (k, &(row, col)) in var_pos.iter().enumerate() {
        z[(row, col)] = sol.x[k];
        z[(col, row)] = sol.x[k];
    }
    // Cone dual W (scaled): only its diagonal blocks carry information (off-blocks equal Q).
    let mut lambda = DMatrix::<f64>::zeros(nd, nd);
    for blk in 0..n {
        for c in 0..d {
            for r in 0..d {
                let (row, col) = (d * blk + r.min(c), d * blk + r.max(c));
                let w = sol.z[svec_index(row, col)] * if r == c { 1.0 } else { 1.0 / sqrt2 };
                lambda[(d * blk + r, d * blk + c)] = q[(d * blk + r, d * blk + c)] - scale * w;
            }
        }
    }
    let slack = dense::symmetrize(&q - &lambda);
    let dual_slack_min_eig = dense::eigenvalues(&slack)[0];
    let dual_value = lambda.trace();
    let lower_bound_solver = dual_value + nd as f64 * dual_slack_min_eig.min(0.0);
    let value = dense::trace_product(&q, &z);
    let mut z_eigenvalues = dense::eigenvalues(&z);
    let z_min_eig = z_eigenvalues[0];
    z_eigenvalues.reverse();

    let (rounded, refine_sweeps) =
        refine_rotations_counted(d, &q, &round_solution(d, &z), opts.refine_sweeps);
    let upper_bound = dense::objective_rotations(&q, d, &rounded);
    let lower_bound_rounded = lower_bound_from_rotations(d, &q, &rounded);
    let lower_bound = lower_bound_solver.max(lower_bound_rounded);
    SdpSolution {
        d,
        status: sol.status,
        iterations: sol.iterations,
        value,
        dual_value,
        z,
        lambda,
        dual_slack_min_eig,
        z_min_eig,
        lower_bound,
        lower_bound_solver,
        lower_bound_rounded,
        refine_sweeps,
        rounded,
        upper_bound,
        z_eigenvalues,
    }
}

/// Build Q~ densely ([`dense::q_tilde`]) and solve Problem 7.
pub fn solve_sdp_graph(d: usize, n: usize, edges: &[Edge], opts: &SdpOptions) -> SdpSolution {
    solve_sdp(d, &dense::q_tilde(d, n, edges), opts)
}

/// Eigenvalues of a symmetric matrix in decreasing order.
pub fn spectrum(z: &DMatrix<f64>) -> Vec<f64> {
    let mut ev = dense::eigenvalues(z);
    ev.reverse();
    ev
}

/// Number of eigenvalues (given in any order) above `rel_tol` times the largest.
pub fn numerical_rank(eigenvalues: &[f64], rel_tol: f64) -> usize {
    let max = eigenvalues.iter().cloned().fold(0.0f64, f64::max);
    eigenvalues.iter().filter(|&&x| x > rel_tol * max).count()
}

/// (numerical rank, eigenvalues decreasing) of a symmetric matrix such as Z.
pub fn rank_and_spectrum(z: &DMatrix<f64>, rel_tol: f64) -> (usize, Vec<f64>) {
    let ev = spectrum(z);
    (numerical_rank(&ev, rel_tol), ev)
}

/// The rounding of Section 5.2 applied to Z: Y = sqrt(Diag(top d eigenvalues)) U_d^T, flipped by
/// Diag(1, .., 1, -1) if fewer than half its blocks have positive determinant, then each block
/// projected to SO(d).
pub fn round_solution(d: usize, z: &DMatrix<f64>) -> Vec<[f64; 9]> {
    let nd = z.nrows();
    let eig = dense::symmetrize(z.clone()).symmetric_eigen();
    let mut order: Vec<usize> = (0..nd).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let mut y = DMatrix::<f64>::zeros(d, nd);
    for (r, &k) in order.iter().take(d).enumerate() {
        let s = eig.eigenvalues[k].max(0.0).sqrt();
        for c in 0..nd {
            y[(r, c)] = s * eig.eigenvectors[(c, k)];
        }
    }
    round_block_row(d, &y)
}

/// Round a d x dn block row to SO(d)^n (sign vote, then per-block projection).
pub fn round_block_row(d: usize, y: &DMatrix<f64>) -> Vec<[f64; 9]> {
    let n = y.ncols() / d;
    let positive = (0..n)
        .filter(|&k| y.view((0, d * k), (d, d)).determinant() > 0.0)
        .count();
    let mut y = y.clone();
    if 2 * positive < n {
        let mut row = y.row_mut(d - 1);
        row *= -1.0;
    }
    let mut blocks = DMatrix::<f64>::zeros(d, d * n);
    for k in 0..n {
        let r = dense::project_to_so(&y.view((0, d * k), (d, d)).into_owned());
        blocks.view_mut((0, d * k), (d, d)).copy_from(&r);
    }
    dense::block_row_rotations(d, &blocks)
}

/// Block coordinate descent for min tr(Q R^T R) over SO(d)^n: R_i <- Proj_SO(d)(-sum_{j != i}
/// R_j Q_ji), which never increases the objective. Stops after `max_sweeps` passes over i = 0..n, or
/// once a whole pass moves no block by more than 1e-15 (max-entry norm).
pub fn refine_rotations(
    d: usize,
    q: &DMatrix<f64>,
    rotations: &[[f64; 9]],
    max_sweeps: usize,
) -> Vec<[f64; 9]> {
    refine_rotations_counted(d, q, rotations, max_sweeps).0
}

/// [`refine_rotations`], also returning the number of sweeps made.
pub fn refine_rotations_counted(
    d: usize,
    q: &DMatrix<f64>,
    rotations: &[[f64; 9]],
    max_sweeps: usize,
) -> (Vec<[f64; 9]>, usize) {
    let n = rotations.len();
    let mut r = dense::rotation_block_row(d, rotations);
    let mut sweeps = 0;
    while sweeps < max_sweeps {
        sweeps += 1;
        let mut moved: f64 = 0.0;
        for i in 0..n {
            let mut g = DMatrix::<f64>::zeros(d, d);
            for j in 0..n {
                if j != i {
                    g += r.view((0, d * j), (d, d)) * q.view((d * j, d * i), (d, d));
                }
            }
            let ri = dense::project_to_so(&(-g));
            moved = moved.max((&ri - r.view((0, d * i), (d, d))).amax());
            r.view_mut((0, d * i), (d, d)).copy_from(&ri);
        }
        if moved <= 1e-15 {
            break;
        }
    }
    (dense::block_row_rotations(d, &r), sweeps)
}

/// The lower bound on p*_SDP given by any symmetric block-diagonal Lambda:
/// tr(Lambda) + dn min(0, lambda_min(Q - Lambda)).
pub fn lower_bound_from_lambda(q: &DMatrix<f64>, lambda: &DMatrix<f64>) -> f64 {
    let ev = dense::eigenvalues(&dense::symmetrize(q - lambda));
    lambda.trace() + q.nrows() as f64 * ev[0].min(0.0)
}

/// The lower bound on p*_SDP from the multipliers (106) of rotations R:
/// Lambda = SymBlockDiag(Q R^T R) in [`lower_bound_from_lambda`] (tight when R is optimal and the
/// relaxation exact: the SE-Sync certificate).
pub fn lower_bound_from_rotations(d: usize, q: &DMatrix<f64>, rotations: &[[f64; 9]]) -> f64 {
    let y = dense::rotation_block_row(d, rotations);
    lower_bound_from_lambda(q, &dense::lambda_of(d, q, &y))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::{noise_free_graph, random_graph};

    #[test]
    fn two_by_two_toy() {
        // d = 1 is not a pose problem, but the formulation is generic: min tr(C Z), Z_ii = 1.
        let c = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 0.0]);
        let s = solve_sdp(1, &c, &SdpOptions::default());
        assert!(s.solved());
        assert!((s.value + 2.0).abs() < 1e-8, "{}", s.value);
        assert!((s.lower_bound + 2.0).abs() < 1e-8);
    }

    #[test]
    fn noise_free_graph_has_zero_sdp_value() {
        for d in [2, 3] {
            let g = noise_free_graph(d, 8, 8, 5.0, 10.0, 21);
            let s = solve_sdp_graph(d, g.n, &g.edges, &SdpOptions::default());
            assert!(s.solved(), "{:?}", s.status);
            let qn = dense::q_tilde(d, g.n, &g.edges).norm();
            // p*_SDP = 0 = min of Problem 1 (the truth attains objective 0).
            assert!(s.value.abs() < 1e-8 * qn, "value {}", s.value);
            assert!(s.lower_bound.abs() < 1e-8 * qn, "lb {}", s.lower_bound);
            assert!(s.upper_bound.abs() < 1e-10 * qn, "ub {}", s.upper_bound);
            assert!(dense::objective_11(d, &g.edges, &g.truth) < 1e-20);
            assert_eq!(s.rank(1e-6), d);
        }
    }

    #[test]
    fn noisy_graph_relaxation_is_exact_and_tight() {
        for d in [2, 3] {
            let g = random_graph(d, 15, 15, 50.0, 20.0, 8, false);
            let s = solve_sdp_graph(d, g.n, &g.edges, &SdpOptions::default());
            assert!(s.solved(), "{:?}", s.status);
            assert_eq!(s.rank(1e-6), d, "{:?}", &s.z_eigenvalues[..d + 2]);
            assert!(s.lower_bound <= s.upper_bound * (1.0 + 1e-12));
            assert!(s.relative_bracket() < 1e-10, "{}", s.relative_bracket());
            // The rounded solution is globally optimal for Problem 1 via optimal translations.
            let t = dense::optimal_translations(d, g.n, &g.edges, &s.rounded);
            let f = dense::objective_11(d, &g.edges, &dense::poses(&s.rounded, &t));
            assert!((f - s.upper_bound).abs() <= 1e-9 * f);
            // The ground truth is feasible, so it cannot beat the lower bound.
            let q = dense::q_tilde(d, g.n, &g.edges);
            let ft = dense::objective_rotations(&q, d, &g.truth_rotations());
            assert!(s.check_candidate(ft).gap_to_lower > 0.0);
        }
    }
}
