//! Symbolic analysis: fill-reducing permutation P, the elimination tree of C = P A P^T, and L's
//! pattern (column pointers and row indices). Done once per pattern; the numeric factorization
//! reuses it many times. What else it keeps is chosen by [`Kept`]: C's own pattern (the
//! up-looking kernel and the a posteriori residual read it) and a map from A's entries to C's
//! (so refactoring from A's values only scatters). A compact analysis keeps neither: C is built
//! twice in scratch (for the tree, then for L's rows), and values are filled through L's pattern.

use super::csc::{check_len, CscRef};
pub(crate) use super::lrows::continues;
pub use super::lrows::LRows;
use super::lrows::{l_rows, row_starts};
pub use super::permute::check_perm;
use super::permute::{invert_perm, new_position, permute_upper, tree_and_pointers};
use super::{amd, etree, SparseError};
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

/// What an analysis keeps beside the order, the tree and L's pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kept {
    /// Nothing else: values are filled through L's pattern ([`crate::sparse::LPositions`]).
    Compact,
    /// C's pattern too (the up-looking kernel and the a posteriori residual need it).
    Pattern,
    /// C's pattern and the map from A's entries to C's ([`crate::sparse::NumericCholesky::factor`]).
    PatternAndMap,
}

impl Kept {
    const fn pattern(self) -> bool {
        !matches!(self, Kept::Compact)
    }
    const fn map(self) -> bool {
        matches!(self, Kept::PatternAndMap)
    }
}

/// The result of symbolic analysis, borrowed from the arena it was built in (shared slices: a copy
/// is another view of the same analysis).
#[derive(Clone, Copy, Debug)]
pub struct SymbolicCholesky<'a> {
    /// Matrix order.
    n: usize,
    /// Entries of A's upper triangle.
    nnz_a: usize,
    /// `perm[k]`: original index of pivot k.
    perm: &'a [u32],
    /// `iperm[i]`: pivot position of original index i.
    iperm: &'a [u32],
    /// Column pointers of C = P A P^T (upper triangle); empty unless the pattern is kept.
    c_col_ptr: &'a [u32],
    /// Row indices of C, sorted within columns; empty unless the pattern is kept.
    c_row_idx: &'a [u32],
    /// Position in C of each entry of A; empty unless the map is kept.
    a_to_c: &'a [u32],
    /// Elimination tree of C (NONE for roots).
    parent: &'a [u32],
    /// Column pointers of the strictly lower part of L.
    l_col_ptr: &'a [u32],
    /// Where each column's rows start in `l_rows` when supernodes share them, else empty
    /// ([`LRows`]).
    l_row_start: &'a [u32],
    /// Row indices of L's strictly lower part ([`LRows`]).
    l_rows: &'a [u32],
}

/// Index scratch to build C: row buckets (n + 1), bucket entries (nnz, and nnz more for the
/// map's sources when it is kept), column cursors (n).
const fn permute_req(n: usize, nnz: usize, map: bool) -> Req {
    let entries = if map { nnz.saturating_mul(2) } else { nnz };
    Req::idx(
        n.saturating_mul(2)
            .saturating_add(1)
            .saturating_add(entries),
    )
}

impl<'a> SymbolicCholesky<'a> {
    /// Scratch (returned after [`Self::analyze`]) for order n with `nnz_upper` stored entries.
    pub const fn analyze_req(n: usize, nnz_upper: usize) -> Req {
        Self::analyze_req_of(n, nnz_upper, Kept::PatternAndMap)
    }

    /// [`Self::analyze_req`] for an analysis that keeps `kept`: the ordering borrows the
    /// persistent arrays it does not write (all but `perm`) before taking from the arena, and a
    /// compact analysis builds C in scratch (twice, one at a time).
    pub const fn analyze_req_of(n: usize, nnz_upper: usize, kept: Kept) -> Req {
        let loan = Self::persistent_req_of(n, nnz_upper, kept).idx - n;
        let amd = amd::order_req_lending(n, nnz_upper, loan);
        let c = if kept.pattern() {
            Req::EMPTY
        } else {
            Req::idx(n.saturating_add(1).saturating_add(nnz_upper))
        };
        let rows = Req::idx(n.saturating_mul(2));
        amd.or(c.and(
            permute_req(n, nnz_upper, kept.map())
                .or(etree::req(n))
                .or(rows),
        ))
    }

