//! After the staircase: verify (the bound), round (Algorithm 2), recover the translations (20), and
//! polish with tighter trust-region rounds while the bound is loose and budget remains.

use super::bounds::{best_bound, Bound};
use super::{Options, SolveError, Timings};
use crate::graph::Edge;
use crate::problem::{Problem, SeSync};
use crate::rounding::round_solution;
use crate::staircase::{evaluate, StairCtx};
use crate::stiefel::Shape;
use crate::translations::recover_translations;
use crate::trust_region::{rtr, Counters, OptError, RtrScratch};

/// The rounded estimate and what was proven about it.
#[derive(Clone, Copy, Debug)]
pub(super) struct Estimate {
    /// F(Q~ R^T R) of the rounded rotations (with their optimal translations).
    pub cost: f64,
    /// F(Q~ Y^T Y) at the final point.
    pub sdp_value: f64,
    /// The suboptimality gap that counts as certified for `cost`.
    pub allowed: f64,
    /// The proven bound.
    pub bound: Bound,
    /// Numerical rank of Y.
    pub solution_rank: usize,
    /// Polishing rounds run.
    pub polish: usize,
}

/// Where the rounded estimate goes: rotations (d x dn column-major) and translations (n x d).
pub(super) struct Rounded<'s> {
    pub rot: &'s mut [f64],
    pub trans: &'s mut [f64],
}

/// Verify, round and recover translations at the staircase's final point `y` (rank `shape.r`),
/// polishing while that sharpens the bound. `verified`: the staircase proved its certificate.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn verify_and_round(
    problem: &mut SeSync<'_, '_, '_>,
    ctx: &mut StairCtx<'_, '_>,
    edges: &[Edge],
    y: &mut [f64],
    shape: Shape,
    verified: bool,
    opts: &Options,
    amplification: f64,
    out: &mut Rounded<'_>,
    counters: &mut Counters,
    timings: &mut Timings,
) -> Result<Estimate, SolveError> {
    let (d, n) = (shape.d, shape.n);
    let dn = (d * n) as f64;
    let mut polish = 0usize;
    let mut last_eta = f64::INFINITY;
    loop {
        let sdp_value = evaluate(problem, y, shape, ctx, counters)?;
        let t0 = problem.now_us();
        let (solution_rank, cost) = round(problem, &y[..shape.len()], shape, out, ctx.y2)?;
        let t1 = problem.now_us();
        timings.round_us += t1.saturating_sub(t0);
        let allowed = opts.allowed_gap(cost);
        let bound = best_bound(
            ctx,
            edges,
            d,
            n,
            sdp_value,
            cost,
            opts,
            verified,
            polish == 0,
            allowed,
            amplification,
        );
        timings.verify_us += problem.now_us().saturating_sub(t1);
        let bound = bound?;
        let mut estimate = Estimate {
            cost,
            sdp_value,
            allowed,
            bound,
            solution_rank,
            polish,
        };
        let closed = cost - bound.lower_bound <= allowed;
        // Polishing does not help when the factorization's rounding floor alone exceeds the budget
        // (the bound is then limited by floating point, not by how stationary Y is) ...
        let floor_bound =
            bound.floor * dn >= 0.9 * allowed.max(opts.gap_tol * libm::fabs(sdp_value));
        // ... and a round that did not halve the provable shift will not be helped by another.
        let stalled = bound.proven_eta > 0.5 * last_eta;
        last_eta = bound.proven_eta;
        if !verified || closed || polish >= opts.polish_rounds || floor_bound || stalled {
            return Ok(estimate);
        }
        polish += 1;
        if !polish_round(
            problem, y, shape, opts, polish, sdp_value, counters, ctx.rtr, timings,
        )? {
            // Nothing moved (budget or already stationary): the next round would repeat this one.
            estimate.sdp_value = evaluate(problem, y, shape, ctx, counters)?;
            estimate.polish = polish;
            return Ok(estimate);
        }
    }
}

/// Round Y to rotations (Algorithm 2), recover their optimal translations (20), and evaluate the
/// rounded cost F(Q~ R^T R) using `buf` (>= d * dn) as scratch. Returns (rank of Y, cost).
#[inline(always)]
fn round(
    problem: &mut SeSync<'_, '_, '_>,
    y: &[f64],
    shape: Shape,
    out: &mut Rounded<'_>,
    buf: &mut [f64],
) -> Result<(usize, f64), SolveError> {
    let spectrum = round_solution(y, shape, out.rot).map_err(OptError::Dense)?;
    let solution_rank = spectrum.rank(1e-6);
    recover_translations(problem.dm, out.rot, out.trans).map_err(SolveError::Sparse)?;
    // The rounded rotations as a rank-d point.
    let rank_d = Shape {
        r: shape.d,
        ..shape
    };
    let len = rank_d.len();
    let cost = problem.cost(&out.rot[..len], rank_d, &mut buf[..len])?;
    Ok((solution_rank, cost))
}

/// One polishing round: the trust region at a tighter gradient tolerance (round `polish`, 1-based).
/// Returns whether it moved.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn polish_round(
    problem: &mut SeSync<'_, '_, '_>,
    y: &mut [f64],
    shape: Shape,
    opts: &Options,
    polish: usize,
    sdp_value: f64,
    counters: &mut Counters,
    scratch: &mut RtrScratch<'_>,
    timings: &mut Timings,
) -> Result<bool, SolveError> {
    let mut tight = opts.rtr;
    let scale = libm::fabs(sdp_value).max(1e-300);
    tight.grad_tol = opts
        .rtr
        .grad_tol
        .min(scale * 1e-7 * libm::pow(1e-2, polish as f64 - 1.0));
    tight.precon_grad_tol = 0.0;
    tight.rel_decrease_tol = 1e-14; // stop once progress is at roundoff level
    tight.step_tol = 0.0;
    tight.max_iterations = 10;
    let before = counters.rtr_iterations;
    let t0 = problem.now_us();
    rtr(problem, y, shape, &tight, opts.limits, counters, scratch)?;
    timings.optimize_us += problem.now_us().saturating_sub(t0);
    Ok(counters.rtr_iterations != before)
}
