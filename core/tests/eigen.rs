//! The LOBPCG eigen-solver (`certificate::min_eigenpair`) on known dense matrices: the smallest
//! eigenpair of S = Q - SymBlockDiag(Lambda) for every block size 1..=5 against nalgebra, the
//! iteration counts (larger blocks need fewer iterations on a clustered spectrum, the
//! preconditioner is applied), and `max_iterations` as a hard limit.

use nalgebra::{DMatrix, DVector};
use sesync_core::certificate::{
    eig_req, min_eigenpair, EigEnd, EigResult, EigScratch, EigStop, MAX_EIG_BLOCK,
};
use sesync_core::stiefel::{Rng, Shape};
use sesync_core::trust_region::{Counters, OptError, Problem};
use sesync_core::workspace::Arena;

/// A Problem whose Q~ is a dense symmetric matrix, with an optional dense preconditioner.
struct DenseProblem {
    q: DMatrix<f64>,
    precon: Option<DMatrix<f64>>,
    preconditioned: u64,
}

impl DenseProblem {
    fn new(q: DMatrix<f64>) -> Self {
        DenseProblem {
            q,
            precon: None,
            preconditioned: 0,
        }
    }
}

impl Problem for DenseProblem {
    fn q_product(&mut self, x: &[f64], shape: Shape, out: &mut [f64]) -> Result<(), OptError> {
        assert_eq!(shape.r, 1, "the eigen-solver works on single vectors");
        assert_eq!(x.len(), self.q.nrows());
        let y = &self.q * DVector::from_column_slice(x);
        out.copy_from_slice(y.as_slice());
        Ok(())
    }
    fn precondition(&mut self, x: &[f64], _shape: Shape, out: &mut [f64]) -> Result<(), OptError> {
        self.preconditioned += 1;
        match &self.precon {
            None => out.copy_from_slice(x),
            Some(m) => out.copy_from_slice((m * DVector::from_column_slice(x)).as_slice()),
        }
        Ok(())
    }
}

/// A random orthogonal matrix of order `n` (Q of a QR of a random matrix).
fn orthogonal(n: usize, rng: &mut Rng) -> DMatrix<f64> {
    DMatrix::from_fn(n, n, |_, _| rng.normal()).qr().q()
}

/// U diag(spectrum) U^T for a random orthogonal U.
fn with_spectrum(spectrum: &[f64], rng: &mut Rng) -> DMatrix<f64> {
    let u = orthogonal(spectrum.len(), rng);
    let m = &u * DMatrix::from_diagonal(&DVector::from_column_slice(spectrum)) * u.transpose();
    (&m + m.transpose()) * 0.5
}

/// Symmetric d x d blocks (column-major, n of them) and the dense block diagonal they form.
fn random_lambda(d: usize, n: usize, rng: &mut Rng) -> (Vec<f64>, DMatrix<f64>) {
    let mut blocks = vec![0.0; n * d * d];
    let mut dense = DMatrix::zeros(d * n, d * n);
    for i in 0..n {
        for p in 0..d {
            for q in 0..=p {
                let v = rng.normal();
                blocks[i * d * d + q * d + p] = v;
                blocks[i * d * d + p * d + q] = v;
                dense[(i * d + p, i * d + q)] = v;
                dense[(i * d + q, i * d + p)] = v;
            }
        }
    }
    (blocks, dense)
}

/// One run of the eigen-solver: its result, its vector, and the counters it advanced.
fn run(
    problem: &mut DenseProblem,
    lambda: &[f64],
    (d, n): (usize, usize),
    b: usize,
    max_iterations: u64,
    stop: EigStop,
) -> (EigResult, Vec<f64>, Counters) {
    let mut f = vec![0.0; eig_req(d, n, b).f64s];
    let mut arena = Arena::new(&mut f);
    let mut scratch = EigScratch::new(d, n, b, &mut arena).expect("eig_req is enough");
    let mut counters = Counters::default();
    let r = min_eigenpair(
        problem,
        lambda,
        d,
        n,
        max_iterations,
        stop,
        7,
        &mut counters,
        &mut scratch,
    )
    .expect("finite problem");
    (r, scratch.vector().to_vec(), counters)
}

/// Smallest eigenpair (value, unit vector) of a dense symmetric matrix.
fn smallest(s: &DMatrix<f64>) -> (f64, DVector<f64>, f64) {
    let e = s.clone().symmetric_eigen();
    let mut order: Vec<usize> = (0..e.eigenvalues.len()).collect();
    order.sort_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]));
    let (lo, next) = (order[0], order[1]);
    (
        e.eigenvalues[lo],
        e.eigenvectors.column(lo).into_owned(),
        e.eigenvalues[next] - e.eigenvalues[lo],
    )
}

