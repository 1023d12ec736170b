//! Solves with a factor P A P^T = L D L^T, for n x nrhs right-hand sides stored row-major (the
//! nrhs entries of each row contiguous, as the solver keeps its iterates).
//!
//! [`NumericCholesky::solve_in_place`] does the whole A^{-1} X; the pieces (permutations, L, D,
//! L^T) work in factor order and are exposed for preconditioners and tests.

use super::csc::check_len;
use super::numeric::NumericCholesky;
use super::symbolic::{LRows, SymbolicCholesky};
use super::SparseError;
use crate::workspace::Req;

/// f64 workspace for [`NumericCholesky::solve_in_place`] with `nrhs` right-hand sides.
pub const fn solve_req(n: usize, nrhs: usize) -> Req {
    Req::f64s(n.saturating_mul(nrhs))
}

/// `out[k, :] = x[perm[k], :]`: original order to factor order.
pub fn permute_rows(
    sym: &SymbolicCholesky<'_>,
    x: &[f64],
    out: &mut [f64],
    nrhs: usize,
) -> Result<(), SparseError> {
    let len = sym.n().saturating_mul(nrhs);
    check_len(x.len(), len)?;
    check_len(out.len(), len)?;
    for (k, &p) in sym.perm().iter().enumerate() {
        let p = p as usize;
        out[k * nrhs..(k + 1) * nrhs].copy_from_slice(&x[p * nrhs..(p + 1) * nrhs]);
    }
    Ok(())
}

/// `out[perm[k], :] = y[k, :]`: factor order back to original order.
pub fn unpermute_rows(
    sym: &SymbolicCholesky<'_>,
    y: &[f64],
    out: &mut [f64],
    nrhs: usize,
) -> Result<(), SparseError> {
    let len = sym.n().saturating_mul(nrhs);
    check_len(y.len(), len)?;
    check_len(out.len(), len)?;
    for (k, &p) in sym.perm().iter().enumerate() {
        let p = p as usize;
        out[p * nrhs..(p + 1) * nrhs].copy_from_slice(&y[k * nrhs..(k + 1) * nrhs]);
    }
    Ok(())
}

/// `Y <- L^{-1} Y` for W right-hand sides (rows of W entries); the same operations, in the same
/// order, as the general loop, so the result is bit-identical to it.
fn forward_fixed<const W: usize>(lp: &[u32], li: LRows<'_>, lx: &[f64], n: usize, y: &mut [f64]) {
    let (rows, _) = y.as_chunks_mut::<W>();
    let (start, ri) = li.parts();
    for j in 0..n {
        let yj = rows[j];
        let range = lp[j] as usize..lp[j + 1] as usize;
        let s = start[j] as usize;
        let col = &ri[s..s + range.len()];
        for (&i, &l) in col.iter().zip(&lx[range]) {
            let t = &mut rows[i as usize];
            for c in 0..W {
                t[c] -= l * yj[c];
            }
        }
    }
}

/// `Y <- L^{-T} Y` for W right-hand sides (see [`forward_fixed`]). With `d_inv` (n entries; empty:
/// none) `Y <- L^{-T} D^{-1} Y`, each row scaled just before its substitution: the same products
/// as a separate pass over Y. With `out` (n rows; empty: none) each finished row is also written
/// to `out[perm[j]]`, as [`unpermute_rows`] would: one pass over Y fewer for each.
#[allow(clippy::too_many_arguments)]
fn backward_fixed<const W: usize>(
    lp: &[u32],
    li: LRows<'_>,
    lx: &[f64],
    n: usize,
    y: &mut [f64],
    d_inv: &[f64],
    out: &mut [f64],
    perm: &[u32],
) {
    let (rows, _) = y.as_chunks_mut::<W>();
    let (out, _) = out.as_chunks_mut::<W>();
    let (start, ri) = li.parts();
    for j in (0..n).rev() {
        let mut s = rows[j];
        if let Some(&dj) = d_inv.get(j) {
            for v in &mut s {
                *v *= dj;
            }
        }
        let range = lp[j] as usize..lp[j + 1] as usize;
        let at = start[j] as usize;
        let col = &ri[at..at + range.len()];
        for (&i, &l) in col.iter().zip(&lx[range]) {
            let t = &rows[i as usize];
            for c in 0..W {
                s[c] -= l * t[c];
            }
        }
        rows[j] = s;
        if let (Some(&p), false) = (perm.get(j), out.is_empty()) {
            out[p as usize] = s;
        }
    }
}

