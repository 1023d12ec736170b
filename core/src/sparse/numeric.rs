//! Numeric LDL^T, up-looking (row by row, like QDLDL): row k of L solves a triangular system whose
//! pattern is the row subtree of k in the elimination tree. All memory is carved in
//! [`NumericCholesky::new`]; [`NumericCholesky::factor`] allocates nothing and can run any number
//! of times with new values of the same pattern.

use super::csc::check_len;
use super::symbolic::SymbolicCholesky;
use super::{SparseError, NONE};
use crate::workspace::{Arena, Req};

/// A numeric factor P A P^T = L D L^T (L unit lower triangular, stored strictly below the diagonal).
#[derive(Debug)]
pub struct NumericCholesky<'a> {
    /// Matrix order.
    pub(super) n: usize,
    /// Row indices of L's strictly lower part, columns as in the symbolic `l_col_ptr`.
    pub(super) l_row_idx: &'a mut [u32],
    /// Values of L's strictly lower part.
    pub(super) l_values: &'a mut [f64],
    /// Pivots D, in factor (permuted) order.
    pub(super) d: &'a mut [f64],
    /// 1 / D, for the solves.
    pub(super) d_inv: &'a mut [f64],
    /// A's values scattered into C = P A P^T.
    c_values: &'a mut [f64],
    /// Dense accumulator for one row of L.
    y: &'a mut [f64],
    /// `mark[i] == k` once node i joined the pattern of row k.
    mark: &'a mut [u32],
    /// Pattern of the current row, in topological order at `stack[top..]`.
    stack: &'a mut [u32],
    /// One tree path, before it is pushed on the stack.
    path: &'a mut [u32],
    /// Next free slot of each column of L during a factorization.
    l_next: &'a mut [u32],
    /// Whether the last [`Self::factor`] succeeded (solves need it).
    pub(super) factored: bool,
}

impl<'a> NumericCholesky<'a> {
    /// Exact memory [`Self::new`] carves for this analysis.
    pub fn req(sym: &SymbolicCholesky<'_>) -> Req {
        let n = sym.n();
        let nnz_l = sym.nnz_l();
        let nnz_a = sym.nnz_a();
        Req::f64s(
            nnz_l
                .saturating_add(nnz_a)
                .saturating_add(n.saturating_mul(3)),
        )
        .and(Req::idx(nnz_l.saturating_add(n.saturating_mul(4))))
    }

    /// Carves the factor's storage and workspaces from `arena` (nothing is allocated later).
    pub fn new(sym: &SymbolicCholesky<'_>, arena: &mut Arena<'a>) -> Result<Self, SparseError> {
        arena.check(Self::req(sym))?;
        let n = sym.n();
        Ok(NumericCholesky {
            n,
            l_row_idx: arena.idx(sym.nnz_l())?,
            l_values: arena.f64s(sym.nnz_l())?,
            d: arena.f64s(n)?,
            d_inv: arena.f64s(n)?,
            c_values: arena.f64s(sym.nnz_a())?,
            y: arena.f64s(n)?,
            mark: arena.idx(n)?,
            stack: arena.idx(n)?,
            path: arena.idx(n)?,
            l_next: arena.idx(n)?,
            factored: false,
        })
    }

    /// Errors unless this factor was made for `sym`'s shape.
    pub(super) fn check_symbolic(&self, sym: &SymbolicCholesky<'_>) -> Result<(), SparseError> {
        if sym.n() != self.n
            || sym.nnz_l() != self.l_row_idx.len()
            || sym.nnz_a() != self.c_values.len()
        {
            return Err(SparseError::SymbolicMismatch);
        }
        Ok(())
    }

