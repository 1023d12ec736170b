//! Errors that prevent producing an estimate at all, and their conversions from the stages' errors.

use crate::chordal::ChordalError;
use crate::error::GraphError;
use crate::matrices::MatrixError;
use crate::sparse::SparseError;
use crate::trust_region::OptError;
use crate::workspace::OutOfMemory;

/// Errors that prevent producing an estimate at all.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SolveError {
    /// Options out of range (which field, as a short name).
    BadOptions(&'static str),
    /// Workspace too small.
    OutOfMemory(OutOfMemory),
    /// A sparse routine failed unexpectedly.
    Sparse(SparseError),
    /// The graph is unusable.
    Graph(GraphError),
    /// Bad numbers reached the optimizer.
    Numerical(OptError),
    /// The output buffer is too short.
    Output { needed: usize, found: usize },
}

impl From<OutOfMemory> for SolveError {
    fn from(e: OutOfMemory) -> Self {
        SolveError::OutOfMemory(e)
    }
}
impl From<MatrixError> for SolveError {
    fn from(e: MatrixError) -> Self {
        match e {
            MatrixError::Sparse(SparseError::OutOfMemory {
                buffer,
                requested,
                available,
            }) => SolveError::OutOfMemory(OutOfMemory {
                buffer,
                requested,
                available,
            }),
            MatrixError::Sparse(s) => SolveError::Sparse(s),
            MatrixError::Graph(g) => SolveError::Graph(g),
        }
    }
}
impl From<SparseError> for SolveError {
    fn from(e: SparseError) -> Self {
        MatrixError::Sparse(e).into()
    }
}
impl From<OptError> for SolveError {
    fn from(e: OptError) -> Self {
        SolveError::Numerical(e)
    }
}
impl From<ChordalError> for SolveError {
    fn from(e: ChordalError) -> Self {
        match e {
            ChordalError::Sparse(s) => SolveError::Sparse(s),
            ChordalError::Dense(d) => SolveError::Numerical(OptError::Dense(d)),
        }
    }
}
