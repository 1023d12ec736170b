//! The factor wrapper: the numeric LDL^T of one [`super::Analysis`] for a fixed pattern, with solve
//! scratch and the backward-error bounds the certificate's rounding floor is built from.

use super::analysis::Analysis;
use super::certificate_matrix::{
    fill_certificate_abs_terms, fill_certificate_with_errors, CertificateData,
};
use super::floors::{add_bound, sum_finite};
pub use super::floors::{worse, RowFloors};
use super::pattern::Kind;
use super::MatrixError;
use crate::graph::Edge;
use crate::sparse::{LPositions, LRows, NumericCholesky, SparseError, SymbolicCholesky};
use crate::workspace::{Arena, Req};

/// A numeric LDL^T of an [`Analysis`], with solve scratch: A's values are filled in place into
/// L's own storage ([`Factor::fill_target`]), then factored.
pub struct Factor<'a> {
    /// Symbolic analysis (ordering, elimination tree, column counts); also where entries go.
    pub symbolic: SymbolicCholesky<'a>,
    /// Numeric factor, refactored in place.
    pub numeric: NumericCholesky<'a>,
    /// Scratch of the solves (up to `max_rhs` right-hand sides), the rounding bounds and every
    /// factorization ([`NumericCholesky::scratch_len`]).
    work: &'a mut [f64],
    max_rhs: usize,
}

/// Sizes of one factor (for the plan and reports).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FactorSizes {
    /// Order of the matrix.
    pub dim: usize,
    /// Entries of its upper triangle.
    pub nnz_a: usize,
    /// Entries of L (strictly lower part).
    pub nnz_l: usize,
}

impl<'a> Factor<'a> {
    /// The numeric factor of `symbolic` and its scratch, carved from `arena`
    /// ([`Analysis::factor_with`]).
    #[inline]
    pub(super) fn carve(
        symbolic: SymbolicCholesky<'a>,
        max_rhs: usize,
        n: usize,
        keep_a: bool,
        arena: &mut Arena<'a>,
    ) -> Result<Self, SparseError> {
        let dim = symbolic.n();
        arena.check(Factor::req(&symbolic, max_rhs, n, keep_a))?;
        // One scratch for the solves, the rounding bounds and the factorizations (never needed
        // at the same time).
        // max_rhs = 0: a factor that never solves (the certificate's) keeps no 1 / D.
        let numeric = NumericCholesky::new_with(&symbolic, keep_a, max_rhs > 0, arena)?;
        let work = arena.f64s(Factor::work_len(dim, max_rhs, n, keep_a))?;
        Ok(Factor {
            symbolic,
            numeric,
            work,
            max_rhs,
        })
    }

    /// Build the pattern of `kind`, analyse it, and allocate the numeric factor and solve scratch
    /// for `max_rhs` right-hand sides, all in `arena` (analysis and factor live together).
    pub fn new(
        kind: Kind,
        d: usize,
        n: usize,
        edges: &[Edge],
        max_rhs: usize,
        arena: &mut Arena<'a>,
    ) -> Result<Self, MatrixError> {
        let analysis = Analysis::new(kind, d, n, edges, false, arena)?;
        Ok(analysis.factor(max_rhs, n, arena)?)
    }

    /// Memory of a factor of `sym` with `max_rhs` right-hand sides (and a copy of A when
    /// `keep_a`): numeric factor and scratch.
    pub fn req(sym: &SymbolicCholesky<'_>, max_rhs: usize, n: usize, keep_a: bool) -> Req {
        let dim = sym.n();
        NumericCholesky::req_of(dim, sym.nnz_a(), sym.nnz_l(), keep_a, max_rhs > 0)
            .and(Req::f64s(Self::work_len(dim, max_rhs, n, keep_a)))
    }

    /// Scratch words of a factor of order `dim` for `max_rhs` right-hand sides: the solves',
    /// two vectors for the rounding bounds, a factorization's, and with the copy of A
    /// (`keep_a`) the a posteriori residual's beside its row sums.
    pub fn work_len(dim: usize, max_rhs: usize, n: usize, keep_a: bool) -> usize {
        let residual = if keep_a {
            dim + NumericCholesky::residual_scratch_len(dim)
        } else {
            0
        };
        crate::sparse::solve_req(dim, max_rhs)
            .f64s
            .max(2 * dim)
            .max(dim + n)
            .max(NumericCholesky::scratch_len(dim))
            .max(residual)
    }

    /// Where to fill the matrix: its positions in the factor's own storage and that storage
    /// (zeroed), see [`NumericCholesky::fill_target`].
    pub fn fill_target(&mut self) -> (LPositions<'_>, &mut [f64]) {
        self.numeric.fill_target(&self.symbolic)
    }

