//! After the staircase: verify (the bound), round (Algorithm 2), recover the translations (20), and
//! polish with tighter trust-region rounds while the bound is loose and budget remains.

use super::bounds::{best_bound, Bound};
use super::phases::Phases;
use super::{Options, Report, SolveError, Status, Timings};
use crate::matrices::FactorSizes;
use crate::staircase::{Levels, StairEnd, StairResult};
use crate::stiefel::Shape;
use crate::trust_region::Counters;

/// The rounded estimate and what was proven about it.
#[derive(Clone, Copy, Debug)]
pub(super) struct Estimate {
    /// Problem 1 of the returned estimate (the best rounding, or its local refinement).
    pub cost: f64,
    /// Problem 1 of the best rounded estimate of any staircase level, before refinement.
    pub rounded_cost: f64,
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

impl Estimate {
    /// The report of this estimate after `stair`: what was proven, and the work that proved it.
    #[inline(always)]
    pub fn report(
        &self,
        stair: &StairResult,
        max_rank: usize,
        counters: Counters,
        factors: [FactorSizes; 3],
        timings: Timings,
    ) -> Report {
        let verified = stair.end == StairEnd::Verified;
        let sdp_certified = verified && self.bound.lower_bound.is_finite();
        let gap = self.cost - self.bound.lower_bound;
        let certified = sdp_certified && gap <= self.allowed;
        Report {
            status: Status::of(
                certified,
                stair.end,
                (self.cost - self.sdp_value) > self.allowed,
            ),
            sdp_certified,
            certified,
            allowed_gap: self.allowed,
            cost: self.cost,
            rounded_cost: self.rounded_cost,
            sdp_value: self.sdp_value,
            lower_bound: self.bound.lower_bound,
            proven_eta: self.bound.proven_eta,
            rounding_floor: self.bound.floor,
            rigorous_lower_bound: self.bound.rigorous_lower_bound,
            polish_rounds: self.polish,
            gap,
            relative_gap: gap / libm::fabs(self.cost).max(1e-300),
            rank: stair.r,
            max_rank,
            solution_rank: self.solution_rank,
            counters,
            factors,
            timings,
        }
    }
}

/// Verify, round and recover translations at the staircase's final point `y` (rank `shape.r`),
/// polishing while that sharpens the bound. `verified`: the staircase proved its certificate.
/// The phases keep the best rounded estimate seen (this point's and earlier levels').
#[allow(clippy::too_many_arguments)]
pub(super) fn verify_and_round(
    phases: &mut Phases<'_, '_, '_>,
    y: &mut [f64],
    shape: Shape,
    verified: bool,
    opts: &Options,
    amplification: f64,
    counters: &mut Counters,
    round_us: &mut u64,
) -> Result<Estimate, SolveError> {
    let (d, n) = (shape.d, shape.n);
    let dn = (d * n) as f64;
    let edges = phases.dm.edges;
    let mut polish = 0usize;
    let mut last_eta = f64::INFINITY;
    loop {
        let sdp_value = phases.evaluate(y, shape, counters)?;
        let t0 = phases.clock.micros();
        let (solution_rank, _) = phases.round(y, shape)?;
        let cost = phases.best;
        *round_us += phases.clock.micros().saturating_sub(t0);
        let allowed = opts.allowed_gap(cost);
        let bound = phases.with_certificate(|c| {
            best_bound(
                c,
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
            )
        })?;
        let mut estimate = Estimate {
            cost,
            rounded_cost: cost,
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
        if !polish_round(phases, y, shape, opts, polish, sdp_value, counters)? {
            // Nothing moved (budget or already stationary): the next round would repeat this one.
            estimate.sdp_value = phases.evaluate(y, shape, counters)?;
            estimate.polish = polish;
            return Ok(estimate);
        }
    }
}

/// One polishing round: the trust region at a tighter gradient tolerance (round `polish`, 1-based).
/// Returns whether it moved.
fn polish_round(
    phases: &mut Phases<'_, '_, '_>,
    y: &mut [f64],
    shape: Shape,
    opts: &Options,
    polish: usize,
    sdp_value: f64,
    counters: &mut Counters,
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
    // A round runs until it meets its own tolerance (or progress is at roundoff level), within the
    // global limits: near a saddle of small negative curvature (where the staircase's trust region
    // stops on relative decrease) the descent takes tens of iterations, and a round cut short
    // leaves F(Y) above the SDP optimum and the bound loose by (-lambda_min(S)) d n.
    tight.max_iterations = opts.rtr.max_iterations;
    let before = counters.rtr_iterations;
    phases.optimize(y, shape, &tight, counters)?;
    Ok(counters.rtr_iterations != before)
}