    /// Factors P A P^T = L D L^T with `a_values` in the entry order of the analysed A.
    pub fn factor(
        &mut self,
        sym: &SymbolicCholesky<'_>,
        a_values: &[f64],
    ) -> Result<(), SparseError> {
        self.check_symbolic(sym)?;
        if a_values.len() != sym.nnz_a() {
            return Err(SparseError::ValuesLength {
                expected: sym.nnz_a(),
                found: a_values.len(),
            });
        }
        self.factored = false;
        self.scatter(sym, a_values);
        self.mark.fill(NONE);
        self.y.fill(0.0);
        let l_col_ptr = sym.l_col_ptr();
        self.l_next.copy_from_slice(&l_col_ptr[..self.n]);
        for k in 0..self.n {
            let top = self.row_pattern(sym, k)?;
            let dk = self.eliminate_row(l_col_ptr, k, top)?;
            self.d[k] = dk;
            if !(dk > 0.0 && dk.is_finite()) {
                return Err(SparseError::NotPositiveDefinite {
                    column: sym.perm()[k] as usize,
                });
            }
            self.d_inv[k] = 1.0 / dk;
        }
        self.factored = true;
        Ok(())
    }

    /// Copies A's values to their places in C.
    fn scatter(&mut self, sym: &SymbolicCholesky<'_>, a_values: &[f64]) {
        for (&q, &v) in sym.a_to_c().iter().zip(a_values) {
            self.c_values[q as usize] = v;
        }
    }

    /// Loads column k of C (above the diagonal) into `y` and finds row k's pattern; returns `top`.
    fn row_pattern(&mut self, sym: &SymbolicCholesky<'_>, k: usize) -> Result<usize, SparseError> {
        let c = sym.permuted_pattern();
        let parent = sym.parent();
        let n = self.n;
        let mut top = n;
        self.mark[k] = k as u32;
        self.y[k] = 0.0;
        for p in c.col_range(k) {
            let i = c.row_idx[p] as usize;
            self.y[i] += self.c_values[p];
            // Climb the tree from i until the pattern is reached, then push the path.
            let mut len = 0;
            let mut x = i;
            while self.mark[x] != k as u32 {
                self.mark[x] = k as u32;
                self.path[len] = x as u32;
                len += 1;
                x = parent[x] as usize;
                if x >= n {
                    return Err(SparseError::Internal);
                }
            }
            while len > 0 {
                len -= 1;
                top -= 1;
                self.stack[top] = self.path[len];
            }
        }
        Ok(top)
    }

    /// Solves for row k of L over the pattern `stack[top..]`, appends it, returns the pivot D_k.
    fn eliminate_row(
        &mut self,
        l_col_ptr: &[u32],
        k: usize,
        top: usize,
    ) -> Result<f64, SparseError> {
        let y = &mut *self.y;
        let l_row_idx = &mut *self.l_row_idx;
        let l_values = &mut *self.l_values;
        let mut dk = y[k];
        y[k] = 0.0;
        for &j in &self.stack[top..self.n] {
            let j = j as usize;
            let yj = y[j];
            y[j] = 0.0;
            let start = l_col_ptr[j] as usize;
            let end = self.l_next[j] as usize;
            if end >= l_col_ptr[j + 1] as usize {
                return Err(SparseError::Internal);
            }
            for (&r, &l) in l_row_idx[start..end].iter().zip(&l_values[start..end]) {
                y[r as usize] -= l * yj;
            }
            let lkj = yj * self.d_inv[j];
            dk -= yj * lkj;
            l_row_idx[end] = k as u32;
            l_values[end] = lkj;
            self.l_next[j] += 1;
        }
        Ok(dk)
    }

    /// Pivots D in factor order (entry k belongs to original index `perm[k]`).
    pub fn d(&self) -> &[f64] {
        self.d
    }

    /// Smallest pivot (a cheap positive-definiteness margin); +inf for n = 0.
    pub fn min_pivot(&self) -> f64 {
        self.d.iter().fold(f64::INFINITY, |m, &v| m.min(v))
    }

    /// Row indices of L's strictly lower part (columns given by the symbolic `l_col_ptr`).
    pub fn l_row_idx(&self) -> &[u32] {
        self.l_row_idx
    }

    /// Values of L's strictly lower part.
    pub fn l_values(&self) -> &[f64] {
        self.l_values
    }

    /// Whether the last factorization succeeded.
    pub fn is_factored(&self) -> bool {
        self.factored
    }

    /// Matrix order.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Errors unless a row-major block of `nrhs` columns has exactly n rows.
    pub(super) fn check_block(&self, len: usize, nrhs: usize) -> Result<(), SparseError> {
        check_len(len, self.n.saturating_mul(nrhs))
    }
}
