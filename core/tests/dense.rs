//! NEARESTROTATION (Algorithm 2): the 2D closed form against the SVD path, and its edge cases.

use sesync_core::dense::{det, nearest_rotation, nearest_rotation_svd, DenseError};

/// Deterministic uniform numbers in [-1, 1) (64-bit LCG, top bits).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// tr(R^T M) for column-major d x d matrices: what the nearest rotation maximizes.
fn alignment(r: &[f64], m: &[f64]) -> f64 {
    r.iter().zip(m).map(|(a, b)| a * b).sum()
}

/// R^T R = I and det R = 1, to `tol`.
fn assert_rotation(r: &[f64], d: usize, tol: f64, what: &str) {
    for p in 0..d {
        for q in 0..d {
            let dot: f64 = (0..d).map(|i| r[p * d + i] * r[q * d + i]).sum();
            let want = if p == q { 1.0 } else { 0.0 };
            assert!(
                (dot - want).abs() <= tol,
                "{what}: R^T R ({p}, {q}) = {dot}"
            );
        }
    }
    assert!((det(r, 2) - 1.0).abs() <= tol, "{what}: det {}", det(r, 2));
}

#[test]
fn closed_form_2d_matches_the_svd() {
    let mut rng = Lcg(7);
    for k in 0..20_000 {
        // Rotations with noise, reflections, near-rank-one and general matrices, over 1e-200..1e200.
        let scale = 10f64.powi((k % 41) * 10 - 200);
        let mut m = [rng.next(), rng.next(), rng.next(), rng.next()];
        match k % 4 {
            0 => {
                let (c, s) = (libm::cos(3.0 * m[0]), libm::sin(3.0 * m[0]));
                m = [c + 0.1 * m[1], s + 0.1 * m[2], -s + 0.1 * m[3], c];
            }
            1 => m = [m[0], m[1], m[1], -m[0] + 1e-9 * m[2]],
            2 => m = [m[0], 2.0 * m[0], m[1], 2.0 * m[1] + 1e-12 * m[2]],
            _ => {}
        }
        let m = m.map(|x| x * scale);
        let (mut fast, mut svd) = ([0.0; 4], [0.0; 4]);
        nearest_rotation(&m, 2, &mut fast).unwrap();
        let what = format!("case {k}: m = {m:?}");
        assert_rotation(&fast, 2, 4.0 * f64::EPSILON, &what);
        // The SVD path forms m^T m, which overflows beyond about 1e154: the closed form does not.
        if nearest_rotation_svd(&m, 2, &mut svd).is_err() {
            assert!(scale > 1e150, "{what}: the SVD path failed");
            continue;
        }
        // At least as aligned with m as the SVD's rotation (to rounding), and the same rotation
        // unless the optimum is nearly flat (m close to a scaled reflection) or m^T m, which the
        // SVD path forms, leaves the normal range (beyond 1e+-150).
        let norm = m.iter().map(|x| x * x).sum::<f64>().sqrt();
        let (a_fast, a_svd) = (alignment(&fast, &m), alignment(&svd, &m));
        assert!(a_fast >= a_svd - 1e-14 * norm, "{what}: {a_fast} < {a_svd}");
        let h = ((m[0] + m[3]).powi(2) + (m[1] - m[2]).powi(2)).sqrt();
        if h > 1e-6 * norm && (1e-150..1e150).contains(&scale) {
            let diff = fast
                .iter()
                .zip(&svd)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(diff <= 1e-8 * norm / h, "{what}: {fast:?} vs {svd:?}");
        }
    }
}

#[test]
fn closed_form_2d_edge_cases() {
    let mut out = [0.0; 4];
    // Every rotation is nearest to 0 and to a scaled reflection: the identity.
    for m in [[0.0; 4], [3.0, 1.0, 1.0, -3.0]] {
        nearest_rotation(&m, 2, &mut out).unwrap();
        assert_eq!(out, [1.0, 0.0, 0.0, 1.0], "{m:?}");
    }
    // The largest finite entries neither overflow nor lose the direction.
    let big = f64::MAX;
    nearest_rotation(&[big, big, -big, big], 2, &mut out).unwrap();
    let h = std::f64::consts::FRAC_1_SQRT_2;
    for (x, want) in out.iter().zip([h, h, -h, h]) {
        assert!((x - want).abs() <= 2.0 * f64::EPSILON, "{out:?}");
    }
    // Subnormal entries too.
    let tiny = f64::from_bits(1);
    nearest_rotation(&[tiny, 0.0, 0.0, tiny], 2, &mut out).unwrap();
    assert_eq!(out, [1.0, 0.0, 0.0, 1.0]);
    // A non-finite entry is an error, not a rotation.
    for bad in [f64::NAN, f64::INFINITY] {
        let r = nearest_rotation(&[1.0, bad, 0.0, 1.0], 2, &mut out);
        assert_eq!(r, Err(DenseError::NonFinite));
    }
    // Short buffers are an error, not a panic.
    assert!(nearest_rotation(&[1.0, 0.0, 0.0], 2, &mut out).is_err());
    assert!(nearest_rotation(&[1.0, 0.0, 0.0, 1.0], 2, &mut [0.0; 3]).is_err());
}

