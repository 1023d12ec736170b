//! The SE-Sync problem on the Stiefel product St(d, r)^n (Problem 9): minimize F(Y) = tr(Q~ Y^T Y).
//!
//! Manopt-style, the optimizer ([`crate::trust_region`], and the staircase and certificate built on
//! it) sees the problem only through [`Problem`]: the product with Q~ ([`Problem::q_product`]),
//! from which the cost ([`Problem::cost`]), the Euclidean gradient ([`euclidean_gradient`]) and the
//! Hessian-vector product ([`Problem::hessian_product`]) follow, and the preconditioner
//! ([`Problem::precondition`]). The Riemannian side (projections, retraction) is [`crate::stiefel`].
//!
//! [`SeSync`] is the instance the solver runs: Q~ products through [`DataMatrices`] (23), and the
//! preconditioner of [`Preconditioner`] (factored by [`factor_preconditioner`]).

use crate::dense::DenseError;
use crate::graph::Edge;
use crate::matrices::{
    connection_laplacian_lambda_max, connection_laplacian_norm_bound, fill_rotational,
    DataMatrices, Factor,
};
use crate::sparse::SparseError;
use crate::stiefel::{inner, sub_block_products, Shape};

/// Failures inside the optimizer: only bad numbers or a failed linear solve can cause them.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum OptError {
    /// A small dense kernel failed (non-finite iterate).
    Dense(DenseError),
    /// A cost or product was not finite.
    NonFinite,
    /// A sparse solve in a product or preconditioner failed.
    Solve,
}

impl From<DenseError> for OptError {
    fn from(e: DenseError) -> Self {
        OptError::Dense(e)
    }
}

/// A monotone clock in microseconds (firmware: a cycle counter; host: `Instant`). Used for phase
/// timings and the wall-time budget; the core never reads time any other way. The clock is also
/// the solver's one channel back to its host while it runs: [`Clock::event`] (a progress display).
pub trait Clock {
    /// Microseconds since an arbitrary origin.
    fn micros(&mut self) -> u64;
    /// What the solver is doing (default: ignored). Never changes the result.
    fn event(&mut self, _event: SolveEvent) {}
}

/// A solver event, for progress displays.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SolveEvent {
    /// The trust region starts at staircase rank `rank`.
    Level {
        /// The rank.
        rank: usize,
    },
    /// A trust-region iteration finished.
    Iteration {
        /// Iteration number within this trust-region run (1-based).
        k: u64,
        /// ||grad F(Y)|| at the current point.
        grad_norm: f64,
    },
    /// Verification (certificate factorizations, or the eigen-solver) starts at rank `rank`.
    Verification {
        /// The rank.
        rank: usize,
    },
}

/// A clock that always reads 0: no timings, no time budget.
pub struct NoClock;

impl Clock for NoClock {
    fn micros(&mut self) -> u64 {
        0
    }
}

/// What the optimizer needs from the problem: products with the data matrix and a preconditioner.
pub trait Problem {
    /// out = X Q~ for X of the given shape (r x dn, column-major).
    fn q_product(&mut self, x: &[f64], shape: Shape, out: &mut [f64]) -> Result<(), OptError>;
    /// out = X P^{-1}, an approximation of X Q~^{-1} (before projection to the tangent space).
    fn precondition(&mut self, x: &[f64], shape: Shape, out: &mut [f64]) -> Result<(), OptError>;
    /// Microseconds on the problem's clock (0 when it has none).
    fn now_us(&mut self) -> u64 {
        0
    }
    /// Whether the wall-time budget is spent (checked at every outer and inner iteration).
    fn out_of_time(&mut self) -> bool {
        false
    }
    /// A trust-region iteration finished (for progress displays; default: ignored).
    fn iteration(&mut self, _k: u64, _grad_norm: f64) {}
    /// The cost F(Y) = <Y, Y Q~>, leaving Y Q~ in `yq` (the gradient and Lambda are formed from it).
    fn cost(&mut self, y: &[f64], shape: Shape, yq: &mut [f64]) -> Result<f64, OptError> {
        self.q_product(y, shape, yq)?;
        check_finite(inner(y, yq))
    }
    /// out = 2 (V Q~ - V Lambda): the Hessian-vector product (43) before the projection onto the
    /// tangent space at Y, with Lambda = SymBlockDiag(Y^T Y Q~) (n blocks of d x d).
    fn hessian_product(
        &mut self,
        v: &[f64],
        lambda: &[f64],
        shape: Shape,
        out: &mut [f64],
    ) -> Result<(), OptError> {
        self.q_product(v, shape, out)?;
        sub_block_products(v, lambda, shape, out);
        for o in out.iter_mut() {
            *o *= 2.0;
        }
        Ok(())
    }
}

/// The Euclidean gradient 2 Y Q~ of F, from Y Q~ (the Riemannian gradient (42) is its projection).
pub fn euclidean_gradient(yq: &[f64], grad: &mut [f64]) {
    for (g, v) in grad.iter_mut().zip(yq) {
        *g = 2.0 * v;
    }
}

