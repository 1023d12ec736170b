//! Numeric LDL^T, left-looking by supernodes, in the factor's own storage and workspaces.
//!
//! A (fundamental) supernode is a run of columns f..l where each column's pattern is the next
//! one's plus that next row: parent(j) = j + 1 and |L(:, j)| = |L(:, j + 1)| + 1. Its columns share
//! the rows R below the diagonal block, so column c of the run stores rows c+1..l-1 and then R,
//! contiguously. A supernode J is factored in three steps:
//! 1. every descendant K whose remaining rows reach into J updates it: for each column j of J that
//!    K has a row in, t = L_K(rows >= j) D_K L_K(j)^T is summed densely over K's columns (one
//!    contiguous axpy per column of K) and subtracted from column j by a relative index map (a
//!    K of one column, most of them in 2D, subtracts its products directly: the same operations);
//!    two consecutive target columns j, j + 1 of K take one pass over K's entries when the
//!    accumulator holds both (`KCols::accumulate_pair`);
//! 2. J's own columns, left to right: column j minus L(j, c) D_c times column c (c < j in J), a
//!    contiguous axpy since column j's rows are a suffix of column c's; columns j and j + 1 take
//!    their updates from the columns before them in one pass (`own_pair`), then j updates j + 1.
//!    Both pairings give each column exactly the one-column operations in the same order.
//! 3. J joins the list of the column its first row below the block belongs to.
//!
//! Rounding: every entry is c minus a sum of products l_ik (l_jk d_k), then times fl(1 / d_j),
//! evaluated in another order than row by row. Higham's Lemma 8.4 holds for any order of
//! evaluation, so the a priori backward error bound of `Factor::backward_error_bound`
//! (gamma_{c_i + 2} per row, c_i the row's entries in L) covers this kernel as well.
//!
//! No memory beyond the up-looking kernel's: the lists live in its index workspaces, the dense
//! update in its accumulator. The pivots are those of the same elimination order, so a
//! non-positive pivot is reported at the same column as by [`NumericCholesky::factor_up_looking`].

use super::numeric::{NumericCholesky, Work};
use super::symbolic::{continues, SymbolicCholesky};
use super::{SparseError, NONE};

