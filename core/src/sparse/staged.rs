//! The symbolic analysis in stages (CSparse's order: ordering, tree and column counts, then L's
//! pattern): the persistent arrays are carved first ([`SymbolicSlots`]), so that A's pattern can
//! be built in a scope released once the order, the elimination tree and L's column pointers are
//! made ([`SymbolicSlots::analyze`]); L's row indices come last ([`SymbolicTree::finish`]), once
//! the caller knows their length and has room for them. The result is a [`SymbolicCholesky`].

use super::csc::{check_len, CscRef};
use super::lrows::{l_rows, row_starts};
use super::permute::{invert_perm, permute_upper, tree_and_pointers};
use super::symbolic::{check_shape, Kept, Ordering, SymbolicCholesky};
use super::{amd, SparseError};
use crate::workspace::Arena;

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
    ) -> Result<(SymbolicTree<'a>, Option<PermutedPattern<'s>>), SparseError> {
        let (tree, c) = self.analyze_in(a, ordering, scratch, true)?;
        Ok((
            tree,
            c.map(|(col_ptr, row_idx)| PermutedPattern { col_ptr, row_idx }),
        ))
    }

    /// [`Self::analyze_keeping_c`] from C itself, the upper triangle of P A P^T in the lent order
    /// (sorted columns), which the caller built directly instead of A: no permutation of A's
    /// pattern. Compact slots with a lent order only (crate-internal: a C of another order
    /// would give L a pattern that misses A's entries).
    pub(crate) fn analyze_permuted<'s>(
        self,
        c: CscRef<'s>,
        scratch: &mut Arena<'_>,
    ) -> Result<(SymbolicTree<'a>, PermutedPattern<'s>), SparseError> {
        c.validate_upper()?;
        let n = self.n;
        check_shape(&c, n, c.nnz())?;
        let SymbolicSlots {
            kept, perm, rest, ..
        } = self;
        let PermSlot::Lent(perm) = perm else {
            return Err(SparseError::Internal);
        };
        if kept.pattern() || kept.map() {
            return Err(SparseError::Internal);
        }
        // The compact layout of [`Self::analyze_in`]: iperm, parent, L's pointers.
        let (iperm, rest) = rest.split_at_mut(n);
        let (parent, l_col_ptr) = rest.split_at_mut(n);
        invert_perm(perm, iperm)?;
        super::scoped(scratch, |s| tree_and_pointers(&c, parent, l_col_ptr, s))?;
        let shared = row_starts(parent, l_col_ptr, &mut []);
        let tree = SymbolicTree {
            n,
            nnz: c.nnz(),
            perm,
            iperm,
            c_col_ptr: &mut [],
            c_row_idx: &mut [],
            a_to_c: &mut [],
            parent,
            l_col_ptr,
            shared,
        };
        let (col_ptr, row_idx) = (c.col_ptr, c.row_idx);
        Ok((tree, PermutedPattern { col_ptr, row_idx }))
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

/// C, the permuted pattern, as an analysis checked (or built) it for its tree: what
/// [`SymbolicTree::finish_from_c`] takes, so that L's rows come from that C without a second check.
pub(crate) struct PermutedPattern<'s> {
    col_ptr: &'s [u32],
    row_idx: &'s [u32],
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
    /// Row indices with supernodes sharing them ([`LRows`](super::LRows)).
    shared: usize,
}

impl<'a> SymbolicTree<'a> {
    /// Entries of L strictly below the diagonal.
    pub fn nnz_l(&self) -> usize {
        self.l_col_ptr[self.n] as usize
    }

    /// Whether supernodes share their row indices: when that saves more than the n column
    /// starts it needs ([`LRows`](super::LRows)).
    fn shares(&self) -> bool {
        self.nnz_l() - self.shared > self.n
    }

    /// The storage of L's row indices, the length [`Self::finish`] needs: n column starts and
    /// the shared rows, or one row per entry ([`LRows`](super::LRows)).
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
        c: PermutedPattern<'_>,
        l_row_idx: &'a mut [u32],
        scratch: &mut Arena<'_>,
    ) -> Result<SymbolicCholesky<'a>, SparseError> {
        let c = CscRef::pattern(self.n, c.col_ptr, c.row_idx);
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
