//! The plan: exactly how much workspace a solve of this graph with these options needs, computed
//! from the graph alone (patterns and symbolic analyses, no numeric work) in bounded scratch.
//!
//! The plan runs the solve's own symbolic analyses and then the phase arithmetic of
//! [`crate::solver::memory`], which the solve itself uses to carve its scopes: the plan is the
//! maximum over the phases, not their sum, and a solve's high-water mark is the plan's peak for
//! the rank it reached ([`Footprint::peak`]).

use crate::error::{Buffer, GraphError};
use crate::graph::{connected_components, extract_component, Edge, Graph};
use crate::matrices::{kind_dim, pattern_bound, pattern_req, Analysis, FactorSizes, Kind};
use crate::solver::{Footprint, Options, Phase, Preconditioner, Report, SolveError};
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
    /// The orders lent to the solve from outside the arena ([`Plan::compute_with_orders`]):
    /// the analyses borrow them instead of storing their own, so the arena is that much smaller.
    pub lent_orders: Req,
}

impl Plan {
    /// Total bytes of workspace (f64 and index parts): the arena and the lent orders.
    pub fn bytes(&self) -> usize {
        self.total.and(self.lent_orders).bytes()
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
        Self::compute_with_orders(graph, opts, scratch, edge_scratch, &mut [])
    }

    /// Entries of the orders [`Plan::compute_with_orders`] writes for a connected graph of n
    /// poses: translational (n), rotational (d n) and certificate ((d + 1) n), in that order.
    pub fn orders_len(d: usize, n: usize) -> usize {
        crate::solver::orders_len(d, n)
    }

    /// [`Plan::compute`], also writing the AMD orders of the three matrices of a connected graph
    /// into `orders` ([`Plan::orders_len`] entries; empty: none), for a solve that borrows them
    /// ([`crate::solver::solve_ordered`]): its analyses make no ordering run and store no order
    /// of their own, so `total` (the arena) is smaller by what `lent_orders` holds outside it.
    /// A disconnected graph's components order their own, so no orders are written for it and
    /// its plan is [`Plan::compute`]'s (`lent_orders` empty).
    pub fn compute_with_orders(
        graph: &Graph<'_>,
        opts: &Options,
        scratch: &mut Arena<'_>,
        edge_scratch: &mut [Edge],
        orders: &mut [u32],
    ) -> Result<Plan, SolveError> {
        let (d, n, m) = (graph.d(), graph.n(), graph.m());
        if !orders.is_empty() && orders.len() != Self::orders_len(d, n) {
            return Err(SolveError::OutOfMemory(OutOfMemory {
                buffer: Buffer::Output,
                requested: Self::orders_len(d, n),
                available: orders.len(),
            }));
        }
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
            add(plan_connected(d, n, graph.edges(), opts, orders, &mut s)?);
            plan.lent_orders = Req::idx(orders.len());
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
                    let edges = &edge_scratch[..mc];
                    add(plan_connected(d, nc, edges, opts, &mut [], &mut s)?);
                }
            }
        }
        let fp = worst.ok_or(SolveError::Graph(GraphError::Empty))?;
        for slot in by_rank.iter_mut().filter(|r| **r != Req::EMPTY) {
            *slot = plan.bookkeeping.and(*slot);
        }
        plan.by_rank = by_rank;
        plan.total = by_rank[opts.r_max];
        plan.footprint = fp;
        plan.peak_phase = fp.peak_phase(opts.r_max);
        plan.factors = core::array::from_fn(|k| FactorPlan {
            sizes: fp.factors[k],
            analysis: fp.kept[k],
            numeric: fp.factor_req(k, 1),
        });
        let used = s.high_water();
        scratch.absorb(used);
        Ok(plan)
    }
}

/// Run the three analyses of one connected graph in scratch, one at a time, and measure them;
/// their orders go to `orders` unless it is empty ([`Plan::orders_len`]).
fn plan_connected(
    d: usize,
    n: usize,
    edges: &[Edge],
    opts: &Options,
    orders: &mut [u32],
    scratch: &mut Arena<'_>,
) -> Result<Footprint, SolveError> {
    if n == 0 {
        return Err(SolveError::Graph(GraphError::Empty));
    }
    let mut kept = [Req::EMPTY; 3];
    let mut peaks = [Req::EMPTY; 3];
    let mut sizes = [FactorSizes::default(); 3];
    let lend = !orders.is_empty();
    let (mut outs, mut rest) = ([&mut [][..], &mut [][..]], orders);
    for (k, kind) in [Kind::Translational, Kind::Rotational]
        .into_iter()
        .enumerate()
    {
        let (out, tail) = rest.split_at_mut(if lend { kind_dim(kind, d, n) } else { 0 });
        (outs[k], rest) = (out, tail);
    }
    let [t_out, r_out] = outs;
    let held = [
        true,
        opts.preconditioner == Preconditioner::RegularizedCholesky,
    ];
    let kinds = [Kind::Translational, Kind::Rotational];
    for (k, (kind, out)) in kinds.into_iter().zip([t_out, r_out]).enumerate() {
        // Each analysis alone, measured without keeping it (L's rows are walked, not written).
        let keep = opts.keeps_pattern(kind);
        (sizes[k], kept[k], peaks[k]) = if lend && held[k] {
            measure_lent(kind, d, n, edges, keep, out, scratch)?
        } else {
            Analysis::measure(kind, d, n, edges, keep, scratch)?
        };
    }
    let (cert, keep) = (Kind::Certificate, opts.keeps_pattern(Kind::Certificate));
    let mut order = Req::EMPTY;
    (sizes[2], kept[2], peaks[2]) = if lend {
        // Held or not, the analysis borrows the lent order.
        measure_lent(cert, d, n, edges, keep, rest, scratch)?
    } else if opts.hold_certificate_analysis {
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
    Ok(Footprint::new(d, n, opts, sizes, kept, peaks, order).lending_orders(lend))
}

/// The AMD order of `kind` into `out` (made in `scratch`), then the measure of its analysis in
/// that order, which the analysis borrows ([`Analysis::new_ordered`]).
fn measure_lent(
    kind: Kind,
    d: usize,
    n: usize,
    edges: &[Edge],
    keep: bool,
    out: &mut [u32],
    scratch: &mut Arena<'_>,
) -> Result<(FactorSizes, Req, Req), crate::matrices::MatrixError> {
    Analysis::order(kind, d, n, edges, out, scratch)?;
    Analysis::measure_ordered(kind, d, n, edges, keep, out, scratch)
}