    /// Sizes for reports.
    pub fn sizes(&self) -> FactorSizes {
        FactorSizes {
            dim: self.symbolic.n(),
            nnz_a: self.symbolic.nnz_a(),
            nnz_l: self.symbolic.nnz_l(),
        }
    }

    /// Bound on ||C - L D L^T||_2 for the last successful factorization: the smaller of the a priori
    /// componentwise bound and the computed residual (see [`crate::certificate::rounding_floor`]).
    ///
    /// Returned per block of rows: `[rows with original index < split, the others]`.
    /// The a posteriori residual (about five factorizations' work in double-double) is computed only
    /// when the a priori bound exceeds `enough`.
    pub fn backward_error_bound(&mut self, split: usize, enough: f64) -> [f64; 2] {
        let n = self.numeric.d().len();
        let perm = self.symbolic.perm();
        let block = |k: usize| usize::from(perm[k] as usize >= split);
        let per_block = |rows: &[f64]| {
            let mut worst = [0.0f64; 2];
            for (k, &r) in rows.iter().enumerate() {
                worst[block(k)] = worse(worst[block(k)], r);
            }
            worst
        };
        let b1_max = self.a_priori_rows();
        let a_priori = per_block(&self.work[..n]);
        let needed = worse(a_priori[0], a_priori[1]) > enough;
        if needed && self.a_posteriori_rows(b1_max).is_ok() {
            let a_posteriori = per_block(&self.work[..n]);
            return [
                a_priori[0].min(a_posteriori[0]),
                a_priori[1].min(a_posteriori[1]),
            ];
        }
        a_priori
    }

    /// A priori bound on each row's absolute sum of the residual C - L D L^T, into `work[..dim]`
    /// (factor order). Componentwise |dA_ij| <= gamma_{k_ij} (|L||D||L^T|)_ij with k_ij <= (entries
    /// of row i of L) + 1 (Higham Thm 10.3), so row i of dA sums to at most gamma_{c_i + 1}
    /// (|L||D||L^T| 1)_i: a per-row gamma. Returns max_i (|L||D||L^T| 1)_i (`work[dim..2 dim]` is
    /// scratch).
    fn a_priori_rows(&mut self) -> f64 {
        let lp = self.symbolic.l_col_ptr();
        let (li, lx, dv) = (
            self.symbolic.l_rows(),
            self.numeric.l_values(),
            self.numeric.d(),
        );
        let n = dv.len();
        let (rows, rest) = self.work.split_at_mut(n);
        let arr = &mut rest[..n];
        rows.fill(0.0);
        for j in 0..n {
            for &i in li.col(j) {
                rows[i as usize] += 1.0;
            }
        }
        let u = f64::EPSILON * 0.5;
        // s = |L^T| 1 (unit diagonal included), t = |D| s, then |L| t computed in place in
        // decreasing column order (column k only updates rows below k, so t_k is intact when read).
        arr.fill(1.0);
        for k in 0..n {
            let (lo, hi) = (lp[k] as usize, lp[k + 1] as usize);
            for p in lo..hi {
                arr[k] += libm::fabs(lx[p]);
            }
        }
        abs_d_then_l(lp, li, lx, dv, arr);
        let gamma = |c: f64| (c + 2.0) * u / (1.0 - (c + 2.0) * u);
        let mut b1_max = 0.0f64;
        for i in 0..n {
            rows[i] = gamma(rows[i]) * arr[i];
            b1_max = worse(b1_max, arr[i]);
        }
        // Entry (i, j) sums over the columns rows i and j of L share, so its length is also at
        // most c_j + 1: row i's sum is at most sum_j gamma_{c_j + 2} (|L||D||L^T|)_ij =
        // (|L||D||L^T| g)_i with g_j = gamma_{c_j + 2}, the same three passes on g. Sharper on
        // the rows of long separators (large c_i), whose entries mostly meet short rows.
        arr.fill(0.0);
        for j in 0..n {
            for &i in li.col(j) {
                arr[i as usize] += 1.0;
            }
        }
        for g in arr.iter_mut() {
            *g = gamma(*g);
        }
        // s = |L^T| g in increasing column order: column k reads g at rows below k, not yet
        // overwritten.
        for k in 0..n {
            let (lo, hi) = (lp[k] as usize, lp[k + 1] as usize);
            let mut sk = arr[k];
            for (&i, &l) in li.col(k).iter().zip(&lx[lo..hi]) {
                sk += libm::fabs(l) * arr[i as usize];
            }
            arr[k] = sk;
        }
        abs_d_then_l(lp, li, lx, dv, arr);
        for i in 0..n {
            // NaN (a bound that could not be computed) stays: min would drop it.
            rows[i] = if arr[i].is_nan() {
                f64::NAN
            } else {
                rows[i].min(arr[i])
            };
        }
        b1_max
    }

