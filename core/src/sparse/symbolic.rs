//! Symbolic analysis: fill-reducing permutation P, the permuted upper pattern C = P A P^T with a
//! map from A's entries to C's (so refactoring only scatters), the elimination tree of C, and the
//! column pointers of L. Done once per pattern; the numeric factorization reuses it many times.

use super::csc::{check_len, CscRef};
use super::{amd, etree, SparseError, NONE};
use crate::workspace::{Arena, Req};

/// How the pivot order is chosen.
#[derive(Clone, Copy, Debug)]
pub enum Ordering<'p> {
    /// Approximate minimum degree.
    Amd,
    /// The identity (no permutation).
    Natural,
    /// A caller-given `perm`, where `perm[k]` is the original index of pivot k.
    Given(&'p [u32]),
}

/// The result of symbolic analysis, borrowed from the arena it was built in (shared slices: a copy
/// is another view of the same analysis).
#[derive(Clone, Copy, Debug)]
pub struct SymbolicCholesky<'a> {
    /// Matrix order.
    n: usize,
    /// `perm[k]`: original index of pivot k.
    perm: &'a [u32],
    /// `iperm[i]`: pivot position of original index i.
    iperm: &'a [u32],
    /// Column pointers of C = P A P^T (upper triangle).
    c_col_ptr: &'a [u32],
    /// Row indices of C, sorted within columns.
    c_row_idx: &'a [u32],
    /// Position in C of each entry of A.
    a_to_c: &'a [u32],
    /// Elimination tree of C (NONE for roots).
    parent: &'a [u32],
    /// Column pointers of the strictly lower part of L.
    l_col_ptr: &'a [u32],
}

/// Index scratch to build C: row buckets (n + 1), bucket entries (2 nnz), column cursors (n).
const fn permute_req(n: usize, nnz: usize) -> Req {
    Req::idx(
        n.saturating_mul(2)
            .saturating_add(1)
            .saturating_add(nnz.saturating_mul(2)),
    )
}

impl<'a> SymbolicCholesky<'a> {
    /// Scratch (returned after [`Self::analyze`]) for order n with `nnz_upper` stored entries.
    pub const fn analyze_req(n: usize, nnz_upper: usize) -> Req {
        Self::analyze_req_of(n, nnz_upper, true)
    }

    /// [`Self::analyze_req`] for an analysis with or without the entry map: the ordering borrows
    /// the persistent arrays it does not write (all but `perm`) before taking from the arena.
    pub const fn analyze_req_of(n: usize, nnz_upper: usize, keep_map: bool) -> Req {
        let loan = Self::persistent_req_of(n, nnz_upper, keep_map).idx - n;
        let amd = amd::order_req_lending(n, nnz_upper, loan);
        amd.or(permute_req(n, nnz_upper)).or(etree::req(n))
    }

    /// Arrays that stay in the arena for the life of the analysis.
    pub const fn persistent_req(n: usize, nnz_upper: usize) -> Req {
        Self::persistent_req_of(n, nnz_upper, true)
    }

    /// [`Self::persistent_req`] with or without the map from A's entries to C's (`keep_map`); an
    /// analysis without it is filled in place through [`Self::position`].
    pub const fn persistent_req_of(n: usize, nnz_upper: usize, keep_map: bool) -> Req {
        let map = if keep_map { nnz_upper } else { 0 };
        Req::idx(
            n.saturating_mul(5)
                .saturating_add(2)
                .saturating_add(nnz_upper)
                .saturating_add(map),
        )
    }

    /// Everything [`Self::analyze`] needs free in the arena (persistent and scratch together).
    pub const fn total_req(n: usize, nnz_upper: usize) -> Req {
        Self::persistent_req(n, nnz_upper).and(Self::analyze_req(n, nnz_upper))
    }

    /// Analysis with the AMD ordering; `a` is the upper triangle of a symmetric matrix.
    pub fn analyze(a: CscRef<'_>, arena: &mut Arena<'a>) -> Result<Self, SparseError> {
        Self::analyze_with(a, Ordering::Amd, arena)
    }

