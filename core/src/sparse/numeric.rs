//! Numeric LDL^T storage and the up-looking kernel (row by row, like QDLDL: row k of L solves a
//! triangular system whose pattern is the row subtree of k in the elimination tree); the
//! factorization itself is supernodal ([`super::supernodal`]) in the same storage. All memory is carved in
//! [`NumericCholesky::new`]; [`NumericCholesky::factor`] allocates nothing and can run any number
//! of times with new values of the same pattern.
//!
//! A is not stored beside L: L's pattern (computed when the factor is made) contains A's, so A's
//! values are filled into L's own storage ([`NumericCholesky::fill_target`], strictly lower
//! entries at their L positions, the diagonal where D goes), and row k of the factorization reads
//! column k of C = P A P^T from the slots that row k of L then overwrites. A copy of A in C's entry
//! order is kept only when asked for ([`NumericCholesky::new_keeping_a`]): the a posteriori
//! residual C - L D L^T needs it.

use super::csc::check_len;
use super::symbolic::{LRows, SymbolicCholesky};
pub(crate) use super::work::Work;
use super::work::{split_f64s, words_as_indices};
use super::{SparseError, NONE};
use crate::workspace::{Arena, Req};

/// A numeric factor P A P^T = L D L^T (L unit lower triangular, stored strictly below the diagonal).
#[derive(Debug)]
pub struct NumericCholesky<'a> {
    /// Matrix order.
    pub(super) n: usize,
    /// Values of L's strictly lower part (nnz_l), then the pivots D in factor (permuted) order (n).
    /// Before a factorization: A's entries at the same places ([`Self::fill_target`]).
    pub(super) store: &'a mut [f64],
    /// 1 / D, for the solves; empty for a factor made without solves.
    pub(super) d_inv: &'a mut [f64],
    /// A copy of C = P A P^T's values as last factored (entry order of the symbolic's
    /// `permuted_pattern`), or empty when not kept.
    pub(super) a_copy: &'a mut [f64],
    /// Whether the last [`Self::factor`] succeeded (solves need it).
    pub(super) factored: bool,
    /// Whether `store` holds only zeros, as the arena carved it (nothing written since): the
    /// first fill then need not zero it again.
    pub(super) zeroed: bool,
}

impl<'a> NumericCholesky<'a> {
    /// Exact memory [`Self::new`] carves for this analysis.
    pub fn req(sym: &SymbolicCholesky<'_>) -> Req {
        Self::req_of(sym.n(), sym.nnz_a(), sym.nnz_l(), false, true)
    }

    /// [`Self::req`] from the sizes alone: order n, entries of A's upper triangle and of L,
    /// whether a copy of A is kept ([`Self::new_keeping_a`]) and whether the factor solves
    /// ([`Self::new_with`]).
    pub const fn req_of(n: usize, nnz_a: usize, nnz_l: usize, keep_a: bool, solves: bool) -> Req {
        let copy = if keep_a { nnz_a } else { 0 };
        let inv = if solves { n } else { 0 };
        Req::f64s(
            nnz_l
                .saturating_add(copy)
                .saturating_add(n)
                .saturating_add(inv),
        )
    }

    /// f64 words of scratch that a factorization of order n, or L's pattern, needs
    /// (`Work`: one f64 vector and four index vectors). The caller lends it for each call, so
    /// it can be the same memory as its solve scratch.
    pub const fn scratch_len(n: usize) -> usize {
        n.saturating_mul(3)
    }

    /// f64 words of scratch that [`Self::residual_row_sums`] needs: a factorization's, one more
    /// f64 vector and two more index vectors.
    pub const fn residual_scratch_len(n: usize) -> usize {
        n.saturating_mul(5)
    }

    /// Carves the factor's storage from `arena` (nothing is allocated later; L's pattern is the
    /// analysis').
    pub fn new(sym: &SymbolicCholesky<'_>, arena: &mut Arena<'a>) -> Result<Self, SparseError> {
        Self::new_with(sym, false, true, arena)
    }

    /// [`Self::new`], also keeping a copy of A as factored, for [`Self::residual_row_sums`]
    /// (which reads it in C's entry order: the analysis must keep C's pattern).
    pub fn new_keeping_a(
        sym: &SymbolicCholesky<'_>,
        arena: &mut Arena<'a>,
    ) -> Result<Self, SparseError> {
        Self::new_with(sym, true, true, arena)
    }