    /// The actual residual C - L D L^T's absolute row sums, computed in double-double arithmetic
    /// (exact up to 8 u^2 |L||D||L^T|, covered with `b1_max` from [`Self::a_priori_rows`]), into
    /// `work[..dim]` (factor order). Usually far below the a priori bound; needs the copy of A.
    fn a_posteriori_rows(&mut self, b1_max: f64) -> Result<(), SparseError> {
        let n = self.numeric.d().len();
        let (rows, rest) = self.work.split_at_mut(n);
        let u = f64::EPSILON * 0.5;
        let res = self.numeric.residual_row_sums(&self.symbolic, rows, rest);
        for r in rows.iter_mut() {
            *r += 8.0 * u * u * b1_max;
        }
        res
    }

    /// Rounding floors of the last successful factorization of the certificate matrix (which it
    /// ends: the assembly is replayed in the factor's storage), row by row. For row i,
    /// rho_i = (bound on the absolute row sum i of the residual C - L D L^T) + (absolute row sum
    /// i of the exact assembly error C - M, with M the matrix of the data in exact arithmetic).
    ///
    /// Why rows and not one norm: with E = M - L D L^T symmetric, |x^T E x| <= sum_ij |E_ij|
    /// |x_i| |x_j| <= sum_ij |E_ij| (x_i^2 + x_j^2) / 2 = sum_i (sum_j |E_ij|) x_i^2, so
    /// M + diag(rho) >= L D L^T >= 0 (D > 0): a diagonal bound, of which the largest row sum (the
    /// old floor, ||E||_inf >= ||E||_2) is the worst entry. The dual bound weighs the rotation
    /// rows by diag(R^T R) = 1, so their floors enter summed, not as d n times the largest
    /// (on long trajectories a few rows near the separators carry most of the residual).
    ///
    /// The residual is a posteriori (needs the copy of A) only when the a priori rows sum to more
    /// than `enough` times d n; the assembly error is always a posteriori (exact up to the sums of
    /// its absolute values, relatively below 1e-8 for rows of fewer than 1e7 terms). `eps` is the
    /// translation diagonal's shift the matrix was filled with ([`fill_certificate_eps`](super::certificate_matrix::fill_certificate_eps)).
    pub fn row_floors(
        &mut self,
        data: &CertificateData<'_>,
        eta: f64,
        eps: f64,
        enough: f64,
    ) -> RowFloors {
        let (d, n) = (data.d, data.n);
        let dim = self.symbolic.n();
        let dn = (d * n) as f64;
        let b1_max = self.a_priori_rows();
        let a_priori = sum_finite(&self.work[..dim]);
        let mut a_posteriori = a_priori > enough * dn;
        if a_posteriori && self.a_posteriori_rows(b1_max).is_err() {
            self.a_priori_rows();
            a_posteriori = false;
        }
        let sym = self.symbolic;
        let (fact, asm) = self.work.split_at_mut(dim);
        let asm = &mut asm[..dim];
        asm.fill(0.0);
        {
            let (pos, values) = self.numeric.fill_target(&sym);
            fill_certificate_with_errors(&pos, data, eta, eps, values, asm);
        }
        let perm = sym.perm();
        let mut out = RowFloors {
            a_posteriori,
            ..RowFloors::default()
        };
        for (k, &f) in fact.iter().enumerate() {
            let orig = perm[k] as usize;
            // Both row sums were accumulated in f64 (relatively below 1e-8 for rows of fewer
            // than 1e7 terms).
            let f = f * (1.0 + 1e-8);
            let a = asm[orig] * (1.0 + 1e-8);
            let rho = f + a;
            out.factorization = add_bound(out.factorization, f);
            out.assembly = add_bound(out.assembly, a);
            if orig < n {
                out.trans_max = worse(out.trans_max, rho);
                out.trans_sum = add_bound(out.trans_sum, rho);
            } else {
                out.rot_max = worse(out.rot_max, rho);
                out.rot_sum = add_bound(out.rot_sum, rho);
            }
        }
        // The sums of floors are themselves rounded: relatively by less than dim u.
        let margin = 1.0 + 2.0 * dim as f64 * f64::EPSILON;
        out.trans_sum *= margin;
        out.rot_sum *= margin;
        out
    }

