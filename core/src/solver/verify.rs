//! After the staircase: verify (the bound), round (Algorithm 2), recover the translations (20), and
//! polish with tighter trust-region rounds while the bound is loose and budget remains; when the
//! bound stays loose at a stationary point, escape the saddle that limits it (one rank up).

use super::bounds::{best_bound, Bound};
use super::phases::Phases;
use super::{Options, Report, SolveError, Status, Timings};
use crate::matrices::FactorSizes;
use crate::staircase::{budget_left, Escape, Levels, StairEnd, StairOptions, StairResult};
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
    /// Rank of the final point Y.
    pub rank: usize,
    /// Whether a saddle escape was attempted from the final rank (and failed).
    pub final_escape: bool,
}

impl Estimate {
    /// The estimate of a staircase that ended at its largest rank, as it stands: the best rounding
    /// of its levels, with no bound ([`Options::stop_at_max_rank`]).
    pub fn unbounded(phases: &Phases<'_, '_, '_>, stair: &StairResult, opts: &Options) -> Self {
        Estimate {
            cost: phases.best,
            rounded_cost: phases.best,
            sdp_value: stair.value.unwrap_or(f64::NAN),
            allowed: opts.allowed_gap(phases.best),
            bound: Bound::NONE,
            solution_rank: phases.candidate_rank,
            polish: 0,
            rank: stair.r,
            final_escape: false,
        }
    }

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
            rigorous_certified: sdp_certified
                && self.bound.rigorous_certified
                && self.cost - self.bound.rigorous_lower_bound <= self.allowed,
            polish_rounds: self.polish,
            gap,
            relative_gap: gap / libm::fabs(self.cost).max(1e-300),
            rank: self.rank,
            max_rank,
            solution_rank: self.solution_rank,
            final_escape: self.final_escape || stair.end == StairEnd::EigenSolver,
            counters,
            factors,
            timings,
        }
    }
}

