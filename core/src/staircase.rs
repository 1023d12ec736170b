//! The Riemannian Staircase (Algorithm 1) with saddle escape: optimize at rank r, verify, and if the
//! certificate fails lift to r + 1 along the eigenvector of negative curvature.
//!
//! The algorithm sees the problem through [`Levels`]: optimize at a rank, verify there, escape to
//! the next rank. Each step brings and returns its own memory (the SE-Sync implementation,
//! `solver::phases`, carves it per phase), so the staircase holds only the point Y.

use crate::problem::Problem;
use crate::stiefel::{inner, lift, project_tangent, retract, Shape};
use crate::trust_region::{Counters, OptError, RtrOptions, RtrResult, RtrStop, WorkLimits};

/// How the staircase ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum StairEnd {
    /// lambda_min(S) >= -eta was proven at the final point.
    Verified,
    /// The certificate failed at the largest rank allowed (by r_max or by the memory).
    MaxRank,
    /// A work limit ran out before verification succeeded.
    Budget,
    /// The eigen-solver found no direction of sufficiently negative curvature although the
    /// factorization failed (or the escape step failed).
    EigenSolver,
}

/// Staircase settings.
#[derive(Clone, Copy, Debug)]
pub struct StairOptions {
    /// Largest rank.
    pub r_max: usize,
    /// Certification shift eta.
    pub eta: f64,
    /// Trust-region options.
    pub rtr: RtrOptions,
    /// Global limits.
    pub limits: WorkLimits,
    /// Eigen-solver iterations per call.
    pub eig_max_iterations: u64,
    /// Eigen-solver relative residual tolerance.
    pub eig_tol: f64,
    /// Eigen-solver stall fraction for a usable direction ([`crate::certificate::EigStop`]).
    pub eig_stall: f64,
    /// Seed of the eigen-solver start.
    pub seed: u64,
}

/// Result of the staircase: the final rank and how it ended.
#[derive(Clone, Copy, Debug)]
pub struct StairResult {
    /// Final rank r.
    pub r: usize,
    /// End state.
    pub end: StairEnd,
    /// Last trust-region stop reason.
    pub last_stop: RtrStop,
    /// Rayleigh quotient of the last escape direction, if one was computed.
    pub last_theta: Option<f64>,
    /// F(Y) at the returned point when its verification was the last step, so that the levels'
    /// Lambda still holds that point's blocks (`None` after a failed escape, which moves Y).
    pub value: Option<f64>,
}

/// What an escape attempt found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Escape {
    /// Y now holds a point of rank r + 1 with lower cost (theta: the curvature used).
    Lifted {
        /// Rayleigh quotient of the direction.
        theta: f64,
        /// ||grad F|| at the lifted point.
        grad_norm: f64,
    },
    /// No usable direction (theta: the smallest Ritz value, if the eigen-solver ran).
    Failed {
        /// Rayleigh quotient of the best direction found.
        theta: Option<f64>,
    },
}

/// The three steps of a staircase level, each with its own working memory.
pub trait Levels {
    /// Error type of the steps (out of memory, numerical failures).
    type Error: From<OptError>;
    /// The trust region at rank `shape.r` from `y` (updated in place). It leaves Lambda(Y) at the
    /// final point in the levels' state, with F(Y) in [`RtrResult::cost`].
    fn optimize(
        &mut self,
        y: &mut [f64],
        shape: Shape,
        opts: &RtrOptions,
        counters: &mut Counters,
    ) -> Result<RtrResult, Self::Error>;
    /// Whether lambda_min(S) >= -eta is proven at `y`, the point the last `optimize` returned
    /// (F(Y) = `f` there, and Lambda(Y) in the levels' state).
    fn verify(
        &mut self,
        y: &[f64],
        shape: Shape,
        eta: f64,
        f: f64,
        counters: &mut Counters,
    ) -> Result<bool, Self::Error>;
    /// The direction of most negative curvature of S at the last verified point (at most
    /// `eig_budget` eigen-solver iterations), and the lift of `y` (cost `f0`) along it to rank
    /// `shape.r + 1` (`y` must hold (r + 1) d n entries).
    #[allow(clippy::too_many_arguments)]
    fn escape(
        &mut self,
        y: &mut [f64],
        shape: Shape,
        f0: f64,
        opts: &StairOptions,
        eig_budget: u64,
        counters: &mut Counters,
    ) -> Result<Escape, Self::Error>;
    /// A level's point whose certificate failed: a candidate estimate (its rounding may beat the
    /// final level's when the relaxation is not exact). It leaves what `verify` evaluated (Lambda)
    /// as it was: [`StairResult::value`] relies on it.
    fn candidate(
        &mut self,
        y: &[f64],
        shape: Shape,
        counters: &mut Counters,
    ) -> Result<(), Self::Error>;
    /// Whether the wall-time budget is spent.
    fn out_of_time(&mut self) -> bool;
}

