//! A long, weakly connected 2D trajectory like KITTI's (issue #9, item 3), as g2o text.

/// A KITTI-like drive: three laps around a 300 m x 200 m block (0.7 m steps, 90 degree turns
/// over 8 poses, each lap 2 m further in), odometry between consecutive poses and only every
/// `every`-th of the loop closures available (the nearest pose of an earlier lap within 3 m, one
/// candidate per 10 poses). KITTI's information: kappa 3e5, tau 500, so kappa / tau = 600, as g2o
/// text. Measurement noise is far below what the weights say (as in KITTI): the cost is small
/// beside the data, and so is the gap budget per unit of shift (about 4e-9 here).
pub fn drive_g2o(seed: u64, every: usize, sd_t: f64, sd_rot: f64) -> Vec<u8> {
    use std::io::Write;
    let (w, h, step) = (300.0f64, 200.0f64, 0.7f64);
    let mut poses: Vec<(f64, f64, f64)> = Vec::new();
    for lap in 0..3 {
        let off = 2.0 * lap as f64;
        let (mut x, mut y, mut th) = (off, off, 0.0f64);
        for side in [w, h, w, h] {
            for _ in 0..((side - 2.0 * off) / step) as usize {
                poses.push((x, y, th));
                x += step * th.cos();
                y += step * th.sin();
            }
            for _ in 0..8 {
                poses.push((x, y, th));
                th += std::f64::consts::FRAC_PI_2 / 8.0;
                x += 0.5 * step * th.cos();
                y += 0.5 * step * th.sin();
            }
        }
    }
    let n = poses.len();
    let mut edges: Vec<(usize, usize)> = (0..n - 1).map(|i| (i, i + 1)).collect();
    let mut closures = Vec::new();
    for i in (0..n).step_by(10) {
        let near = (0..i.saturating_sub(500))
            .map(|j| {
                let (dx, dy) = (poses[i].0 - poses[j].0, poses[i].1 - poses[j].1);
                (dx * dx + dy * dy, j)
            })
            .filter(|&(d2, _)| d2 < 9.0)
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((_, j)) = near {
            closures.push((j, i));
        }
    }
    edges.extend(closures.into_iter().step_by(every));
    let mut rng = sesync_std::gen::SplitMix64::new(seed);
    let mut out = Vec::new();
    for (i, j) in edges {
        let (a, b) = (poses[i], poses[j]);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (c, s) = (a.2.cos(), a.2.sin());
        let m = [
            c * dx + s * dy + sd_t * rng.gaussian(),
            -s * dx + c * dy + sd_t * rng.gaussian(),
            b.2 - a.2 + sd_rot * rng.gaussian(),
        ];
        writeln!(
            out,
            "EDGE_SE2 {i} {j} {:.9} {:.9} {:.9} 500 0 0 500 0 300000",
            m[0], m[1], m[2]
        )
        .unwrap();
    }
    out
}