impl NumericCholesky<'_> {
    /// Errors unless the factor is complete, matches `sym`, and `len` holds n x nrhs.
    fn check_solve(
        &self,
        sym: &SymbolicCholesky<'_>,
        len: usize,
        nrhs: usize,
    ) -> Result<(), SparseError> {
        self.check_symbolic(sym)?;
        if !self.factored {
            return Err(SparseError::NotFactored);
        }
        if self.d_inv.len() != self.n {
            return Err(SparseError::FactorOnly);
        }
        self.check_block(len, nrhs)
    }

    /// `X <- A^{-1} X` for row-major n x nrhs `x`; `work` needs [`solve_req`] (at least n*nrhs).
    pub fn solve_in_place(
        &self,
        sym: &SymbolicCholesky<'_>,
        x: &mut [f64],
        nrhs: usize,
        work: &mut [f64],
    ) -> Result<(), SparseError> {
        self.check_solve(sym, x.len(), nrhs)?;
        let len = x.len();
        let Some(w) = work.get_mut(..len) else {
            return Err(SparseError::DimensionMismatch {
                expected: len,
                found: work.len(),
            });
        };
        permute_rows(sym, x, w, nrhs)?;
        self.solve_l_in_place(sym, w, nrhs)?;
        // D^{-1} and the unpermutation folded into the backward pass where a fixed-width kernel
        // runs (x is n x nrhs and perm a permutation of 0..n: both checked above).
        let (lp, li, lx, n) = (sym.l_col_ptr(), sym.l_rows(), &self.store[..], self.n);
        let (d_inv, perm) = (&self.d_inv[..], sym.perm());
        let fused = with_width!(nrhs, backward_fixed, lp, li, lx, n, w, d_inv, x, perm);
        if fused.is_some() {
            return Ok(());
        }
        self.solve_d_in_place(sym, w, nrhs)?;
        self.solve_lt_in_place(sym, w, nrhs)?;
        unpermute_rows(sym, w, x, nrhs)
    }

    /// `Y <- L^{-1} Y` in factor order (forward substitution, unit diagonal).
    pub fn solve_l_in_place(
        &self,
        sym: &SymbolicCholesky<'_>,
        y: &mut [f64],
        nrhs: usize,
    ) -> Result<(), SparseError> {
        self.check_solve(sym, y.len(), nrhs)?;
        let (lp, li) = (sym.l_col_ptr(), sym.l_rows());
        if nrhs == 1 {
            for j in 0..self.n {
                let yj = y[j];
                if yj == 0.0 {
                    continue;
                }
                let range = lp[j] as usize..lp[j + 1] as usize;
                for (&i, &l) in li.col(j).iter().zip(&self.store[range]) {
                    y[i as usize] -= l * yj;
                }
            }
            return Ok(());
        }
        if let Some(()) = with_width!(nrhs, forward_fixed, lp, li, &self.store[..], self.n, y) {
            return Ok(());
        }
        for j in 0..self.n {
            // Rows below j live in `tail`; row j itself is the last row of `head`.
            let (head, tail) = y.split_at_mut((j + 1) * nrhs);
            let yj = &head[j * nrhs..];
            let range = lp[j] as usize..lp[j + 1] as usize;
            for (&i, &l) in li.col(j).iter().zip(&self.store[range]) {
                let r = i as usize - (j + 1);
                for (t, s) in tail[r * nrhs..(r + 1) * nrhs].iter_mut().zip(yj) {
                    *t -= l * s;
                }
            }
        }
        Ok(())
    }

    /// `Y <- D^{-1} Y` in factor order.
    pub fn solve_d_in_place(
        &self,
        sym: &SymbolicCholesky<'_>,
        y: &mut [f64],
        nrhs: usize,
    ) -> Result<(), SparseError> {
        self.check_solve(sym, y.len(), nrhs)?;
        if nrhs == 0 {
            return Ok(());
        }
        for (row, &s) in y.chunks_exact_mut(nrhs).zip(self.d_inv.iter()) {
            for v in row {
                *v *= s;
            }
        }
        Ok(())
    }

    /// `Y <- L^{-T} Y` in factor order (backward substitution, unit diagonal).
    pub fn solve_lt_in_place(
        &self,
        sym: &SymbolicCholesky<'_>,
        y: &mut [f64],
        nrhs: usize,
    ) -> Result<(), SparseError> {
        self.check_solve(sym, y.len(), nrhs)?;
        let (lp, li) = (sym.l_col_ptr(), sym.l_rows());
        if nrhs == 1 {
            for j in (0..self.n).rev() {
                let mut s = y[j];
                let range = lp[j] as usize..lp[j + 1] as usize;
                for (&i, &l) in li.col(j).iter().zip(&self.store[range]) {
                    s -= l * y[i as usize];
                }
                y[j] = s;
            }
            return Ok(());
        }
        let (lx, n) = (&self.store[..], self.n);
        if let Some(()) = with_width!(nrhs, backward_fixed, lp, li, lx, n, y, &[], &mut [], &[]) {
            return Ok(());
        }
        for j in (0..self.n).rev() {
            let (head, tail) = y.split_at_mut((j + 1) * nrhs);
            let yj = &mut head[j * nrhs..];
            let range = lp[j] as usize..lp[j + 1] as usize;
            for (&i, &l) in li.col(j).iter().zip(&self.store[range]) {
                let r = i as usize - (j + 1);
                for (s, t) in yj.iter_mut().zip(&tail[r * nrhs..(r + 1) * nrhs]) {
                    *s -= l * t;
                }
            }
        }
        Ok(())
    }
}
