//! The measurement graph (Section 3.2): edges (i, j, R~_ij, t~_ij, kappa_ij, tau_ij) over n poses in SE(d).
//!
//! All storage is borrowed from the caller: [`GraphStorage`] builds a graph into caller slices (a
//! `static` buffer on firmware, a `Vec` on a host) and [`Graph`] is the validated, read-only view the
//! solver works on. Vertex ids in files are arbitrary `u64`; dense indices are the ranks of the ids in
//! increasing order, and `ids` keeps the map so results can be written back with the original ids.

mod components;
pub mod rotation;
mod storage;
mod view;

pub use components::{connected_components, extract_component};
pub use rotation::{pack_rotation, unpack_rotation};
pub use storage::{id_table_len, GraphStorage};
pub use view::{rotation_error, validate_edge, Graph};

/// Largest supported dimension.
pub const MAX_D: usize = 3;

/// Rotations must satisfy ||R^T R - I||_max <= this and |det R - 1| <= this.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// One relative measurement x~_ij = (t~_ij, R~_ij) of x_i^{-1} x_j with weights (10), stored in
/// 80 bytes: R~_ij packed as four numbers ([`pack_rotation`]: the first column in 2D, the unit
/// quaternion in 3D), decoded where a product needs it ([`Edge::rotation`]).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Edge {
    /// Dense index of the tail pose.
    pub i: u32,
    /// Dense index of the head pose.
    pub j: u32,
    /// R~_ij packed: 2D (cos, sin, 0, 0), 3D the unit quaternion (qx, qy, qz, qw).
    pub q: [f64; 4],
    /// t~_ij (only the first d entries are used).
    pub t: [f64; 3],
    /// Rotational concentration kappa_ij > 0.
    pub kappa: f64,
    /// Translational precision tau_ij > 0.
    pub tau: f64,
}

impl Edge {
    /// An all-zero placeholder for filling caller buffers (not a valid measurement).
    pub const ZERO: Edge = Edge {
        i: 0,
        j: 0,
        q: [0.0; 4],
        t: [0.0; 3],
        kappa: 0.0,
        tau: 0.0,
    };

    /// The measurement with R~_ij given as a matrix (column-major, leading dimension d), packed
    /// ([`pack_rotation`]); [`Graph::new`] checks that it decodes to a rotation.
    pub fn new(d: usize, i: u32, j: u32, r: &[f64; 9], t: [f64; 3], kappa: f64, tau: f64) -> Edge {
        Edge {
            i,
            j,
            q: pack_rotation(d, r),
            t,
            kappa,
            tau,
        }
    }

    /// R~_ij for dimension `d`, column-major with leading dimension d (decoded from `q`).
    #[inline]
    pub fn rotation(&self, d: usize) -> [f64; 9] {
        unpack_rotation(d, &self.q)
    }
}

/// A pose (R, t) in SE(d), 56 bytes, its rotation packed as an edge's is ([`pack_rotation`]).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Pose {
    /// R packed: 2D (cos, sin, 0, 0), 3D the unit quaternion (qx, qy, qz, qw).
    pub q: [f64; 4],
    /// Translation (only the first d entries are used).
    pub t: [f64; 3],
}

impl Pose {
    /// The 3D identity (qw = 1); also a placeholder for filling output buffers of either
    /// dimension. [`Pose::identity`] gives the identity of a given dimension.
    pub const IDENTITY: Pose = Pose {
        q: [0.0, 0.0, 0.0, 1.0],
        t: [0.0; 3],
    };

    /// The identity for dimension `d`.
    pub fn identity(d: usize) -> Pose {
        let q = if d == 2 {
            [1.0, 0.0, 0.0, 0.0]
        } else {
            [0.0, 0.0, 0.0, 1.0]
        };
        Pose { q, t: [0.0; 3] }
    }

    /// The pose with R given as a matrix (column-major, leading dimension d), packed.
    pub fn new(d: usize, r: &[f64; 9], t: [f64; 3]) -> Pose {
        Pose {
            q: pack_rotation(d, r),
            t,
        }
    }

    /// R for dimension `d`, column-major with leading dimension d (decoded from `q`).
    #[inline]
    pub fn rotation(&self, d: usize) -> [f64; 9] {
        unpack_rotation(d, &self.q)
    }
}
