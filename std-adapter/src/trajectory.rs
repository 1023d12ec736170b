//! Trajectories in the TUM format that evo reads: one line `id tx ty tz qx qy qz qw` per pose, in
//! increasing vertex id (the id stands in for the timestamp). A 2D pose is written with z = 0 and
//! its rotation as a rotation about z.

use std::io::{self, Write};

use sesync_core::{Graph, Pose};

/// Unit quaternion `[qx, qy, qz, qw]` (qw >= 0) of a pose's rotation (column-major, dimension `d`).
pub fn quaternion(d: usize, pose: &Pose) -> [f64; 4] {
    let r = |row: usize, col: usize| pose.r[col * d + row];
    if d == 2 {
        let half = r(1, 0).atan2(r(0, 0)) / 2.0;
        let (s, c) = half.sin_cos();
        return if c < 0.0 {
            [0.0, 0.0, -s, -c]
        } else {
            [0.0, 0.0, s, c]
        };
    }
    // Shepperd's method: divide by the largest of the four candidates.
    let trace = r(0, 0) + r(1, 1) + r(2, 2);
    let q = if trace > r(0, 0).max(r(1, 1)).max(r(2, 2)) {
        let s = 2.0 * (1.0 + trace).sqrt();
        [
            (r(2, 1) - r(1, 2)) / s,
            (r(0, 2) - r(2, 0)) / s,
            (r(1, 0) - r(0, 1)) / s,
            s / 4.0,
        ]
    } else if r(0, 0) >= r(1, 1) && r(0, 0) >= r(2, 2) {
        let s = 2.0 * (1.0 + r(0, 0) - r(1, 1) - r(2, 2)).sqrt();
        [
            s / 4.0,
            (r(0, 1) + r(1, 0)) / s,
            (r(0, 2) + r(2, 0)) / s,
            (r(2, 1) - r(1, 2)) / s,
        ]
    } else if r(1, 1) >= r(2, 2) {
        let s = 2.0 * (1.0 + r(1, 1) - r(0, 0) - r(2, 2)).sqrt();
        [
            (r(0, 1) + r(1, 0)) / s,
            s / 4.0,
            (r(1, 2) + r(2, 1)) / s,
            (r(0, 2) - r(2, 0)) / s,
        ]
    } else {
        let s = 2.0 * (1.0 + r(2, 2) - r(0, 0) - r(1, 1)).sqrt();
        [
            (r(0, 2) + r(2, 0)) / s,
            (r(1, 2) + r(2, 1)) / s,
            s / 4.0,
            (r(1, 0) - r(0, 1)) / s,
        ]
    };
    let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    let sign = if q[3] < 0.0 { -1.0 } else { 1.0 };
    q.map(|x| sign * x / norm)
}

/// Write `poses` (dense order of `graph`) as a TUM trajectory.
pub fn write_tum<W: Write>(mut out: W, graph: &Graph<'_>, poses: &[Pose]) -> io::Result<()> {
    let d = graph.d();
    let mut order: Vec<usize> = (0..graph.n().min(poses.len())).collect();
    order.sort_by_key(|&k| graph.id(k));
    for k in order {
        let p = &poses[k];
        let z = if d == 3 { p.t[2] } else { 0.0 };
        let [qx, qy, qz, qw] = quaternion(d, p);
        writeln!(
            out,
            "{} {} {} {} {} {} {} {}",
            graph.id(k),
            p.t[0],
            p.t[1],
            z,
            qx,
            qy,
            qz,
            qw
        )?;
    }
    out.flush()
}
