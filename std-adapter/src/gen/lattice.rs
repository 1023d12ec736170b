//! The cube of Section 6.1: its parameters, the lattice walk, ground truth, loop closures and
//! measurements.

use sesync_core::graph::Edge;

use super::noise::{measure, rotation_2d, sample_uniform_rotation, Frame};
use super::rng::SplitMix64;

/// Ground-truth orientation of the cube's poses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Orientation {
    /// The robot faces its direction of travel (towards the next pose; the last pose keeps the
    /// previous heading). In 3D the frame is (dir, e_{(a+1) mod 3}, dir x e_{(a+1) mod 3}) for
    /// dir = +-e_a; in 2D it is R(heading angle). No random numbers are drawn.
    Heading,
    /// Independent Haar-uniform rotations ([`sample_uniform_rotation`]) drawn pose by pose.
    Random,
}

/// Parameters of the cube experiment of Section 6.1.
#[derive(Clone, Debug, PartialEq)]
pub struct CubeParams {
    /// Dimension: 3 (the cube, s^3 poses) or 2 (the square grid, s^2 poses).
    pub d: usize,
    /// Side length s in poses (s >= 2).
    pub side: usize,
    /// Probability of each loop closure between lattice neighbours that are not sequential.
    pub p_lc: f64,
    /// Rotational concentration kappa (written as the edge weight; used for the noise if `noisy`).
    pub kappa: f64,
    /// Translational precision tau (written as the edge weight; used for the noise if `noisy`).
    pub tau: f64,
    /// Sample measurement noise; false gives the exact relative transforms (with the same weights).
    pub noisy: bool,
    /// Lattice spacing (metres between neighbouring poses).
    pub spacing: f64,
    /// Ground-truth orientations.
    pub orientation: Orientation,
    /// Seed of all random choices.
    pub seed: u64,
}

impl CubeParams {
    /// The paper's defaults (kappa = 16.67, tau = 75, p_lc = 0.1), heading orientation, unit spacing.
    pub fn new(d: usize, side: usize, seed: u64) -> Self {
        CubeParams {
            d,
            side,
            p_lc: 0.1,
            kappa: 16.67,
            tau: 75.0,
            noisy: true,
            spacing: 1.0,
            orientation: Orientation::Heading,
            seed,
        }
    }
}

/// A generated data set: measurements, ground truth, and which edges are odometry.
#[derive(Clone, Debug, PartialEq)]
pub struct Cube {
    /// Dimension.
    pub d: usize,
    /// Number of poses (s^d); vertex ids are the dense indices 0..n in path order.
    pub n: usize,
    /// Measurements; the first `odometry` are (k, k+1) for k = 0..n-1, then the loop closures.
    pub edges: Vec<Edge>,
    /// Number of odometry edges (n - 1).
    pub odometry: usize,
    /// Ground-truth poses x_0..x_{n-1}.
    pub truth: Vec<Frame>,
}

/// Lattice coordinates of the k-th pose of the walk: a boustrophedon through each layer, every odd
/// layer walked in reverse so consecutive poses are always lattice neighbours.
pub fn lattice_point(d: usize, side: usize, k: usize) -> [usize; 3] {
    let plane = |q: usize| -> (usize, usize) {
        let y = q / side;
        let x = if y.is_multiple_of(2) {
            q % side
        } else {
            side - 1 - q % side
        };
        (x, y)
    };
    if d == 2 {
        let (x, y) = plane(k);
        return [x, y, 0];
    }
    let s2 = side * side;
    let z = k / s2;
    let q = k % s2;
    let (x, y) = if z.is_multiple_of(2) {
        plane(q)
    } else {
        plane(s2 - 1 - q)
    };
    [x, y, z]
}

fn heading_rotation(d: usize, dir: [i64; 3]) -> [f64; 9] {
    if d == 2 {
        let angle = libm::atan2(dir[1] as f64, dir[0] as f64);
        return rotation_2d(angle);
    }
    let a = dir.iter().position(|&c| c != 0).unwrap_or(0);
    let c0 = dir.map(|c| c as f64);
    let mut c1 = [0.0; 3];
    c1[(a + 1) % 3] = 1.0;
    let c2 = [
        c0[1] * c1[2] - c0[2] * c1[1],
        c0[2] * c1[0] - c0[0] * c1[2],
        c0[0] * c1[1] - c0[1] * c1[0],
    ];
    [
        c0[0], c0[1], c0[2], c1[0], c1[1], c1[2], c2[0], c2[1], c2[2],
    ]
}