    /// Arrays that stay in the arena for the life of the analysis, L's row indices apart
    /// ([`SymbolicTree::rows_len`] of them, carved once the tree has counted them).
    pub const fn persistent_req(n: usize, nnz_upper: usize) -> Req {
        Self::persistent_req_of(n, nnz_upper, Kept::PatternAndMap)
    }

    /// [`Self::persistent_req`] for an analysis that keeps `kept`.
    pub const fn persistent_req_of(n: usize, nnz_upper: usize, kept: Kept) -> Req {
        let map = if kept.map() { nnz_upper } else { 0 };
        let pattern = if kept.pattern() {
            n.saturating_add(1).saturating_add(nnz_upper)
        } else {
            0
        };
        Req::idx(
            n.saturating_mul(4)
                .saturating_add(1)
                .saturating_add(pattern)
                .saturating_add(map),
        )
    }

    /// [`Self::persistent_req_of`] for an analysis in a lent order
    /// ([`SymbolicSlots::carve_lent`]): the same arrays without the order.
    pub const fn persistent_req_lent(n: usize, nnz_upper: usize, kept: Kept) -> Req {
        Req::idx(Self::persistent_req_of(n, nnz_upper, kept).idx - n)
    }

    /// L's stored row indices for `a` in `ordering` ([`SymbolicTree::rows_len`]; the analysis
    /// runs in a scope of `arena`, which needs [`Self::total_req`]; nothing stays): with
    /// [`Self::total_req`], what [`Self::analyze_with`] needs.
    pub fn rows_len_of(
        a: CscRef<'_>,
        ordering: Ordering<'_>,
        arena: &mut Arena<'_>,
    ) -> Result<usize, SparseError> {
        super::scoped(arena, |s| {
            a.validate_upper()?;
            let slots = SymbolicSlots::carve(a.ncols, a.nnz(), Kept::PatternAndMap, s)?;
            Ok(slots.analyze(a, ordering, s)?.rows_len())
        })
    }

    /// Everything [`Self::analyze`] needs free in the arena before L's rows: persistent arrays
    /// and scratch.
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
        let slots = SymbolicSlots::carve(n, nnz, Kept::PatternAndMap, arena)?;
        let tree = slots.analyze(a, ordering, arena)?;
        let rows = arena.idx(tree.rows_len())?;
        tree.finish(a, rows, arena)
    }

    /// Position in C's entries of entry (i, j) of A (either triangle), if it is in the pattern.
    /// Lets a caller fill C's values directly, without A's pattern or values (binary search in
    /// column max(i', j') of C, rows sorted).
    pub fn position(&self, i: usize, j: usize) -> Option<usize> {
        if i >= self.n || j >= self.n || !self.has_pattern() {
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
        self.nnz_a
    }

    /// Whether C's pattern is kept ([`Kept::Pattern`] or [`Kept::PatternAndMap`]).
    pub fn has_pattern(&self) -> bool {
        self.c_col_ptr.len() == self.n + 1
    }

    /// Row indices of L's strictly lower part, column by column ([`LRows`]).
    pub fn l_rows(&self) -> LRows<'a> {
        let shared = !self.l_row_start.is_empty();
        LRows {
            l_col_ptr: self.l_col_ptr,
            start: if shared {
                self.l_row_start
            } else {
                self.l_col_ptr
            },
            shared,
            rows: self.l_rows,
        }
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

    /// Pattern of C = P A P^T, upper triangle, rows sorted; `None` for a compact analysis.
    pub fn permuted_pattern(&self) -> Option<CscRef<'a>> {
        self.has_pattern()
            .then(|| CscRef::pattern(self.n, self.c_col_ptr, self.c_row_idx))
    }

    /// Position in C's entries of each entry of A (empty for an analysis without the map).
    pub fn a_to_c(&self) -> &'a [u32] {
        self.a_to_c
    }

    /// Whether A's entries can be scattered into C (the analysis kept the map).
    pub fn has_map(&self) -> bool {
        self.has_pattern() && self.a_to_c.len() == self.nnz_a
    }
}

/// The persistent arrays of an analysis, carved before it runs: the caller may then build A's
/// pattern in a scope that is released after [`SymbolicSlots::analyze`] (see
/// [`SymbolicCholesky::position`]).
pub struct SymbolicSlots<'a> {
    n: usize,
    nnz: usize,
    kept: Kept,
    perm: PermSlot<'a>,
    /// iperm, C's pointers and rows and the map (as kept), parent and L's pointers, in that
    /// order: lent to the ordering, which does not need them yet.
    rest: &'a mut [u32],
}