    /// [`Self::new`] keeping a copy of A when `keep_a` (see [`Self::new_keeping_a`]), and 1 / D
    /// for solves only when `solves`: a factor that only has to exist (the certificate's, whose
    /// success is the proof) saves n words, and its solves are a [`SparseError::FactorOnly`]
    /// error. The factorization is the same either way.
    pub fn new_with(
        sym: &SymbolicCholesky<'_>,
        keep_a: bool,
        solves: bool,
        arena: &mut Arena<'a>,
    ) -> Result<Self, SparseError> {
        if keep_a && !sym.has_pattern() {
            return Err(SparseError::SymbolicMismatch);
        }
        let (n, nnz_a, nnz_l) = (sym.n(), sym.nnz_a(), sym.nnz_l());
        arena.check(Self::req_of(n, nnz_a, nnz_l, keep_a, solves))?;
        let num = NumericCholesky {
            n,
            store: arena.f64s(nnz_l + n)?,
            d_inv: arena.f64s(if solves { n } else { 0 })?,
            a_copy: arena.f64s(if keep_a { nnz_a } else { 0 })?,
            factored: false,
            zeroed: true,
        };
        Ok(num)
    }

    /// Zeros the storage before a fill, unless it is still as carved (the arena hands out zeros),
    /// and marks it written: whatever is filled next is all it holds.
    fn zero_store(&mut self) {
        if !self.zeroed {
            self.store.fill(0.0);
        }
        self.zeroed = false;
    }

    /// Errors unless this factor was made for `sym`'s shape.
    pub(super) fn check_symbolic(&self, sym: &SymbolicCholesky<'_>) -> Result<(), SparseError> {
        if sym.n() != self.n
            || sym.nnz_l() != self.nnz_l()
            || !(self.a_copy.is_empty() || sym.nnz_a() == self.a_copy.len())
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
        scratch: &mut [f64],
    ) -> Result<(), SparseError> {
        self.checked_scatter(sym, a_values)?;
        self.factor_filled(sym, scratch)
    }

    /// [`Self::factor`] by the up-looking kernel ([`Self::factor_up_looking`]).
    pub fn factor_by_rows(
        &mut self,
        sym: &SymbolicCholesky<'_>,
        a_values: &[f64],
        scratch: &mut [f64],
    ) -> Result<(), SparseError> {
        self.checked_scatter(sym, a_values)?;
        self.factor_up_looking(sym, scratch)
    }

    /// Checks `a_values` against the analysis and copies them into the storage.
    fn checked_scatter(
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
        if !sym.has_map() {
            return Err(SparseError::SymbolicMismatch);
        }
        self.scatter(sym, a_values)
    }

