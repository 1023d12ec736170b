//! The symbolic analysis of one of the three matrices (pattern -> order -> elimination tree -> L's
//! pattern), made once and held, from which each phase carves its numeric [`Factor`].

use super::factor::{Factor, FactorSizes};
use super::pattern::{build_pattern, build_pattern_permuted, kind_dim, pose_pattern, Kind};
use super::MatrixError;
use crate::graph::Edge;
use crate::sparse::{
    symbolic::check_perm, Kept, Ordering, SparseError, SymbolicCholesky, SymbolicSlots,
    SymbolicTree,
};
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
    /// Analyse the pattern of `kind` (in [`Self::order`]); only the analysis stays in `arena`. It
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

    /// The order of `kind` into `perm` (its order, [`kind_dim`]), for [`Self::new_ordered`]: one
    /// AMD order of the pose graph ([`pose_pattern`]) with each pose's unknowns eliminated
    /// together, its rotation's d before its translation. Each of the three matrices is that
    /// graph with every node replaced by the pose's unknowns, so ordering the n-node graph
    /// costs a fraction of ordering the matrix (of order up to (d + 1) n, with up to (d + 1)^2
    /// times the entries) and fills L about as much. The pattern and the ordering's scratch
    /// are built in a scope of `arena` and released. The order of every analysis made here.
    /// Returns that scope's high-water mark above what was in use.
    pub fn order(
        kind: Kind,
        d: usize,
        n: usize,
        edges: &[Edge],
        perm: &mut [u32],
        arena: &mut Arena<'_>,
    ) -> Result<Req, MatrixError> {
        let dim = kind_dim(kind, d, n);
        if perm.len() != dim {
            return Err(SparseError::DimensionMismatch {
                expected: dim,
                found: perm.len(),
            }
            .into());
        }
        let mut s = arena.scope();
        let start = s.in_use();
        let out = match pose_pattern(n, edges, &mut s) {
            Ok(poses) => crate::sparse::amd::order(&poses.with_values(&[]), &mut perm[..n], &mut s)
                .map_err(MatrixError::Sparse),
            Err(e) => Err(e.into()),
        };
        let peak = s.high_water();
        arena.absorb(peak);
        out?;
        expand_order(kind, d, n, perm);
        Ok(peak.minus(start))
    }

    /// [`Self::order`] of `kind` from the pose order `poses` (the translational order, n
    /// entries) instead of a new AMD run.
    pub fn order_from(
        kind: Kind,
        d: usize,
        n: usize,
        poses: &[u32],
        perm: &mut [u32],
    ) -> Result<(), MatrixError> {
        let dim = kind_dim(kind, d, n);
        for (expected, found) in [(n, poses.len()), (dim, perm.len())] {
            if found != expected {
                return Err(SparseError::DimensionMismatch { expected, found }.into());
            }
        }
        perm[..n].copy_from_slice(poses);
        expand_order(kind, d, n, perm);
        Ok(())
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
            None => {
                let p = arena.idx(dim)?;
                Self::order(kind, d, n, edges, p, arena)?;
                let p: &'b [u32] = p;
                (
                    SymbolicSlots::carve_lent(dim, nnz, kept, p, arena)?,
                    Ordering::Given(p),
                )
            }
        };
        let mut s = arena.scope();
        let pattern = build_pattern(kind, d, n, edges, &mut s)?;
        let tree = slots.analyze(pattern.with_values(&[]), ordering, &mut s);
        let peak = s.high_water();
        arena.absorb(peak);
        Ok(tree?)
    }

    /// The analysis of `kind` in the order `perm` ([`Self::order`], which the analysis borrows),
    /// made in one pass with its storage and its scratch apart, for a host that holds it
    /// outside the arena: the tree and L's column pointers to `slots` ([`Self::slots_req`]), and
    /// L's rows to the slice `rows_for` returns for their length, known only once the tree is.
    /// C, the permuted pattern, is built once, in `perm`'s order directly (A's own pattern is
    /// built and permuted only when the analysis keeps it), and kept in `scratch` from the tree to
    /// L's rows, which the arena's analysis, built in scopes, rebuilds; `scratch` is a scope the
    /// caller releases (what is carved there stays until then). The same analysis as
    /// [`Self::new_ordered`] in `perm`.
    #[allow(clippy::too_many_arguments)]
    pub fn make_lent(
        kind: Kind,
        d: usize,
        n: usize,
        edges: &[Edge],
        keep_pattern: bool,
        perm: &'a [u32],
        slots: &mut Arena<'a>,
        scratch: &mut Arena<'_>,
        rows_for: &mut dyn FnMut(usize) -> Option<&'a mut [u32]>,
    ) -> Result<Self, MatrixError> {
        let dim = kind_dim(kind, d, n);
        if !keep_pattern {
            // C built in the order directly: A's pattern is never needed.
            let slots = SymbolicSlots::carve_lent(dim, 0, kept_of(false), perm, slots)?;
            let iperm = scratch.idx(dim)?;
            check_perm(perm, dim, iperm)?;
            let c = build_pattern_permuted(kind, d, n, edges, iperm, scratch)?;
            let (tree, c) = slots.analyze_permuted(c.with_values(&[]), scratch)?;
            let len = tree.rows_len();
            let rows = rows_for(len).ok_or(SparseError::DimensionMismatch {
                expected: len,
                found: 0,
            })?;
            let symbolic = tree.finish_from_c(c, rows, scratch)?;
            return Ok(Analysis { kind, symbolic });
        }
        let pattern = build_pattern(kind, d, n, edges, scratch)?;
        let a = pattern.with_values(&[]);
        let kept = kept_of(true);
        let slots = SymbolicSlots::carve_lent(dim, a.nnz(), kept, perm, slots)?;
        let (tree, c) = slots.analyze_keeping_c(a, Ordering::Given(perm), scratch)?;
        let len = tree.rows_len();
        let rows = rows_for(len).ok_or(SparseError::DimensionMismatch {
            expected: len,
            found: 0,
        })?;
        let symbolic = match c {
            Some(c) => tree.finish_from_c(c, rows, scratch)?,
            None => tree.finish(a, rows, scratch)?,
        };
        Ok(Analysis { kind, symbolic })
    }

    /// What [`Self::make_lent`] keeps in its `slots` for an analysis of order `dim` with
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

/// Expands the pose order in `perm[..n]` in place to the order of `kind` (`perm`'s length): pose
/// k's block of unknowns at pivots w k.. w k + w - 1, w its width (1, d or d + 1), its rotation
/// first. Backwards, so that pose k is read before its block (from w k >= k on) is written.
fn expand_order(kind: Kind, d: usize, n: usize, perm: &mut [u32]) {
    let (w, rot0) = match kind {
        Kind::Translational => return,
        Kind::Rotational => (d, 0),
        Kind::Certificate => (d + 1, n),
    };
    for k in (0..n).rev() {
        let v = perm[k] as usize;
        let block = &mut perm[w * k..w * k + w];
        for (a, p) in block.iter_mut().take(d).enumerate() {
            *p = (rot0 + d * v + a) as u32;
        }
        if kind == Kind::Certificate {
            block[d] = v as u32;
        }
    }
}

fn kept_of(keep_pattern: bool) -> Kept {
    if keep_pattern {
        Kept::Pattern
    } else {
        Kept::Compact
    }
}
