//! The g2o writer: `VERTEX_*` estimates and `EDGE_*` measurements, one fixed line buffer per line.

use core::fmt::{self, Write as _};

use embedded_io::{Error as _, Write};

use super::{TAG_EDGE_SE2, TAG_EDGE_SE3, TAG_VERTEX_SE2, TAG_VERTEX_SE3};
use crate::graph::{Edge, Graph, Pose};

/// Why writing failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WriteError {
    /// The byte sink failed (its error kind).
    Io(embedded_io::ErrorKind),
    /// The byte sink accepted zero bytes of a non-empty write.
    WriteZero,
    /// A line did not fit the writer's fixed line buffer (cannot happen for finite numbers).
    Format,
    /// Dimension other than 2 or 3.
    Dimension { found: usize },
    /// A pose slice whose length is not the graph's vertex count.
    PoseCount { expected: usize, found: usize },
}

impl fmt::Display for WriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WriteError::Io(kind) => write!(f, "write failed: {kind:?}"),
            WriteError::WriteZero => f.write_str("write failed: sink accepted no bytes"),
            WriteError::Format => f.write_str("line too long for the writer's buffer"),
            WriteError::Dimension { found } => write!(f, "dimension {found} is not 2 or 3"),
            WriteError::PoseCount { expected, found } => {
                write!(f, "{found} poses given for {expected} vertices")
            }
        }
    }
}

/// Bytes of the writer's line buffer: 31 fields of at most 25 bytes each, with room to spare.
const OUT_LINE: usize = 1024;

/// One output line assembled in a fixed buffer, so each line is a single `write_all`.
struct OutLine {
    buf: [u8; OUT_LINE],
    len: usize,
}

impl OutLine {
    /// An empty line.
    fn new() -> Self {
        OutLine {
            buf: [0; OUT_LINE],
            len: 0,
        }
    }

    /// Append ` x`, shortest round-trip form; exponent form outside [1e-5, 1e16) to stay short.
    fn num(&mut self, x: f64) -> fmt::Result {
        let a = libm::fabs(x);
        if x == 0.0 || (1e-5..1e16).contains(&a) {
            write!(self, " {x}")
        } else {
            write!(self, " {x:e}")
        }
    }

    /// Append ` x` for each number.
    fn nums(&mut self, xs: &[f64]) -> fmt::Result {
        xs.iter().try_for_each(|&x| self.num(x))
    }

    /// Terminate the line and send it.
    fn send<W: Write>(&mut self, w: &mut W) -> Result<(), WriteError> {
        self.write_str("\n").map_err(|_| WriteError::Format)?;
        write_all(w, self.buf.get(..self.len).unwrap_or(&[]))
    }
}

impl fmt::Write for OutLine {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let b = s.as_bytes();
        let end = self.len.checked_add(b.len()).ok_or(fmt::Error)?;
        let dst = self.buf.get_mut(self.len..end).ok_or(fmt::Error)?;
        dst.copy_from_slice(b);
        self.len = end;
        Ok(())
    }
}

/// `write_all` that reports a zero-length write as an error instead of panicking.
fn write_all<W: Write>(w: &mut W, mut bytes: &[u8]) -> Result<(), WriteError> {
    while !bytes.is_empty() {
        match w.write(bytes) {
            Ok(0) => return Err(WriteError::WriteZero),
            Ok(n) => bytes = bytes.get(n..).unwrap_or(&[]),
            Err(e) => return Err(WriteError::Io(e.kind())),
        }
    }
    Ok(())
}

/// Check a dimension for the writer.
fn check_d(d: usize) -> Result<(), WriteError> {
    if d == 2 || d == 3 {
        Ok(())
    } else {
        Err(WriteError::Dimension { found: d })
    }
}

/// Write `VERTEX_SE2 id x y theta` or `VERTEX_SE3:QUAT id x y z qx qy qz qw`.
pub fn write_vertex<W: Write>(w: &mut W, d: usize, id: u64, pose: &Pose) -> Result<(), WriteError> {
    check_d(d)?;
    let mut line = OutLine::new();
    let res = if d == 2 {
        let theta = libm::atan2(pose.q[1], pose.q[0]);
        write!(line, "{TAG_VERTEX_SE2} {id}")
            .and_then(|_| line.nums(&[pose.t[0], pose.t[1], theta]))
    } else {
        let q = pose.q;
        write!(line, "{TAG_VERTEX_SE3} {id}")
            .and_then(|_| line.nums(&pose.t))
            .and_then(|_| line.nums(&q))
    };
    res.map_err(|_| WriteError::Format)?;
    line.send(w)
}

/// Write one edge with an isotropic information matrix that [`read_g2o`](super::read_g2o) maps back to its kappa
/// and tau (2D: I33 = kappa, translation tau*I; 3D: rotation 2*kappa*I, translation tau*I).
pub fn write_edge<W: Write>(
    w: &mut W,
    d: usize,
    id_i: u64,
    id_j: u64,
    e: &Edge,
) -> Result<(), WriteError> {
    check_d(d)?;
    let mut line = OutLine::new();
    let (k, t) = (e.kappa, e.tau);
    let res = if d == 2 {
        let theta = libm::atan2(e.q[1], e.q[0]);
        write!(line, "{TAG_EDGE_SE2} {id_i} {id_j}")
            .and_then(|_| line.nums(&[e.t[0], e.t[1], theta, t, 0.0, 0.0, t, 0.0, k]))
    } else {
        let q = e.q;
        let k2 = 2.0 * k;
        #[rustfmt::skip]
        let info = [
            t, 0.0, 0.0, 0.0, 0.0, 0.0,
               t,   0.0, 0.0, 0.0, 0.0,
                    t,   0.0, 0.0, 0.0,
                         k2,  0.0, 0.0,
                              k2,  0.0,
                                   k2,
        ];
        write!(line, "{TAG_EDGE_SE3} {id_i} {id_j}")
            .and_then(|_| line.nums(&e.t))
            .and_then(|_| line.nums(&q))
            .and_then(|_| line.nums(&info))
    };
    res.map_err(|_| WriteError::Format)?;
    line.send(w)
}

/// Write a graph: vertex lines (from `poses`, indexed by dense vertex, or the graph's initial
/// guesses where it has them when `poses` is `None`), then the edges if `edges` is set; flushes.
pub fn write_g2o<W: Write>(
    w: &mut W,
    graph: &Graph<'_>,
    poses: Option<&[Pose]>,
    edges: bool,
) -> Result<(), WriteError> {
    let d = graph.d();
    check_d(d)?;
    match poses {
        Some(p) => {
            if p.len() != graph.n() {
                return Err(WriteError::PoseCount {
                    expected: graph.n(),
                    found: p.len(),
                });
            }
            for (k, pose) in p.iter().enumerate() {
                write_vertex(w, d, graph.id(k), pose)?;
            }
        }
        None => {
            for k in 0..graph.n() {
                if let Some(pose) = graph.initial_pose(k) {
                    write_vertex(w, d, graph.id(k), &pose)?;
                }
            }
        }
    }
    if edges {
        for e in graph.edges() {
            write_edge(w, d, graph.id(e.i as usize), graph.id(e.j as usize), e)?;
        }
    }
    w.flush().map_err(|e| WriteError::Io(e.kind()))
}