impl NumericCholesky<'_> {
    /// Factors the values filled through [`Self::fill_target`] in place, by supernodes.
    /// `scratch`: at least [`Self::scratch_len`] words.
    pub fn factor_filled(
        &mut self,
        sym: &SymbolicCholesky<'_>,
        scratch: &mut [f64],
    ) -> Result<(), SparseError> {
        self.check_symbolic(sym)?;
        self.factored = false;
        self.zeroed = false;
        let w = Work::split(scratch, self.n)?.0;
        if !self.a_copy.is_empty() {
            self.copy_filled_a(sym)?;
        }
        let n = self.n;
        let lp = sym.l_col_ptr();
        let parent = sym.parent();
        let nnz_l = sym.nnz_l();
        let len = |j: usize| (lp[j + 1] - lp[j]) as usize;
        // Column j + 1 continues the supernode of column j.
        let continues = |j: usize| continues(parent, lp, j);
        let end_of = |f: usize| {
            let mut l = f + 1;
            while continues(l - 1) {
                l += 1;
            }
            l
        };
        let li = sym.l_rows();
        let store = &mut *self.store;
        // Lists of supernodes by the column of their next row (heads by column, links and row
        // cursors by a supernode's first column), and J's relative row map.
        let head = w.l_next;
        let next = w.stack;
        let cursor = w.path;
        let rel = w.mark;
        let t = w.y;
        head.fill(NONE);
        let mut f = 0;
        while f < n {
            let l = end_of(f);
            let r_j = li.col(l - 1);
            for i in f..l {
                rel[i] = (i - f) as u32;
            }
            for (q, &i) in r_j.iter().enumerate() {
                rel[i as usize] = (l - f + q) as u32;
            }
            // 1. Updates from the descendants waiting at J's columns.
            for c0 in f..l {
                let mut k = core::mem::replace(&mut head[c0], NONE);
                while k != NONE {
                    let kf = k as usize;
                    let k_next = next[kf];
                    let kl = end_of(kf);
                    let r_k = li.col(kf).get(kl - 1 - kf..).ok_or(SparseError::Internal)?;
                    let a = cursor[kf] as usize;
                    let b = a + r_k[a..].iter().take_while(|&&i| (i as usize) < l).count();
                    if kl == kf + 1 {
                        // One column: its products go straight to J's columns (the same
                        // operations as through the accumulator, which adds nothing to one term).
                        // K's column lies before J's in the storage, the pivots after both.
                        let pf = lp[f] as usize;
                        let (lo, rest) = store.split_at_mut(pf);
                        let (hi, dv) =
                            rest.split_at_mut(nnz_l.checked_sub(pf).ok_or(SparseError::Internal)?);
                        let col = lo
                            .get(lp[kf] as usize..lp[kf + 1] as usize)
                            .ok_or(SparseError::Internal)?;
                        let dk = dv[kf];
                        for jj in a..b {
                            let j = r_k[jj] as usize;
                            let s = col[jj] * dk;
                            let base = lp[j] as usize;
                            let skip = j - f + 1 + pf;
                            let rows_j = li.col(j);
                            dv[j] -= col[jj] * s;
                            for (&i, &v) in r_k[jj + 1..].iter().zip(&col[jj + 1..]) {
                                let pos = (base + rel[i as usize] as usize)
                                    .checked_sub(skip)
                                    .ok_or(SparseError::Internal)?;
                                if rows_j.get(pos + pf - base) != Some(&i) {
                                    return Err(SparseError::Internal);
                                }
                                hi[pos] -= v * s;
                            }
                        }
                    } else {
                        let mut jj = a;
                        while jj < b {
                            let m = r_k.len() - jj;
                            let cols = KCols {
                                store,
                                lp,
                                nnz_l,
                                kf,
                                kl,
                            };
                            // Two target columns at once when both are K's and there is room:
                            // each of K's entries is loaded once for both.
                            let pair = jj + 1 < b && t.len() >= 2 * m;
                            if pair {
                                let (acc, rest) = t.split_at_mut(m);
                                let below = &mut rest[..m - 1];
                                cols.accumulate_pair(jj, acc, below)?;
                            } else {
                                cols.accumulate(jj, &mut t[..m])?;
                            }
                            let (acc, rest) = t.split_at_mut(m);
                            let mut sub = |jj: usize, acc: &[f64]| -> Result<(), SparseError> {
                                let j = r_k[jj] as usize;
                                store[nnz_l + j] -= acc[0];
                                // Row i of column j sits at lp[j] + rel[i] - (j - f) - 1.
                                let base = lp[j] as usize;
                                let skip = j - f + 1;
                                let rows_j = li.col(j);
                                for (&i, &x) in r_k[jj + 1..].iter().zip(&acc[1..]) {
                                    let pos = (base + rel[i as usize] as usize)
                                        .checked_sub(skip)
                                        .ok_or(SparseError::Internal)?;
                                    if rows_j.get(pos - base) != Some(&i) {
                                        return Err(SparseError::Internal);
                                    }
                                    store[pos] -= x;
                                }
                                Ok(())
                            };
                            sub(jj, acc)?;
                            if pair {
                                sub(jj + 1, &rest[..m - 1])?;
                                jj += 2;
                            } else {
                                jj += 1;
                            }
                        }
                    }
                    cursor[kf] = b as u32;
                    if let Some(&row) = r_k.get(b) {
                        next[kf] = head[row as usize];
                        head[row as usize] = kf as u32;
                    }
                    k = k_next;
                }
            }
            // 2. J's own columns, two at a time where two remain.
            let mut j = f;
            while j + 1 < l {
                own_pair(store, self.d_inv, sym.perm(), lp, nnz_l, f, j)?;
                j += 2;
            }
            if j < l {
                let pj = lp[j] as usize;
                let lenj = len(j);
                let mut dj = store[nnz_l + j];
                // Column c from row j + 1 on holds exactly column j's rows, scaled by L(j, c) D_c
                // (d_j loses L(j, c)^2 D_c, in the same order).
                let (lo, hi) = store.split_at_mut(pj);
                let (hi, dv) = hi.split_at_mut(nnz_l - pj);
                let col_j = &mut hi[..lenj];
                let mut scaled = |c: usize| -> Result<(&[f64], f64), SparseError> {
                    let pc = lp[c] as usize;
                    let ljc = lo[pc + (j - c - 1)];
                    let s = ljc * dv[c];
                    dj -= ljc * s;
                    let col = lo.get(pc + (j - c)..pc + (j - c) + lenj);
                    Ok((col.ok_or(SparseError::Internal)?, s))
                };
                let mut c = f;
                while lenj >= FUSE_MIN && c + 4 <= j {
                    let q = [scaled(c)?, scaled(c + 1)?, scaled(c + 2)?, scaled(c + 3)?];
                    add_scaled4(col_j, q, -1.0);
                    c += 4;
                }
                for c in c..j {
                    let (col, s) = scaled(c)?;
                    for (x, &v) in col_j.iter_mut().zip(col) {
                        *x -= s * v;
                    }
                }
                if !(dj > 0.0 && dj.is_finite()) {
                    return Err(SparseError::NotPositiveDefinite {
                        column: sym.perm()[j] as usize,
                    });
                }
                finish_pivot(store, self.d_inv, nnz_l, pj, lenj, j, dj);
            }
            // 3. J waits at the column of its first row below the block.
            if let Some(&row) = r_j.first() {
                cursor[f] = 0;
                next[f] = head[row as usize];
                head[row as usize] = f as u32;
            }
            f = l;
        }
        self.factored = true;
        Ok(())
    }
}