/// `spread` eigenvalues evenly in [lo, hi].
fn spread(count: usize, lo: f64, hi: f64) -> Vec<f64> {
    (0..count)
        .map(|k| lo + (hi - lo) * k as f64 / (count - 1).max(1) as f64)
        .collect()
}

#[test]
fn smallest_eigenpair_for_every_block_size() {
    let mut rng = Rng::new(0x5eed);
    let (d, n) = (3, 12);
    let mut spectrum = vec![-2.5];
    spectrum.extend(spread(d * n - 1, -1.0, 10.0));
    let q = with_spectrum(&spectrum, &mut rng);
    // S = Q - SymBlockDiag(Lambda): the solver must subtract Lambda's blocks.
    let (lambda, lambda_dense) = random_lambda(d, n, &mut rng);
    let s = &q - &lambda_dense;
    let (lmin, u, gap) = smallest(&s);
    let scale = s.abs().max();
    assert!(gap > 0.1, "a separated smallest eigenvalue ({gap})");
    for b in 1..=MAX_EIG_BLOCK {
        let mut p = DenseProblem::new(q.clone());
        let tol = 1e-10;
        let (r, x, c) = run(&mut p, &lambda, (d, n), b, 10_000, EigStop::residual(tol));
        let x = DVector::from_vec(x);
        assert_eq!(r.end, EigEnd::Converged, "block {b}: not converged ({r:?})");
        assert!(
            r.iterations > 0,
            "block {b}: a random start is not converged"
        );
        assert_eq!(c.eig_iterations, r.iterations, "block {b}");
        assert!(
            (r.theta - lmin).abs() <= 1e-9 * scale,
            "block {b}: theta {} vs lambda_min {lmin}",
            r.theta
        );
        assert!((x.norm() - 1.0).abs() <= 1e-12, "block {b}: unit vector");
        // The reported residual is that of the returned pair, and within the tolerance.
        let res = (&s * &x - &x * r.theta).norm();
        assert!(
            (res - r.residual).abs() <= 1e-12 * scale,
            "block {b}: {res} vs {}",
            r.residual
        );
        assert!(r.residual <= tol * scale * 1.0001);
        // The vector is the eigenvector (up to sign): sin(angle) <= residual / gap.
        let sign = x.dot(&u).signum();
        let err = (&x - &u * sign).norm();
        assert!(
            err <= 2.0 * r.residual / gap + 1e-12,
            "block {b}: eigenvector error {err}"
        );
        // One product per start vector, then at most one per residual per iteration.
        let bound = b as u64 * (1 + r.iterations);
        assert!(
            c.q_products <= bound,
            "block {b}: {} products",
            c.q_products
        );
        assert!(p.preconditioned >= r.iterations);
    }
}

/// The residual rule of the clustered problems.
const TIGHT: EigStop = EigStop::residual(1e-9);

/// Poses and dimension of the clustered problems.
const CLUSTER: (usize, usize) = (2, 100);

/// A clustered spectrum (five eigenvalues within 0.04 at the bottom, the rest in [1, 10]), randomly
/// rotated: Q, a zero Lambda, and lambda_min.
fn clustered(seed: u64) -> (DMatrix<f64>, Vec<f64>, f64) {
    let (d, n) = CLUSTER;
    let mut spectrum = vec![-1.0, -0.99, -0.98, -0.97, -0.96];
    spectrum.extend(spread(d * n - 5, 1.0, 10.0));
    let q = with_spectrum(&spectrum, &mut Rng::new(seed));
    let lmin = smallest(&q).0;
    (q, vec![0.0; n * d * d], lmin)
}

#[test]
fn larger_blocks_need_no_more_iterations_on_a_cluster() {
    let (d, n) = CLUSTER;
    let (q, lambda, lmin) = clustered(42);
    let mut iterations = vec![];
    for b in 1..=MAX_EIG_BLOCK {
        let mut p = DenseProblem::new(q.clone());
        let (r, _, _) = run(&mut p, &lambda, (d, n), b, 100_000, TIGHT);
        assert_eq!(r.end, EigEnd::Converged, "block {b}: {r:?}");
        assert!((r.theta - lmin).abs() <= 1e-8, "block {b}: {}", r.theta);
        iterations.push(r.iterations);
    }
    println!("iterations by block size 1..=5: {iterations:?}");
    for b in 1..iterations.len() {
        assert!(
            iterations[b] <= iterations[b - 1],
            "block {} needs more iterations than block {b}: {iterations:?}",
            b + 1
        );
    }
    // A block that spans the cluster converges at the rate of the gap above it, far faster.
    assert!(
        2 * iterations[4] < iterations[0],
        "block 5 is not faster than block 1: {iterations:?}"
    );
}

