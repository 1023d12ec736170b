//! SE-Sync for onboard computers: certifiably correct pose-graph optimization, `no_std`, no allocator.
//!
//! The pipeline, in module order: [`graph`] (measurements, read by [`g2o`]) -> [`workspace`] / `plan`
//! (all memory sized up front) -> `matrices` (the data matrices of Section 4.1) -> [`sparse`]
//! (preallocated sparse Cholesky) -> `stiefel` (the manifold of Section 5.1) -> `trust_region` ->
//! `staircase` -> `certificate` -> `rounding` -> `translations`, all driven by `solver`.
#![no_std]
#![forbid(unsafe_code)]
// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops mirror the paper's and CSparse's notation in the numeric kernels.
#![allow(clippy::needless_range_loop)]

pub mod certificate;
pub mod chordal;
pub mod dense;
pub mod error;
pub mod g2o;
pub mod graph;
pub mod matrices;
pub mod plan;
pub mod problem;
pub mod rounding;
pub mod solver;
pub mod sparse;
pub mod staircase;
pub mod stiefel;
pub mod translations;
pub mod trust_region;
pub mod workspace;

pub use error::{Buffer, GraphError, ParseError, ParseErrorKind, Weight};
pub use graph::{Edge, Graph, GraphStorage, Pose};
pub use workspace::{Arena, Req};
