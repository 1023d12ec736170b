//! Elimination tree and column counts of the Cholesky factor of a symmetric matrix given by its
//! (validated) upper triangle.
//!
//! The tree comes from Liu's algorithm with path compression. Column counts come from walking each
//! row subtree once (the same walk the up-looking factorization does), O(nnz(L)) in all.

use super::csc::{check_len, CscRef};
use super::{SparseError, NONE};
use crate::workspace::Req;

/// Index scratch for a symbolic pass: the `ancestor`/`mark` array and the counts (n each).
pub const fn req(n: usize) -> Req {
    Req::idx(n.saturating_mul(2))
}

/// `parent[j]` = parent of column j in the elimination tree (NONE for roots); `ancestor` is scratch.
pub fn etree(c: &CscRef<'_>, parent: &mut [u32], ancestor: &mut [u32]) -> Result<(), SparseError> {
    let n = c.ncols;
    check_len(parent.len(), n)?;
    check_len(ancestor.len(), n)?;
    parent.fill(NONE);
    ancestor.fill(NONE);
    for k in 0..n {
        for &i in &c.row_idx[c.col_range(k)] {
            let mut i = i as usize;
            // Climb from i towards k, pointing every visited node's ancestor at k.
            while i < k {
                let next = ancestor[i];
                ancestor[i] = k as u32;
                if next == NONE {
                    parent[i] = k as u32;
                    break;
                }
                i = next as usize;
            }
        }
    }
    Ok(())
}

/// `counts[j]` = entries of column j of L strictly below the diagonal; returns their sum.
pub fn col_counts(
    c: &CscRef<'_>,
    parent: &[u32],
    counts: &mut [u32],
    mark: &mut [u32],
) -> Result<usize, SparseError> {
    let n = c.ncols;
    check_len(parent.len(), n)?;
    check_len(counts.len(), n)?;
    check_len(mark.len(), n)?;
    counts.fill(0);
    mark.fill(NONE);
    let mut total: usize = 0;
    for k in 0..n {
        mark[k] = k as u32;
        for &i in &c.row_idx[c.col_range(k)] {
            // Row k of L is the union of the tree paths from each i up to k.
            let mut i = i as usize;
            while mark[i] != k as u32 {
                mark[i] = k as u32;
                counts[i] += 1;
                total += 1;
                let p = parent[i];
                if p == NONE {
                    return Err(SparseError::Internal);
                }
                i = p as usize;
            }
        }
    }
    Ok(total)
}

/// Column pointers of L from column counts: `ptr[0] = 0`, `ptr[j + 1] = ptr[j] + counts[j]`.
pub fn counts_to_pointers(counts: &[u32], ptr: &mut [u32]) -> Result<(), SparseError> {
    check_len(ptr.len(), counts.len() + 1)?;
    let mut acc: u64 = 0;
    ptr[0] = 0;
    for (j, &c) in counts.iter().enumerate() {
        acc += c as u64;
        if acc > u32::MAX as u64 {
            return Err(SparseError::TooLarge {
                n: counts.len(),
                nnz: acc as usize,
            });
        }
        ptr[j + 1] = acc as u32;
    }
    Ok(())
}
