//! Synthetic pose graphs: the cube of Section 6.1, and the samplers of the generative model (10).
//!
//! Everything here is deterministic for a seed and uses only integer arithmetic, IEEE-exact
//! operations and the pure-Rust `libm` functions, so the same parameters give the same bytes on every
//! platform and in every version that keeps the algorithm documented below. Nothing depends on the
//! `rand` crate (whose `StdRng` algorithm is explicitly unstable).
//!
//! # Random numbers
//! * [`SplitMix64`] (Steele, Lea and Flood 2014): `state += 0x9E3779B97F4A7C15`, then the output is
//!   the standard SplitMix64 finaliser of the state.
//! * [`SplitMix64::uniform`]: the top 53 bits of the next output times 2^-53, in [0, 1);
//!   [`SplitMix64::uniform_open`] adds half an ulp: (k + 0.5) 2^-53, in (0, 1).
//! * [`SplitMix64::gaussian`]: Box-Muller with one uniform_open `u1` then one uniform `u2`:
//!   `sqrt(-2 ln u1) cos(2 pi u2)` (the sine half is discarded, so every Gaussian costs two draws).
//! * [`sample_von_mises`]`(lambda)`: vM(0, lambda) by Best and Fisher (1979) for
//!   `1e-8 <= lambda <= 1e6` (per try: uniform `u1`, uniform_open `u2`; after acceptance one uniform
//!   `u3` for the sign), uniform on [-pi, pi) for `lambda < 1e-8` (one uniform), and the Gaussian limit
//!   (61) N(0, 1/lambda) for `lambda > 1e6` (one Gaussian).
//! * [`sample_langevin`]`(d, kappa)`: Algorithm 4 of Appendix A: theta ~ vM(0, 2 kappa); in 3D then an
//!   axis uniform on S^2 from two uniforms (`z = 2 u - 1`, `phi = 2 pi u'`) and Rodrigues' formula.
//!
//! # The cube
//! See [`cube`] for the lattice walk, the edge order and the order in which random numbers are drawn.

use std::io::{self, Write};

use sesync_core::graph::{Edge, Pose};

/// The SplitMix64 generator: tiny, fast, full period 2^64, and with a fixed specification.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl SplitMix64 {
    /// A generator whose first output is `mix64(seed + golden)`.
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// An independent stream number `stream` derived from `seed`: the state is
    /// `mix64(seed ^ mix64(stream + 1))`.
    pub fn stream(seed: u64, stream: u64) -> Self {
        SplitMix64 {
            state: mix64(seed ^ mix64(stream.wrapping_add(1))),
        }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN);
        mix64(self.state)
    }

    /// Uniform in [0, 1), a multiple of 2^-53.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }

    /// Uniform in (0, 1): (k + 0.5) 2^-53.
    pub fn uniform_open(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / 9_007_199_254_740_992.0)
    }

    /// Uniform integer in [0, n) by rejection (unbiased); `n` must be positive.
    pub fn below(&mut self, n: u64) -> u64 {
        assert!(n > 0, "below(0)");
        // Accept the largest multiple of n values: reject the top 2^64 mod n outputs.
        let reject = (u64::MAX % n + 1) % n;
        loop {
            let x = self.next_u64();
            if x <= u64::MAX - reject {
                return x % n;
            }
        }
    }

    /// Standard normal by Box-Muller (two draws, the sine half discarded).
    pub fn gaussian(&mut self) -> f64 {
        let u1 = self.uniform_open();
        let u2 = self.uniform();
        libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(2.0 * core::f64::consts::PI * u2)
    }
}

/// A sample of the von Mises distribution vM(0, lambda) on [-pi, pi] (density (58)).
pub fn sample_von_mises(rng: &mut SplitMix64, lambda: f64) -> f64 {
    use core::f64::consts::PI;
    assert!(lambda >= 0.0, "von Mises concentration must be >= 0");
    if lambda < 1e-8 {
        return PI * (2.0 * rng.uniform() - 1.0);
    }
    if lambda > 1e6 {
        return rng.gaussian() / libm::sqrt(lambda);
    }
    // Best & Fisher (1979): wrapped-Cauchy envelope.
    let a = 1.0 + libm::sqrt(1.0 + 4.0 * lambda * lambda);
    let rho = (a - libm::sqrt(2.0 * a)) / (2.0 * lambda);
    let r = (1.0 + rho * rho) / (2.0 * rho);
    let f = loop {
        let u1 = rng.uniform();
        let u2 = rng.uniform_open();
        let z = libm::cos(PI * u1);
        let f = (1.0 + r * z) / (r + z);
        let c = lambda * (r - f);
        if c * (2.0 - c) - u2 > 0.0 || libm::log(c / u2) + 1.0 - c >= 0.0 {
            break f;
        }
    };
    let theta = libm::acos(f.clamp(-1.0, 1.0));
    if rng.uniform() < 0.5 {
        -theta
    } else {
        theta
    }
}