    /// A priori bound on ||A_fp - A||_2 for the certificate matrix A assembled in floating point
    /// (A_fp); the floor uses the a posteriori errors of [`Self::row_floors`], which never exceed
    /// it (tested), and this stays as their reference:
    /// entry-wise |error| <= gamma_t sum |terms|, and the 2-norm of the symmetric error is at most
    /// its largest absolute row sum. t counts the roundings an entry's terms go through: within
    /// one vertex's rows and columns (translation k, rotation k) at most 2 deg_k + 4 (incident
    /// edges' terms of up to three factors, Sigma, Lambda, eta, the pin); between two vertices
    /// only the edges joining them contribute, one product of two factors each, so at most
    /// min(deg_i, deg_j) + 1. The terms are summed in the factor's storage, so this ends the
    /// factorization (the next one refills it). Per block of rows: `[translation rows, rotation
    /// rows]`.
    pub fn assembly_error_bound(&mut self, data: &CertificateData<'_>, eta: f64) -> [f64; 2] {
        let CertificateData { d, n, edges, .. } = *data;
        let dim = self.symbolic.n();
        let (deg, rs) = self.work.split_at_mut(n);
        deg.fill(0.0);
        for e in edges {
            deg[e.i as usize] += 1.0;
            deg[e.j as usize] += 1.0;
        }
        let sym = self.symbolic;
        {
            let (pos, values) = self.numeric.fill_target(&sym);
            fill_certificate_abs_terms(&pos, data, eta, values);
        }
        // Absolute row sums of the symmetric matrix over L's pattern (which holds A's; its other
        // slots are 0) and the diagonal, in factor order (original row = perm[row]).
        let rs = &mut rs[..dim];
        rs.fill(0.0);
        let (lp, perm) = (sym.l_col_ptr(), sym.perm());
        let (li, lx, diag) = (
            self.symbolic.l_rows(),
            self.numeric.l_values(),
            self.numeric.d(),
        );
        // Row r belongs to vertex k (translation row k, or rotation rows n + d k ..).
        let vertex = |r: usize| (if r < n { r } else { (r - n) / d }).min(n - 1);
        let u = f64::EPSILON * 0.5;
        let gamma = |t: f64| t * u / (1.0 - t * u);
        for col in 0..dim {
            let (c, kc) = (perm[col] as usize, vertex(perm[col] as usize));
            rs[c] += gamma(2.0 * deg[kc] + 4.0) * diag[col];
            let (lo, rows) = (lp[col] as usize, li.col(col));
            for k in lo..lp[col + 1] as usize {
                let r = perm[rows[k - lo] as usize] as usize;
                let kr = vertex(r);
                let t = if kr == kc {
                    2.0 * deg[kc] + 4.0
                } else {
                    deg[kr].min(deg[kc]) + 1.0
                };
                let e = gamma(t) * lx[k];
                rs[r] += e;
                rs[c] += e;
            }
        }
        // The sums of |terms| and the row sums are themselves rounded (relatively by less than
        // gamma of their lengths, far below 1e-10 for any row this code can hold).
        let mut worst = [0.0f64; 2];
        for (r, &bound) in rs.iter().enumerate() {
            let b = usize::from(r >= n);
            worst[b] = worse(worst[b], bound * (1.0 + 1e-10));
        }
        worst
    }

    /// Numeric factorization of the values filled through [`Factor::fill_target`].
    pub fn factor(&mut self) -> Result<(), SparseError> {
        self.numeric.factor_filled(&self.symbolic, self.work)
    }

    /// Solve A X = B in place; `x` is dim x nrhs row-major.
    pub fn solve(&mut self, x: &mut [f64], nrhs: usize) -> Result<(), SparseError> {
        if nrhs > self.max_rhs {
            return Err(SparseError::DimensionMismatch {
                expected: self.max_rhs,
                found: nrhs,
            });
        }
        self.numeric
            .solve_in_place(&self.symbolic, x, nrhs, self.work)
    }
}

/// `arr <- |L| |D| arr` in place (unit diagonal included): |D| first, then |L| in decreasing
/// column order (column k only updates rows below k, so arr_k is final when read).
fn abs_d_then_l(lp: &[u32], li: LRows<'_>, lx: &[f64], dv: &[f64], arr: &mut [f64]) {
    let n = dv.len();
    for k in 0..n {
        arr[k] *= libm::fabs(dv[k]);
    }
    for k in (0..n).rev() {
        let (lo, hi) = (lp[k] as usize, lp[k + 1] as usize);
        let tk = arr[k];
        for (&i, &l) in li.col(k).iter().zip(&lx[lo..hi]) {
            arr[i as usize] += libm::fabs(l) * tk;
        }
    }
}
