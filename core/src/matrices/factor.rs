//! The factor wrapper: one symbolic analysis and its numeric LDL^T for a fixed pattern, with solve
//! scratch and the backward-error bounds the certificate's rounding floor is built from.

use super::certificate_matrix::fill_certificate_abs_terms;
use super::pattern::{build_pattern, Kind, Pattern};
use super::MatrixError;
use crate::graph::Edge;
use crate::sparse::{NumericCholesky, SparseError, SymbolicCholesky};
use crate::workspace::Arena;

/// A symbolic analysis with its numeric factor: one sparse LDL^T of a fixed pattern.
pub struct Factor<'a> {
    /// The pattern (upper triangle) this factor was analysed for.
    pub pattern: Pattern<'a>,
    /// Values in pattern order (refilled before each numeric factorization).
    pub values: &'a mut [f64],
    /// Symbolic analysis (ordering, elimination tree, column counts).
    pub symbolic: SymbolicCholesky<'a>,
    /// Numeric factor, refactored in place.
    pub numeric: NumericCholesky<'a>,
    /// Solve scratch for up to `max_rhs` right-hand sides.
    work: &'a mut [f64],
    /// Index scratch of the residual bound (2 dim).
    iwork: &'a mut [u32],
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
    /// Build the pattern of `kind`, analyse it once, and allocate the numeric factor and solve
    /// scratch for `max_rhs` right-hand sides. Analysis scratch is returned to the arena.
    pub fn new(
        kind: Kind,
        d: usize,
        n: usize,
        edges: &[Edge],
        max_rhs: usize,
        arena: &mut Arena<'a>,
    ) -> Result<Self, MatrixError> {
        let pattern = build_pattern(kind, d, n, edges, arena)?;
        let values = arena.f64s(pattern.nnz())?;
        let symbolic = SymbolicCholesky::analyze(pattern.with_values(&*values), arena)?;
        let numeric = NumericCholesky::new(&symbolic, arena)?;
        // At least two vectors (and two index vectors): the rounding bound needs them.
        let work = arena.f64s(Self::work_len(pattern.dim, max_rhs, n))?;
        let iwork = arena.idx(2 * pattern.dim)?;
        Ok(Factor {
            pattern,
            values,
            symbolic,
            numeric,
            work,
            iwork,
            max_rhs,
        })
    }

    /// f64 solve scratch of a factor of order `dim` for `max_rhs` right-hand sides.
    pub fn work_len(dim: usize, max_rhs: usize, n: usize) -> usize {
        crate::sparse::solve_req(dim, max_rhs)
            .f64s
            .max(2 * dim)
            .max(dim + n)
    }

    /// Sizes for reports.
    pub fn sizes(&self) -> FactorSizes {
        FactorSizes {
            dim: self.pattern.dim,
            nnz_a: self.pattern.nnz(),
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
        let lp = self.symbolic.l_col_ptr();
        let li = self.numeric.l_row_idx();
        let lx = self.numeric.l_values();
        let dv = self.numeric.d();
        let n = dv.len();
        // Componentwise |dA_ij| <= gamma_{k_ij} (|L||D||L^T|)_ij with k_ij <= (entries of row i of L) + 1,
        // so row i of dA sums to at most gamma_{c_i + 1} (|L||D||L^T| 1)_i: a per-row gamma.
        let (rows, rest) = self.work.split_at_mut(n);
        let arr = &mut rest[..n];
        rows.fill(0.0);
        for &i in li.iter().take(lx.len()) {
            rows[i as usize] += 1.0;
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
        for k in 0..n {
            arr[k] *= libm::fabs(dv[k]);
        }
        for k in (0..n).rev() {
            let (lo, hi) = (lp[k] as usize, lp[k + 1] as usize);
            let tk = arr[k];
            for p in lo..hi {
                arr[li[p] as usize] += libm::fabs(lx[p]) * tk;
            }
        }
        // Per block of rows: original index < split ("translation" rows) or not (rotation rows).
        let perm = self.symbolic.perm();
        let block = |k: usize| usize::from(perm[k] as usize >= split);
        let mut a_priori = [0.0f64; 2];
        let mut b1_max = [0.0f64; 2];
        for i in 0..n {
            let c = rows[i] + 2.0;
            let gamma = c * u / (1.0 - c * u);
            let b = block(i);
            a_priori[b] = a_priori[b].max(gamma * arr[i]);
            b1_max[b] = b1_max[b].max(arr[i]);
        }
        // A posteriori: the actual residual C - L D L^T, computed in double-double arithmetic
        // (exact up to 8 u^2 |L||D||L^T|). Usually far below the a priori bound.
        let (xl, rest) = self.work.split_at_mut(n);
        let (seen, list) = self.iwork.split_at_mut(n);
        let mut a_posteriori = [f64::INFINITY; 2];
        let needed = a_priori[0].max(a_priori[1]) > enough;
        if needed
            && self
                .numeric
                .residual_row_sums(&self.symbolic, xl, &mut rest[..n], seen, list)
                .is_ok()
        {
            a_posteriori = [0.0; 2];
            for (k, &r) in rest[..n].iter().enumerate() {
                let b = block(k);
                a_posteriori[b] = a_posteriori[b].max(r);
            }
            for b in 0..2 {
                a_posteriori[b] += 8.0 * u * u * b1_max[b];
            }
        }
        [
            a_priori[0].min(a_posteriori[0]),
            a_priori[1].min(a_posteriori[1]),
        ]
    }

    /// Bound on ||A_fp - A||_2 for the certificate matrix A assembled in floating point (A_fp):
    /// entry-wise |error| <= gamma_t sum |terms| (t terms, t <= 2 max degree + 4), and the 2-norm of
    /// the symmetric error is at most its largest absolute row sum. Overwrites `values` (they are
    /// refilled before every factorization). Per block of rows: `[translation rows, rotation rows]`.
    #[allow(clippy::too_many_arguments)]
    pub fn assembly_error_bound(
        &mut self,
        d: usize,
        n: usize,
        edges: &[Edge],
        lambda: &[f64],
        eta: f64,
    ) -> [f64; 2] {
        let dim = self.pattern.dim;
        let (deg, rs) = self.work.split_at_mut(n);
        deg.fill(0.0);
        for e in edges {
            deg[e.i as usize] += 1.0;
            deg[e.j as usize] += 1.0;
        }
        fill_certificate_abs_terms(&self.pattern, d, n, edges, lambda, eta, self.values);
        let rs = &mut rs[..dim];
        rs.fill(0.0);
        for c in 0..dim {
            for k in self.pattern.col_ptr[c] as usize..self.pattern.col_ptr[c + 1] as usize {
                let r = self.pattern.row_idx[k] as usize;
                rs[r] += self.values[k];
                if r != c {
                    rs[c] += self.values[k];
                }
            }
        }
        // Row r belongs to vertex k (translation row k, or rotation rows n + d k ..); every entry of
        // it sums at most 2 deg_k + 4 terms (diagonal: incident edges, Sigma, Lambda, eta, pin).
        let u = f64::EPSILON * 0.5;
        let mut worst = [0.0f64; 2];
        for (r, &sum) in rs.iter().enumerate() {
            let k = if r < n { r } else { (r - n) / d };
            let t = 2.0 * deg[k.min(n - 1)] + 4.0;
            let b = usize::from(r >= n);
            worst[b] = worst[b].max(t * u / (1.0 - t * u) * sum);
        }
        worst
    }

    /// Numeric factorization of the current `values`.
    pub fn factor(&mut self) -> Result<(), SparseError> {
        self.numeric.factor(&self.symbolic, self.values)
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
