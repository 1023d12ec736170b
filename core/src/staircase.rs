//! The Riemannian Staircase (Algorithm 1) with saddle escape: optimize at rank r, verify, and if the
//! certificate fails lift to r + 1 along the eigenvector of negative curvature.

use crate::certificate::{min_eigenpair, test_shift, EigScratch, ShiftTest};
use crate::matrices::Factor;
use crate::stiefel::{inner, lift, project_tangent, retract, Shape};
use crate::trust_region::{
    lambda_blocks, rtr, Counters, OptError, Problem, RtrOptions, RtrScratch, RtrStop, WorkLimits,
};

/// How the staircase ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum StairEnd {
    /// lambda_min(S) >= -eta was proven at the final point.
    Verified,
    /// The certificate failed at r_max.
    MaxRank,
    /// A work limit ran out before verification succeeded.
    Budget,
    /// The eigen-solver found no direction of sufficiently negative curvature although the
    /// factorization failed (or the escape step failed).
    EigenSolver,
}

/// Everything the staircase needs besides the problem.
pub struct StairCtx<'s, 'a> {
    /// Explicit certificate factor.
    pub cert: &'s mut Factor<'a>,
    /// Trust-region scratch (sized for r_max).
    pub rtr: &'s mut RtrScratch<'a>,
    /// Eigen-solver scratch.
    pub eig: &'s mut EigScratch<'a>,
    /// Y Q~ at the current point (r_max * dn).
    pub yq: &'s mut [f64],
    /// Lambda blocks (n d^2).
    pub lambda: &'s mut [f64],
    /// A second point buffer (r_max * dn) for lifting.
    pub y2: &'s mut [f64],
    /// Microseconds spent in verification (certificate factorizations and eigen-solves).
    pub verify_us: u64,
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
}

/// F(Y) and Lambda at Y (fills ctx.yq and ctx.lambda).
pub fn evaluate<P: Problem>(
    problem: &mut P,
    y: &[f64],
    shape: Shape,
    ctx: &mut StairCtx<'_, '_>,
    counters: &mut Counters,
) -> Result<f64, OptError> {
    let len = shape.len();
    let f = problem.cost(&y[..len], shape, &mut ctx.yq[..len])?;
    counters.q_products += 1;
    lambda_blocks(
        &y[..len],
        &ctx.yq[..len],
        shape,
        &mut ctx.lambda[..shape.n * shape.d * shape.d],
    );
    Ok(f)
}

fn budget_left<P: Problem>(problem: &mut P, c: &Counters, l: &WorkLimits) -> bool {
    c.rtr_iterations < l.rtr_iterations
        && c.hvps < l.hvps
        && c.cg_iterations < l.cg_iterations
        && !problem.out_of_time()
}