/// Verify, round and recover translations at the staircase's final point `y` (rank `shape.r`),
/// polishing while that sharpens the bound. `verified`: the staircase proved its certificate.
/// `value`: F(Y) at `y` when the phases' Lambda already holds its blocks (the staircase's last
/// verification), which spares the first evaluation.
/// The phases keep the best rounded estimate seen (this point's and earlier levels').
///
/// The staircase stops once lambda_min(S) >= -eta_c is proven, but the gap tolerance needs a far
/// smaller shift. When polishing leaves the bound loose and the floor is not what limits it, Y is
/// a saddle of small negative curvature (in (-eta_c, -eta_needed)): it is escaped to rank r + 1
/// (up to `stair.r_max`) as the staircase would, and verification starts again there; `shape`
/// is then the new rank. A bound proven at an earlier point stays true and is kept if better.
///
/// Always inlined, like the solve's other steps: on its own it adds a frame to the deepest path
/// (704 bytes more stack on the Cortex-M7 image when a branch around its call kept it out of line).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn verify_and_round(
    phases: &mut Phases<'_, '_, '_>,
    y: &mut [f64],
    shape: &mut Shape,
    verified: bool,
    mut value: Option<f64>,
    opts: &Options,
    stair: &StairOptions,
    amplification: f64,
    counters: &mut Counters,
    round_us: &mut u64,
) -> Result<Estimate, SolveError> {
    let (d, n) = (shape.d, shape.n);
    let dn = (d * n) as f64;
    let mut polish = 0usize;
    let mut last_eta = f64::INFINITY;
    // The staircase proved eta_c at its final point; not at a point this function lifted to.
    let mut fresh = true;
    // The best bound proven so far, with the F(Y) and rank of its point.
    let mut kept: Option<(Bound, f64, usize)> = None;
    // A point about to be polished skips the search below a failed target (the polished point's
    // search supersedes it); when no polishing follows after all, the point is bounded again in
    // full, and polishing stops (`settled`).
    let may_defer = verified && opts.polish_rounds > 0;
    let (mut defer, mut settled) = (may_defer, false);
    loop {
        let shape_now = *shape;
        let sdp_value = match value.take() {
            Some(f) => f,
            None => phases.evaluate(y, shape_now, counters)?,
        };
        let t0 = phases.clock.micros();
        let (solution_rank, _) = phases.round(y, shape_now)?;
        let cost = phases.best;
        *round_us += phases.clock.micros().saturating_sub(t0);
        let allowed = opts.allowed_gap(cost);
        let proof = phases.proof;
        let tests = &mut counters.certificate_factorizations;
        let rigorous_tests = &mut counters.rigorous_factorizations;
        let bound = phases.with_certificate(|c| {
            best_bound(
                c,
                sdp_value,
                cost,
                opts,
                verified,
                fresh && polish == 0,
                allowed,
                amplification,
                proof,
                tests,
                rigorous_tests,
                defer && polish == 0,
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
            rank: shape_now.r,
            final_escape: false,
        };
        if let Some((b, v, sr)) = kept {
            if b.lower_bound > estimate.bound.lower_bound {
                (estimate.bound, estimate.sdp_value, estimate.solution_rank) = (b, v, sr);
            }
        }
        let closed = cost - estimate.bound.lower_bound <= allowed;
        // Polishing does not help when the factorization's rounding floor alone exceeds the budget
        // (the bound is then limited by floating point, not by how stationary Y is) ...
        let floor_bound =
            bound.floor * dn >= 0.9 * allowed.max(opts.gap_tol * libm::fabs(sdp_value));
        // ... and a round that did not halve the provable shift, or proved the one aimed at, will
        // not be helped by another.
        let stalled = bound.proven_eta > 0.5 * last_eta || bound.at_target;
        last_eta = bound.proven_eta;
        let polishing = !(!verified
            || closed
            || polish >= opts.polish_rounds
            || floor_bound
            || stalled
            || settled);
        if bound.deferred && !polishing {
            (defer, value, last_eta) = (false, Some(sdp_value), f64::INFINITY);
            continue;
        }
        if polishing {
            polish += 1;
            if polish_round(phases, y, shape_now, opts, polish, sdp_value, counters)? {
                continue;
            }
            // Nothing moved (budget or already stationary): the next round would repeat this one.
            let f = phases.evaluate(y, shape_now, counters)?;
            if bound.deferred {
                // Bound this point in full, without another round.
                (defer, settled, value, last_eta) = (false, true, Some(f), f64::INFINITY);
                continue;
            }
            if estimate.rank == shape_now.r && estimate.bound.lower_bound == bound.lower_bound {
                estimate.sdp_value = f;
            }
            estimate.polish = polish;
        }
        // Still loose, not because of the floor, with lambda_min(S) below minus the shift the gap
        // needs, at a point the polishing made stationary: a saddle. Lambda holds this point's
        // blocks (evaluated last), as the escape needs.
        if verified && !closed && !floor_bound && bound.shift_limited && shape_now.r < stair.r_max {
            kept = Some((estimate.bound, estimate.sdp_value, estimate.solution_rank));
            match lift(phases, y, shape_now, sdp_value, stair, counters)? {
                Lift::Up(up) => {
                    *shape = up;
                    (fresh, polish, last_eta) = (false, 0, f64::INFINITY);
                    (defer, settled) = (may_defer, false);
                    continue;
                }
                Lift::Failed => estimate.final_escape = true,
                // No escape scope was opened: the high-water has none of its memory.
                Lift::NoBudget => {}
            }
        }
        return Ok(estimate);
    }
}

/// What [`lift`] did.
enum Lift {
    /// Escaped and optimized at this shape.
    Up(Shape),
    /// Tried (the escape's memory was used) and found no usable direction.
    Failed,
    /// Not tried: no eigen-solver or other budget left.
    NoBudget,
}

/// Escape the saddle at `y` (rank `shape.r`, F = `f0`) to rank r + 1 along the eigenvector of
/// the most negative curvature of S and optimize there, within the budgets. Unless it went up,
/// `y` still holds the point of rank r.
fn lift(
    phases: &mut Phases<'_, '_, '_>,
    y: &mut [f64],
    shape: Shape,
    f0: f64,
    stair: &StairOptions,
    counters: &mut Counters,
) -> Result<Lift, SolveError> {
    let eig_budget = stair.eig_max_iterations.min(
        stair
            .limits
            .eig_iterations
            .saturating_sub(counters.eig_iterations),
    );
    if eig_budget == 0 || !budget_left(phases, counters, &stair.limits) {
        return Ok(Lift::NoBudget);
    }
    match phases.escape(y, shape, f0, stair, eig_budget, counters)? {
        Escape::Lifted { grad_norm, .. } => {
            let up = Shape {
                r: shape.r + 1,
                ..shape
            };
            let mut rtr = stair.rtr;
            rtr.grad_tol = rtr.grad_tol.min(0.1 * grad_norm);
            counters.staircase_levels += 1;
            phases.optimize(y, up, &rtr, counters)?;
            Ok(Lift::Up(up))
        }
        Escape::Failed { .. } => Ok(Lift::Failed),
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