    /// Analysis with the identity order (testing, or matrices that are already well ordered).
    pub fn analyze_natural(a: CscRef<'_>, arena: &mut Arena<'a>) -> Result<Self, SparseError> {
        Self::analyze_with(a, Ordering::Natural, arena)
    }

    /// Analysis with a caller-given permutation (`perm[k]` = original index of pivot k).
    pub fn analyze_with_perm(
        a: CscRef<'_>,
        perm: &[u32],
        arena: &mut Arena<'a>,
    ) -> Result<Self, SparseError> {
        Self::analyze_with(a, Ordering::Given(perm), arena)
    }

    /// Analysis with any [`Ordering`].
    pub fn analyze_with(
        a: CscRef<'_>,
        ordering: Ordering<'_>,
        arena: &mut Arena<'a>,
    ) -> Result<Self, SparseError> {
        a.validate_upper()?;
        let (n, nnz) = (a.ncols, a.nnz());
        arena.check(Self::total_req(n, nnz))?;
        if let Ordering::Given(p) = ordering {
            // Validate before anything persistent is carved, so a bad order costs no memory.
            super::scoped(arena, |s| check_perm(p, n, s.idx(n)?))?;
        }
        let slots = SymbolicSlots::carve(n, nnz, true, arena)?;
        slots.analyze(a, ordering, arena)
    }

    /// Position in C's entries of entry (i, j) of A (either triangle), if it is in the pattern.
    /// Lets a caller fill C's values directly, without A's pattern or values (binary search in
    /// column max(i', j') of C, rows sorted).
    pub fn position(&self, i: usize, j: usize) -> Option<usize> {
        if i >= self.n || j >= self.n {
            return None;
        }
        let (r, c) = new_position(self.iperm, i, j);
        let (lo, hi) = (self.c_col_ptr[c] as usize, self.c_col_ptr[c + 1] as usize);
        let rows = self.c_row_idx.get(lo..hi)?;
        rows.binary_search(&(r as u32)).ok().map(|k| lo + k)
    }

    /// Matrix order.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Stored entries of the analysed upper triangle (the length of a values array).
    pub fn nnz_a(&self) -> usize {
        self.c_col_ptr[self.n] as usize
    }

    /// Entries of L strictly below the diagonal (unit diagonal implicit, D stored apart).
    pub fn nnz_l(&self) -> usize {
        self.l_col_ptr[self.n] as usize
    }

    /// `perm[k]`: original index of pivot k.
    pub fn perm(&self) -> &'a [u32] {
        self.perm
    }

    /// `iperm[i]`: pivot position of original index i.
    pub fn iperm(&self) -> &'a [u32] {
        self.iperm
    }

    /// Elimination tree of the permuted matrix (NONE for roots).
    pub fn parent(&self) -> &'a [u32] {
        self.parent
    }

    /// Column pointers of L's strictly lower part (n + 1 entries).
    pub fn l_col_ptr(&self) -> &'a [u32] {
        self.l_col_ptr
    }

    /// Pattern of C = P A P^T, upper triangle, rows sorted.
    pub fn permuted_pattern(&self) -> CscRef<'a> {
        CscRef::pattern(self.n, self.c_col_ptr, self.c_row_idx)
    }

    /// Position in C's entries of each entry of A (empty for an analysis without the map).
    pub fn a_to_c(&self) -> &'a [u32] {
        self.a_to_c
    }

    /// Whether A's entries can be scattered into C (the analysis kept the map).
    pub fn has_map(&self) -> bool {
        self.a_to_c.len() == self.nnz_a()
    }
}

/// The persistent arrays of an analysis, carved before it runs: the caller may then build A's
/// pattern in a scope that is released after [`SymbolicSlots::analyze`] (see
/// [`SymbolicCholesky::position`]).
pub struct SymbolicSlots<'a> {
    n: usize,
    nnz: usize,
    keep_map: bool,
    perm: &'a mut [u32],
    /// iperm, C's pointers and rows, the map, parent and L's pointers, in that order: lent to
    /// the ordering, which does not need them yet.
    rest: &'a mut [u32],
}