/// Where an analysis' order lives: carved with it (the ordering writes it), or lent by the caller
/// (made once, shared by analyses that are made and released again, such as each verification's).
enum PermSlot<'a> {
    Carved(&'a mut [u32]),
    Lent(&'a [u32]),
}

impl<'a> SymbolicSlots<'a> {
    /// Storage for an analysis of order n with `nnz` upper entries that keeps `kept`
    /// ([`SymbolicCholesky::persistent_req_of`]).
    pub fn carve(
        n: usize,
        nnz: usize,
        kept: Kept,
        arena: &mut Arena<'a>,
    ) -> Result<Self, SparseError> {
        arena.check(SymbolicCholesky::persistent_req_of(n, nnz, kept))?;
        let rest_len = SymbolicCholesky::persistent_req_of(n, nnz, kept).idx - n;
        Ok(SymbolicSlots {
            n,
            nnz,
            kept,
            perm: PermSlot::Carved(arena.idx(n)?),
            rest: arena.idx(rest_len)?,
        })
    }

    /// [`Self::carve`] for an analysis in the caller's order `perm` (`perm[k]`: the original index
    /// of pivot k), which it borrows instead of copying: n indices fewer
    /// ([`SymbolicCholesky::persistent_req_lent`]). [`Self::analyze`] then uses `perm`, whatever
    /// its `ordering` says, and fails on a `perm` that is no permutation of 0..n.
    pub fn carve_lent(
        n: usize,
        nnz: usize,
        kept: Kept,
        perm: &'a [u32],
        arena: &mut Arena<'a>,
    ) -> Result<Self, SparseError> {
        check_len(perm.len(), n)?;
        let rest_len = SymbolicCholesky::persistent_req_lent(n, nnz, kept).idx;
        Ok(SymbolicSlots {
            n,
            nnz,
            kept,
            perm: PermSlot::Lent(perm),
            rest: arena.idx(rest_len)?,
        })
    }

    /// Order `a` (upper triangle, of the carved order and size) and build the elimination tree
    /// and L's column pointers, with scratch from `scratch`. L's rows come next
    /// ([`SymbolicTree::finish`]), once the caller has carved room for them.
    pub fn analyze(
        self,
        a: CscRef<'_>,
        ordering: Ordering<'_>,
        scratch: &mut Arena<'_>,
    ) -> Result<SymbolicTree<'a>, SparseError> {
        self.analyze_in(a, ordering, scratch, false)
            .map(|(tree, _)| tree)
    }

    /// [`Self::analyze`] that leaves C, the permuted pattern, carved in `scratch` (which a
    /// compact analysis otherwise builds in a scope and drops), for
    /// [`SymbolicTree::finish_from_c`]: L's rows without building C again. `None` for an
    /// analysis that keeps C's pattern itself.
    #[allow(clippy::type_complexity)]
    pub(crate) fn analyze_keeping_c<'s>(
        self,
        a: CscRef<'_>,
        ordering: Ordering<'_>,
        scratch: &mut Arena<'s>,
    ) -> Result<(SymbolicTree<'a>, Option<(&'s [u32], &'s [u32])>), SparseError> {
        self.analyze_in(a, ordering, scratch, true)
    }

    #[allow(clippy::type_complexity)]
    fn analyze_in<'s>(
        self,
        a: CscRef<'_>,
        ordering: Ordering<'_>,
        scratch: &mut Arena<'s>,
        keep_c: bool,
    ) -> Result<(SymbolicTree<'a>, Option<(&'s [u32], &'s [u32])>), SparseError> {
        a.validate_upper()?;
        let n = self.n;
        // A compact analysis keeps nothing sized by nnz: its slots take it from `a`.
        let nnz = if self.kept.pattern() {
            self.nnz
        } else {
            a.nnz()
        };
        check_shape(&a, n, nnz)?;
        let SymbolicSlots {
            kept, perm, rest, ..
        } = self;
        let perm: &'a [u32] = match (perm, ordering) {
            (PermSlot::Lent(p), _) => p,
            (PermSlot::Carved(perm), Ordering::Amd) => {
                amd::order_lending(&a, perm, rest, scratch)?;
                rest.fill(0);
                perm
            }
            (PermSlot::Carved(perm), Ordering::Natural) => {
                for (k, p) in perm.iter_mut().enumerate() {
                    *p = k as u32;
                }
                perm
            }
            (PermSlot::Carved(perm), Ordering::Given(p)) => {
                check_len(p.len(), n)?;
                perm.copy_from_slice(p);
                perm
            }
        };
        let pattern = if kept.pattern() { n + 1 + nnz } else { 0 };
        let (iperm, rest) = rest.split_at_mut(n);
        let (c, rest) = rest.split_at_mut(pattern);
        let (a_to_c, rest) = rest.split_at_mut(if kept.map() { nnz } else { 0 });
        let (parent, l_col_ptr) = rest.split_at_mut(n);
        invert_perm(perm, iperm)?;
        let mut left = None;
        if kept.pattern() {
            let (c_col_ptr, c_row_idx) = c.split_at_mut(n + 1);
            super::scoped(scratch, |s| {
                permute_upper(&a, iperm, c_col_ptr, c_row_idx, a_to_c, s)
            })?;
            let c = CscRef::pattern(n, c_col_ptr, c_row_idx);
            super::scoped(scratch, |s| tree_and_pointers(&c, parent, l_col_ptr, s))?;
        } else if keep_c {
            let (c_col_ptr, c_row_idx) = (scratch.idx(n + 1)?, scratch.idx(nnz)?);
            super::scoped(scratch, |s| {
                permute_upper(&a, iperm, c_col_ptr, c_row_idx, &mut [], s)
            })?;
            let c = CscRef::pattern(n, c_col_ptr, c_row_idx);
            super::scoped(scratch, |s| tree_and_pointers(&c, parent, l_col_ptr, s))?;
            left = Some((&*c_col_ptr, &*c_row_idx));
        } else {
            super::scoped(scratch, |s| {
                let (c_col_ptr, c_row_idx) = (s.idx(n + 1)?, s.idx(nnz)?);
                permute_upper(&a, iperm, c_col_ptr, c_row_idx, &mut [], s)?;
                let c = CscRef::pattern(n, c_col_ptr, c_row_idx);
                tree_and_pointers(&c, parent, l_col_ptr, s)
            })?;
        }
        let (c_col_ptr, c_row_idx) = c.split_at_mut(if kept.pattern() { n + 1 } else { 0 });
        let shared = row_starts(parent, l_col_ptr, &mut []);
        let tree = SymbolicTree {
            n,
            nnz,
            perm,
            iperm,
            c_col_ptr,
            c_row_idx,
            a_to_c,
            parent,
            l_col_ptr,
            shared,
        };
        Ok((tree, left))
    }
}

