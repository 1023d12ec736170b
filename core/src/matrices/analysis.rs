//! The symbolic analysis of one of the three matrices (pattern -> order -> elimination tree -> L's
//! pattern), made once and held, from which each phase carves its numeric [`Factor`].

use super::factor::{Factor, FactorSizes};
use super::pattern::{build_pattern, kind_dim, Kind};
use super::MatrixError;
use crate::graph::Edge;
use crate::sparse::{Kept, Ordering, SparseError, SymbolicCholesky, SymbolicSlots, SymbolicTree};
use crate::workspace::{Arena, Req};

/// The symbolic analysis of one of the three matrices, kept for the whole solve: indices only
/// (ordering, the permuted pattern C, elimination tree, L's column pointers). A's own pattern is
/// built in a scope and released (when C's pattern is kept, once more before, to count its
/// entries). The
/// numeric factor is carved per phase from the analysis ([`Analysis::factor`]) and filled in place.
#[derive(Clone, Copy, Debug)]
pub struct Analysis<'a> {
    /// Which matrix.
    pub kind: Kind,
    /// The analysis.
    pub symbolic: SymbolicCholesky<'a>,
}

impl<'a> Analysis<'a> {
    /// Analyse the pattern of `kind` (AMD ordering); only the analysis stays in `arena`. It
    /// keeps C's pattern only when `keep_pattern` (a factor that keeps a copy of A needs it);
    /// otherwise the pattern is built twice in scratch, for the tree and for L's rows.
    pub fn new(
        kind: Kind,
        d: usize,
        n: usize,
        edges: &[Edge],
        keep_pattern: bool,
        arena: &mut Arena<'a>,
    ) -> Result<Self, MatrixError> {
        Self::new_in(kind, d, n, edges, keep_pattern, None, arena)
    }

    /// [`Self::new`] in the order `perm` (from [`Self::order`]), which the analysis borrows: no
    /// AMD run, and n indices fewer kept.
    pub fn new_ordered(
        kind: Kind,
        d: usize,
        n: usize,
        edges: &[Edge],
        keep_pattern: bool,
        perm: &'a [u32],
        arena: &mut Arena<'a>,
    ) -> Result<Self, MatrixError> {
        Self::new_in(kind, d, n, edges, keep_pattern, Some(perm), arena)
    }

    fn new_in(
        kind: Kind,
        d: usize,
        n: usize,
        edges: &[Edge],
        keep_pattern: bool,
        perm: Option<&'a [u32]>,
        arena: &mut Arena<'a>,
    ) -> Result<Self, MatrixError> {
        let tree = Self::tree(kind, d, n, edges, keep_pattern, perm, arena)?;
        let rows = arena.idx(tree.rows_len())?;
        let symbolic = {
            let mut s = arena.scope();
            let pattern = build_pattern(kind, d, n, edges, &mut s)?;
            let sym = tree.finish(pattern.with_values(&[]), rows, &mut s);
            let peak = s.high_water();
            arena.absorb(peak);
            sym?
        };
        Ok(Analysis { kind, symbolic })
    }

    /// What [`Analysis::new`] would keep in `arena` and its high-water mark there (above what
    /// was in use), and the sizes, without keeping anything: L's rows are walked, not written, so
    /// a plan's scratch needs no room for them.
    pub fn measure(
        kind: Kind,
        d: usize,
        n: usize,
        edges: &[Edge],
        keep_pattern: bool,
        arena: &mut Arena<'_>,
    ) -> Result<(FactorSizes, Req, Req), MatrixError> {
        Self::measure_in(kind, d, n, edges, keep_pattern, None, arena)
    }

    /// [`Self::measure`] for [`Self::new_ordered`] in the order `perm`.
    pub fn measure_ordered(
        kind: Kind,
        d: usize,
        n: usize,
        edges: &[Edge],
        keep_pattern: bool,
        perm: &[u32],
        arena: &mut Arena<'_>,
    ) -> Result<(FactorSizes, Req, Req), MatrixError> {
        Self::measure_in(kind, d, n, edges, keep_pattern, Some(perm), arena)
    }

    fn measure_in(
        kind: Kind,
        d: usize,
        n: usize,
        edges: &[Edge],
        keep_pattern: bool,
        perm: Option<&[u32]>,
        arena: &mut Arena<'_>,
    ) -> Result<(FactorSizes, Req, Req), MatrixError> {
        let mut s = arena.scope();
        let start = s.in_use();
        let tree = Self::tree(kind, d, n, edges, keep_pattern, perm, &mut s)?;
        let before_rows = s.in_use();
        let rows = Req::idx(tree.rows_len());
        let mut peak = s.high_water();
        {
            let mut s2 = s.scope();
            let pattern = build_pattern(kind, d, n, edges, &mut s2)?;
            tree.dry_finish(pattern.with_values(&[]), &mut s2)?;
            let above = s2.high_water().minus(before_rows);
            peak = peak.or(before_rows.and(rows).and(above));
        }
        let sizes = FactorSizes {
            dim: kind_dim(kind, d, n),
            nnz_a: tree.nnz_a(),
            nnz_l: tree.nnz_l(),
        };
        let kept = before_rows.minus(start).and(rows);
        let peak = peak.minus(start);
        let used = s.high_water();
        arena.absorb(used);
        Ok((sizes, kept, peak))
    }

