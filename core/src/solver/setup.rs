//! Construct and initialize: the three symbolic analyses, the largest staircase rank that fits the
//! arena, the data matrices and the point Y (held for the whole solve), then the starting point Y0
//! and the preconditioner's regularization (in scopes of their own). The order of the allocations
//! is the one [`super::memory`] describes.

use super::lent::HeldAnalyses;
use super::memory::Footprint;
use super::{Initialization, Options, Preconditioner, SolveError};
use crate::chordal::chordal_initialization;
use crate::error::{Buffer, GraphError};
use crate::graph::{Edge, Graph};
use crate::matrices::{kind_dim, Analysis, DataMatrices, FactorSizes, Kind, MatrixError};
use crate::problem::{jacobi_diagonal, regularization_shift};
use crate::sparse::SparseError;
use crate::stiefel::{lift, random_point, Rng, Shape};
use crate::trust_region::OptError;
use crate::workspace::{Arena, OutOfMemory, Req};

/// What one connected solve holds from start to end.
pub(super) struct Persistent<'a, 'g> {
    /// Dimension and poses.
    pub d: usize,
    pub n: usize,
    /// The measurements.
    pub edges: &'g [Edge],
    /// Analysis of the translational Laplacian: each phase that makes Q~ products factors it in
    /// its own scope ([`data_matrices`]).
    pub trans: Analysis<'a>,
    /// Analysis of L(G~rho), held for the Cholesky preconditioner (the chordal initialization
    /// analyses it in its own scope otherwise).
    pub rot: Option<Analysis<'a>>,
    /// Analysis of the certificate matrix, or only its order.
    pub cert: CertificateAnalysis<'a>,
    /// Sizes of the certificate matrix and its factor.
    pub cert_sizes: FactorSizes,
    /// The staircase point (r_top d n).
    pub y: &'a mut [f64],
    /// Lambda blocks (n d^2).
    pub lambda: &'a mut [f64],
    /// The Jacobi diagonal (n; empty unless the preconditioner is Jacobi).
    pub jacobi: &'a mut [f64],
    /// The largest rank the staircase may climb to: r_max, or less if the arena holds less.
    pub r_top: usize,
    /// Sizes of L(G~rho) and its factor (measured even when the analysis is not held).
    pub rot_sizes: FactorSizes,
}