/// An analysis whose order, tree and L's column pointers are made, before L's row indices.
pub struct SymbolicTree<'a> {
    n: usize,
    nnz: usize,
    perm: &'a [u32],
    iperm: &'a mut [u32],
    c_col_ptr: &'a mut [u32],
    c_row_idx: &'a mut [u32],
    a_to_c: &'a mut [u32],
    parent: &'a mut [u32],
    l_col_ptr: &'a mut [u32],
    /// Row indices with supernodes sharing them ([`LRows`]).
    shared: usize,
}

impl<'a> SymbolicTree<'a> {
    /// Entries of L strictly below the diagonal.
    pub fn nnz_l(&self) -> usize {
        self.l_col_ptr[self.n] as usize
    }

    /// Whether supernodes share their row indices: when that saves more than the n column
    /// starts it needs ([`LRows`]).
    fn shares(&self) -> bool {
        self.nnz_l() - self.shared > self.n
    }

    /// The storage of L's row indices, the length [`Self::finish`] needs: n column starts and
    /// the shared rows, or one row per entry ([`LRows`]).
    pub fn rows_len(&self) -> usize {
        if self.shares() {
            self.n + self.shared
        } else {
            self.nnz_l()
        }
    }

    /// Entries of the analysed upper triangle.
    pub fn nnz_a(&self) -> usize {
        self.nnz
    }