/// `x` if it is finite, else [`OptError::NonFinite`].
pub fn check_finite(x: f64) -> Result<f64, OptError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(OptError::NonFinite)
    }
}

/// Preconditioner of the trust-region subproblem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Preconditioner {
    /// None.
    Identity,
    /// Inverse of the diagonal of L(G~rho).
    Jacobi,
    /// Cholesky of L(G~rho) + (lambda_max / 1e6) I (the reference's default).
    RegularizedCholesky,
}

/// Power iterations for the regularization's lambda_max: a scale, not a value to converge on. After
/// 8 the estimate is 0.78-0.97 of lambda_max on the datasets (sphere2500 lowest, intel highest;
/// 0.98-1.0 after 30), and every dataset takes the same trust-region steps and HVPs as with 30,
/// for 22 fewer products with L(G~rho) (4% of intel's instructions).
pub const SHIFT_POWER_ITERATIONS: usize = 8;

/// The regularization of the Cholesky preconditioner: lambda_max(L(G~rho)) / 1e6 (the reference's),
/// lambda_max estimated by [`SHIFT_POWER_ITERATIONS`] of power iteration, falling back to the
/// Gershgorin bound if the estimate is not positive. `scratch` needs 2 d n entries.
pub fn regularization_shift(d: usize, n: usize, edges: &[Edge], scratch: &mut [f64]) -> f64 {
    let estimate = {
        let (v, w) = scratch.split_at_mut(d * n);
        connection_laplacian_lambda_max(d, n, edges, SHIFT_POWER_ITERATIONS, v, w)
    };
    let lam_max = if estimate > 0.0 && estimate.is_finite() {
        estimate
    } else {
        connection_laplacian_norm_bound(d, n, edges, &mut scratch[..n])
    };
    lam_max / 1e6
}

/// The Jacobi preconditioner's diagonal: per pose, the sum of kappa over its edges.
pub fn jacobi_diagonal(edges: &[Edge], jacobi: &mut [f64]) {
    jacobi.fill(0.0);
    for e in edges {
        jacobi[e.i as usize] += e.kappa;
        jacobi[e.j as usize] += e.kappa;
    }
}

/// Fill and factor the preconditioner L(G~rho) + shift I into `rotf` (a rotational factor).
pub fn factor_preconditioner(
    d: usize,
    n: usize,
    edges: &[Edge],
    shift: f64,
    rotf: &mut Factor<'_>,
) -> Result<(), SparseError> {
    let (sym, values) = rotf.fill_target();
    fill_rotational(&sym, d, n, edges, shift, values);
    rotf.factor()
}

/// The SE-Sync instance of the optimizer's problem: products with Q~ and the preconditioner.
pub struct SeSync<'s, 'a, 'g, 'f> {
    /// The data matrices (Q~ products, translation recovery).
    pub dm: &'s mut DataMatrices<'a, 'g>,
    /// The factored preconditioner (see [`factor_preconditioner`]) while a phase holds one; without
    /// it the Cholesky preconditioner is an error.
    pub precond: Option<&'s mut Factor<'f>>,
    /// Which preconditioner to apply.
    pub kind: Preconditioner,
    /// Diagonal of L(G~rho) (per pose; the Jacobi preconditioner).
    pub jacobi: &'s [f64],
    /// The caller's clock.
    pub clock: &'s mut dyn Clock,
    /// Wall-time budget end on `clock` (u64::MAX: none).
    pub deadline_us: u64,
}

impl Problem for SeSync<'_, '_, '_, '_> {
    fn now_us(&mut self) -> u64 {
        self.clock.micros()
    }

    fn out_of_time(&mut self) -> bool {
        self.deadline_us != u64::MAX && self.clock.micros() >= self.deadline_us
    }

    fn iteration(&mut self, k: u64, grad_norm: f64) {
        self.clock.event(SolveEvent::Iteration { k, grad_norm });
    }

    fn q_product(&mut self, x: &[f64], shape: Shape, out: &mut [f64]) -> Result<(), OptError> {
        self.dm
            .q_product(x, shape.r, out)
            .map_err(|_| OptError::Solve)
    }

    fn precondition(&mut self, x: &[f64], shape: Shape, out: &mut [f64]) -> Result<(), OptError> {
        let len = shape.len();
        match self.kind {
            Preconditioner::Identity => out[..len].copy_from_slice(&x[..len]),
            Preconditioner::Jacobi => {
                let bs = shape.block();
                for i in 0..shape.n {
                    let s = 1.0 / self.jacobi[i];
                    for k in 0..bs {
                        out[i * bs + k] = x[i * bs + k] * s;
                    }
                }
            }
            Preconditioner::RegularizedCholesky => {
                // X P^{-1}: solve P Z^T = X^T; Y^T row-major (dn x r) is Y column-major in memory.
                out[..len].copy_from_slice(&x[..len]);
                self.precond
                    .as_mut()
                    .ok_or(OptError::Solve)?
                    .solve(&mut out[..len], shape.r)
                    .map_err(|_| OptError::Solve)?;
            }
        }
        Ok(())
    }
}
