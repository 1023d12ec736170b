//! Streaming g2o reader and writer: no allocation, no panics, one fixed line buffer.
//!
//! The reader pulls bytes from any [`embedded_io::Read`], splits them into lines inside a caller
//! buffer and feeds each measurement into a [`GraphStorage`](crate::GraphStorage) (edges with `push_edge`, `VERTEX_*`
//! initial guesses with `set_pose`); the caller then calls [`GraphStorage::finish`](crate::GraphStorage::finish). Weights follow
//! the SE-Sync convention (see [`edge_weights_2d`] and [`edge_weights_3d`]).
//!
//! Field indices in errors count the tag as field 0, so in `EDGE_SE2 i j ...` the id `i` is field 1.

mod reader;
mod writer;

pub use crate::graph::rotation::{
    quaternion_to_rotation, rotation_2d, rotation_to_quaternion, unit_quaternion,
};
pub use reader::{
    edge_information_2d, edge_information_3d, edge_weights_2d, edge_weights_3d, parse_line,
    read_g2o, EdgeInformation, LineWarnings, ReadOptions, ReadSummary,
};
pub use writer::{write_edge, write_g2o, write_vertex, WriteError};

/// The I/O traits the reader and writer use, re-exported so callers implement the same version.
pub use embedded_io;

/// Line buffer size that fits every line of the public benchmark files (longest is 313 bytes).
pub const DEFAULT_LINE_CAPACITY: usize = 512;

/// Tag of a planar relative-pose measurement.
pub const TAG_EDGE_SE2: &str = "EDGE_SE2";
/// Tag of a 3D relative-pose measurement with a quaternion.
pub const TAG_EDGE_SE3: &str = "EDGE_SE3:QUAT";
/// Tag of a planar initial guess.
pub const TAG_VERTEX_SE2: &str = "VERTEX_SE2";
/// Tag of a 3D initial guess with a quaternion.
pub const TAG_VERTEX_SE3: &str = "VERTEX_SE3:QUAT";
/// Tag of a gauge fix, `FIX id [id ...]`: SE-Sync's gauge is free, so it is checked and skipped.
pub const TAG_FIX: &str = "FIX";

/// Standard g2o tags that do not change the SE-Sync model: recognized and skipped (counted in
/// [`ReadSummary::ignored_tags`]) without [`ReadOptions::skip_unknown`]. `FIX` (a gauge fix; its ids
/// are checked), `ROBOTLASER1` (raw laser data attached to a pose), `PARAMS_SE3OFFSET` (a sensor
/// offset, used only by `*_OFFSET` edges, which stay unknown tags). Any other tag is unknown.
pub const IGNORED_TAGS: &[&str] = &[TAG_FIX, "ROBOTLASER1", "PARAMS_SE3OFFSET"];

/// Whether a line's first token is one of [`IGNORED_TAGS`] (for hosts that pre-scan files).
pub fn is_ignored_tag(tag: &[u8]) -> bool {
    IGNORED_TAGS.iter().any(|t| t.as_bytes() == tag)
}
