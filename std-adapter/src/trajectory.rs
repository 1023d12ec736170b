//! Trajectories in the TUM format that evo reads: one line `id tx ty tz qx qy qz qw` per pose, in
//! increasing vertex id (the id stands in for the timestamp). A 2D pose is written with z = 0 and
//! its rotation as a rotation about z.

use std::io::{self, Write};

use sesync_core::{Graph, Pose};

/// Unit quaternion `[qx, qy, qz, qw]` (qw >= 0) of a pose's rotation in dimension `d` (3D: the
/// pose's own packed quaternion; 2D: the rotation about z by the pose's angle).
pub fn quaternion(d: usize, pose: &Pose) -> [f64; 4] {
    let q = if d == 2 {
        let half = pose.q[1].atan2(pose.q[0]) / 2.0;
        let (s, c) = half.sin_cos();
        [0.0, 0.0, s, c]
    } else {
        pose.q
    };
    if q[3] < 0.0 {
        q.map(|x| -x)
    } else {
        q
    }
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