/// The polar factor U of an r x 2 block A is characterized by U^T U = I with U^T A symmetric
/// positive definite: checked on random blocks over 1e-100..1e100, ill-conditioned ones included.
#[test]
fn stiefel_projection_2d_is_the_polar_factor() {
    use sesync_core::dense::stiefel_projection;
    let mut rng = Lcg(11);
    for k in 0..20_000 {
        let r = 2 + k % 4;
        let scale = 10f64.powi((k as i32 % 21) * 10 - 100);
        let mut a = [0.0; 10];
        for x in &mut a[..2 * r] {
            *x = rng.next() * scale;
        }
        if k % 3 == 0 {
            // Nearly parallel columns: condition numbers up to about 1e5 (1e10 for the Gram
            // matrix; near 1e16 no Gram-based method resolves the rank).
            let eps = 10f64.powi(-((k % 5) as i32));
            for i in 0..r {
                a[r + i] = a[i] + eps * a[r + i];
            }
        }
        let a = &a[..2 * r];
        let mut u = [0.0; 10];
        stiefel_projection(a, r, 2, &mut u).unwrap_or_else(|e| panic!("case {k}: {a:?}: {e:?}"));
        let u = &u[..2 * r];
        let dot = |x: &[f64], p: usize, y: &[f64], q: usize| -> f64 {
            (0..r).map(|i| x[p * r + i] * y[q * r + i]).sum()
        };
        let what = format!("case {k}: r {r}, a = {a:?}");
        // Through the Gram matrix the error grows with its condition number (as on the eigen
        // path): kappa <= tr^2 / det.
        let tr = dot(a, 0, a, 0) + dot(a, 1, a, 1);
        let g = [
            dot(a, 0, a, 0) / tr,
            dot(a, 0, a, 1) / tr,
            dot(a, 1, a, 1) / tr,
        ];
        let kappa = 1.0 / (g[0] * g[2] - g[1] * g[1]);
        let tol = 1e-15 * kappa.max(1.0);
        for (p, q) in [(0, 0), (0, 1), (1, 1)] {
            let want = if p == q { 1.0 } else { 0.0 };
            let got = dot(u, p, u, q);
            assert!(
                (got - want).abs() <= tol,
                "{what}: U^T U ({p}, {q}) = {got}, tol {tol}"
            );
        }
        let m = [
            dot(u, 0, a, 0),
            dot(u, 1, a, 0),
            dot(u, 0, a, 1),
            dot(u, 1, a, 1),
        ];
        let norm = a.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(
            (m[1] - m[2]).abs() <= tol * norm,
            "{what}: U^T A = {m:?} not symmetric"
        );
        assert!(
            m[0] > 0.0 && m[3] > 0.0 && det(&m, 2) > 0.0,
            "{what}: U^T A = {m:?} not PD"
        );
    }
}

#[test]
fn stiefel_projection_2d_rank_loss_and_bad_numbers_are_errors() {
    use sesync_core::dense::stiefel_projection;
    let mut u = [0.0; 6];
    // A zero column, parallel columns, and the zero block have lost rank.
    for a in [
        [1.0, 2.0, 3.0, 0.0, 0.0, 0.0],
        [1.0, 2.0, 3.0, 2.0, 4.0, 6.0],
        [0.0; 6],
    ] {
        assert_eq!(
            stiefel_projection(&a, 3, 2, &mut u),
            Err(DenseError::Singular),
            "{a:?}"
        );
    }
    for bad in [f64::NAN, f64::INFINITY, 1e200] {
        let a = [1.0, 0.0, 0.0, 0.0, 1.0, bad];
        assert!(stiefel_projection(&a, 3, 2, &mut u).is_err(), "{bad}");
    }
}
