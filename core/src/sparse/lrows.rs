//! L's row indices by fundamental supernode ([`LRows`]): where each column's rows start, and
//! their computation from C's pattern and the elimination tree (the last step of the analysis).

use super::csc::CscRef;
use super::{SparseError, NONE};
use crate::workspace::Arena;

/// L's row indices, stored once per fundamental supernode: the columns f..l of a supernode
/// (parent(j) = j + 1 and one entry fewer per column) share the rows of column f, column j's
/// being those of f from its (j - f)-th on (struct(L_j) = {j + 1} ∪ struct(L_{j+1})). Entry p of
/// column j (p in `l_col_ptr[j]..l_col_ptr[j + 1]`, where its value is) has row
/// `col(j)[p - l_col_ptr[j]]`. Sharing costs a start per column, so it is used only where it
/// saves more than that ([`SymbolicTree::rows_len`](super::SymbolicTree::rows_len)); otherwise every column has its own rows,
/// starting at `l_col_ptr`.
#[derive(Clone, Copy, Debug)]
pub struct LRows<'a> {
    pub(super) l_col_ptr: &'a [u32],
    /// Each column's first row in `rows`: the column starts, or `l_col_ptr` itself when the
    /// columns do not share their rows.
    pub(super) start: &'a [u32],
    pub(super) shared: bool,
    pub(super) rows: &'a [u32],
}

impl<'a> LRows<'a> {
    /// The rows of column j, sorted (empty for j out of range).
    #[inline]
    pub fn col(&self, j: usize) -> &'a [u32] {
        let (Some(&s), Some(&a), Some(&b)) = (
            self.start.get(j),
            self.l_col_ptr.get(j),
            self.l_col_ptr.get(j + 1),
        ) else {
            return &[];
        };
        let s = s as usize;
        self.rows.get(s..s + (b - a) as usize).unwrap_or(&[])
    }

    /// The column starts (`l_col_ptr` itself when not shared) and the rows, for hot loops that
    /// slice `rows[start[j]..start[j] + len(j)]` themselves.
    #[inline]
    pub fn parts(&self) -> (&'a [u32], &'a [u32]) {
        (self.start, self.rows)
    }

    /// Column pointers of L (n + 1 entries).
    pub fn col_ptr(&self) -> &'a [u32] {
        self.l_col_ptr
    }

    /// Entries of L strictly below the diagonal.
    pub fn nnz(&self) -> usize {
        self.l_col_ptr.last().map_or(0, |&v| v as usize)
    }

    /// Indices stored: the column starts (when supernodes share their rows) and the rows.
    pub fn stored(&self) -> usize {
        let starts = if self.shared { self.start.len() } else { 0 };
        starts + self.rows.len()
    }
}

/// Whether column j + 1 continues column j's fundamental supernode (see [`LRows`]).
#[inline]
pub(crate) fn continues(parent: &[u32], l_col_ptr: &[u32], j: usize) -> bool {
    let n = parent.len();
    let len = |j: usize| l_col_ptr[j + 1] - l_col_ptr[j];
    j + 1 < n && parent[j] as usize == j + 1 && len(j) == len(j + 1) + 1
}

/// Each column's start in the supernodal row storage ([`LRows`]), written to `start` unless it is
/// empty; returns the storage's length.
pub(super) fn row_starts(parent: &[u32], l_col_ptr: &[u32], start: &mut [u32]) -> usize {
    let n = parent.len();
    let mut next = 0u32;
    let mut j = 0;
    while j < n {
        let f = j;
        if let Some(s) = start.get_mut(f) {
            *s = next;
        }
        while continues(parent, l_col_ptr, j) {
            j += 1;
            if let Some(s) = start.get_mut(j) {
                *s = next + (j - f) as u32;
            }
        }
        next += l_col_ptr[f + 1] - l_col_ptr[f];
        j += 1;
    }
    next as usize
}

/// The flag of a supernode's last column in [`l_rows`]'s cursors.
const JUMP: u32 = 1 << 31;

/// L's row indices from C's pattern and the tree (scratch: 2n indices); `None` only walks
/// them (the same scratch, for [`SymbolicTree::dry_finish`]).
pub(super) fn l_rows(
    c: &CscRef<'_>,
    parent: &[u32],
    l_col_ptr: &[u32],
    start: &[u32],
    mut l_row_idx: Option<&mut [u32]>,
    s: &mut Arena<'_>,
) -> Result<(), SparseError> {
    let n = c.ncols;
    let mark = s.idx(n)?;
    let l_next = s.idx(n)?;
    mark.fill(NONE);
    l_next.copy_from_slice(&l_col_ptr[..n]);
    // Shared rows (`start` not empty) hold a supernode f..l's rows once: f + 1..=l, written here,
    // then the rows below it, each written once through column l, to which the walk jumps from
    // any column of the supernode it enters (each of them has every row below the supernode:
    // struct(L_j) = {j + 1} ∪ struct(L_{j+1})). A column j < l keeps l, flagged by JUMP, in
    // `l_next[j]` instead of a cursor (`jumps` only when every cursor stays below JUMP). The
    // rows are those of the column-by-column walk, which visits each entry of L.
    let jumps = !start.is_empty() && l_col_ptr.get(n).is_some_and(|&nnz| nnz < JUMP);
    if jumps {
        let mut j = 0;
        while j < n {
            let f = j;
            while continues(parent, l_col_ptr, j) {
                j += 1;
            }
            l_next[f..j].fill(JUMP | j as u32);
            if let Some(rows) = l_row_idx.as_deref_mut() {
                let at = *start.get(f).ok_or(SparseError::Internal)? as usize;
                let inside = rows
                    .get_mut(at..at + (j - f))
                    .ok_or(SparseError::Internal)?;
                for (t, r) in inside.iter_mut().enumerate() {
                    *r = (f + 1 + t) as u32;
                }
            }
            j += 1;
        }
    }
    for k in 0..n {
        mark[k] = k as u32;
        for &i in &c.row_idx[c.col_range(k)] {
            let mut x = i as usize;
            while mark[x] != k as u32 {
                if jumps && l_next[x] & JUMP != 0 {
                    let last = (l_next[x] & !JUMP) as usize;
                    // k inside the supernode: one of the rows written above, where the walk ends.
                    if last >= k {
                        break;
                    }
                    x = last;
                    if mark[x] == k as u32 {
                        break;
                    }
                }
                mark[x] = k as u32;
                let slot = l_next[x] as usize;
                if slot >= l_col_ptr[x + 1] as usize {
                    return Err(SparseError::Internal);
                }
                // Column x's q-th row; a supernode's columns share their slots ([`LRows`]).
                if let Some(rows) = l_row_idx.as_deref_mut() {
                    let at = match start.get(x) {
                        Some(&s) => s as usize + (slot - l_col_ptr[x] as usize),
                        None => slot,
                    };
                    *rows.get_mut(at).ok_or(SparseError::Internal)? = k as u32;
                }
                l_next[x] += 1;
                x = parent[x] as usize;
                if x >= n {
                    return Err(SparseError::Internal);
                }
            }
        }
    }
    Ok(())
}