    /// The AMD order of `kind`'s pattern into `perm` (its order, [`kind_dim`]), for
    /// [`Self::new_ordered`]; the pattern and the ordering's scratch are built in a scope of
    /// `arena` and released. The same order as [`Self::new`]'s. Returns that scope's high-water
    /// mark above what was in use.
    pub fn order(
        kind: Kind,
        d: usize,
        n: usize,
        edges: &[Edge],
        perm: &mut [u32],
        arena: &mut Arena<'_>,
    ) -> Result<Req, MatrixError> {
        let mut s = arena.scope();
        let start = s.in_use();
        let pattern = build_pattern(kind, d, n, edges, &mut s)?;
        let out = crate::sparse::amd::order(&pattern.with_values(&[]), perm, &mut s);
        let peak = s.high_water();
        arena.absorb(peak);
        out.map_err(MatrixError::Sparse)?;
        Ok(peak.minus(start))
    }

    /// The order (AMD, or `perm` lent), tree and L's column pointers of `kind`
    /// ([`SymbolicSlots::analyze`]), kept in `arena`; A's pattern is built in a scope (and, for a
    /// kept pattern, once before to count its entries).
    fn tree<'b>(
        kind: Kind,
        d: usize,
        n: usize,
        edges: &[Edge],
        keep_pattern: bool,
        perm: Option<&'b [u32]>,
        arena: &mut Arena<'b>,
    ) -> Result<SymbolicTree<'b>, MatrixError> {
        // Written out rather than through the helpers `begin_ordered` uses: the firmware's
        // stack high-water is about 900 B lower this way (firmware-sim's stack check).
        let nnz = if keep_pattern {
            let mut s = arena.scope();
            let nnz = build_pattern(kind, d, n, edges, &mut s)?.nnz();
            let peak = s.high_water();
            arena.absorb(peak);
            nnz
        } else {
            0
        };
        let dim = kind_dim(kind, d, n);
        let kept = kept_of(keep_pattern);
        let (slots, ordering) = match perm {
            Some(p) => (
                SymbolicSlots::carve_lent(dim, nnz, kept, p, arena)?,
                Ordering::Given(p),
            ),
            None => (SymbolicSlots::carve(dim, nnz, kept, arena)?, Ordering::Amd),
        };
        let mut s = arena.scope();
        let pattern = build_pattern(kind, d, n, edges, &mut s)?;
        let tree = slots.analyze(pattern.with_values(&[]), ordering, &mut s);
        let peak = s.high_water();
        arena.absorb(peak);
        Ok(tree?)
    }

    /// The first half of [`Self::new_ordered`] with the analysis' storage and its scratch apart:
    /// the order `perm` (borrowed), tree and L's column pointers, kept in `slots`
    /// ([`Self::slots_req`]); A's pattern and the rest in `scratch`, released. L's rows come
    /// next ([`PendingAnalysis::finish`]), once the caller has room for them: so a host can
    /// make an analysis once, outside the arena, before it knows L's size.
    #[allow(clippy::too_many_arguments)]
    pub fn begin_ordered(
        kind: Kind,
        d: usize,
        n: usize,
        edges: &[Edge],
        keep_pattern: bool,
        perm: &'a [u32],
        slots: &mut Arena<'a>,
        scratch: &mut Arena<'_>,
    ) -> Result<PendingAnalysis<'a>, MatrixError> {
        let nnz = count_for_slots(kind, d, n, edges, keep_pattern, scratch)?;
        let dim = kind_dim(kind, d, n);
        let carved = carve_slots(dim, nnz, keep_pattern, Some(perm), slots)?;
        let mut s = scratch.scope();
        let tree = analyze_slots(kind, d, n, edges, carved, Some(perm), &mut s);
        let peak = s.high_water();
        scratch.absorb(peak);
        Ok(PendingAnalysis { kind, tree: tree? })
    }

    /// What [`Self::begin_ordered`] keeps in its `slots` for an analysis of order `dim` with
    /// `nnz_a` upper entries of A (read only when `keep_pattern`).
    pub fn slots_req(dim: usize, nnz_a: usize, keep_pattern: bool) -> Req {
        SymbolicCholesky::persistent_req_lent(dim, nnz_a, kept_of(keep_pattern))
    }

    /// What [`Analysis::new`] keeps, for an analysis of order `dim` with `nnz_a` entries of A
    /// and `nnz_l` of L.
    pub fn kept_req(dim: usize, nnz_a: usize, nnz_l: usize, keep_pattern: bool) -> Req {
        SymbolicCholesky::persistent_req_of(dim, nnz_a, kept_of(keep_pattern)).and(Req::idx(nnz_l))
    }

    /// Memory of [`Analysis::factor`] with `max_rhs` right-hand sides (`n` poses).
    pub fn factor_req(&self, max_rhs: usize, n: usize) -> Req {
        Factor::req(&self.symbolic, max_rhs, n, false)
    }

    /// A numeric factor of this analysis with solve scratch for `max_rhs` right-hand sides.
    pub fn factor<'b>(
        &self,
        max_rhs: usize,
        n: usize,
        arena: &mut Arena<'b>,
    ) -> Result<Factor<'b>, SparseError>
    where
        'a: 'b,
    {
        self.factor_with(max_rhs, n, false, arena)
    }

    /// [`Self::factor`], keeping a copy of A when `keep_a` (the a posteriori residual of
    /// [`Factor::backward_error_bound`] needs it; without it the a priori bound is used).
    /// `max_rhs` 0 makes a factor that never solves (its solves are errors) and keeps no 1 / D.
    pub fn factor_with<'b>(
        &self,
        max_rhs: usize,
        n: usize,
        keep_a: bool,
        arena: &mut Arena<'b>,
    ) -> Result<Factor<'b>, SparseError>
    where
        'a: 'b,
    {
        Factor::carve(self.symbolic, max_rhs, n, keep_a, arena)
    }

    /// Sizes for reports.
    pub fn sizes(&self) -> FactorSizes {
        FactorSizes {
            dim: self.symbolic.n(),
            nnz_a: self.symbolic.nnz_a(),
            nnz_l: self.symbolic.nnz_l(),
        }
    }
}

