//! Construct and initialize: the data matrices, the two further factors and every buffer of one
//! solve, carved from the arena in the order [`crate::plan`] replays; then the starting point Y0.

use super::{Initialization, Options, SolveError};
use crate::certificate::EigScratch;
use crate::chordal::chordal_initialization;
use crate::error::GraphError;
use crate::graph::{Edge, Graph};
use crate::matrices::{DataMatrices, Factor, FactorSizes, Kind, MatrixError};
use crate::sparse::SparseError;
use crate::stiefel::{lift, random_point, Rng, Shape};
use crate::trust_region::{OptError, RtrScratch};
use crate::workspace::Arena;

/// Everything one connected solve holds.
pub(super) struct Buffers<'a, 'g> {
    /// Q~ products and translation recovery (factor of the translational Laplacian).
    pub dm: DataMatrices<'a, 'g>,
    /// The rotational factor: chordal initialization, then the preconditioner.
    pub rotf: Factor<'a>,
    /// The certificate factor.
    pub cert: Factor<'a>,
    /// The staircase point (r_max * dn).
    pub y: &'a mut [f64],
    /// A second point (r_max * dn): lifting, and scratch before the staircase.
    pub y2: &'a mut [f64],
    /// Y Q~ (r_max * dn).
    pub yq: &'a mut [f64],
    /// Lambda blocks (n d^2).
    pub lambda: &'a mut [f64],
    /// Rotations (d x dn).
    pub rot: &'a mut [f64],
    /// Translations (n x d).
    pub trans: &'a mut [f64],
    /// The Jacobi diagonal (n).
    pub jacobi: &'a mut [f64],
    /// Trust-region scratch.
    pub rtr: RtrScratch<'a>,
    /// Eigen-solver scratch.
    pub eig: EigScratch<'a>,
}

impl<'a, 'g> Buffers<'a, 'g> {
    /// Build and factor the data matrices, analyse the rotational and certificate factors, and
    /// carve the vectors. The order of the allocations is the plan's.
    #[inline(always)]
    pub fn new(
        graph: &Graph<'g>,
        opts: &Options,
        arena: &mut Arena<'a>,
    ) -> Result<Self, SolveError> {
        let (d, n, edges) = (graph.d(), graph.n(), graph.edges());
        let r_max = opts.r_max;
        let dm = DataMatrices::new(graph, r_max, arena).map_err(|e| match e {
            // The pinned translational Laplacian is singular exactly when the graph is disconnected.
            MatrixError::Sparse(SparseError::NotPositiveDefinite { .. }) => {
                SolveError::Graph(GraphError::Empty)
            }
            other => other.into(),
        })?;
        let rotf = Factor::new(Kind::Rotational, d, n, edges, r_max, arena)?;
        let cert = Factor::new(Kind::Certificate, d, n, edges, 1, arena)?;
        let len = r_max * d * n;
        Ok(Buffers {
            dm,
            rotf,
            cert,
            y: arena.f64s(len)?,
            y2: arena.f64s(len)?,
            yq: arena.f64s(len)?,
            lambda: arena.f64s(n * d * d)?,
            rot: arena.f64s(n * d * d)?,
            trans: arena.f64s(n * d)?,
            jacobi: arena.f64s(n)?,
            rtr: RtrScratch::new(r_max, d, n, arena)?,
            eig: EigScratch::new(d, n, opts.eig_block_size, arena)?,
        })
    }

    /// Sizes of the three factors (translational, rotational, certificate).
    pub fn factor_sizes(&self) -> [FactorSizes; 3] {
        [
            self.dm.translational.sizes(),
            self.rotf.sizes(),
            self.cert.sizes(),
        ]
    }

    /// Y0 at rank r0 (before the rotational factor becomes the preconditioner): the chordal
    /// relaxation (through the rotational factor and `rot`) lifted to rank r0, or a random point.
    #[inline(always)]
    pub fn initialize(
        &mut self,
        opts: &Options,
        d: usize,
        n: usize,
        edges: &[Edge],
    ) -> Result<(), SolveError> {
        let shape0 = Shape { r: opts.r0, d, n };
        match opts.init {
            Initialization::Chordal => {
                chordal_initialization(d, n, edges, &mut self.rotf, self.rot)?;
                // Y0 = [R; 0]: R is d x dn column-major, i.e. shape (d, d, n).
                lift(
                    self.rot,
                    Shape { r: d, d, n },
                    opts.r0,
                    &mut self.y[..shape0.len()],
                );
            }
            Initialization::Random(seed) => {
                let mut rng = Rng::new(seed);
                random_point(&mut rng, shape0, &mut self.y[..shape0.len()])
                    .map_err(OptError::Dense)?;
            }
        }
        Ok(())
    }
}
