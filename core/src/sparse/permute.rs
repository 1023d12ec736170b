//! The permutation step of the analysis: inverting the order, C = P A P^T with its entry map,
//! and the elimination tree and L's column pointers of C.

use super::csc::{check_len, CscRef};
use super::{etree, SparseError, NONE};
use crate::workspace::Arena;

/// Errors unless `perm` is a permutation of `0..n`; `scratch` (n entries) receives its inverse.
pub fn check_perm(perm: &[u32], n: usize, scratch: &mut [u32]) -> Result<(), SparseError> {
    if perm.len() != n {
        return Err(SparseError::InvalidPermutation { index: perm.len() });
    }
    invert_perm(perm, scratch)
}

/// `iperm[perm[k]] = k`, erroring on a repeated entry (ranges already checked).
pub(super) fn invert_perm(perm: &[u32], iperm: &mut [u32]) -> Result<(), SparseError> {
    let n = perm.len();
    check_len(iperm.len(), n)?;
    iperm.fill(NONE);
    for (k, &p) in perm.iter().enumerate() {
        let p = p as usize;
        if p >= n || iperm[p] != NONE {
            return Err(SparseError::InvalidPermutation { index: k });
        }
        iperm[p] = k as u32;
    }
    Ok(())
}

/// Builds C = P A P^T (upper, rows sorted) and the entry map, by bucketing entries by their new row.
pub(super) fn permute_upper(
    a: &CscRef<'_>,
    iperm: &[u32],
    c_col_ptr: &mut [u32],
    c_row_idx: &mut [u32],
    a_to_c: &mut [u32],
    s: &mut Arena<'_>,
) -> Result<(), SparseError> {
    let n = a.ncols;
    let nnz = a.nnz();
    let row_ptr = s.idx(n + 1)?;
    let bucket_col = s.idx(nnz)?;
    // Where each bucketed entry came from: only the map needs it.
    let bucket_src = s.idx(if a_to_c.is_empty() { 0 } else { nnz })?;
    let cursor = s.idx(n)?;
    // Counts per new row (into row_ptr[r + 1]) and per new column (into c_col_ptr[c + 1]).
    for j in 0..n {
        for &i in &a.row_idx[a.col_range(j)] {
            let (r, c) = new_position(iperm, i as usize, j);
            row_ptr[r + 1] += 1;
            c_col_ptr[c + 1] += 1;
        }
    }
    for x in 0..n {
        row_ptr[x + 1] += row_ptr[x];
        c_col_ptr[x + 1] += c_col_ptr[x];
    }
    cursor.copy_from_slice(&row_ptr[..n]);
    for j in 0..n {
        for p in a.col_range(j) {
            let (r, c) = new_position(iperm, a.row_idx[p] as usize, j);
            let t = cursor[r] as usize;
            cursor[r] += 1;
            bucket_col[t] = c as u32;
            if let Some(src) = bucket_src.get_mut(t) {
                *src = p as u32;
            }
        }
    }
    // Visiting rows in increasing order leaves every column of C sorted.
    cursor.copy_from_slice(&c_col_ptr[..n]);
    for r in 0..n {
        for t in row_ptr[r] as usize..row_ptr[r + 1] as usize {
            let c = bucket_col[t] as usize;
            let q = cursor[c] as usize;
            cursor[c] += 1;
            c_row_idx[q] = r as u32;
            if let Some(&src) = bucket_src.get(t) {
                if let Some(slot) = a_to_c.get_mut(src as usize) {
                    *slot = q as u32;
                }
            }
        }
    }
    Ok(())
}

/// New (row, column) in the upper triangle of P A P^T of entry (i, j) of A.
#[inline]
pub(super) fn new_position(iperm: &[u32], i: usize, j: usize) -> (usize, usize) {
    let a = iperm[i] as usize;
    let b = iperm[j] as usize;
    if a <= b {
        (a, b)
    } else {
        (b, a)
    }
}

/// Elimination tree and L's column pointers of the permuted pattern.
pub(super) fn tree_and_pointers(
    c: &CscRef<'_>,
    parent: &mut [u32],
    l_col_ptr: &mut [u32],
    s: &mut Arena<'_>,
) -> Result<(), SparseError> {
    let n = c.ncols;
    let mark = s.idx(n)?;
    let counts = s.idx(n)?;
    etree::etree(c, parent, mark)?;
    etree::col_counts(c, parent, counts, mark)?;
    etree::counts_to_pointers(counts, l_col_ptr)
}
