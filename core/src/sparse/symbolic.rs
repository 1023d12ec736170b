//! Symbolic analysis: fill-reducing permutation P, the elimination tree of C = P A P^T, and L's
//! pattern (column pointers and row indices). Done once per pattern; the numeric factorization
//! reuses it many times. It is made in stages ([`SymbolicSlots`], then [`SymbolicTree`]: the
//! staged module). What else it keeps is chosen by [`Kept`]: C's own pattern (the up-looking
//! kernel and the a posteriori residual read it) and a map from A's entries to C's (so
//! refactoring from A's values only scatters). A compact analysis keeps neither: C is built
//! twice in scratch (for the tree, then for L's rows), and values are filled through L's pattern.

use super::csc::CscRef;
pub(crate) use super::lrows::continues;
pub use super::lrows::LRows;
pub use super::permute::check_perm;
use super::permute::new_position;
pub use super::staged::{SymbolicSlots, SymbolicTree};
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
    pub(super) const fn pattern(self) -> bool {
        !matches!(self, Kept::Compact)
    }
    pub(super) const fn map(self) -> bool {
        matches!(self, Kept::PatternAndMap)
    }
}

/// The result of symbolic analysis, borrowed from the arena it was built in (shared slices: a copy
/// is another view of the same analysis).
#[derive(Clone, Copy, Debug)]
pub struct SymbolicCholesky<'a> {
    /// Matrix order.
    pub(super) n: usize,
    /// Entries of A's upper triangle.
    pub(super) nnz_a: usize,
    /// `perm[k]`: original index of pivot k.
    pub(super) perm: &'a [u32],
    /// `iperm[i]`: pivot position of original index i.
    pub(super) iperm: &'a [u32],
    /// Column pointers of C = P A P^T (upper triangle); empty unless the pattern is kept.
    pub(super) c_col_ptr: &'a [u32],
    /// Row indices of C, sorted within columns; empty unless the pattern is kept.
    pub(super) c_row_idx: &'a [u32],
    /// Position in C of each entry of A; empty unless the map is kept.
    pub(super) a_to_c: &'a [u32],
    /// Elimination tree of C (NONE for roots).
    pub(super) parent: &'a [u32],
    /// Column pointers of the strictly lower part of L.
    pub(super) l_col_ptr: &'a [u32],
    /// Where each column's rows start in `l_rows` when supernodes share them, else empty
    /// ([`LRows`]).
    pub(super) l_row_start: &'a [u32],
    /// Row indices of L's strictly lower part ([`LRows`]).
    pub(super) l_rows: &'a [u32],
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

/// Errors unless `a` has order n and `nnz` entries.
pub(super) fn check_shape(a: &CscRef<'_>, n: usize, nnz: usize) -> Result<(), SparseError> {
    if a.ncols != n || a.nnz() != nnz {
        return Err(SparseError::DimensionMismatch {
            expected: nnz,
            found: a.nnz(),
        });
    }
    Ok(())
}