/// Stores pivot d_j, its inverse (when kept) and column j of L (`lenj` entries at `pj`) over d_j.
#[inline]
fn finish_pivot(
    store: &mut [f64],
    d_inv: &mut [f64],
    nnz_l: usize,
    pj: usize,
    lenj: usize,
    j: usize,
    dj: f64,
) {
    store[nnz_l + j] = dj;
    let inv = 1.0 / dj;
    if let Some(x) = d_inv.get_mut(j) {
        *x = inv;
    }
    for x in &mut store[pj..pj + lenj] {
        *x *= inv;
    }
}

/// Step 2 for columns j and j + 1 of the supernode starting at f: the columns c < j update both
/// in one pass (column j + 1's rows are column j's from its second on, so each entry of column c
/// is loaded once for both), then j is finished and updates j + 1. Each column gets exactly the
/// operations, in the order, of the one-column step (`add_scaled4` equals four axpys bit for bit).
fn own_pair(
    store: &mut [f64],
    d_inv: &mut [f64],
    perm: &[u32],
    lp: &[u32],
    nnz_l: usize,
    f: usize,
    j: usize,
) -> Result<(), SparseError> {
    // Columns j and j + 1 end where a supernode's must, inside L's values, with d_j and d_{j+1}
    // after them: every index below is then in bounds.
    let Some(&[pj, ej, ek]) = lp.get(j..j + 3) else {
        return Err(SparseError::Internal);
    };
    let (pj, ej, ek) = (pj as usize, ej as usize, ek as usize);
    let lenj = ej.checked_sub(pj).ok_or(SparseError::Internal)?;
    if lenj == 0 || ek != pj + 2 * lenj - 1 || ek > nnz_l || nnz_l + j + 2 > store.len() {
        return Err(SparseError::Internal);
    }
    let not_pd = |k: usize| SparseError::NotPositiveDefinite {
        column: perm.get(k).map_or(k, |&p| p as usize),
    };
    {
        let (lo, hi) = store.split_at_mut(pj);
        let (hi, dv) = hi.split_at_mut(nnz_l.checked_sub(pj).ok_or(SparseError::Internal)?);
        let (col_j, rest) = hi.split_at_mut(lenj);
        let col_k = &mut rest[..lenj - 1];
        let (mut dj, mut dk) = (dv[j], dv[j + 1]);
        // Column c from row j + 1 on, and its scales for columns j and j + 1 (d_j and d_{j+1}
        // lose L(j, c)^2 D_c and L(j + 1, c)^2 D_c, in the same order as one column at a time).
        let mut scales = |c: usize| -> Result<(&[f64], f64, f64), SparseError> {
            let pc = lp[c] as usize;
            // L(j, c), then column c from row j + 1 on.
            let col = lo
                .get(pc + (j - c - 1)..pc + (j - c) + lenj)
                .ok_or(SparseError::Internal)?;
            let (ljc, col) = (col[0], &col[1..]);
            let dc = *dv.get(c).ok_or(SparseError::Internal)?;
            let (s, u) = (ljc * dc, col[0] * dc);
            dj -= ljc * s;
            dk -= col[0] * u;
            Ok((col, s, u))
        };
        let (head, tail) = col_j.split_at_mut(1);
        let mut c = f;
        while c + 4 <= j {
            let q = [scales(c)?, scales(c + 1)?, scales(c + 2)?, scales(c + 3)?];
            let [(v0, s0, u0), (v1, s1, u1), (v2, s2, u2), (v3, s3, u3)] = q;
            head[0] = (((head[0] - s0 * v0[0]) - s1 * v1[0]) - s2 * v2[0]) - s3 * v3[0];
            let it = tail.iter_mut().zip(col_k.iter_mut());
            let it = it.zip(&v0[1..]).zip(&v1[1..]).zip(&v2[1..]).zip(&v3[1..]);
            for (((((x, y), &a), &b), &cc), &d) in it {
                *x = (((*x - s0 * a) - s1 * b) - s2 * cc) - s3 * d;
                *y = (((*y - u0 * a) - u1 * b) - u2 * cc) - u3 * d;
            }
            c += 4;
        }
        for c in c..j {
            let (col, s, u) = scales(c)?;
            head[0] -= s * col[0];
            for ((x, y), &v) in tail.iter_mut().zip(col_k.iter_mut()).zip(&col[1..]) {
                *x -= s * v;
                *y -= u * v;
            }
        }
        if !(dj > 0.0 && dj.is_finite()) {
            return Err(not_pd(j));
        }
        dv[j] = dj;
        dv[j + 1] = dk;
    }
    let dj = store[nnz_l + j];
    finish_pivot(store, d_inv, nnz_l, pj, lenj, j, dj);
    // Column j, finished, updates column j + 1 last, as c = j of the one-column step.
    let pk = pj + lenj;
    let mut dk = store[nnz_l + j + 1];
    let (col_j, col_k) = store[pj..pk + lenj - 1].split_at_mut(lenj);
    let ljc = col_j[0];
    let s = ljc * dj;
    dk -= ljc * s;
    for (y, &v) in col_k.iter_mut().zip(&col_j[1..]) {
        *y -= s * v;
    }
    if !(dk > 0.0 && dk.is_finite()) {
        return Err(not_pd(j + 1));
    }
    finish_pivot(store, d_inv, nnz_l, pk, lenj - 1, j + 1, dk);
    Ok(())
}

