//! The plan: exactly how much workspace a solve of this graph with these options needs, computed
//! from the graph alone (patterns and symbolic analyses, no numeric work) in bounded scratch.
//!
//! The plan replays the allocation sequence of [`crate::solver::solve`] arithmetically, using the
//! same `*_req` functions the allocating code uses, so plan and high-water mark agree; a test
//! checks that they do.

use crate::error::{Buffer, GraphError};
use crate::graph::{connected_components, extract_component, Edge, Graph};
use crate::matrices::{
    build_pattern, kind_dim, pattern_bound, pattern_req, FactorSizes, Kind, MatrixError,
};
use crate::solver::{Options, SolveError};
use crate::sparse::{NumericCholesky, SymbolicCholesky};
use crate::trust_region::RtrScratch;
use crate::workspace::{Arena, OutOfMemory, Req};

/// What one symbolic factorization costs, measured in scratch.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FactorPlan {
    /// Sizes (order, nnz of A, nnz of L).
    pub sizes: FactorSizes,
    /// Pattern storage (column pointers and the row buffer, duplicates included).
    pub pattern: Req,
    /// Values of A.
    pub values: Req,
    /// What the symbolic analysis keeps.
    pub symbolic: Req,
    /// What the symbolic analysis needs free while it runs (kept and scratch together).
    pub analysis: Req,
    /// The numeric factor.
    pub numeric: Req,
    /// Solve scratch.
    pub work: Req,
}

impl FactorPlan {
    /// Everything this factor keeps.
    pub fn kept(&self) -> Req {
        self.pattern
            .and(self.values)
            .and(self.symbolic)
            .and(self.numeric)
            .and(self.work)
    }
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
    /// Largest staircase rank planned for.
    pub r_max: usize,
    /// Factors of the largest component: translational, rotational, certificate.
    pub factors: [FactorPlan; 3],
    /// Connectivity and component bookkeeping.
    pub bookkeeping: Req,
    /// Optimizer vectors (points, trust-region and eigen-solver scratch, results).
    pub vectors: Req,
    /// Peak requirement: what the arena must hold.
    pub total: Req,
    /// Edge scratch the caller must pass (0 for a connected graph).
    pub edge_scratch: usize,
}

impl Plan {
    /// Total bytes of workspace (f64 and index parts).
    pub fn bytes(&self) -> usize {
        self.total.bytes()
    }

    /// Scratch that [`Plan::compute`] needs, from the sizes alone.
    pub fn scratch_req(d: usize, n: usize, m: usize) -> Req {
        let mut worst = Req::EMPTY;
        for kind in [Kind::Translational, Kind::Rotational, Kind::Certificate] {
            let dim = kind_dim(kind, d, n);
            let bound = pattern_bound(kind, d, n, m);
            let r = pattern_req(kind, d, n, m)
                .and(Req::f64s(bound))
                .and(SymbolicCholesky::total_req(dim, bound));
            worst = worst.or(r);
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
        let bookkeeping = Req::idx(2 * n);
        if count == 1 {
            let (factors, vectors, peak) = plan_connected(d, n, graph.edges(), opts, &mut s)?;
            plan.factors = factors;
            plan.vectors = vectors;
            plan.bookkeeping = bookkeeping;
            plan.total = bookkeeping.and(peak);
            let used = s.high_water();
            scratch.absorb(used);
            return Ok(plan);
        }
        if edge_scratch.len() < m {
            return Err(SolveError::OutOfMemory(OutOfMemory {
                buffer: Buffer::Edges,
                requested: m,
                available: edge_scratch.len(),
            }));
        }
        let local = s.idx(n)?;
        let members = s.idx(n)?;
        let mut worst = Req::EMPTY;
        let mut worst_n = 0usize;
        for c in 0..count as u32 {
            let (nc, mc) = extract_component(graph, label, c, local, members, edge_scratch)
                .map_err(SolveError::Graph)?;
            if mc == 0 {
                continue;
            }
            let (factors, vectors, peak) =
                plan_connected(d, nc, &edge_scratch[..mc], opts, &mut s)?;
            if peak.bytes() > worst.bytes() || nc > worst_n {
                plan.factors = factors;
                plan.vectors = vectors;
                worst_n = nc;
            }
            worst = worst.or(peak);
        }
        plan.bookkeeping = Req::idx(4 * n);
        plan.total = plan.bookkeeping.and(worst);
        plan.edge_scratch = m;
        let used = s.high_water();
        scratch.absorb(used);
        Ok(plan)
    }
}

/// Measure one factor's symbolic analysis in scratch.
fn plan_factor(
    kind: Kind,
    d: usize,
    n: usize,
    edges: &[Edge],
    max_rhs: usize,
    scratch: &mut Arena<'_>,
) -> Result<FactorPlan, SolveError> {
    let mut s = scratch.scope();
    let before = s.in_use();
    let pattern = build_pattern(kind, d, n, edges, &mut s)?;
    let pattern_req = Req {
        f64s: 0,
        idx: s.in_use().idx - before.idx,
    };
    let values = s.f64s(pattern.nnz())?;
    let sym = SymbolicCholesky::analyze(pattern.with_values(&*values), &mut s)
        .map_err(|e| SolveError::from(MatrixError::Sparse(e)))?;
    let dim = pattern.dim;
    let numeric = NumericCholesky::req(&sym);
    let symbolic = SymbolicCholesky::persistent_req(dim, pattern.nnz());
    let nnz_l = sym.nnz_l();
    let nnz_a = pattern.nnz();
    let used = s.high_water();
    scratch.absorb(used);
    Ok(FactorPlan {
        sizes: FactorSizes { dim, nnz_a, nnz_l },
        pattern: pattern_req,
        values: Req::f64s(nnz_a),
        symbolic,
        analysis: SymbolicCholesky::total_req(dim, nnz_a),
        numeric,
        work: Req::f64s(crate::matrices::Factor::work_len(dim, max_rhs, n)).and(Req::idx(2 * dim)),
    })
}

/// Replay of `solve_connected`'s allocations: (factors, vectors, peak).
fn plan_connected(
    d: usize,
    n: usize,
    edges: &[Edge],
    opts: &Options,
    scratch: &mut Arena<'_>,
) -> Result<([FactorPlan; 3], Req, Req), SolveError> {
    if n == 0 {
        return Err(SolveError::Graph(GraphError::Empty));
    }
    let r_max = opts.r_max;
    let rhs_w = r_max.max(d);
    let kinds = [
        (Kind::Translational, rhs_w),
        (Kind::Rotational, r_max),
        (Kind::Certificate, 1),
    ];
    let mut factors = [FactorPlan::default(); 3];
    let mut cur = Req::EMPTY;
    let mut peak = Req::EMPTY;
    for (slot, (kind, rhs)) in factors.iter_mut().zip(kinds) {
        let f = plan_factor(kind, d, n, edges, rhs, scratch)?;
        // During analysis: pattern and values are held, and the analysis checks for `analysis` free.
        peak = peak.or(cur.and(f.pattern).and(f.values).and(f.analysis));
        cur = cur.and(f.kept());
        peak = peak.or(cur);
        if kind == Kind::Translational {
            cur = cur.and(Req::f64s(n * rhs_w));
        }
        *slot = f;
    }
    let len = r_max * d * n;
    let vectors = Req::f64s(3 * len + 2 * n * d * d + n * d + n)
        .and(RtrScratch::req(r_max, d, n))
        .and(crate::certificate::eig_req(d, n, opts.eig_block_size));
    cur = cur.and(vectors);
    peak = peak.or(cur);
    Ok((factors, vectors, peak))
}