    /// L's row indices into `l_row_idx` ([`Self::rows_len`] entries): row k joins column j for
    /// every j in the reach of C[:, k] in the elimination tree, in increasing k (so every column
    /// is sorted). `a` is the analysed matrix again: a compact analysis rebuilds C from it in
    /// `scratch`.
    pub fn finish(
        self,
        a: CscRef<'_>,
        l_row_idx: &'a mut [u32],
        scratch: &mut Arena<'_>,
    ) -> Result<SymbolicCholesky<'a>, SparseError> {
        self.finish_with(Rows::A(a), l_row_idx, scratch)
    }

    fn finish_with(
        self,
        from: Rows<'_>,
        l_row_idx: &'a mut [u32],
        scratch: &mut Arena<'_>,
    ) -> Result<SymbolicCholesky<'a>, SparseError> {
        check_len(l_row_idx.len(), self.rows_len())?;
        let (l_row_start, l_row_idx) =
            l_row_idx.split_at_mut(if self.shares() { self.n } else { 0 });
        row_starts(self.parent, self.l_col_ptr, l_row_start);
        match from {
            Rows::A(a) => self.rows(a, &*l_row_start, Some(&mut *l_row_idx), scratch)?,
            Rows::C(c) => super::scoped(scratch, |s| {
                let (parent, l_col_ptr) = (&*self.parent, &*self.l_col_ptr);
                l_rows(
                    &c,
                    parent,
                    l_col_ptr,
                    &*l_row_start,
                    Some(&mut *l_row_idx),
                    s,
                )
            })?,
        }
        let SymbolicTree {
            n,
            nnz,
            perm,
            iperm,
            c_col_ptr,
            c_row_idx,
            a_to_c,
            parent,
            l_col_ptr,
            ..
        } = self;
        Ok(SymbolicCholesky {
            n,
            nnz_a: nnz,
            perm,
            iperm,
            c_col_ptr,
            c_row_idx,
            a_to_c,
            parent,
            l_col_ptr,
            l_row_start,
            l_rows: l_row_idx,
        })
    }

    /// [`Self::finish`] from C itself, the permuted pattern that
    /// [`SymbolicSlots::analyze_keeping_c`] left (crate-internal: any other C would give L a
    /// wrong pattern).
    pub(crate) fn finish_from_c(
        self,
        c: (&[u32], &[u32]),
        l_row_idx: &'a mut [u32],
        scratch: &mut Arena<'_>,
    ) -> Result<SymbolicCholesky<'a>, SparseError> {
        let c = CscRef::pattern(self.n, c.0, c.1);
        c.validate_upper()?;
        check_shape(&c, self.n, self.nnz)?;
        self.finish_with(Rows::C(c), l_row_idx, scratch)
    }

    /// [`Self::finish`]'s work and scratch without writing L's rows: its high-water mark in
    /// `scratch` is the real one's above L's rows (a plan measures an analysis this way without
    /// keeping L's pattern).
    pub fn dry_finish(&self, a: CscRef<'_>, scratch: &mut Arena<'_>) -> Result<(), SparseError> {
        self.rows(a, &[], None, scratch)
    }

    /// L's rows into `l_row_idx` (`start`: the column starts, empty when each column has its
    /// own rows), or only walked without it.
    fn rows(
        &self,
        a: CscRef<'_>,
        start: &[u32],
        l_row_idx: Option<&mut [u32]>,
        scratch: &mut Arena<'_>,
    ) -> Result<(), SparseError> {
        let (n, nnz) = (self.n, self.nnz);
        let (parent, l_col_ptr) = (&*self.parent, &*self.l_col_ptr);
        if self.c_col_ptr.len() == n + 1 {
            let c = CscRef::pattern(n, self.c_col_ptr, self.c_row_idx);
            super::scoped(scratch, |s| {
                l_rows(&c, parent, l_col_ptr, start, l_row_idx, s)
            })
        } else {
            a.validate_upper()?;
            check_shape(&a, n, nnz)?;
            super::scoped(scratch, |s| {
                let (cp, ri) = (s.idx(n + 1)?, s.idx(nnz)?);
                permute_upper(&a, self.iperm, cp, ri, &mut [], s)?;
                let c = CscRef::pattern(n, cp, ri);
                l_rows(&c, parent, l_col_ptr, start, l_row_idx, s)
            })
        }
    }
}

/// What [`SymbolicTree::finish_with`] computes L's rows from: A (C is rebuilt from it, or the
/// kept C used) or C itself.
enum Rows<'x> {
    A(CscRef<'x>),
    C(CscRef<'x>),
}

/// Errors unless `a` has order n and `nnz` entries.
fn check_shape(a: &CscRef<'_>, n: usize, nnz: usize) -> Result<(), SparseError> {
    if a.ncols != n || a.nnz() != nnz {
        return Err(SparseError::DimensionMismatch {
            expected: nnz,
            found: a.nnz(),
        });
    }
    Ok(())
}