/// Generate the cube (d = 3) or square grid (d = 2) data set.
///
/// Algorithm (the stable specification of the output):
/// 1. Poses k = 0..n-1 (n = s^d) visit the lattice {0..s-1}^d in the order of [`lattice_point`];
///    t_k = spacing * lattice_point(k). Rotations per [`Orientation`]; `Random` draws them from
///    stream 0 (`SplitMix64::stream(seed, 0)`), pose 0 first.
/// 2. Odometry edges (k, k+1), k = 0..n-2, in order.
/// 3. Loop-closure candidates: every unordered pair of lattice neighbours (distance 1) whose path
///    indices i < j are not sequential (j != i + 1), ordered by i then j. For each candidate, one
///    uniform u from stream 1 (`SplitMix64::stream(seed, 1)`); it becomes the edge (i, j) iff
///    u < p_lc.
/// 4. If `noisy`, each edge in final order (odometry first) draws its noise from stream 2 with
///    [`measure`]; otherwise the measurements are exact.
///
/// Every edge carries the weights `kappa` and `tau`.
pub fn cube(params: &CubeParams) -> Cube {
    let CubeParams {
        d,
        side,
        p_lc,
        kappa,
        tau,
        noisy,
        spacing,
        orientation,
        seed,
    } = *params;
    assert!(d == 2 || d == 3, "cube dimension must be 2 or 3");
    assert!(side >= 2, "cube side must be at least 2");
    assert!(
        kappa > 0.0 && kappa.is_finite() && tau > 0.0 && tau.is_finite(),
        "cube weights must be positive and finite"
    );
    let n = side.pow(d as u32);
    let points: Vec<[usize; 3]> = (0..n).map(|k| lattice_point(d, side, k)).collect();

    // 1. Ground truth.
    let mut truth_rng = SplitMix64::stream(seed, 0);
    let mut truth = Vec::with_capacity(n);
    for k in 0..n {
        let r = match orientation {
            Orientation::Random => sample_uniform_rotation(&mut truth_rng, d),
            Orientation::Heading => {
                let (a, b) = if k + 1 < n { (k, k + 1) } else { (k - 1, k) };
                let mut dir = [0i64; 3];
                for c in 0..3 {
                    dir[c] = points[b][c] as i64 - points[a][c] as i64;
                }
                heading_rotation(d, dir)
            }
        };
        let mut t = [0.0; 3];
        for c in 0..d {
            t[c] = spacing * points[k][c] as f64;
        }
        truth.push(Frame { r, t });
    }

    // 2-3. Topology.
    let mut pairs: Vec<(usize, usize)> = (0..n - 1).map(|k| (k, k + 1)).collect();
    let mut index_of = vec![0usize; n];
    for (k, p) in points.iter().enumerate() {
        index_of[(p[2] * side + p[1]) * side + p[0]] = k;
    }
    let mut select_rng = SplitMix64::stream(seed, 1);
    for (i, &p) in points.iter().enumerate() {
        let mut neighbours: Vec<usize> = Vec::with_capacity(2 * d);
        for c in 0..d {
            for step in [-1i64, 1] {
                let v = p[c] as i64 + step;
                if v < 0 || v >= side as i64 {
                    continue;
                }
                let mut q = p;
                q[c] = v as usize;
                neighbours.push(index_of[(q[2] * side + q[1]) * side + q[0]]);
            }
        }
        neighbours.sort_unstable();
        for j in neighbours {
            if j <= i + 1 {
                continue;
            }
            if select_rng.uniform() < p_lc {
                pairs.push((i, j));
            }
        }
    }

    // 4. Measurements.
    let mut noise_rng = SplitMix64::stream(seed, 2);
    let (kn, tn) = if noisy {
        (kappa, tau)
    } else {
        (f64::INFINITY, f64::INFINITY)
    };
    let edges = pairs
        .iter()
        .map(|&(i, j)| {
            let (r, t) = measure(&mut noise_rng, d, &truth[i], &truth[j], kn, tn);
            Edge {
                i: i as u32,
                j: j as u32,
                q: packed(d, &r),
                t,
                kappa,
                tau,
            }
        })
        .collect();
    Cube {
        d,
        n,
        edges,
        odometry: n - 1,
        truth,
    }
}

/// R packed as an edge stores it: the first column in 2D, and in 3D the quaternion the g2o writer
/// prints ([`super::quaternion_from_rotation`]), so a generated graph and its file hold the same
/// numbers.
fn packed(d: usize, r: &[f64; 9]) -> [f64; 4] {
    if d == 2 {
        [r[0], r[1], 0.0, 0.0]
    } else {
        super::quaternion_from_rotation(r)
    }
}
