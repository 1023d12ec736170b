//! The samplers of the generative model (10): von Mises, Langevin and Haar rotations, the noisy
//! measurement of a relative pose, and the small rotation algebra they use.

use sesync_core::graph::Pose;

use super::rng::SplitMix64;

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

/// `exp(theta [v]_x)` for a unit axis v (Rodrigues), column-major 3x3.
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
    rotation_from_quaternion(q.map(|c| c / norm))
}

/// The column-major 3x3 rotation of a unit quaternion (qx, qy, qz, qw).
pub(super) fn rotation_from_quaternion([x, y, z, w]: [f64; 4]) -> [f64; 9] {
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

/// A pose with its rotation as a matrix (column-major, leading dimension d): the generators'
/// ground truth, kept unpacked so measurements are drawn from the exact rotations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Rotation, column-major with leading dimension d.
    pub r: [f64; 9],
    /// Translation (the first d entries).
    pub t: [f64; 3],
}

impl Frame {
    /// The frame of a (packed) pose.
    pub fn of(d: usize, p: &Pose) -> Frame {
        Frame {
            r: p.rotation(d),
            t: p.t,
        }
    }

    /// The pose, its rotation packed.
    pub fn pose(&self, d: usize) -> Pose {
        Pose::new(d, &self.r, self.t)
    }
}

/// The measurement (10) of x_i^{-1} x_j: R~ = R_i^T R_j P with P ~ Langevin(I, kappa) (skipped when
/// kappa = +inf) and t~ = R_i^T (t_j - t_i) + N(0, I/tau) (skipped when tau = +inf). Draws the
/// rotation noise first (Algorithm 4), then d Gaussians for the translation.
pub fn measure(
    rng: &mut SplitMix64,
    d: usize,
    xi: &Frame,
    xj: &Frame,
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