/// Column-major d x d rotation R(theta) = [[c, -s], [s, c]] (d = 2), leading dimension 2.
pub fn rotation_2d(theta: f64) -> [f64; 9] {
    let (s, c) = (libm::sin(theta), libm::cos(theta));
    [c, s, -s, c, 0.0, 0.0, 0.0, 0.0, 0.0]
}

/// exp(theta [v]_x) for a unit axis v (Rodrigues), column-major 3x3.
pub fn rotation_axis_angle(v: [f64; 3], theta: f64) -> [f64; 9] {
    let (s, c) = (libm::sin(theta), libm::cos(theta));
    let k = 1.0 - c;
    let [x, y, z] = v;
    // Row-major entries, then stored column-major.
    let m = [
        [c + k * x * x, k * x * y - s * z, k * x * z + s * y],
        [k * y * x + s * z, c + k * y * y, k * y * z - s * x],
        [k * z * x - s * y, k * z * y + s * x, c + k * z * z],
    ];
    let mut r = [0.0; 9];
    for row in 0..3 {
        for col in 0..3 {
            r[col * 3 + row] = m[row][col];
        }
    }
    r
}

/// A unit vector uniform on S^2 (Archimedes: z = 2u - 1, phi = 2 pi u').
pub fn sample_unit_sphere(rng: &mut SplitMix64) -> [f64; 3] {
    let z = 2.0 * rng.uniform() - 1.0;
    let phi = 2.0 * core::f64::consts::PI * rng.uniform();
    let rho = libm::sqrt((1.0 - z * z).max(0.0));
    [rho * libm::cos(phi), rho * libm::sin(phi), z]
}

/// A sample of Langevin(I_d, kappa) on SO(d), d in {2, 3} (Algorithm 4), column-major with leading
/// dimension d. `kappa = +inf` gives the identity without drawing anything.
pub fn sample_langevin(rng: &mut SplitMix64, d: usize, kappa: f64) -> [f64; 9] {
    assert!(d == 2 || d == 3, "Langevin sampler supports d = 2, 3");
    if kappa == f64::INFINITY {
        return identity(d);
    }
    let theta = sample_von_mises(rng, 2.0 * kappa);
    if d == 2 {
        rotation_2d(theta)
    } else {
        let v = sample_unit_sphere(rng);
        rotation_axis_angle(v, theta)
    }
}

/// A rotation uniform (Haar) on SO(d): d = 2 from one uniform angle, d = 3 from a normalised
/// quaternion of four Gaussians.
pub fn sample_uniform_rotation(rng: &mut SplitMix64, d: usize) -> [f64; 9] {
    use core::f64::consts::PI;
    if d == 2 {
        return rotation_2d(PI * (2.0 * rng.uniform() - 1.0));
    }
    let q = [
        rng.gaussian(),
        rng.gaussian(),
        rng.gaussian(),
        rng.gaussian(),
    ];
    let norm = libm::sqrt(q.iter().map(|x| x * x).sum::<f64>());
    let [x, y, z, w] = q.map(|c| c / norm);
    [
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y + z * w),
        2.0 * (x * z - y * w),
        2.0 * (x * y - z * w),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z + x * w),
        2.0 * (x * z + y * w),
        2.0 * (y * z - x * w),
        1.0 - 2.0 * (x * x + y * y),
    ]
}

/// Identity rotation with leading dimension d.
pub fn identity(d: usize) -> [f64; 9] {
    let mut r = [0.0; 9];
    for k in 0..d {
        r[k * d + k] = 1.0;
    }
    r
}

/// C = A B for column-major d x d matrices.
pub fn mat_mul(d: usize, a: &[f64; 9], b: &[f64; 9]) -> [f64; 9] {
    let mut c = [0.0; 9];
    for col in 0..d {
        for row in 0..d {
            let mut s = 0.0;
            for k in 0..d {
                s += a[k * d + row] * b[col * d + k];
            }
            c[col * d + row] = s;
        }
    }
    c
}