    /// Where to fill A before [`Self::factor_filled`]: its positions in this factor's storage
    /// (see [`LPositions`]) and the storage itself, zeroed. Marks the factor stale.
    pub fn fill_target<'s>(
        &'s mut self,
        sym: &SymbolicCholesky<'s>,
    ) -> (LPositions<'s>, &'s mut [f64]) {
        self.factored = false;
        self.zero_store();
        (
            LPositions {
                iperm: sym.iperm(),
                rows: sym.l_rows(),
            },
            self.store,
        )
    }

    /// Factors the values filled through [`Self::fill_target`] in place, row by row: the
    /// reference the supernodal [`Self::factor_filled`] is tested against (the same pivots in
    /// exact arithmetic, other rounding).
    pub fn factor_up_looking(
        &mut self,
        sym: &SymbolicCholesky<'_>,
        scratch: &mut [f64],
    ) -> Result<(), SparseError> {
        self.check_symbolic(sym)?;
        self.factored = false;
        self.zeroed = false;
        let mut w = Work::split(scratch, self.n)?.0;
        w.mark.fill(NONE);
        w.y.fill(0.0);
        let l_col_ptr = sym.l_col_ptr();
        let nnz_l = self.nnz_l();
        w.l_next.copy_from_slice(&l_col_ptr[..self.n]);
        for k in 0..self.n {
            let top = self.row_pattern(sym, &mut w, k, Source::Store)?;
            let dk = self.eliminate_row(sym, &mut w, l_col_ptr, k, top)?;
            self.store[nnz_l + k] = dk;
            if !(dk > 0.0 && dk.is_finite()) {
                return Err(SparseError::NotPositiveDefinite {
                    column: sym.perm()[k] as usize,
                });
            }
            if let Some(inv) = self.d_inv.get_mut(k) {
                *inv = 1.0 / dk;
            }
        }
        self.factored = true;
        Ok(())
    }

    /// Copies the filled values of C = P A P^T to `a_copy`, in C's entry order.
    pub(super) fn copy_filled_a(&mut self, sym: &SymbolicCholesky<'_>) -> Result<(), SparseError> {
        let c = sym
            .permuted_pattern()
            .ok_or(SparseError::SymbolicMismatch)?;
        for k in 0..self.n {
            for p in c.col_range(k) {
                let i = *c.row_idx.get(p).ok_or(SparseError::Internal)? as usize;
                // C is upper (i <= k): the entry is L(k, i), or D_k.
                let slot = lower_position(sym.l_rows(), k, i).ok_or(SparseError::Internal)?;
                *self.a_copy.get_mut(p).ok_or(SparseError::Internal)? = self.store[slot];
            }
        }
        Ok(())
    }

    /// Copies A's values (entry order of the analysed A) to their places in the storage.
    fn scatter(&mut self, sym: &SymbolicCholesky<'_>, a_values: &[f64]) -> Result<(), SparseError> {
        self.zero_store();
        let c = sym
            .permuted_pattern()
            .ok_or(SparseError::SymbolicMismatch)?;
        for (&q, &v) in sym.a_to_c().iter().zip(a_values) {
            let q = q as usize;
            // The column of C's entry q, then its place in L (or D).
            let col = c
                .col_ptr
                .partition_point(|&x| x as usize <= q)
                .saturating_sub(1);
            let row = c.row_idx.get(q).ok_or(SparseError::Internal)?;
            // C is upper (row <= col): the entry is L(col, row), in column `row` of L.
            let pos =
                lower_position(sym.l_rows(), col, *row as usize).ok_or(SparseError::Internal)?;
            self.store[pos] = v;
        }
        Ok(())
    }

    /// Loads column k of C (above the diagonal) into `y` and finds row k's pattern; returns `top`.
    /// From the storage, C(i, k) is the slot of row k in column i of L (its cursor `l_next[i]`)
    /// and C(k, k) the slot of D_k; the copy of A is read in C's own entry order.
    fn row_pattern(
        &mut self,
        sym: &SymbolicCholesky<'_>,
        w: &mut Work<'_>,
        k: usize,
        from: Source,
    ) -> Result<usize, SparseError> {
        let c = sym
            .permuted_pattern()
            .ok_or(SparseError::SymbolicMismatch)?;
        let parent = sym.parent();
        let n = self.n;
        let nnz_l = self.nnz_l();
        let mut top = n;
        w.mark[k] = k as u32;
        w.y[k] = 0.0;
        for p in c.col_range(k) {
            let i = c.row_idx[p] as usize;
            let v = match from {
                Source::Copy => self.a_copy[p],
                Source::Store => {
                    let slot = if i == k {
                        nnz_l + k
                    } else {
                        w.l_next[i] as usize
                    };
                    let v = self.store[slot];
                    if let Some(copy) = self.a_copy.get_mut(p) {
                        *copy = v;
                    }
                    v
                }
            };
            w.y[i] += v;
            // Climb the tree from i until the pattern is reached, then push the path.
            let mut len = 0;
            let mut x = i;
            while w.mark[x] != k as u32 {
                w.mark[x] = k as u32;
                w.path[len] = x as u32;
                len += 1;
                x = parent[x] as usize;
                if x >= n {
                    return Err(SparseError::Internal);
                }
            }
            while len > 0 {
                len -= 1;
                top -= 1;
                w.stack[top] = w.path[len];
            }
        }
        Ok(top)
    }

    /// Solves for row k of L over the pattern `stack[top..]`, appends it, returns the pivot D_k.
    fn eliminate_row(
        &mut self,
        sym: &SymbolicCholesky<'_>,
        w: &mut Work<'_>,
        l_col_ptr: &[u32],
        k: usize,
        top: usize,
    ) -> Result<f64, SparseError> {
        let y = &mut *w.y;
        let rows = sym.l_rows();
        let (l_values, pivots) = self.store.split_at_mut(rows.nnz());
        let mut dk = y[k];
        y[k] = 0.0;
        for &j in &w.stack[top..self.n] {
            let j = j as usize;
            let yj = y[j];
            y[j] = 0.0;
            let start = l_col_ptr[j] as usize;
            let end = w.l_next[j] as usize;
            if end >= l_col_ptr[j + 1] as usize {
                return Err(SparseError::Internal);
            }
            let col = rows.col(j);
            for (&r, &l) in col[..end - start].iter().zip(&l_values[start..end]) {
                y[r as usize] -= l * yj;
            }
            // The same 1 / D_j as stored for solves, or recomputed by the same operation.
            let inv = self.d_inv.get(j).copied().unwrap_or(1.0 / pivots[j]);
            let lkj = yj * inv;
            dk -= yj * lkj;
            if col.get(end - start).map(|&r| r as usize) != Some(k) {
                return Err(SparseError::Internal);
            }
            l_values[end] = lkj;
            w.l_next[j] += 1;
        }
        Ok(dk)
    }

    /// Entries of L strictly below the diagonal (the storage holds them, then D).
    fn nnz_l(&self) -> usize {
        self.store.len() - self.n
    }

    /// Pivots D in factor order (entry k belongs to original index `perm[k]`).
    pub fn d(&self) -> &[f64] {
        &self.store[self.nnz_l()..]
    }

    /// Smallest pivot (a cheap positive-definiteness margin); +inf for n = 0.
    pub fn min_pivot(&self) -> f64 {
        self.d().iter().fold(f64::INFINITY, |m, &v| m.min(v))
    }

    /// Values of L's strictly lower part.
    pub fn l_values(&self) -> &[f64] {
        &self.store[..self.nnz_l()]
    }

    /// L's values and the pivots D, writable: a test hook to perturb a finished factor on
    /// purpose (the residual bound must see the perturbation). The factor stays "factored"; 1/D
    /// used by the solves is not updated.
    #[doc(hidden)]
    pub fn factor_values_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        self.zeroed = false;
        self.store.split_at_mut(self.nnz_l())
    }

    /// Whether the last factorization succeeded.
    pub fn is_factored(&self) -> bool {
        self.factored
    }

    /// Matrix order.
    pub fn n(&self) -> usize {
        self.n
    }

    /// A posteriori residual of the last successful factorization: for every row i of
    /// R = C - L D L^T (C = P A P^T as factored), `row_sums[i] = sum_j |R_ij|` on the filled pattern.
    ///
    /// L D L^T with D > 0 is positive semidefinite exactly, so lambda_min(C) >= `-max_i row_sums[i]`
    /// (Gershgorin for the symmetric R). Products and sums run in double-double arithmetic
    /// (error-free TwoProd/TwoSum), so the computed R is exact up to `8 u^2 (|L||D||L^T|)_ij`; the
    /// caller adds that term. `row_sums` has n entries; `scratch` at least
    /// [`Self::residual_scratch_len`] words.
    pub fn residual_row_sums(
        &mut self,
        sym: &SymbolicCholesky<'_>,
        row_sums: &mut [f64],
        scratch: &mut [f64],
    ) -> Result<(), SparseError> {
        self.check_symbolic(sym)?;
        let n = self.n;
        if !self.factored {
            return Err(SparseError::NotFactored);
        }
        if self.a_copy.len() != sym.nnz_a() {
            return Err(SparseError::NoCopyOfA);
        }
        let found = row_sums.len();
        let row_sums = row_sums
            .get_mut(..n)
            .ok_or(SparseError::DimensionMismatch { expected: n, found })?;
        let (mut w, rest) = Work::split(scratch, n)?;
        let (xl, rest) = split_f64s(rest, n)?;
        let idx = words_as_indices(rest, 2 * n)?;
        let (seen, list) = idx.split_at_mut(n);
        xl.fill(0.0);
        row_sums.fill(0.0);
        seen.fill(NONE);
        w.y.fill(0.0);
        w.mark.fill(NONE);
        let l_col_ptr = sym.l_col_ptr();
        let c = sym
            .permuted_pattern()
            .ok_or(SparseError::SymbolicMismatch)?;
        let nnz_l = self.nnz_l();
        // Replay the up-looking order: when row k is processed, its entry in column j sits at the
        // cursor l_next[j] (rows are appended to each column in increasing order).
        w.l_next.copy_from_slice(&l_col_ptr[..n]);
        for k in 0..n {
            // row_pattern loads y = C[:, k] (upper part, rows <= k, no duplicates) while finding
            // row k's pattern; negate it so that x = -C[:, k] + (L D L^T)[:, k] accumulates below.
            let top = self.row_pattern(sym, &mut w, k, Source::Copy)?;
            let mut touched_top = n;
            for p in c.col_range(k) {
                let i = c.row_idx[p] as usize;
                if seen[i] != k as u32 {
                    seen[i] = k as u32;
                    w.y[i] = -w.y[i];
                    touched_top -= 1;
                    list[touched_top] = i as u32;
                }
            }
            // x += sum over j in row k of L: L_kj D_j L[:, j] (rows <= k) and L_kj D_j e_j.
            for idx in top..n {
                let j = w.stack[idx] as usize;
                let pk = w.l_next[j] as usize;
                let start = l_col_ptr[j] as usize;
                let col = sym.l_rows().col(j);
                if pk >= l_col_ptr[j + 1] as usize
                    || col.get(pk - start).map(|&r| r as usize) != Some(k)
                {
                    return Err(SparseError::Internal);
                }
                let (wh, wl) = two_prod(self.store[pk], self.store[nnz_l + j]);
                for q in start..=pk {
                    let i = col[q - start] as usize;
                    let lij = self.store[q];
                    let (ph, pl) = two_prod(wh, lij);
                    dd_add(&mut w.y[i], &mut xl[i], ph, pl + wl * lij);
                    if seen[i] != k as u32 {
                        seen[i] = k as u32;
                        touched_top -= 1;
                        list[touched_top] = i as u32;
                    }
                }
                dd_add(&mut w.y[j], &mut xl[j], wh, wl);
                if seen[j] != k as u32 {
                    seen[j] = k as u32;
                    touched_top -= 1;
                    list[touched_top] = j as u32;
                }
                w.l_next[j] += 1;
            }
            dd_add(&mut w.y[k], &mut xl[k], self.store[nnz_l + k], 0.0);
            if seen[k] != k as u32 {
                seen[k] = k as u32;
                touched_top -= 1;
                list[touched_top] = k as u32;
            }
            // R_ik = -x_i; accumulate |R_ik| into both rows (R is symmetric).
            for idx in touched_top..n {
                let i = list[idx] as usize;
                let r = libm::fabs(w.y[i] + xl[i]);
                row_sums[i] += r;
                if i != k {
                    row_sums[k] += r;
                }
                w.y[i] = 0.0;
                xl[i] = 0.0;
            }
        }
        Ok(())
    }

    /// Errors unless a row-major block of `nrhs` columns has exactly n rows.
    pub(super) fn check_block(&self, len: usize, nrhs: usize) -> Result<(), SparseError> {
        check_len(len, self.n.saturating_mul(nrhs))
    }
}