#[test]
fn the_preconditioner_is_applied() {
    let (d, n) = CLUSTER;
    let (q, lambda, lmin) = clustered(9);
    let mut plain = DenseProblem::new(q.clone());
    let (r0, _, _) = run(&mut plain, &lambda, (d, n), 1, 100_000, TIGHT);
    // (Q - sigma I)^-1 with sigma below the spectrum: SPD, and nearly inverse iteration.
    let shifted = &q - DMatrix::identity(d * n, d * n) * (lmin - 0.05);
    let mut pre = DenseProblem::new(q.clone());
    pre.precon = Some(shifted.cholesky().expect("SPD").inverse());
    let (r1, _, _) = run(&mut pre, &lambda, (d, n), 1, 100_000, TIGHT);
    println!(
        "block 1: {} iterations plain, {} preconditioned",
        r0.iterations, r1.iterations
    );
    assert!(r0.end == EigEnd::Converged && r1.end == EigEnd::Converged);
    assert!((r1.theta - lmin).abs() <= 1e-8);
    assert!(
        2 * r1.iterations < r0.iterations,
        "preconditioned {} vs plain {}",
        r1.iterations,
        r0.iterations
    );
}

#[test]
fn max_iterations_is_a_hard_limit() {
    let (d, n) = CLUSTER;
    let (q, lambda, _) = clustered(3);
    for b in 1..=MAX_EIG_BLOCK {
        for max in [0u64, 1, 7] {
            let mut p = DenseProblem::new(q.clone());
            let (r, _, c) = run(&mut p, &lambda, (d, n), b, max, EigStop::residual(1e-12));
            assert_eq!(r.iterations, max, "block {b}, limit {max}");
            assert_eq!(r.end, EigEnd::Limit, "block {b}, limit {max}");
            assert_eq!(c.eig_iterations, max, "block {b}, limit {max}");
            assert!(c.q_products <= b as u64 * (1 + max));
            assert!(r.theta.is_finite() && r.residual > 0.0);
        }
    }
}

/// The escape rule stops at a usable Ritz value (below -eta / 2) once it has stopped improving,
/// long before the residual converges, and within the promised distance of lambda_min; with a
/// threshold below lambda_min it never fires and the residual rule decides.
#[test]
fn usable_direction_stops_early() {
    let (d, n) = CLUSTER;
    let (q, lambda, lmin) = clustered(5);
    let solve = |b, stop| {
        run(
            &mut DenseProblem::new(q.clone()),
            &lambda,
            (d, n),
            b,
            100_000,
            stop,
        )
    };
    let full = solve(2, EigStop::residual(1e-12)).0;
    assert_eq!(full.end, EigEnd::Converged);
    for b in 1..=MAX_EIG_BLOCK {
        let eta = 0.2;
        let (r, x, _) = solve(b, EigStop::escape(eta, 1e-12, 0.03));
        println!("block {b}: {r:?} (lambda_min {lmin})");
        assert_eq!(r.end, EigEnd::Usable, "block {b}");
        assert!(
            r.theta < -0.5 * eta && r.theta >= lmin - 1e-12,
            "block {b}: {}",
            r.theta
        );
        assert!(
            r.theta - lmin <= 0.2 * r.theta.abs(),
            "block {b}: {} vs {lmin}",
            r.theta
        );
        // theta is the Rayleigh quotient of the returned unit vector.
        let x = DVector::from_vec(x);
        assert!((x.dot(&(&q * &x)) - r.theta).abs() <= 1e-12 * q.abs().max());
        if b == 2 {
            assert!(r.iterations < full.iterations, "{r:?} vs {full:?}");
        }
        // A threshold below lambda_min: only the residual can stop it.
        let (r, _, _) = solve(b, EigStop::escape(-4.0 * lmin, 1e-9, 0.03));
        assert_eq!(r.end, EigEnd::Converged, "block {b}");
    }
}

#[test]
fn scratch_grows_with_the_block_and_is_clamped() {
    let (d, n) = (3, 10);
    for b in 1..MAX_EIG_BLOCK {
        assert!(eig_req(d, n, b).f64s < eig_req(d, n, b + 1).f64s);
    }
    assert_eq!(eig_req(d, n, 0), eig_req(d, n, 1));
    assert_eq!(eig_req(d, n, 9), eig_req(d, n, MAX_EIG_BLOCK));
    assert_eq!(MAX_EIG_BLOCK, 5);
}
