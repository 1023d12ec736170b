//! The SE-Sync data matrices (Section 4.1, Appendix B), kept sparse, and the products built on them.
//!
//! Storage conventions: symmetric matrices are assembled as their upper triangle in CSC (the form
//! the sparse LDL^T takes). The translational gauge is fixed by *pinning* vertex [`PIN`]: its row and
//! column of L(W^tau) are replaced by the identity, which decouples it and leaves the reduced
//! Laplacian A Omega A^T (38a) on the other vertices, so the same pattern serves every solve.
//!
//! Products with Q~ (23) are evaluated edge by edge without forming Q~: the connection Laplacian part
//! from the measurements directly, the translational part T~^T Omega^1/2 Pi Omega^1/2 T~ (23c) with Pi
//! from the cached factor (38b): two passes over the edges around one multi-RHS sparse solve.

mod analysis;
mod certificate_matrix;
mod data;
mod factor;
mod floors;
mod incidence;
mod laplacian;
mod pattern;

pub use analysis::Analysis;
pub use certificate_matrix::{
    fill_certificate, fill_certificate_abs_terms, fill_certificate_eps,
    fill_certificate_with_errors, CertificateData,
};
pub use data::{objective, DataMatrices};
pub use factor::{worse, Factor, FactorSizes, RowFloors};
pub use incidence::{
    omega_diagonal, reduced_incidence, reduced_incidence_req, t_tilde, t_tilde_req,
};
pub use laplacian::{
    connection_laplacian_lambda_max, connection_laplacian_norm_bound, connection_laplacian_product,
    fill_rotational, fill_rotational_pinned, fill_translational,
};
pub use pattern::{
    build_pattern, kind_dim, pattern_bound, pattern_req, pose_pattern, Kind, Pattern, Positions,
};

use crate::error::GraphError;
use crate::sparse::SparseError;
use crate::workspace::OutOfMemory;

/// The vertex whose translation (and, for the chordal initialization, rotation) is pinned.
pub const PIN: usize = 0;

/// Errors while building or using the data matrices.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum MatrixError {
    /// A sparse routine failed (out of memory, or a factorization that must succeed did not).
    Sparse(SparseError),
    /// The graph is unusable (e.g. disconnected where a connected one is needed).
    Graph(GraphError),
}

impl From<SparseError> for MatrixError {
    fn from(e: SparseError) -> Self {
        MatrixError::Sparse(e)
    }
}
impl From<OutOfMemory> for MatrixError {
    fn from(e: OutOfMemory) -> Self {
        MatrixError::Sparse(e.into())
    }
}