impl<'a> SymbolicSlots<'a> {
    /// Storage for an analysis of order n with `nnz` upper entries
    /// ([`SymbolicCholesky::persistent_req_of`]).
    pub fn carve(
        n: usize,
        nnz: usize,
        keep_map: bool,
        arena: &mut Arena<'a>,
    ) -> Result<Self, SparseError> {
        arena.check(SymbolicCholesky::persistent_req_of(n, nnz, keep_map))?;
        let rest_len = SymbolicCholesky::persistent_req_of(n, nnz, keep_map).idx - n;
        Ok(SymbolicSlots {
            n,
            nnz,
            keep_map,
            perm: arena.idx(n)?,
            rest: arena.idx(rest_len)?,
        })
    }

    /// Analyse `a` (upper triangle, of the carved order and size) with scratch from `scratch`.
    pub fn analyze(
        self,
        a: CscRef<'_>,
        ordering: Ordering<'_>,
        scratch: &mut Arena<'_>,
    ) -> Result<SymbolicCholesky<'a>, SparseError> {
        a.validate_upper()?;
        let n = self.n;
        if a.ncols != n || a.nnz() != self.nnz {
            return Err(SparseError::DimensionMismatch {
                expected: self.nnz,
                found: a.nnz(),
            });
        }
        let SymbolicSlots {
            nnz,
            keep_map,
            perm,
            rest,
            ..
        } = self;
        match ordering {
            Ordering::Amd => {
                amd::order_lending(&a, perm, rest, scratch)?;
                rest.fill(0);
            }
            Ordering::Natural => {
                for (k, p) in perm.iter_mut().enumerate() {
                    *p = k as u32;
                }
            }
            Ordering::Given(p) => {
                check_len(p.len(), n)?;
                perm.copy_from_slice(p)
            }
        }
        let (iperm, rest) = rest.split_at_mut(n);
        let (c_col_ptr, rest) = rest.split_at_mut(n + 1);
        let (c_row_idx, rest) = rest.split_at_mut(nnz);
        let (a_to_c, rest) = rest.split_at_mut(if keep_map { nnz } else { 0 });
        let (parent, l_col_ptr) = rest.split_at_mut(n);
        invert_perm(perm, iperm)?;
        super::scoped(scratch, |s| {
            permute_upper(&a, iperm, c_col_ptr, c_row_idx, a_to_c, s)
        })?;
        let c = CscRef::pattern(n, c_col_ptr, c_row_idx);
        super::scoped(scratch, |s| tree_and_pointers(&c, parent, l_col_ptr, s))?;
        Ok(SymbolicCholesky {
            n,
            perm,
            iperm,
            c_col_ptr,
            c_row_idx,
            a_to_c,
            parent,
            l_col_ptr,
        })
    }
}

/// Errors unless `perm` is a permutation of `0..n`; `scratch` (n entries) receives its inverse.
pub fn check_perm(perm: &[u32], n: usize, scratch: &mut [u32]) -> Result<(), SparseError> {
    if perm.len() != n {
        return Err(SparseError::InvalidPermutation { index: perm.len() });
    }
    invert_perm(perm, scratch)
}

/// `iperm[perm[k]] = k`, erroring on a repeated entry (ranges already checked).
fn invert_perm(perm: &[u32], iperm: &mut [u32]) -> Result<(), SparseError> {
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
fn permute_upper(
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
    let bucket_src = s.idx(nnz)?;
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
            bucket_src[t] = p as u32;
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
            if let Some(slot) = a_to_c.get_mut(bucket_src[t] as usize) {
                *slot = q as u32;
            }
        }
    }
    Ok(())
}

/// New (row, column) in the upper triangle of P A P^T of entry (i, j) of A.
#[inline]
fn new_position(iperm: &[u32], i: usize, j: usize) -> (usize, usize) {
    let a = iperm[i] as usize;
    let b = iperm[j] as usize;
    if a <= b {
        (a, b)
    } else {
        (b, a)
    }
}

/// Elimination tree and L's column pointers of the permuted pattern.
fn tree_and_pointers(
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
