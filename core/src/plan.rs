//! The plan: exactly how much workspace a solve of this graph with these options needs, computed
//! from the graph alone (patterns and symbolic analyses, no numeric work) in bounded scratch.
//!
//! The plan runs the solve's own symbolic analyses and then the phase arithmetic of
//! [`crate::solver::memory`], which the solve itself uses to carve its scopes: the plan is the
//! maximum over the phases, not their sum, and a solve's high-water mark is the plan's peak for
//! the rank it reached ([`Footprint::peak`]).
//!
//! A host, which can hold memory outside the arena, instead makes the held analyses once
//! ([`HeldAnalyses::make`]) and plans a solve that borrows them ([`Plan::compute_lent`]): nothing
//! is analysed twice, and the arena is smaller by exactly what the analyses keep.

use crate::error::{Buffer, GraphError};
use crate::graph::{connected_components, extract_component, Edge, Graph};
use crate::matrices::{kind_dim, pattern_bound, pattern_req, Analysis, FactorSizes, Kind};
use crate::solver::{Footprint, HeldAnalyses, Options, Phase, Report, SolveError};
use crate::sparse::SparseError;
use crate::sparse::SymbolicCholesky;
use crate::workspace::{Arena, OutOfMemory, Req};

/// What one factor costs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FactorPlan {
    /// Sizes (order, nnz of A, nnz of L).
    pub sizes: FactorSizes,
    /// What its symbolic analysis keeps for the whole solve.
    pub analysis: Req,
    /// A numeric factor with one right-hand side of solve scratch (held by a phase).
    pub numeric: Req,
}

/// Memory plan of a solve, with its breakdown.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Plan {
    /// Dimension.
    pub d: usize,
    /// Poses.
    pub n: usize,
    /// Measurements.
    pub m: usize,
    /// Connected components.
    pub components: usize,
    /// Largest staircase rank planned for (the options' r_max).
    pub r_max: usize,
    /// Factors of the largest component: translational, rotational, certificate.
    pub factors: [FactorPlan; 3],
    /// The memory arithmetic of the largest component (phase by phase).
    pub footprint: Footprint,
    /// Connectivity and component bookkeeping.
    pub bookkeeping: Req,
    /// Peak requirement: what the arena must hold (staircase up to r_max).
    pub total: Req,
    /// The phase at the peak (of the largest component).
    pub peak_phase: Phase,
    /// `by_rank[r]`: the arena needed when the staircase may climb to rank r (r0 ..= r_max; the
    /// other entries are empty).
    pub by_rank: [Req; crate::dense::MAX_SMALL + 1],
    /// Edge scratch the caller must pass (0 for a connected graph).
    pub edge_scratch: usize,
    /// What the solve borrows from outside the arena ([`Plan::compute_lent`]): the orders and the
    /// held analyses, which then take no room in `total` (empty otherwise).
    pub lent: Req,
}

impl Plan {
    /// Total bytes of workspace (f64 and index parts): the arena and what the solve borrows.
    pub fn bytes(&self) -> usize {
        self.total.and(self.lent).bytes()
    }

    /// The high-water mark a solve of a connected graph reaches, from its report: the plan's peak
    /// for the rank it ended at (`None` for a disconnected graph, whose components each have one).
    pub fn expected_high_water(&self, report: &Report) -> Option<Req> {
        (self.components == 1).then(|| {
            let escaped = report.final_escape;
            self.bookkeeping
                .and(self.footprint.peak(report.max_rank, report.rank, escaped))
        })
    }

    /// The largest rank whose plan fits `avail_bytes` and `limit_bytes`, if r0's does.
    pub fn fit(&self, avail_bytes: usize, limit_bytes: usize) -> Option<usize> {
        (0..=self.r_max.min(crate::dense::MAX_SMALL))
            .rev()
            .find(|&r| {
                let t = self.by_rank[r];
                t != Req::EMPTY && t.bytes() <= avail_bytes.min(limit_bytes)
            })
    }

