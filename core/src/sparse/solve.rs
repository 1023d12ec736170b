//! Solves with a factor P A P^T = L D L^T, for n x nrhs right-hand sides stored row-major (the
//! nrhs entries of each row contiguous, as the solver keeps its iterates).
//!
//! [`NumericCholesky::solve_in_place`] does the whole A^{-1} X; the pieces (permutations, L, D,
//! L^T) work in factor order and are exposed for preconditioners and tests.

use super::csc::check_len;
use super::numeric::NumericCholesky;
use super::symbolic::{continues, LRows, SymbolicCholesky};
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
    if let Some(()) = with_width!(nrhs, permute_fixed, sym.perm(), x, out) {
        return Ok(());
    }
    for (k, &p) in sym.perm().iter().enumerate() {
        let p = p as usize;
        out[k * nrhs..(k + 1) * nrhs].copy_from_slice(&x[p * nrhs..(p + 1) * nrhs]);
    }
    Ok(())
}

/// [`permute_rows`] for rows of W entries: each row one fixed-size copy, not a call to memcpy.
fn permute_fixed<const W: usize>(perm: &[u32], x: &[f64], out: &mut [f64]) {
    let (xs, _) = x.as_chunks::<W>();
    let (os, _) = out.as_chunks_mut::<W>();
    for (o, &p) in os.iter_mut().zip(perm) {
        *o = xs[p as usize];
    }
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

/// Most columns a solve takes together from one supernode (see [`forward_fixed`]).
const GROUP: usize = 4;

/// Fewest rows below a group for the grouped pass to pay for its set-up (shorter: column by
/// column).
const MIN_SHARED: usize = 4;

/// Fewest entries per column, on average, for a solve to look for groups at all: in factors of
/// shorter columns (2D graphs' rotational and translational ones) finding the supernodes costs
/// more than the groups save (intel: 4% more instructions).
const MIN_MEAN_COLUMN: usize = 12;

/// Whether the solves of a factor with these column pointers go by groups.
fn by_groups(lp: &[u32], n: usize) -> bool {
    lp.get(n)
        .is_some_and(|&nnz| nnz as usize >= MIN_MEAN_COLUMN * n)
}

/// Entries of column j below the diagonal.
#[inline(always)]
fn len(lp: &[u32], j: usize) -> usize {
    (lp[j + 1] - lp[j]) as usize
}

/// The group of consecutive columns of one supernode that ends before `e` in the backward pass
/// (`e` > 0; formed from the end, up to [`GROUP`] columns): its first column, and whether it is
/// taken as a group (more than one column, at least [`MIN_SHARED`] rows below it). Every backward
/// pass uses these groups, so that all of them sum in the same order (see [`split`]).
#[inline(always)]
fn group_before(lp: &[u32], parent: &[u32], e: usize, groups: bool) -> (usize, bool) {
    let mut j = e - 1;
    if !groups {
        return (j, false);
    }
    while e - j < GROUP && j > 0 && continues(parent, lp, j - 1) {
        j -= 1;
    }
    (j, e - j > 1 && len(lp, e - 1) >= MIN_SHARED)
}

/// Where column c's backward sum starts, in a group ending before `e`: a grouped column sums
/// its entries from the rows below the group (entry `split` on) and then those inside it
/// (entries before `split`); a column alone sums them in row order (`split` 0).
#[inline(always)]
fn split(c: usize, e: usize, grouped: bool) -> usize {
    if grouped {
        e - 1 - c
    } else {
        0
    }
}

/// `Y <- L^{-1} Y` for W right-hand sides (rows of W entries), by groups of up to [`GROUP`]
/// consecutive columns of one supernode: their triangle first, then one pass over the rows they
/// share (column q's rows are q + 1..=last, then those of the group's last column), so each such
/// row is loaded once per group instead of once per column. Every row receives the same products
/// in the same (column) order as column by column, so the result is bit-identical to that.
fn forward_fixed<const W: usize>(
    lp: &[u32],
    li: LRows<'_>,
    lx: &[f64],
    parent: &[u32],
    n: usize,
    y: &mut [f64],
) {
    let (rows, _) = y.as_chunks_mut::<W>();
    if !by_groups(lp, n) {
        for j in 0..n {
            forward_column(lp, li, lx, j, rows);
        }
        return;
    }
    let mut j = 0;
    while j < n {
        let mut e = j + 1;
        while e - j < GROUP && continues(parent, lp, e - 1) {
            e += 1;
        }
        let last = e - 1;
        if e - j == 1 || len(lp, last) < MIN_SHARED {
            for q in j..e {
                forward_column(lp, li, lx, q, rows);
            }
            j = e;
            continue;
        }
        for q in j..last {
            let yq = rows[q];
            let at = lp[q] as usize;
            for (t, &l) in lx[at..at + (last - q)].iter().enumerate() {
                let r = &mut rows[q + 1 + t];
                for c in 0..W {
                    r[c] -= l * yq[c];
                }
            }
        }
        match e - j {
            2 => forward_group::<W, 2>(lp, li, lx, j, rows),
            3 => forward_group::<W, 3>(lp, li, lx, j, rows),
            _ => forward_group::<W, GROUP>(lp, li, lx, j, rows),
        }
        j = e;
    }
}

/// Column j's part of [`forward_fixed`] alone.
#[inline(always)]
fn forward_column<const W: usize>(
    lp: &[u32],
    li: LRows<'_>,
    lx: &[f64],
    j: usize,
    rows: &mut [[f64; W]],
) {
    let (start, ri) = li.parts();
    let yj = rows[j];
    let range = lp[j] as usize..lp[j + 1] as usize;
    let s = start[j] as usize;
    for (&i, &l) in ri[s..s + range.len()].iter().zip(&lx[range]) {
        let t = &mut rows[i as usize];
        for c in 0..W {
            t[c] -= l * yj[c];
        }
    }
}

/// The values of columns first..first + K below the group's last column, and its rows: column
/// q's entries from its (last - q)-th on (see [`forward_fixed`]).
#[inline(always)]
fn group_columns<'a, const K: usize>(
    lp: &[u32],
    li: LRows<'a>,
    lx: &'a [f64],
    first: usize,
) -> ([&'a [f64]; K], &'a [u32]) {
    let last = first + K - 1;
    let rl = li.col(last);
    let m = rl.len();
    let cols = core::array::from_fn(|q| {
        let at = lp[first + q] as usize + (K - 1 - q);
        &lx[at..at + m]
    });
    (cols, rl)
}

/// The shared rows' update of [`forward_fixed`] for a group of K columns from `first`.
#[inline(always)]
fn forward_group<const W: usize, const K: usize>(
    lp: &[u32],
    li: LRows<'_>,
    lx: &[f64],
    first: usize,
    rows: &mut [[f64; W]],
) {
    let (cols, rl) = group_columns::<K>(lp, li, lx, first);
    let ys: [[f64; W]; K] = core::array::from_fn(|q| rows[first + q]);
    for (p, &i) in rl.iter().enumerate() {
        let t = &mut rows[i as usize];
        for q in 0..K {
            let l = cols[q][p];
            for c in 0..W {
                t[c] -= l * ys[q][c];
            }
        }
    }
}

/// The columns of a backward pass in its order, each with where its sum starts ([`split`]).
fn backward_order(lp: &[u32], parent: &[u32], n: usize, mut f: impl FnMut(usize, usize)) {
    let groups = by_groups(lp, n);
    let mut e = n;
    while e > 0 {
        let (j, grouped) = group_before(lp, parent, e, groups);
        for c in (j..e).rev() {
            f(c, split(c, e, grouped));
        }
        e = j;
    }
}

/// `Y <- L^{-T} Y` for W right-hand sides, by the groups of [`group_before`]: a group's shared
/// rows in one pass for all its columns, then its triangle, so each column sums its entries in
/// the order [`split`] gives (as every backward pass does). With `d_inv` (n entries; empty:
/// none) `Y <- L^{-T} D^{-1} Y`, each row scaled just before its substitution: the same products
/// as a separate pass over Y. With `out` (n rows; empty: none) each finished row is also written
/// to `out[perm[j]]`, as [`unpermute_rows`] would: one pass over Y fewer for each.
#[allow(clippy::too_many_arguments)]
fn backward_fixed<const W: usize>(
    lp: &[u32],
    li: LRows<'_>,
    lx: &[f64],
    parent: &[u32],
    n: usize,
    y: &mut [f64],
    d_inv: &[f64],
    out: &mut [f64],
    perm: &[u32],
) {
    let (rows, _) = y.as_chunks_mut::<W>();
    let (out, _) = out.as_chunks_mut::<W>();
    let scaled = |rows: &[[f64; W]], q: usize| {
        let mut s = rows[q];
        if let Some(&dq) = d_inv.get(q) {
            for v in &mut s {
                *v *= dq;
            }
        }
        s
    };
    let mut finish = |rows: &mut [[f64; W]], q: usize, s: [f64; W]| {
        rows[q] = s;
        if let (Some(&p), false) = (perm.get(q), out.is_empty()) {
            out[p as usize] = s;
        }
    };
    let groups = by_groups(lp, n);
    if !groups {
        for j in (0..n).rev() {
            let s = backward_column(lp, li, lx, j, 0..len(lp, j), rows, scaled(rows, j));
            finish(rows, j, s);
        }
        return;
    }
    let mut e = n;
    while e > 0 {
        let (j, grouped) = group_before(lp, parent, e, groups);
        if !grouped {
            for q in (j..e).rev() {
                let s = backward_column(lp, li, lx, q, 0..len(lp, q), rows, scaled(rows, q));
                finish(rows, q, s);
            }
            e = j;
            continue;
        }
        let mut s = [[0.0; W]; GROUP];
        for (q, sq) in s.iter_mut().enumerate().take(e - j) {
            *sq = scaled(rows, j + q);
        }
        match e - j {
            2 => backward_group::<W, 2>(lp, li, lx, j, rows, &mut s),
            3 => backward_group::<W, 3>(lp, li, lx, j, rows, &mut s),
            _ => backward_group::<W, GROUP>(lp, li, lx, j, rows, &mut s),
        }
        for c in (j..e).rev() {
            // The shared rows are in; the rows inside the group remain.
            let inside = 0..split(c, e, true);
            let sc = backward_column(lp, li, lx, c, inside, rows, s[c - j]);
            finish(rows, c, sc);
        }
        e = j;
    }
}

/// Column j's sum in [`backward_fixed`] over its entries `part` (positions within the column), in
/// row order, from `s`.
#[inline(always)]
fn backward_column<const W: usize>(
    lp: &[u32],
    li: LRows<'_>,
    lx: &[f64],
    j: usize,
    part: core::ops::Range<usize>,
    rows: &[[f64; W]],
    mut s: [f64; W],
) -> [f64; W] {
    let (start, ri) = li.parts();
    let (at, v) = (start[j] as usize, lp[j] as usize);
    let idx = &ri[at + part.start..at + part.end];
    for (&i, &l) in idx.iter().zip(&lx[v + part.start..v + part.end]) {
        let t = &rows[i as usize];
        for c in 0..W {
            s[c] -= l * t[c];
        }
    }
    s
}

/// The shared rows' part of [`backward_fixed`] for a group of K columns from `first`.
#[inline(always)]
fn backward_group<const W: usize, const K: usize>(
    lp: &[u32],
    li: LRows<'_>,
    lx: &[f64],
    first: usize,
    rows: &[[f64; W]],
    s: &mut [[f64; W]; GROUP],
) {
    let (cols, rl) = group_columns::<K>(lp, li, lx, first);
    let mut acc: [[f64; W]; K] = core::array::from_fn(|q| s[q]);
    for (p, &i) in rl.iter().enumerate() {
        let t = &rows[i as usize];
        for q in 0..K {
            let l = cols[q][p];
            for c in 0..W {
                acc[q][c] -= l * t[c];
            }
        }
    }
    s[..K].copy_from_slice(&acc);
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
        let (d_inv, perm, parent) = (&self.d_inv[..], sym.perm(), sym.parent());
        let fused = with_width!(
            nrhs,
            backward_fixed,
            lp,
            li,
            lx,
            parent,
            n,
            w,
            d_inv,
            x,
            perm
        );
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
        let (lx, parent) = (&self.store[..], sym.parent());
        if let Some(()) = with_width!(nrhs, forward_fixed, lp, li, lx, parent, self.n, y) {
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
        let (lp, li, parent) = (sym.l_col_ptr(), sym.l_rows(), sym.parent());
        let (lx, n) = (&self.store[..], self.n);
        let fixed = with_width!(
            nrhs,
            backward_fixed,
            lp,
            li,
            lx,
            parent,
            n,
            y,
            &[],
            &mut [],
            &[]
        );
        if let Some(()) = fixed {
            return Ok(());
        }
        backward_order(lp, parent, n, |j, split| {
            let (col, v) = (li.col(j), &lx[lp[j] as usize..lp[j + 1] as usize]);
            let (head, tail) = y.split_at_mut((j + 1) * nrhs);
            let yj = &mut head[j * nrhs..];
            for k in (split..col.len()).chain(0..split) {
                let r = col[k] as usize - (j + 1);
                for (s, t) in yj.iter_mut().zip(&tail[r * nrhs..(r + 1) * nrhs]) {
                    *s -= v[k] * t;
                }
            }
        });
        Ok(())
    }
}