/// Whether the work limits and the wall-time budget leave room for more.
pub fn budget_left<L: Levels>(levels: &mut L, c: &Counters, l: &WorkLimits) -> bool {
    c.rtr_iterations < l.rtr_iterations
        && c.hvps < l.hvps
        && c.cg_iterations < l.cg_iterations
        && !levels.out_of_time()
}

/// Run Algorithm 1 from `y` at rank `r0` up to rank `opts.r_max`; `y` (r_max d n entries) holds
/// the final point at the returned rank.
pub fn riemannian_staircase<L: Levels>(
    levels: &mut L,
    n: usize,
    d: usize,
    r0: usize,
    y: &mut [f64],
    opts: &StairOptions,
    counters: &mut Counters,
) -> Result<StairResult, L::Error> {
    let mut r = r0;
    let mut last_theta = None;
    let mut rtr = opts.rtr;
    loop {
        counters.staircase_levels += 1;
        let shape = Shape { r, d, n };
        let res = levels.optimize(y, shape, &rtr, counters)?;
        let f = res.cost;
        let proven = levels.verify(y, shape, opts.eta, f, counters)?;
        let end = |end| StairResult {
            r,
            end,
            last_stop: res.stop,
            last_theta,
            value: Some(f),
        };
        if proven {
            return Ok(end(StairEnd::Verified));
        }
        levels.candidate(y, shape, counters)?;
        if res.stop == RtrStop::Budget || !budget_left(levels, counters, &opts.limits) {
            return Ok(end(StairEnd::Budget));
        }
        if r >= opts.r_max {
            return Ok(end(StairEnd::MaxRank));
        }
        // Per escape at most eig_max_iterations, and never past the global eigen-solver budget.
        let eig_budget = opts.eig_max_iterations.min(
            opts.limits
                .eig_iterations
                .saturating_sub(counters.eig_iterations),
        );
        if eig_budget == 0 {
            return Ok(end(StairEnd::Budget));
        }
        match levels.escape(y, shape, f, opts, eig_budget, counters)? {
            Escape::Lifted { theta, grad_norm } => {
                last_theta = Some(theta);
                // Near a saddle with small curvature the lifted point's gradient can be below the
                // tolerance: the next level's trust region must still move off it.
                rtr.grad_tol = opts.rtr.grad_tol.min(0.1 * grad_norm);
            }
            Escape::Failed { theta } => {
                last_theta = theta.or(last_theta);
                return Ok(StairResult {
                    r,
                    end: StairEnd::EigenSolver,
                    last_stop: res.stop,
                    last_theta,
                    value: None,
                });
            }
        }
        r += 1;
    }
}

/// Largest step [`escape_saddle`] tries along the (unit) escape direction.
pub const ALPHA_MAX: f64 = 1.0;

/// Whether a Ritz value is negative enough to escape along: below -eta / 1000.
pub fn usable_curvature(theta: f64, eta: f64) -> bool {
    theta < -eta * 1e-3
}