    /// Scratch that [`Plan::compute`] needs, from the sizes alone: one analysis at a time, with
    /// its pattern and ordering scratch, and the components.
    pub fn scratch_req(d: usize, n: usize, m: usize) -> Req {
        let mut worst = Req::EMPTY;
        for kind in [Kind::Translational, Kind::Rotational, Kind::Certificate] {
            let dim = kind_dim(kind, d, n);
            let bound = pattern_bound(kind, d, n, m);
            // The certificate's order, when only it is held, beside its analysis.
            let order = Req::idx(if kind == Kind::Certificate { dim } else { 0 });
            let one = pattern_req(kind, d, n, m)
                .and(SymbolicCholesky::total_req(dim, bound))
                .and(order);
            worst = worst.or(one);
        }
        // Components: parent, label, local numbering, members.
        Req::idx(4 * n).and(worst)
    }

    /// Plan a solve of `graph` with `opts`. `edge_scratch` needs `graph.m()` entries when the
    /// graph is disconnected (it is used to build the components, as the solve will).
    pub fn compute(
        graph: &Graph<'_>,
        opts: &Options,
        scratch: &mut Arena<'_>,
        edge_scratch: &mut [Edge],
    ) -> Result<Plan, SolveError> {
        let (d, n, m) = (graph.d(), graph.n(), graph.m());
        opts.validate(d)?;
        let mut s = scratch.scope();
        let parent = s.idx(n)?;
        let label = s.idx(n)?;
        let count = connected_components(graph, parent, label).map_err(SolveError::Graph)?;
        let mut plan = Plan {
            d,
            n,
            m,
            components: count,
            r_max: opts.r_max,
            ..Plan::default()
        };
        let mut worst: Option<Footprint> = None;
        let mut by_rank = [Req::EMPTY; crate::dense::MAX_SMALL + 1];
        let mut add = |fp: Footprint| {
            for (r, slot) in by_rank.iter_mut().enumerate() {
                if (opts.first_rank(d)..=opts.r_max).contains(&r) {
                    *slot = slot.or(fp.total(r));
                }
            }
            let bigger = worst.is_none_or(|w| {
                fp.total(opts.r_max).bytes() > w.total(opts.r_max).bytes() || fp.n > w.n
            });
            if bigger {
                worst = Some(fp);
            }
        };
        if count == 1 {
            plan.bookkeeping = Req::idx(2 * n);
            add(plan_connected(d, n, graph.edges(), opts, &mut s)?);
        } else {
            if edge_scratch.len() < m {
                return Err(SolveError::OutOfMemory(OutOfMemory {
                    buffer: Buffer::Edges,
                    requested: m,
                    available: edge_scratch.len(),
                }));
            }
            plan.bookkeeping = Req::idx(4 * n);
            plan.edge_scratch = m;
            let local = s.idx(n)?;
            let members = s.idx(n)?;
            for c in 0..count as u32 {
                let (nc, mc) = extract_component(graph, label, c, local, members, edge_scratch)
                    .map_err(SolveError::Graph)?;
                if mc > 0 {
                    add(plan_connected(d, nc, &edge_scratch[..mc], opts, &mut s)?);
                }
            }
        }
        let fp = worst.ok_or(SolveError::Graph(GraphError::Empty))?;
        plan.finish(fp, by_rank, opts);
        let used = s.high_water();
        scratch.absorb(used);
        Ok(plan)
    }