/// Where [`NumericCholesky::row_pattern`] reads C.
#[derive(Clone, Copy)]
enum Source {
    /// The factor's storage, before row k overwrites it (also refreshing the copy, if kept).
    Store,
    /// The copy of A.
    Copy,
}

/// Where entry (i, j) of A (original indices, either triangle) is filled in a factor's storage:
/// a strictly lower entry of P A P^T at its slot in L (binary search in L's sorted column), a
/// diagonal entry at D's.
#[derive(Clone, Copy, Debug)]
pub struct LPositions<'s> {
    iperm: &'s [u32],
    rows: LRows<'s>,
}

impl LPositions<'_> {
    /// Storage position of entry (i, j) of A, if L's pattern holds it.
    pub fn position(&self, i: usize, j: usize) -> Option<usize> {
        let (a, b) = (*self.iperm.get(i)? as usize, *self.iperm.get(j)? as usize);
        if a == b {
            return Some(self.rows.nnz() + a);
        }
        lower_position(self.rows, a.max(b), a.min(b))
    }
}

/// Slot of L(row, col) (row > col, permuted order) in L's storage, or of D_col when row == col.
fn lower_position(rows: LRows<'_>, row: usize, col: usize) -> Option<usize> {
    if row == col {
        return Some(rows.nnz() + col);
    }
    let lo = *rows.col_ptr().get(col)? as usize;
    let k = rows.col(col).binary_search(&(row as u32)).ok()?;
    Some(lo + k)
}

/// Error-free product: a * b = hi + lo exactly (fused multiply-add).
#[inline]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let hi = a * b;
    (hi, libm::fma(a, b, -hi))
}

/// (hi, lo) += (bh, bl) in double-double arithmetic (TwoSum, then renormalize).
#[inline]
fn dd_add(hi: &mut f64, lo: &mut f64, bh: f64, bl: f64) {
    let s = *hi + bh;
    let bb = s - *hi;
    let e = (*hi - (s - bb)) + (bh - bb) + *lo + bl;
    let h = s + e;
    *lo = e - (h - s);
    *hi = h;
}
