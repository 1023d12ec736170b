//! SE-Sync for onboard computers: certifiably correct pose-graph optimization, `no_std`, no allocator.
//!
//! The pipeline, in module order: [`graph`] (measurements, read by [`g2o`]) -> [`workspace`] / `plan`
//! (all memory sized up front) -> `matrices` (the data matrices of Section 4.1) -> [`sparse`]
//! (preallocated sparse Cholesky) -> `stiefel` (the manifold of Section 5.1) -> `trust_region` ->
//! `staircase` -> `certificate` -> `rounding` -> `translations`, all driven by `solver`.
//!
//! # Example: a firmware-style solve
//!
//! Fixed buffers for the graph, the g2o stream through the core's reader, a plan, one arena of
//! exactly the plan's size, the solve, and the certificate (as the Cortex-M7 image does, with
//! `static` buffers instead of these arrays):
//!
//! ```
//! # fn main() -> Result<(), String> {
//! # let e = |e: &dyn core::fmt::Debug| format!("{e:?}");
//! use sesync_core::g2o::{read_g2o, ReadOptions, DEFAULT_LINE_CAPACITY};
//! use sesync_core::graph::{id_table_len, Edge, GraphStorage, Pose};
//! use sesync_core::plan::Plan;
//! use sesync_core::solver::{solve, Options, Status};
//! use sesync_core::Arena;
//!
//! const N: usize = 64; // vertex capacity
//! const M: usize = 80; // edge capacity
//! let bytes: &[u8] = include_bytes!("../../fixtures/grid2d_s8.g2o");
//! let (mut edges, mut ids) = ([Edge::ZERO; M], [0u64; N]);
//! let mut table = [0u32; id_table_len(N)];
//! let mut line = [0u8; DEFAULT_LINE_CAPACITY];
//! let mut storage = GraphStorage::new(&mut edges, &mut ids, &mut [], &mut table).map_err(|x| e(&x))?;
//! read_g2o(bytes, &mut line, &mut storage, &ReadOptions::default()).map_err(|x| e(&x))?;
//! let graph = storage.finish().map_err(|x| e(&x))?;
//!
//! // Firmware defaults (rank d); a larger r_max climbs only as high as the arena holds.
//! let opts = Options::firmware(graph.d());
//! // The plan, in scratch (on a target: the same static arena, before the solve).
//! let need = Plan::scratch_req(graph.d(), graph.n(), graph.m());
//! let mut sf = vec![0.0; need.buffer_len()];
//! let mut scratch = Arena::new(&mut sf);
//! let plan = Plan::compute(&graph, &opts, &mut scratch, &mut []).map_err(|x| e(&x))?;
//! // An arena of exactly the plan (a `static` sized from `firmware-sim plan` on a target).
//! let mut f = vec![0.0; plan.total.buffer_len()];
//! let mut arena = Arena::new(&mut f);
//! let mut poses = [Pose::IDENTITY; N];
//! let (report, _) =
//!     solve(&graph, &opts, &mut arena, &mut [], &mut poses, &mut []).map_err(|x| e(&x))?;
//!
//! // The certificate: proven globally optimal within the gap it allows, with a true bound.
//! assert_eq!(report.status, Status::GloballyOptimal);
//! assert!(report.certified && report.lower_bound <= report.cost);
//! assert!(report.cost - report.lower_bound <= report.allowed_gap);
//! assert_eq!(arena.high_water().bytes(), plan.total.bytes()); // the plan was exact
//! # Ok(())
//! # }
//! ```
#![no_std]
#![forbid(unsafe_code)]
// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops mirror the paper's and CSparse's notation in the numeric kernels.
#![allow(clippy::needless_range_loop)]

#[macro_use]
mod widths;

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