/// What the solve holds of the certificate matrix's analysis ([`Options::hold_certificate_analysis`]).
#[derive(Clone, Copy)]
pub(super) enum CertificateAnalysis<'a> {
    /// The whole analysis, made once.
    Held(Analysis<'a>),
    /// Its order only: each verification makes the analysis in it, in its own scope, and
    /// releases it (no ordering run per verification).
    Order(&'a [u32]),
}

/// The Q~ products' analysis and what the preconditioner needs, from [`Persistent::initialize`].
pub(super) struct Initialized {
    /// Bound on ||L_r^-1 V_r|| (the certificate's rigorous floor).
    pub amplification: f64,
    /// Regularization of the Cholesky preconditioner.
    pub shift: f64,
}

impl<'a, 'g> Persistent<'a, 'g> {
    /// Analyse the three matrices, choose r_top (the largest rank whose phases all fit what the
    /// arena had free, within `opts.memory_limit`), then build and factor the data matrices and
    /// carve Y, Lambda and the Jacobi diagonal. Too little memory for r0 is an error here, before
    /// any numeric work. With `lent` analyses (made for this graph and these options), the solve
    /// makes none of the held ones and holds none in the arena.
    pub fn new(
        graph: &Graph<'g>,
        opts: &Options,
        arena: &mut Arena<'a>,
        lent: Option<&HeldAnalyses<'a>>,
    ) -> Result<Self, SolveError> {
        let (d, n, edges) = (graph.d(), graph.n(), graph.edges());
        let (avail, in_use_before) = (arena.available_bytes(), arena.in_use());
        if let Some(l) = lent {
            l.check(graph, opts)?;
        }
        let mut kept = [Req::EMPTY; 3];
        let mut peaks = [Req::EMPTY; 3];
        let mut analyse = |kind, k: usize, arena: &mut Arena<'a>| {
            measured(kind, graph, opts, arena, &mut kept[k], &mut peaks[k])
        };
        let t = match lent {
            Some(l) => l.trans,
            None => analyse(Kind::Translational, 0, arena)?,
        };
        let holds_rot = opts.preconditioner == Preconditioner::RegularizedCholesky;
        let rot = match (holds_rot, lent) {
            (false, _) => None,
            // `check` proved that the lent analyses hold it too.
            (true, Some(l)) => l.rot,
            (true, None) => Some(analyse(Kind::Rotational, 1, arena)?),
        };
        let mut order = Req::EMPTY;
        let cert = if let Some(l) = lent {
            l.cert
        } else if opts.hold_certificate_analysis {
            CertificateAnalysis::Held(analyse(Kind::Certificate, 2, arena)?)
        } else {
            let dim = kind_dim(Kind::Certificate, d, n);
            let perm = arena.idx(dim)?;
            order = Req::idx(dim).and(Analysis::order(
                Kind::Certificate,
                d,
                n,
                edges,
                perm,
                arena,
            )?);
            CertificateAnalysis::Order(perm)
        };
        // Not held: measured once here in a scope, as the verifications will make it.
        let cert_sizes = match cert {
            CertificateAnalysis::Held(c) => c.sizes(),
            CertificateAnalysis::Order(perm) => in_scope!(arena, |s| {
                let (sizes, k, p) = Analysis::measure_ordered(
                    Kind::Certificate,
                    d,
                    n,
                    edges,
                    opts.keeps_pattern(Kind::Certificate),
                    perm,
                    &mut s,
                )?;
                (kept[2], peaks[2]) = (k, p);
                Ok(sizes)
            })?,
        };
        // Not held (Jacobi or no preconditioner): the chordal initialization analyses L(G~rho) in
        // its own scope; measure that analysis once here so that the fit below is exact.
        let rot_sizes = match &rot {
            Some(r) => r.sizes(),
            None => in_scope!(arena, |s| {
                let (k, p) = (&mut kept[1], &mut peaks[1]);
                Ok(measured(Kind::Rotational, graph, opts, &mut s, k, p)?.sizes())
            })?,
        };
        let sizes = [t.sizes(), rot_sizes, cert_sizes];
        let fp = Footprint::new(d, n, opts, sizes, kept, peaks, order).lending(lent.is_some());
        // The limit covers the whole arena: what was in use before this solve counts too.
        let limit = opts.memory_limit.saturating_sub(in_use_before.bytes());
        let Some(r_top) = fp.fit(opts.r_max, avail, limit) else {
            return Err(out_of_memory(fp.total(opts.first_rank(d)), avail));
        };
        Ok(Persistent {
            d,
            n,
            edges,
            trans: t,
            rot,
            cert,
            cert_sizes,
            y: arena.f64s(r_top * d * n)?,
            lambda: arena.f64s(n * d * d)?,
            jacobi: arena.f64s(fp.jacobi_len())?,
            r_top,
            rot_sizes,
        })
    }

    /// Sizes of the three factors (translational, rotational, certificate).
    pub fn factor_sizes(&self) -> [FactorSizes; 3] {
        [self.trans.sizes(), self.rot_sizes, self.cert_sizes]
    }

    /// Y0 at rank r0: the chordal relaxation (through a rotational factor) lifted to rank r0, or a
    /// random point; then the amplification bound, the preconditioner's regularization and the
    /// Jacobi diagonal. Each in a scope of `arena`.
    pub fn initialize(
        &mut self,
        opts: &Options,
        arena: &mut Arena<'_>,
    ) -> Result<Initialized, SolveError> {
        let (d, n, edges) = (self.d, self.n, self.edges);
        // The data matrices first: a disconnected graph fails here, before any other numeric work.
        let trans = &self.trans;
        let out = in_scope!(arena, |s| {
            let mut dm = data_matrices(trans, d, n, edges, d, &mut s)?;
            let buf = s.f64s(2 * d * n)?;
            let amplification = dm.amplification_bound(&mut buf[..n + d * n])?;
            let shift = if opts.preconditioner == Preconditioner::RegularizedCholesky {
                regularization_shift(d, n, edges, buf)
            } else {
                0.0
            };
            Ok(Initialized {
                amplification,
                shift,
            })
        })?;
        let shape0 = Shape {
            r: opts.first_rank(d),
            d,
            n,
        };
        let y0 = &mut self.y[..shape0.len()];
        let rot = &self.rot;
        in_scope!(arena, |s| {
            match opts.init {
                Initialization::Chordal => {
                    let here;
                    let analysis = match rot {
                        Some(a) => a,
                        None => {
                            here = Analysis::new(Kind::Rotational, d, n, edges, false, &mut s)?;
                            &here
                        }
                    };
                    let mut f = analysis.factor(d, n, &mut s)?;
                    let r = s.f64s(n * d * d)?;
                    chordal_initialization(d, n, edges, &mut f, r)?;
                    // Y0 = [R; 0]: R is d x dn column-major, i.e. shape (d, d, n).
                    lift(r, Shape { r: d, d, n }, shape0.r, y0);
                }
                Initialization::Random(seed) => {
                    let mut rng = Rng::new(seed);
                    random_point(&mut rng, shape0, y0).map_err(OptError::Dense)?;
                }
            }
            Ok(())
        })?;
        if !self.jacobi.is_empty() {
            jacobi_diagonal(edges, self.jacobi);
        }
        Ok(out)
    }
}

/// The data matrices for Q~ products of rank up to `r`, factored in `arena` (a phase's scope).
pub(super) fn data_matrices<'s, 'b, 'g>(
    trans: &Analysis<'s>,
    d: usize,
    n: usize,
    edges: &'g [Edge],
    r: usize,
    arena: &mut Arena<'b>,
) -> Result<DataMatrices<'b, 'g>, SolveError>
where
    's: 'b,
{
    DataMatrices::with_analysis(d, n, edges, trans, r, arena).map_err(|e| match e {
        // The pinned translational Laplacian is singular exactly when the graph is disconnected.
        MatrixError::Sparse(SparseError::NotPositiveDefinite { .. }) => {
            SolveError::Graph(GraphError::Empty)
        }
        other => other.into(),
    })
}

/// The analysis of `kind`, made in `arena`; `kept` receives what it holds there and `peak` the
/// arena's high-water mark above where it started.
fn measured<'b>(
    kind: Kind,
    graph: &Graph<'_>,
    opts: &Options,
    arena: &mut Arena<'b>,
    kept: &mut Req,
    peak: &mut Req,
) -> Result<Analysis<'b>, SolveError> {
    let start = arena.in_use();
    let (d, n, edges) = (graph.d(), graph.n(), graph.edges());
    let a = Analysis::new(kind, d, n, edges, opts.keeps_pattern(kind), arena)?;
    *kept = arena.in_use().minus(start);
    // The arena's mark only grows, so this is the analysis' peak or an earlier, higher one: either
    // way it has fit already.
    *peak = arena.high_water().minus(start);
    Ok(a)
}

/// The typed error for a `need` that `avail` does not hold (the first buffer that is short).
fn out_of_memory(need: Req, avail_bytes: usize) -> SolveError {
    SolveError::OutOfMemory(OutOfMemory {
        buffer: Buffer::Workspace,
        requested: need.bytes(),
        available: avail_bytes,
    })
}