/// Lift Y (cost `f0`) to rank r + 1 along the unit eigenvector `v` (d n entries):
/// Y+ = retract([Y; 0], alpha [0; v^T]), halving alpha until the cost decreases and the gradient is
/// large enough for the trust region to move; failing that, the largest step that decreased the
/// cost (its gradient is then below `grad_tol`, and the caller tightens the next trust region);
/// failing that, doubling alpha up to [`ALPHA_MAX`] until the cost decreases. (The first step,
/// 10 grad_tol / |theta|, makes a decrease of about 100 grad_tol^2 / |theta|: under a tight
/// `grad_tol` that is below the rounding of F itself, and no smaller step can show one.)
/// Returns the gradient norm at Y+, or `None` (no step decreased the cost: `y` holds the unlifted
/// point again). `y2` and `dir` need (r + 1) d n entries each.
#[allow(clippy::too_many_arguments)]
pub fn escape_saddle<P: Problem>(
    problem: &mut P,
    y: &mut [f64],
    shape: Shape,
    f0: f64,
    theta: f64,
    v: &[f64],
    grad_tol: f64,
    y2: &mut [f64],
    dir: &mut [f64],
    counters: &mut Counters,
) -> Result<Option<f64>, OptError> {
    let (r, d, n) = (shape.r, shape.d, shape.n);
    let up = Shape { r: r + 1, d, n };
    let len = up.len();
    let (y2, dir) = (&mut y2[..len], &mut dir[..len]);
    lift(&y[..shape.len()], shape, r + 1, y2);
    let alpha_min: f64 = 1e-6;
    let alpha0 = (16.0 * alpha_min).max(10.0 * grad_tol / libm::fabs(theta));
    // Y+ at step alpha into `y`: F there and the Riemannian gradient's norm, grad = Proj(2 Y Q~),
    // in `dir` (a non-finite F fails every test below).
    let place = |alpha: f64, y: &mut [f64], dir: &mut [f64]| {
        // Direction [0; alpha v^T] in the lifted space (tangent: Y+_i^T dot_i = 0).
        dir.fill(0.0);
        for c in 0..d * n {
            dir[c * (r + 1) + r] = alpha * v[c];
        }
        retract(y2, dir, up, &mut y[..len])
    };
    let mut trial = |alpha: f64, y: &mut [f64], dir: &mut [f64]| -> Result<(f64, f64), OptError> {
        place(alpha, y, dir)?;
        problem.q_product(&y[..len], up, dir)?;
        counters.q_products += 1;
        let f = inner(&y[..len], dir);
        for x in dir.iter_mut() {
            *x *= 2.0;
        }
        project_tangent(&y[..len], dir, up);
        let mut gsq = 0.0;
        for x in dir.iter() {
            gsq += x * x;
        }
        Ok((f, libm::sqrt(gsq)))
    };
    // The largest step that decreased the cost, and its gradient norm.
    let mut fallback: Option<(f64, f64)> = None;
    let mut alpha = alpha0;
    while alpha >= alpha_min {
        let (f, g) = trial(alpha, y, dir)?;
        if f < f0 && g > grad_tol {
            return Ok(Some(g));
        }
        if f < f0 && fallback.is_none() && g > 0.0 {
            fallback = Some((alpha, g));
        }
        alpha *= 0.5;
    }
    if let Some((alpha, g)) = fallback {
        place(alpha, y, dir)?;
        return Ok(Some(g));
    }
    let mut alpha = 2.0 * alpha0;
    while alpha <= ALPHA_MAX {
        let (f, g) = trial(alpha, y, dir)?;
        if f < f0 && g > 0.0 {
            return Ok(Some(g));
        }
        alpha *= 2.0;
    }
    // Restore the unlifted point.
    for c in 0..d * n {
        for k in 0..r {
            y[c * r + k] = y2[c * (r + 1) + k];
        }
    }
    Ok(None)
}

/// F(Y) at `y`, with Y Q~ left in `yq` and Lambda = SymBlockDiag(Y^T Y Q~) in `lambda`.
pub fn evaluate<P: Problem>(
    problem: &mut P,
    y: &[f64],
    shape: Shape,
    yq: &mut [f64],
    lambda: &mut [f64],
    counters: &mut Counters,
) -> Result<f64, OptError> {
    let len = shape.len();
    let f = problem.cost(&y[..len], shape, &mut yq[..len])?;
    counters.q_products += 1;
    crate::trust_region::lambda_blocks(
        &y[..len],
        &yq[..len],
        shape,
        &mut lambda[..shape.n * shape.d * shape.d],
    );
    Ok(f)
}