/// Columns kf..kl of a descendant supernode K in the factor's storage, read by the dense update of
/// step 1.
struct KCols<'s> {
    store: &'s [f64],
    lp: &'s [u32],
    nnz_l: usize,
    kf: usize,
    kl: usize,
}

impl KCols<'_> {
    /// Column c of K from its entry at K's row `jj` on (`m` entries), and D_c.
    #[inline]
    fn column(&self, c: usize, jj: usize, m: usize) -> Result<(&[f64], f64), SparseError> {
        let off = self.lp[c] as usize + (self.kl - 1 - c) + jj;
        let col = self.store.get(off..off + m).ok_or(SparseError::Internal)?;
        let dc = self
            .store
            .get(self.nnz_l + c)
            .ok_or(SparseError::Internal)?;
        Ok((col, *dc))
    }

    /// [`Self::column`] with its first entry times D_c, the scale of row jj's update.
    #[inline]
    fn scaled(&self, c: usize, jj: usize, m: usize) -> Result<(&[f64], f64), SparseError> {
        let (col, dc) = self.column(c, jj, m)?;
        Ok((col, col[0] * dc))
    }

    /// acc = L_K(rows >= jj) D_K L_K(jj)^T, summed over K's columns in order (four at a time
    /// where the column is long enough: the same operations).
    fn accumulate(&self, jj: usize, acc: &mut [f64]) -> Result<(), SparseError> {
        let m = acc.len();
        let (col, s) = self.scaled(self.kf, jj, m)?;
        for (x, &v) in acc.iter_mut().zip(col) {
            *x = v * s;
        }
        let mut c = self.kf + 1;
        while m >= FUSE_MIN && c + 4 <= self.kl {
            let q = [
                self.scaled(c, jj, m)?,
                self.scaled(c + 1, jj, m)?,
                self.scaled(c + 2, jj, m)?,
                self.scaled(c + 3, jj, m)?,
            ];
            add_scaled4(acc, q, 1.0);
            c += 4;
        }
        for c in c..self.kl {
            let (col, s) = self.scaled(c, jj, m)?;
            for (x, &v) in acc.iter_mut().zip(col) {
                *x += v * s;
            }
        }
        Ok(())
    }

    /// [`Self::accumulate`] for rows jj (into `acc`) and jj + 1 (into `below`, one entry shorter)
    /// in one pass over K: each accumulator gets exactly the operations, in the order, that
    /// [`Self::accumulate`] would give it (`add_scaled4` equals four axpys bit for bit).
    fn accumulate_pair(
        &self,
        jj: usize,
        acc: &mut [f64],
        below: &mut [f64],
    ) -> Result<(), SparseError> {
        let m = acc.len();
        if below.len() + 1 != m || m < 2 {
            return Err(SparseError::Internal);
        }
        let scales = |c: usize| -> Result<(&[f64], f64, f64), SparseError> {
            let (col, dc) = self.column(c, jj, m)?;
            Ok((col, col[0] * dc, col[1] * dc))
        };
        let (head, tail) = acc.split_at_mut(1);
        let (col, s, u) = scales(self.kf)?;
        head[0] = col[0] * s;
        for ((x, y), &v) in tail.iter_mut().zip(below.iter_mut()).zip(&col[1..]) {
            *x = v * s;
            *y = v * u;
        }
        let mut c = self.kf + 1;
        while c + 4 <= self.kl {
            let q = [scales(c)?, scales(c + 1)?, scales(c + 2)?, scales(c + 3)?];
            let [(v0, s0, u0), (v1, s1, u1), (v2, s2, u2), (v3, s3, u3)] = q;
            head[0] = (((head[0] + v0[0] * s0) + v1[0] * s1) + v2[0] * s2) + v3[0] * s3;
            let it = tail.iter_mut().zip(below.iter_mut());
            let it = it.zip(&v0[1..]).zip(&v1[1..]).zip(&v2[1..]).zip(&v3[1..]);
            for (((((x, y), &a), &b), &cc), &d) in it {
                *x = (((*x + a * s0) + b * s1) + cc * s2) + d * s3;
                *y = (((*y + a * u0) + b * u1) + cc * u2) + d * u3;
            }
            c += 4;
        }
        for c in c..self.kl {
            let (col, s, u) = scales(c)?;
            head[0] += col[0] * s;
            for ((x, y), &v) in tail.iter_mut().zip(below.iter_mut()).zip(&col[1..]) {
                *x += v * s;
                *y += v * u;
            }
        }
        Ok(())
    }
}

/// Shortest column for which [`add_scaled4`] pays: below it, its setup costs more than the
/// three passes over the accumulator it saves (2D graphs' supernodes are mostly that short).
const FUSE_MIN: usize = 8;

/// `acc[i] += sign * (v_k[i] s_k)` for k = 0, 1, 2, 3 in turn, element by element (`sign` is 1 or
/// -1: an add or a subtract of the product): the operations of four axpys one after the other, in
/// the same order for every element, so the result is theirs bit for bit; `acc` is read and
/// written once instead of four times. Each `v_k` has at least `acc.len()` entries.
#[inline]
fn add_scaled4(acc: &mut [f64], q: [(&[f64], f64); 4], sign: f64) {
    let [(v0, s0), (v1, s1), (v2, s2), (v3, s3)] = q;
    let it = acc.iter_mut().zip(v0).zip(v1).zip(v2).zip(v3);
    if sign > 0.0 {
        for ((((x, &a), &b), &c), &d) in it {
            *x = (((*x + a * s0) + b * s1) + c * s2) + d * s3;
        }
    } else {
        for ((((x, &a), &b), &c), &d) in it {
            *x = (((*x - s0 * a) - s1 * b) - s2 * c) - s3 * d;
        }
    }
}
