//! [`Graph`], the validated read-only view the solver works on, and the checks of one edge.

use super::{Edge, Pose, ROTATION_TOLERANCE};
use crate::error::{Buffer, GraphError, Weight};

/// Check one edge's numbers: finite, kappa and tau positive, R~ a rotation within tolerance (and
/// in 3D its quaternion of unit length within tolerance).
pub fn validate_edge(d: usize, index: usize, e: &Edge) -> Result<(), GraphError> {
    if e.q.iter().chain(e.t[..d].iter()).any(|x| !x.is_finite())
        || !e.kappa.is_finite()
        || !e.tau.is_finite()
    {
        return Err(GraphError::NonFinite { edge: index });
    }
    if e.kappa <= 0.0 {
        return Err(GraphError::NonPositiveWeight {
            edge: index,
            weight: Weight::Kappa,
            value: e.kappa,
        });
    }
    if e.tau <= 0.0 {
        return Err(GraphError::NonPositiveWeight {
            edge: index,
            weight: Weight::Tau,
            value: e.tau,
        });
    }
    // The decoded matrix must be a rotation, and in 3D the quaternion itself unit (a non-unit one
    // can still decode to a rotation, e.g. (0, 0, 0, w), but would be read back differently).
    let mut err = rotation_error(d, &e.rotation(d));
    if d == 3 {
        let norm2: f64 = e.q.iter().map(|x| x * x).sum();
        err = err.max(libm::fabs(norm2 - 1.0));
    }
    if err > ROTATION_TOLERANCE {
        return Err(GraphError::NotRotation {
            edge: index,
            error: err,
        });
    }
    Ok(())
}

/// max(||R^T R - I||_max, |det R - 1|) for a column-major d x d matrix (NaN-safe: NaN gives infinity).
pub fn rotation_error(d: usize, r: &[f64; 9]) -> f64 {
    let mut err: f64 = 0.0;
    for a in 0..d {
        for b in 0..d {
            let mut s = 0.0;
            for k in 0..d {
                s += r[a * d + k] * r[b * d + k];
            }
            let target = if a == b { 1.0 } else { 0.0 };
            let e = libm::fabs(s - target);
            err = if e.is_nan() {
                f64::INFINITY
            } else {
                err.max(e)
            };
        }
    }
    let det = if d == 2 {
        r[0] * r[3] - r[2] * r[1]
    } else {
        r[0] * (r[4] * r[8] - r[7] * r[5]) - r[3] * (r[1] * r[8] - r[7] * r[2])
            + r[6] * (r[1] * r[5] - r[4] * r[2])
    };
    let e = libm::fabs(det - 1.0);
    if e.is_nan() {
        f64::INFINITY
    } else {
        err.max(e)
    }
}

/// A validated measurement graph: the read-only view the solver works on.
#[derive(Clone, Copy, Debug)]
pub struct Graph<'a> {
    d: usize,
    n: usize,
    edges: &'a [Edge],
    ids: &'a [u64],
    poses: &'a [Option<Pose>],
}

impl<'a> Graph<'a> {
    /// Validate and wrap. `ids` is either empty (ids are the dense indices) or of length n;
    /// `poses` is either empty or of length n.
    pub fn new(
        d: usize,
        n: usize,
        edges: &'a [Edge],
        ids: &'a [u64],
        poses: &'a [Option<Pose>],
    ) -> Result<Self, GraphError> {
        if d != 2 && d != 3 {
            return Err(GraphError::Dimension {
                expected: 0,
                found: d.min(255) as u8,
            });
        }
        if edges.is_empty() {
            return Err(GraphError::Empty);
        }
        if n >= u32::MAX as usize {
            return Err(GraphError::TooManyVertices { n });
        }
        if !ids.is_empty() && ids.len() != n {
            return Err(GraphError::Capacity {
                buffer: Buffer::Vertices,
                capacity: ids.len(),
            });
        }
        if !poses.is_empty() && poses.len() != n {
            return Err(GraphError::Capacity {
                buffer: Buffer::Poses,
                capacity: poses.len(),
            });
        }
        for (index, e) in edges.iter().enumerate() {
            for v in [e.i, e.j] {
                if v as usize >= n {
                    return Err(GraphError::VertexOutOfRange {
                        edge: index,
                        vertex: v,
                        n,
                    });
                }
            }
            if e.i == e.j {
                let vertex = ids.get(e.i as usize).copied().unwrap_or(e.i as u64);
                return Err(GraphError::SelfLoop {
                    edge: index,
                    vertex,
                });
            }
            validate_edge(d, index, e)?;
        }
        Ok(Graph {
            d,
            n,
            edges,
            ids,
            poses,
        })
    }

    /// Dimension d (2 or 3).
    pub fn d(&self) -> usize {
        self.d
    }
    /// Number of poses n.
    pub fn n(&self) -> usize {
        self.n
    }
    /// Number of measurements m.
    pub fn m(&self) -> usize {
        self.edges.len()
    }
    /// The measurements.
    pub fn edges(&self) -> &'a [Edge] {
        self.edges
    }
    /// Original id of dense vertex `k`.
    pub fn id(&self, k: usize) -> u64 {
        self.ids.get(k).copied().unwrap_or(k as u64)
    }
    /// Initial guess for dense vertex `k`, if the input had one.
    pub fn initial_pose(&self, k: usize) -> Option<Pose> {
        self.poses.get(k).copied().flatten()
    }
    /// Range (min, max) of kappa and of tau over the edges.
    pub fn weight_ranges(&self) -> ((f64, f64), (f64, f64)) {
        let mut k = (f64::INFINITY, f64::NEG_INFINITY);
        let mut t = (f64::INFINITY, f64::NEG_INFINITY);
        for e in self.edges {
            k = (k.0.min(e.kappa), k.1.max(e.kappa));
            t = (t.0.min(e.tau), t.1.max(e.tau));
        }
        (k, t)
    }
}