/// C = A^T B for column-major d x d matrices.
pub fn mat_tmul(d: usize, a: &[f64; 9], b: &[f64; 9]) -> [f64; 9] {
    let mut c = [0.0; 9];
    for col in 0..d {
        for row in 0..d {
            let mut s = 0.0;
            for k in 0..d {
                s += a[row * d + k] * b[col * d + k];
            }
            c[col * d + row] = s;
        }
    }
    c
}

/// y = A^T x for a column-major d x d matrix.
pub fn mat_tvec(d: usize, a: &[f64; 9], x: &[f64; 3]) -> [f64; 3] {
    let mut y = [0.0; 3];
    for (row, yr) in y.iter_mut().enumerate().take(d) {
        for k in 0..d {
            *yr += a[row * d + k] * x[k];
        }
    }
    y
}

/// The measurement (10) of x_i^{-1} x_j: R~ = R_i^T R_j P with P ~ Langevin(I, kappa) (skipped when
/// kappa = +inf) and t~ = R_i^T (t_j - t_i) + N(0, I/tau) (skipped when tau = +inf). Draws the
/// rotation noise first (Algorithm 4), then d Gaussians for the translation.
pub fn measure(
    rng: &mut SplitMix64,
    d: usize,
    xi: &Pose,
    xj: &Pose,
    kappa: f64,
    tau: f64,
) -> ([f64; 9], [f64; 3]) {
    let rij = mat_tmul(d, &xi.r, &xj.r);
    let mut diff = [0.0; 3];
    for (k, dk) in diff.iter_mut().enumerate().take(d) {
        *dk = xj.t[k] - xi.t[k];
    }
    let mut t = mat_tvec(d, &xi.r, &diff);
    let r = if kappa == f64::INFINITY {
        rij
    } else {
        let p = sample_langevin(rng, d, kappa);
        mat_mul(d, &rij, &p)
    };
    if tau != f64::INFINITY {
        let sd = 1.0 / libm::sqrt(tau);
        for tk in t.iter_mut().take(d) {
            *tk += sd * rng.gaussian();
        }
    }
    (r, t)
}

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
    pub truth: Vec<Pose>,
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
        truth.push(Pose { r, t });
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
                r,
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
                angle_2d(&e.r),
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
        let q = quaternion_from_rotation(&e.r);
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
pub fn write_g2o_vertex<W: Write>(out: &mut W, d: usize, id: usize, p: &Pose) -> io::Result<()> {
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
    vertices: Option<&[Pose]>,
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

/// The angular standard deviation (62) of Langevin(I, kappa) in d = 2, 3:
/// sqrt(int_{-pi}^{pi} theta^2 exp(2 kappa cos theta) / (2 pi I0(2 kappa)) dtheta), by composite
/// Simpson quadrature with the exponent shifted by -2 kappa (no overflow for large kappa).
pub fn langevin_angular_sd(kappa: f64) -> f64 {
    let lambda = 2.0 * kappa;
    let steps = 20_000usize; // even
    let h = core::f64::consts::PI / steps as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..=steps {
        let th = k as f64 * h;
        let w = if k == 0 || k == steps {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let f = libm::exp(lambda * (libm::cos(th) - 1.0));
        num += w * th * th * f;
        den += w * f;
    }
    libm::sqrt(num / den)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn below_is_in_range() {
        let mut rng = SplitMix64::new(1);
        for n in [1u64, 2, 3, 7, 1 << 40] {
            for _ in 0..100 {
                assert!(rng.below(n) < n);
            }
        }
    }

    #[test]
    fn shepperd_round_trip() {
        let mut rng = SplitMix64::new(5);
        for _ in 0..200 {
            let r = sample_uniform_rotation(&mut rng, 3);
            let [x, y, z, w] = quaternion_from_rotation(&r);
            assert!(w >= 0.0);
            let back = [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y + z * w),
                2.0 * (x * z - y * w),
                2.0 * (x * y - z * w),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z + x * w),
                2.0 * (x * z + y * w),
                2.0 * (y * z - x * w),
                1.0 - 2.0 * (x * x + y * y),
            ];
            for k in 0..9 {
                assert!((back[k] - r[k]).abs() < 1e-14);
            }
        }
    }
}