/// An analysis made up to L's column pointers ([`Analysis::begin_ordered`]), waiting for room
/// for L's rows.
pub struct PendingAnalysis<'a> {
    kind: Kind,
    tree: SymbolicTree<'a>,
}

impl<'a> PendingAnalysis<'a> {
    /// The length of L's row storage that [`Self::finish`] needs.
    pub fn rows_len(&self) -> usize {
        self.tree.rows_len()
    }

    /// L's rows into `rows` ([`Self::rows_len`] entries), from A's pattern (the same graph as
    /// [`Analysis::begin_ordered`]'s) built in `scratch` and released: the analysis.
    pub fn finish(
        self,
        d: usize,
        n: usize,
        edges: &[Edge],
        rows: &'a mut [u32],
        scratch: &mut Arena<'_>,
    ) -> Result<Analysis<'a>, MatrixError> {
        let mut s = scratch.scope();
        let pattern = build_pattern(self.kind, d, n, edges, &mut s)?;
        let sym = self.tree.finish(pattern.with_values(&[]), rows, &mut s);
        let peak = s.high_water();
        scratch.absorb(peak);
        Ok(Analysis {
            kind: self.kind,
            symbolic: sym?,
        })
    }
}

fn kept_of(keep_pattern: bool) -> Kept {
    if keep_pattern {
        Kept::Pattern
    } else {
        Kept::Compact
    }
}

/// A's entries when the analysis keeps C's pattern (its slots are sized by them), counted from
/// a pattern built in a scope of `scratch`; 0 otherwise (a compact analysis's slots do not depend
/// on them, and it takes them from the pattern it analyses).
fn count_for_slots(
    kind: Kind,
    d: usize,
    n: usize,
    edges: &[Edge],
    keep_pattern: bool,
    scratch: &mut Arena<'_>,
) -> Result<usize, MatrixError> {
    if !keep_pattern {
        return Ok(0);
    }
    let mut s = scratch.scope();
    let nnz = build_pattern(kind, d, n, edges, &mut s)?.nnz();
    let peak = s.high_water();
    scratch.absorb(peak);
    Ok(nnz)
}

/// The analysis' storage in `arena`: its own order slot, or none for a lent `perm`.
fn carve_slots<'b>(
    dim: usize,
    nnz: usize,
    keep_pattern: bool,
    perm: Option<&'b [u32]>,
    arena: &mut Arena<'b>,
) -> Result<SymbolicSlots<'b>, MatrixError> {
    let kept = kept_of(keep_pattern);
    Ok(match perm {
        Some(p) => SymbolicSlots::carve_lent(dim, nnz, kept, p, arena)?,
        None => SymbolicSlots::carve(dim, nnz, kept, arena)?,
    })
}

/// Order (AMD unless `perm`), tree and L's column pointers into `slots`, from A's pattern built
/// in `scratch` (a scope the caller releases).
fn analyze_slots<'b>(
    kind: Kind,
    d: usize,
    n: usize,
    edges: &[Edge],
    slots: SymbolicSlots<'b>,
    perm: Option<&[u32]>,
    scratch: &mut Arena<'_>,
) -> Result<SymbolicTree<'b>, MatrixError> {
    let pattern = build_pattern(kind, d, n, edges, scratch)?;
    let ordering = perm.map_or(Ordering::Amd, Ordering::Given);
    Ok(slots.analyze(pattern.with_values(&[]), ordering, scratch)?)
}
