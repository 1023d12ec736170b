//! Writing generated graphs as g2o: vertex and edge lines whose information matrices give back
//! the weights exactly.

use std::io::{self, Write};

use sesync_core::graph::Edge;

use super::lattice::{cube, CubeParams};
use super::noise::Frame;

/// Unit quaternion (qx, qy, qz, qw) with qw >= 0 of a column-major 3x3 rotation, by Shepperd's
/// method (the largest of |qw|, |qx|, |qy|, |qz| is computed from the diagonal, the rest from
/// off-diagonal sums/differences divided by it).
pub fn quaternion_from_rotation(r: &[f64; 9]) -> [f64; 4] {
    let m = |row: usize, col: usize| r[col * 3 + row];
    let tr = m(0, 0) + m(1, 1) + m(2, 2);
    let cands = [tr, m(0, 0), m(1, 1), m(2, 2)];
    let mut best = 0;
    for k in 1..4 {
        if cands[k] > cands[best] {
            best = k;
        }
    }
    let q = match best {
        0 => {
            let w = 0.5 * libm::sqrt(1.0 + tr);
            let f = 0.25 / w;
            [
                (m(2, 1) - m(1, 2)) * f,
                (m(0, 2) - m(2, 0)) * f,
                (m(1, 0) - m(0, 1)) * f,
                w,
            ]
        }
        1 => {
            let x = 0.5 * libm::sqrt(1.0 + 2.0 * m(0, 0) - tr);
            let f = 0.25 / x;
            [
                x,
                (m(0, 1) + m(1, 0)) * f,
                (m(0, 2) + m(2, 0)) * f,
                (m(2, 1) - m(1, 2)) * f,
            ]
        }
        2 => {
            let y = 0.5 * libm::sqrt(1.0 + 2.0 * m(1, 1) - tr);
            let f = 0.25 / y;
            [
                (m(0, 1) + m(1, 0)) * f,
                y,
                (m(1, 2) + m(2, 1)) * f,
                (m(0, 2) - m(2, 0)) * f,
            ]
        }
        _ => {
            let z = 0.5 * libm::sqrt(1.0 + 2.0 * m(2, 2) - tr);
            let f = 0.25 / z;
            [
                (m(0, 2) + m(2, 0)) * f,
                (m(1, 2) + m(2, 1)) * f,
                z,
                (m(1, 0) - m(0, 1)) * f,
            ]
        }
    };
    if q[3] < 0.0 {
        q.map(|c| -c)
    } else {
        q
    }
}

/// Angle of a column-major 2x2 rotation.
pub fn angle_2d(r: &[f64; 9]) -> f64 {
    libm::atan2(r[1], r[0])
}

fn write_nums<W: Write>(out: &mut W, xs: &[f64]) -> io::Result<()> {
    for x in xs {
        // Rust's Display for f64 prints the shortest string that parses back to the same value.
        write!(out, " {x}")?;
    }
    Ok(())
}

/// Write one measurement as a g2o line whose information matrix gives back exactly `kappa` and
/// `tau` under the SE-Sync convention:
/// * 2D `EDGE_SE2 i j dx dy dtheta I11 I12 I13 I22 I23 I33` with I = diag(tau, tau, kappa)
///   (kappa = I33, tau = 2 / tr(inv(translational block)));
/// * 3D `EDGE_SE3:QUAT i j tx ty tz qx qy qz qw` + the 21-entry row-major upper triangle of
///   I = diag(tau I3, 2 kappa I3) (translation first; kappa = 3 / (2 tr(inv(rotational block))),
///   tau = 3 / tr(inv(translational block))).
pub fn write_g2o_edge<W: Write>(out: &mut W, d: usize, e: &Edge) -> io::Result<()> {
    if d == 2 {
        write!(out, "EDGE_SE2 {} {}", e.i, e.j)?;
        write_nums(
            out,
            &[
                e.t[0],
                e.t[1],
                libm::atan2(e.q[1], e.q[0]),
                e.tau,
                0.0,
                0.0,
                e.tau,
                0.0,
                e.kappa,
            ],
        )?;
    } else {
        write!(out, "EDGE_SE3:QUAT {} {}", e.i, e.j)?;
        let q = e.q;
        write_nums(out, &[e.t[0], e.t[1], e.t[2], q[0], q[1], q[2], q[3]])?;
        let diag = [
            e.tau,
            e.tau,
            e.tau,
            2.0 * e.kappa,
            2.0 * e.kappa,
            2.0 * e.kappa,
        ];
        let mut info = Vec::with_capacity(21);
        for (r, &dr) in diag.iter().enumerate() {
            for c in r..6 {
                info.push(if r == c { dr } else { 0.0 });
            }
        }
        write_nums(out, &info)?;
    }
    writeln!(out)
}

/// Write `VERTEX_SE2 id x y theta` or `VERTEX_SE3:QUAT id x y z qx qy qz qw`.
pub fn write_g2o_vertex<W: Write>(out: &mut W, d: usize, id: usize, p: &Frame) -> io::Result<()> {
    if d == 2 {
        write!(out, "VERTEX_SE2 {id}")?;
        write_nums(out, &[p.t[0], p.t[1], angle_2d(&p.r)])?;
    } else {
        write!(out, "VERTEX_SE3:QUAT {id}")?;
        let q = quaternion_from_rotation(&p.r);
        write_nums(out, &[p.t[0], p.t[1], p.t[2], q[0], q[1], q[2], q[3]])?;
    }
    writeln!(out)
}

/// Write a whole graph in g2o: the `vertices` (if given, vertex k with id k) first, then the edges
/// in order (vertex ids are the dense indices).
pub fn write_g2o<W: Write>(
    mut out: W,
    d: usize,
    edges: &[Edge],
    vertices: Option<&[Frame]>,
) -> io::Result<()> {
    assert!(d == 2 || d == 3, "g2o writer supports d = 2, 3");
    if let Some(vs) = vertices {
        for (k, p) in vs.iter().enumerate() {
            write_g2o_vertex(&mut out, d, k, p)?;
        }
    }
    for e in edges {
        write_g2o_edge(&mut out, d, e)?;
    }
    out.flush()
}

/// Generate the cube for `params` and write its edges as g2o (no vertex lines; use
/// [`write_g2o`]`(out, cube.d, &cube.edges, Some(&cube.truth))` for the ground truth as well).
pub fn write_cube_g2o<W: Write>(params: &CubeParams, out: W) -> io::Result<()> {
    let c = cube(params);
    write_g2o(out, c.d, &c.edges, None)
}