/// Run Algorithm 1 from `y` at rank `r0`; `y` holds the final point at the returned rank.
#[allow(clippy::too_many_arguments)]
pub fn riemannian_staircase<P: Problem>(
    problem: &mut P,
    edges: &[crate::graph::Edge],
    d: usize,
    n: usize,
    r0: usize,
    y: &mut [f64],
    opts: &StairOptions,
    counters: &mut Counters,
    ctx: &mut StairCtx<'_, '_>,
) -> Result<StairResult, OptError> {
    let mut r = r0;
    let mut last_theta = None;
    loop {
        counters.staircase_levels += 1;
        let shape = Shape { r, d, n };
        let res = rtr(problem, y, shape, &opts.rtr, opts.limits, counters, ctx.rtr)?;
        evaluate(problem, y, shape, ctx, counters)?;
        match test_shift(ctx.cert, d, n, edges, ctx.lambda, opts.eta, None)
            .map_err(|_| OptError::Solve)?
        {
            ShiftTest::Proven { .. } => {
                return Ok(StairResult {
                    r,
                    end: StairEnd::Verified,
                    last_stop: res.stop,
                    last_theta,
                });
            }
            ShiftTest::Failed { .. } => {}
        }
        if res.stop == RtrStop::Budget || !budget_left(problem, counters, &opts.limits) {
            return Ok(StairResult {
                r,
                end: StairEnd::Budget,
                last_stop: res.stop,
                last_theta,
            });
        }
        if r >= opts.r_max {
            return Ok(StairResult {
                r,
                end: StairEnd::MaxRank,
                last_stop: res.stop,
                last_theta,
            });
        }
        // Per escape at most eig_max_iterations, and never past the global eigen-solver budget.
        let eig_budget = opts.eig_max_iterations.min(
            opts.limits
                .eig_iterations
                .saturating_sub(counters.eig_iterations),
        );
        if eig_budget == 0 {
            return Ok(StairResult {
                r,
                end: StairEnd::Budget,
                last_stop: res.stop,
                last_theta,
            });
        }
        let eig = min_eigenpair(
            problem,
            ctx.lambda,
            d,
            n,
            eig_budget,
            opts.eig_tol,
            opts.seed ^ r as u64,
            counters,
            ctx.eig,
        )?;
        last_theta = Some(eig.theta);
        if !(eig.theta < -opts.eta * 1e-3) {
            return Ok(StairResult {
                r,
                end: StairEnd::EigenSolver,
                last_stop: res.stop,
                last_theta,
            });
        }
        if !escape_saddle(
            problem,
            y,
            Shape { r, d, n },
            eig.theta,
            ctx,
            opts,
            counters,
        )? {
            return Ok(StairResult {
                r,
                end: StairEnd::EigenSolver,
                last_stop: res.stop,
                last_theta,
            });
        }
        r += 1;
    }
}

/// Lift Y to rank r + 1 along the eigenvector v (Y+ = retract([Y; 0], alpha [0; v^T])), halving
/// alpha until the cost decreases and the gradient is large enough for the trust region to move.
fn escape_saddle<P: Problem>(
    problem: &mut P,
    y: &mut [f64],
    shape: Shape,
    theta: f64,
    ctx: &mut StairCtx<'_, '_>,
    opts: &StairOptions,
    counters: &mut Counters,
) -> Result<bool, OptError> {
    let (r, d, n) = (shape.r, shape.d, shape.n);
    let up = Shape { r: r + 1, d, n };
    let len = up.len();
    let f0 = inner(&y[..shape.len()], &ctx.yq[..shape.len()]);
    lift(&y[..shape.len()], shape, r + 1, &mut ctx.y2[..len]);
    let alpha_min: f64 = 1e-6;
    let mut alpha = (16.0 * alpha_min).max(10.0 * opts.rtr.grad_tol / libm::fabs(theta));
    let v = ctx.eig.vector();
    while alpha >= alpha_min {
        // Direction [0; alpha v^T] in the lifted space (tangent: Y+_i^T dot_i = 0).
        let dir = &mut ctx.yq[..len];
        dir.fill(0.0);
        for c in 0..d * n {
            dir[c * (r + 1) + r] = alpha * v[c];
        }
        retract(&ctx.y2[..len], dir, up, &mut y[..len])?;
        problem.q_product(&y[..len], up, &mut ctx.yq[..len])?;
        counters.q_products += 1;
        let f = inner(&y[..len], &ctx.yq[..len]);
        // Riemannian gradient norm at the trial point: grad = Proj(2 Y Q~), in the yq buffer.
        let mut gsq = 0.0;
        for x in ctx.yq[..len].iter_mut() {
            *x *= 2.0;
        }
        project_tangent(&y[..len], &mut ctx.yq[..len], up);
        for x in ctx.yq[..len].iter() {
            gsq += x * x;
        }
        if f < f0 && libm::sqrt(gsq) > opts.rtr.grad_tol {
            return Ok(true);
        }
        alpha *= 0.5;
    }
    // Restore the unlifted point.
    let src = &ctx.y2[..len];
    for c in 0..d * n {
        for k in 0..r {
            y[c * r + k] = src[c * (r + 1) + k];
        }
    }
    Ok(false)
}