    /// The plan of a solve of connected `graph` with `opts` that borrows `lent` (made for them:
    /// [`HeldAnalyses::make`]): the arena holds no analysis the solve holds and no order, and
    /// `lent` counts the orders and the analyses ([`HeldAnalyses::kept`]).
    /// Only the analyses a solve does not hold are made here, in `scratch`, to be measured.
    pub fn compute_lent(
        graph: &Graph<'_>,
        opts: &Options,
        lent: &HeldAnalyses<'_>,
        scratch: &mut Arena<'_>,
    ) -> Result<Plan, SolveError> {
        let (d, n, m) = (graph.d(), graph.n(), graph.m());
        opts.validate(d)?;
        lent.check(graph, opts)?;
        let edges = graph.edges();
        {
            let mut s = scratch.scope();
            let (parent, label) = (s.idx(n)?, s.idx(n)?);
            let count = connected_components(graph, parent, label).map_err(SolveError::Graph)?;
            if count != 1 {
                return Err(SolveError::BadOptions(
                    "lent analyses: the graph is not connected",
                ));
            }
        }
        let mut kept = [Req::EMPTY; 3];
        let mut peaks = [Req::EMPTY; 3];
        let [t, r, c] = lent.sizes();
        let mut sizes = [FactorSizes::default(); 3];
        sizes[0] = t.ok_or(SolveError::Sparse(SparseError::Internal))?;
        let rot = Kind::Rotational;
        (sizes[1], kept[1], peaks[1]) = match r {
            Some(sz) => (sz, Req::EMPTY, Req::EMPTY),
            // Not held: made in the chordal initialization's scope, in its order.
            None => Analysis::measure(rot, d, n, edges, opts.keeps_pattern(rot), scratch)?,
        };
        let cert = Kind::Certificate;
        (sizes[2], kept[2], peaks[2]) = match c {
            Some(sz) => (sz, Req::EMPTY, Req::EMPTY),
            // Not held: made per verification, in the lent order.
            None => {
                let keep = opts.keeps_pattern(cert);
                let perm = lent.cert_order();
                Analysis::measure_ordered(cert, d, n, edges, keep, perm, scratch)?
            }
        };
        let fp = Footprint::new(d, n, opts, sizes, kept, peaks, Req::EMPTY).lending(true);
        let mut plan = Plan {
            d,
            n,
            m,
            components: 1,
            r_max: opts.r_max,
            bookkeeping: Req::idx(2 * n),
            lent: lent.kept(),
            ..Plan::default()
        };
        let mut by_rank = [Req::EMPTY; crate::dense::MAX_SMALL + 1];
        for (r, slot) in by_rank.iter_mut().enumerate() {
            if (opts.first_rank(d)..=opts.r_max).contains(&r) {
                *slot = fp.total(r);
            }
        }
        plan.finish(fp, by_rank, opts);
        Ok(plan)
    }

    /// The totals by rank (bookkeeping added), the largest component's footprint and factors.
    fn finish(
        &mut self,
        fp: Footprint,
        mut by_rank: [Req; crate::dense::MAX_SMALL + 1],
        opts: &Options,
    ) {
        for slot in by_rank.iter_mut().filter(|r| **r != Req::EMPTY) {
            *slot = self.bookkeeping.and(*slot);
        }
        self.by_rank = by_rank;
        self.total = by_rank[opts.r_max];
        self.footprint = fp;
        self.peak_phase = fp.peak_phase(opts.r_max);
        self.factors = core::array::from_fn(|k| FactorPlan {
            sizes: fp.factors[k],
            analysis: fp.kept[k],
            numeric: fp.factor_req(k, 1),
        });
    }
}

/// Run the three analyses of one connected graph in scratch, one at a time, and measure them.
fn plan_connected(
    d: usize,
    n: usize,
    edges: &[Edge],
    opts: &Options,
    scratch: &mut Arena<'_>,
) -> Result<Footprint, SolveError> {
    if n == 0 {
        return Err(SolveError::Graph(GraphError::Empty));
    }
    let mut kept = [Req::EMPTY; 3];
    let mut peaks = [Req::EMPTY; 3];
    let mut sizes = [FactorSizes::default(); 3];
    let kinds = [Kind::Translational, Kind::Rotational];
    for (k, kind) in kinds.into_iter().enumerate() {
        // Each analysis alone, measured without keeping it (L's rows are walked, not written).
        let keep = opts.keeps_pattern(kind);
        (sizes[k], kept[k], peaks[k]) = Analysis::measure(kind, d, n, edges, keep, scratch)?;
    }
    let (cert, keep) = (Kind::Certificate, opts.keeps_pattern(Kind::Certificate));
    let mut order = Req::EMPTY;
    (sizes[2], kept[2], peaks[2]) = if opts.hold_certificate_analysis {
        Analysis::measure(cert, d, n, edges, keep, scratch)?
    } else {
        // Only the order is held: made (and measured) first, then the analysis in it.
        let mut s = scratch.scope();
        let dim = kind_dim(cert, d, n);
        let perm = s.idx(dim)?;
        order = Req::idx(dim).and(Analysis::order(cert, d, n, edges, perm, &mut s)?);
        let out = Analysis::measure_ordered(cert, d, n, edges, keep, perm, &mut s)?;
        let used = s.high_water();
        scratch.absorb(used);
        out
    };
    Ok(Footprint::new(d, n, opts, sizes, kept, peaks, order))
}
