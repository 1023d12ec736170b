//! Riemannian trust region with truncated (Steihaug-Toint) preconditioned conjugate gradient
//! (Absil, Baker, Gallivan 2007; Boumal et al. 2016a), on St(d, r)^n, with the exact Hessian (43).
//!
//! The problem is reached through [`Problem`] (products with Q~ and the preconditioner); the
//! manifold geometry is [`crate::stiefel`]. All vectors are caller scratch ([`RtrScratch`]).

use crate::graph::MAX_D;
use crate::problem::{check_finite, euclidean_gradient};
use crate::stiefel::{axpy, inner, project_tangent, retract, sym_block, Shape};
use crate::workspace::{Arena, OutOfMemory, Req};

/// The problem interface lives with the problem; re-exported here, where the optimizer consumes it.
pub use crate::problem::{Clock, NoClock, OptError, Problem, SolveEvent};

/// Trust-region settings (defaults: the reference implementation's known-good values).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct RtrOptions {
    /// Initial trust-region radius, as a Euclidean (tangent-space) length: each run's first radius
    /// in the preconditioner's norm is the one at which tCG's first direction, the preconditioned
    /// gradient, has this length. The preconditioner's norm scales with the measurements' weights
    /// (on parking-garage a radius of 1 in it let the first step reach Euclidean length 94, with
    /// sqrt(d n) = 71 the length of the point itself); this length does not. Default 1.25 (the
    /// commit that set it gives the measurements).
    pub initial_radius: f64,
    /// Accept a step when rho exceeds this.
    pub acceptance: f64,
    /// Grow the radius when rho exceeds this and the step hit the boundary.
    pub expansion: f64,
    /// Radius factor on rejection.
    pub shrink: f64,
    /// Radius factor on expansion.
    pub grow: f64,
    /// Stop when ||grad F|| is below this.
    pub grad_tol: f64,
    /// Stop when the preconditioned gradient norm is below this.
    pub precon_grad_tol: f64,
    /// Stop when an accepted step decreases F by less than this, relatively.
    pub rel_decrease_tol: f64,
    /// Stop when an accepted step is shorter than this.
    pub step_tol: f64,
    /// Outer iterations at most.
    pub max_iterations: usize,
    /// tCG iterations per outer iteration at most.
    pub max_inner: usize,
    /// tCG residual reduction target kappa (linear) and exponent theta (superlinear): tCG stops
    /// once ||r|| <= ||r0|| min(||r0||^theta, kappa). The reference's defaults, 0.1 and 0.5.
    pub tcg_kappa: f64,
    /// See `tcg_kappa`.
    pub tcg_theta: f64,
}

impl Default for RtrOptions {
    fn default() -> Self {
        RtrOptions {
            initial_radius: 1.25,
            acceptance: 0.05,
            expansion: 0.9,
            shrink: 0.25,
            grow: 2.5,
            grad_tol: 1e-2,
            precon_grad_tol: 1e-4,
            rel_decrease_tol: 1e-6,
            step_tol: 1e-3,
            max_iterations: 1000,
            max_inner: 10000,
            tcg_kappa: 0.1,
            tcg_theta: 0.5,
        }
    }
}

/// Global work limits shared by all staircase levels (hard limits: never exceeded).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct WorkLimits {
    /// Trust-region (outer) iterations in total.
    pub rtr_iterations: u64,
    /// Hessian-vector products in total.
    pub hvps: u64,
    /// tCG iterations in total.
    pub cg_iterations: u64,
    /// Eigen-solver (LOBPCG) iterations in total, over all saddle escapes.
    pub eig_iterations: u64,
    /// Wall time in microseconds on the caller's clock, for the whole solve (u64::MAX: none).
    pub time_us: u64,
}

impl WorkLimits {
    /// No limit beyond the per-call options.
    pub const UNLIMITED: WorkLimits = WorkLimits {
        rtr_iterations: u64::MAX,
        hvps: u64::MAX,
        cg_iterations: u64::MAX,
        eig_iterations: u64::MAX,
        time_us: u64::MAX,
    };
}

/// Work done so far (monotone counters).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Counters {
    /// Staircase levels visited.
    pub staircase_levels: u64,
    /// Trust-region outer iterations.
    pub rtr_iterations: u64,
    /// Of those, the ones whose step was rejected (the radius shrank, the point stayed).
    pub rejected_steps: u64,
    /// Hessian-vector products.
    pub hvps: u64,
    /// tCG iterations.
    pub cg_iterations: u64,
    /// Products with Q~ (cost and gradient evaluations, Hessian products included).
    pub q_products: u64,
    /// Eigen-solver iterations.
    pub eig_iterations: u64,
    /// Numeric factorizations of the certificate matrix (shift tests).
    pub certificate_factorizations: u64,
    /// Of those, the ones for the rigorous bound (not counted in `certificate_factorizations`).
    pub rigorous_factorizations: u64,
}

/// Why the trust region stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum RtrStop {
    /// ||grad F|| < grad_tol.
    Gradient,
    /// Preconditioned gradient norm below tolerance.
    PreconditionedGradient,
    /// Relative decrease below tolerance.
    RelativeDecrease,
    /// Step shorter than tolerance.
    StepSize,
    /// The per-call iteration limit.
    MaxIterations,
    /// A global work limit (iterations, HVPs or CG iterations) ran out.
    Budget,
    /// The radius collapsed (no progress possible in floating point).
    RadiusCollapsed,
}

/// Result of one trust-region run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RtrResult {
    /// F(Y) at the returned point.
    pub cost: f64,
    /// ||grad F(Y)||.
    pub grad_norm: f64,
    /// Why it stopped.
    pub stop: RtrStop,
    /// Outer iterations of this run.
    pub iterations: u64,
}

/// Scratch vectors for [`rtr`]: five of r * d * n entries and one n*d*d block buffer.
///
/// Five is what the iteration needs at once: the gradient, the step eta, and tCG's residual,
/// direction and H direction. H eta is not stored: the model needs only <eta, H eta>, which tCG
/// updates from its scalars (one inner product <eta, H delta> per product). tCG's preconditioned
/// residual z lives in the H direction buffer: z is made after H delta has updated eta and the
/// residual, and is dead once the next direction is formed, before the next H delta. The candidate point and its Y Q~ reuse
/// tCG's residual and direction once tCG has returned, and the preconditioned gradient of the
/// stopping test is tCG's first preconditioned residual.
pub struct RtrScratch<'a> {
    grad: &'a mut [f64],
    eta: &'a mut [f64],
    res: &'a mut [f64],
    delta: &'a mut [f64],
    /// H delta, and the preconditioned residual z between two products.
    hdelta: &'a mut [f64],
    lambda: &'a mut [f64],
}

const RTR_VECTORS: usize = 5;

impl<'a> RtrScratch<'a> {
    /// Memory for rank up to `r_max`.
    pub fn req(r_max: usize, d: usize, n: usize) -> Req {
        Req::f64s(RTR_VECTORS * r_max * d * n + n * d * d)
    }
    /// Carve from an arena, Lambda's blocks included.
    pub fn new(
        r_max: usize,
        d: usize,
        n: usize,
        arena: &mut Arena<'a>,
    ) -> Result<Self, OutOfMemory> {
        let len = r_max * d * n;
        Ok(RtrScratch {
            grad: arena.f64s(len)?,
            eta: arena.f64s(len)?,
            res: arena.f64s(len)?,
            delta: arena.f64s(len)?,
            hdelta: arena.f64s(len)?,
            lambda: arena.f64s(n * d * d)?,
        })
    }

    /// Memory of [`Self::with_lambda`]: the five vectors alone.
    pub fn vectors_req(r: usize, d: usize, n: usize) -> Req {
        Req::f64s(RTR_VECTORS * r * d * n)
    }

    /// Carve the vectors for rank `r` and use the caller's Lambda buffer (n d^2 entries; its
    /// contents are overwritten).
    pub fn with_lambda<'b: 'a>(
        r: usize,
        d: usize,
        n: usize,
        lambda: &'a mut [f64],
        arena: &mut Arena<'b>,
    ) -> Result<Self, OutOfMemory> {
        let len = r * d * n;
        if lambda.len() < n * d * d {
            return Err(OutOfMemory {
                buffer: crate::error::Buffer::F64,
                requested: n * d * d,
                available: lambda.len(),
            });
        }
        Ok(RtrScratch {
            grad: arena.f64s(len)?,
            eta: arena.f64s(len)?,
            res: arena.f64s(len)?,
            delta: arena.f64s(len)?,
            hdelta: arena.f64s(len)?,
            lambda,
        })
    }
}

/// Lambda = SymBlockDiag_d(Y^T (Y Q~)) (Theorem 7), n blocks of d x d, from Y and YQ.
pub fn lambda_blocks(y: &[f64], yq: &[f64], shape: Shape, out: &mut [f64]) {
    let (r, d) = (shape.r, shape.d);
    let bs = shape.block();
    let mut s = [0.0; MAX_D * MAX_D];
    for i in 0..shape.n {
        sym_block(
            &y[i * bs..(i + 1) * bs],
            &yq[i * bs..(i + 1) * bs],
            r,
            d,
            &mut s,
        );
        out[i * d * d..(i + 1) * d * d].copy_from_slice(&s[..d * d]);
    }
}

/// grad F(Y) = Proj_Y(2 Y Q~) (42), from Y Q~.
fn gradient(y: &[f64], yq: &[f64], shape: Shape, grad: &mut [f64]) {
    euclidean_gradient(yq, grad);
    project_tangent(y, grad, shape);
}

struct Ctx<'p, P: Problem> {
    problem: &'p mut P,
    shape: Shape,
    counters: &'p mut Counters,
    limits: WorkLimits,
}

impl<P: Problem> Ctx<'_, P> {
    /// Hess F(Y)[V] = Proj_Y(2 V Q~ - 2 V Lambda) (43), with Lambda = SymBlockDiag(Y^T Y Q~).
    fn hess(
        &mut self,
        y: &[f64],
        lambda: &[f64],
        v: &[f64],
        out: &mut [f64],
    ) -> Result<(), OptError> {
        self.problem.hessian_product(v, lambda, self.shape, out)?;
        self.counters.q_products += 1;
        self.counters.hvps += 1;
        project_tangent(y, out, self.shape);
        Ok(())
    }

    fn precon(&mut self, y: &[f64], v: &[f64], out: &mut [f64]) -> Result<(), OptError> {
        self.problem.precondition(v, self.shape, out)?;
        project_tangent(y, out, self.shape);
        Ok(())
    }

    fn cost(&mut self, y: &[f64], yq: &mut [f64]) -> Result<f64, OptError> {
        let f = self.problem.cost(y, self.shape, yq)?;
        self.counters.q_products += 1;
        Ok(f)
    }

    /// Products, inner iterations and wall time left (checked at every outer and inner iteration).
    fn hvp_budget_left(&mut self) -> bool {
        self.counters.hvps < self.limits.hvps
            && self.counters.cg_iterations < self.limits.cg_iterations
            && !self.problem.out_of_time()
    }
}

/// Outcome of one truncated-CG solve.
struct TcgOut {
    hit_boundary: bool,
    /// <eta, H eta> of the returned step, from tCG's scalar recurrence.
    e_he: f64,
    out_of_budget: bool,
    /// The step's length in the preconditioner's norm (the radius when it hit the boundary).
    m_norm: f64,
}

/// Steihaug-Toint truncated CG for the trust-region subproblem, preconditioned, in the tangent space.
#[allow(clippy::too_many_arguments)]
fn tcg<P: Problem>(
    ctx: &mut Ctx<'_, P>,
    opts: &RtrOptions,
    y: &[f64],
    lambda: &[f64],
    grad: &[f64],
    radius: f64,
    s: &mut TcgVecs<'_>,
) -> Result<TcgOut, OptError> {
    s.eta.fill(0.0);
    s.res.copy_from_slice(grad);
    // s.hdelta holds the preconditioned gradient z: the caller computed it for its stopping test.
    let mut z_r = inner(s.hdelta, s.res);
    let mut d_pd = z_r;
    let mut e_pd = 0.0;
    let mut e_pe = 0.0;
    // <eta, H eta>: with eta' = eta + a delta, <eta', H eta'> = <eta, H eta> + 2 a <eta, H delta>
    // + a^2 <delta, H delta> (H symmetric), so H eta needs no vector of its own.
    let mut e_he = 0.0;
    for (dl, zv) in s.delta.iter_mut().zip(s.hdelta.iter()) {
        *dl = -zv;
    }
    let norm_r0 = libm::sqrt(inner(s.res, s.res));
    let target = norm_r0 * libm::pow(norm_r0, opts.tcg_theta).min(opts.tcg_kappa);
    let r2 = radius * radius;
    for _ in 0..opts.max_inner {
        if !ctx.hvp_budget_left() {
            return Ok(TcgOut {
                hit_boundary: false,
                e_he,
                out_of_budget: true,
                m_norm: libm::sqrt(e_pe),
            });
        }
        ctx.counters.cg_iterations += 1;
        ctx.hess(y, lambda, s.delta, s.hdelta)?;
        let d_hd = check_finite(inner(s.delta, s.hdelta))?;
        let e_hd = inner(s.eta, s.hdelta);
        let alpha = z_r / d_hd;
        let e_pe_new = e_pe + 2.0 * alpha * e_pd + alpha * alpha * d_pd;
        if d_hd <= 0.0 || e_pe_new >= r2 || !alpha.is_finite() {
            // Step to the boundary along delta (the M-norm of eta + tau delta equals the radius).
            let disc = (e_pd * e_pd + d_pd * (r2 - e_pe)).max(0.0);
            let tau = (-e_pd + libm::sqrt(disc)) / d_pd;
            let tau = if tau.is_finite() { tau } else { 0.0 };
            axpy(tau, s.delta, s.eta);
            return Ok(TcgOut {
                hit_boundary: true,
                e_he: e_he + 2.0 * tau * e_hd + tau * tau * d_hd,
                out_of_budget: false,
                m_norm: radius,
            });
        }
        e_pe = e_pe_new;
        axpy(alpha, s.delta, s.eta);
        e_he += 2.0 * alpha * e_hd + alpha * alpha * d_hd;
        axpy(alpha, s.hdelta, s.res);
        // Re-project the residual: keeps it tangent against accumulated rounding.
        project_tangent(y, s.res, ctx.shape);
        let norm_r = libm::sqrt(inner(s.res, s.res));
        if norm_r <= target {
            break;
        }
        ctx.precon(y, s.res, s.hdelta)?;
        let z_r_new = inner(s.hdelta, s.res);
        let beta = z_r_new / z_r;
        z_r = z_r_new;
        if !beta.is_finite() || z_r <= 0.0 {
            break;
        }
        for (dl, zv) in s.delta.iter_mut().zip(s.hdelta.iter()) {
            *dl = -zv + beta * *dl;
        }
        e_pd = beta * (e_pd + alpha * d_pd);
        d_pd = z_r + beta * beta * d_pd;
    }
    Ok(TcgOut {
        hit_boundary: false,
        e_he,
        out_of_budget: false,
        m_norm: libm::sqrt(e_pe),
    })
}

struct TcgVecs<'s> {
    eta: &'s mut [f64],
    res: &'s mut [f64],
    delta: &'s mut [f64],
    /// H delta, and z = P res from the residual's update to the next direction.
    hdelta: &'s mut [f64],
}

/// The first radius in the preconditioner's norm: the one at which tCG's first direction (the
/// preconditioned gradient, of preconditioner norm `pg` and Euclidean norm `z_norm`) has Euclidean
/// length `length`; `length` itself if that ratio is not a positive number.
fn first_radius(length: f64, pg: f64, z_norm: f64) -> f64 {
    let radius = length * (pg / z_norm);
    if radius.is_finite() && radius > 0.0 {
        radius
    } else {
        length
    }
}

/// Run the trust region from `y` (of `shape`, updated in place) until a stopping rule fires.
///
/// About 100 lines because the algorithm is: the outer loop of Absil et al.'s RTR with its seven
/// stopping rules, the acceptance test and the radius update, around one `tcg` call.
pub fn rtr<P: Problem>(
    problem: &mut P,
    y: &mut [f64],
    shape: Shape,
    opts: &RtrOptions,
    limits: WorkLimits,
    counters: &mut Counters,
    scratch: &mut RtrScratch<'_>,
) -> Result<RtrResult, OptError> {
    let len = shape.len();
    let y = &mut y[..len];
    let mut ctx = Ctx {
        problem,
        shape,
        counters,
        limits,
    };
    let grad = &mut scratch.grad[..len];
    let lambda = &mut scratch.lambda[..shape.n * shape.d * shape.d];
    let mut vecs = TcgVecs {
        eta: &mut scratch.eta[..len],
        res: &mut scratch.res[..len],
        delta: &mut scratch.delta[..len],
        hdelta: &mut scratch.hdelta[..len],
    };
    // Y Q~ lives in tCG's direction buffer and a candidate point in its residual buffer: both are
    // free whenever tCG is not running.
    let mut f = ctx.cost(y, vecs.delta)?;
    gradient(y, vecs.delta, shape, grad);
    lambda_blocks(y, vecs.delta, shape, lambda);
    let mut grad_norm = libm::sqrt(inner(grad, grad));
    // Set from the first direction before the first step (see `RtrOptions::initial_radius`).
    let mut radius = opts.initial_radius;
    let mut iterations = 0u64;
    let stop = loop {
        if grad_norm < opts.grad_tol {
            break RtrStop::Gradient;
        }
        ctx.precon(y, grad, vecs.hdelta)?;
        let pg = libm::sqrt(inner(grad, vecs.hdelta).max(0.0));
        if pg < opts.precon_grad_tol {
            break RtrStop::PreconditionedGradient;
        }
        if iterations as usize >= opts.max_iterations {
            break RtrStop::MaxIterations;
        }
        if ctx.counters.rtr_iterations >= ctx.limits.rtr_iterations || !ctx.hvp_budget_left() {
            break RtrStop::Budget;
        }
        if iterations == 0 {
            let z_norm = libm::sqrt(inner(vecs.hdelta, vecs.hdelta));
            radius = first_radius(opts.initial_radius, pg, z_norm);
        }
        if !(radius > 1e-300) {
            break RtrStop::RadiusCollapsed;
        }
        iterations += 1;
        ctx.counters.rtr_iterations += 1;
        let out = tcg(&mut ctx, opts, y, lambda, grad, radius, &mut vecs)?;
        // Model decrease: -<grad, eta> - 1/2 <eta, Hess eta>.
        let model_decrease = -inner(grad, vecs.eta) - 0.5 * out.e_he;
        retract(y, vecs.eta, shape, vecs.res)?;
        let f_new = ctx.cost(vecs.res, vecs.delta)?;
        let actual = f - f_new;
        // Rounding guard as in Manopt: near convergence both decreases are at roundoff level.
        let guard = 1e-12 * libm::fabs(f).max(1.0);
        let rho = (actual + guard) / (model_decrease + guard);
        let step = libm::sqrt(inner(vecs.eta, vecs.eta));
        let accepted = model_decrease > 0.0 && rho > opts.acceptance && f_new <= f;
        if !accepted {
            ctx.counters.rejected_steps += 1;
            // Shrink from the step, not the radius (as the reference's TNT does): a rejected step
            // inside the region would otherwise be recomputed, product for product, until the
            // radius fell below it (ten identical 78-product tCG runs on parking-garage's polish).
            radius = opts.shrink * radius.min(out.m_norm);
        } else if rho > opts.expansion && out.hit_boundary {
            radius *= opts.grow;
        }
        if accepted {
            y.copy_from_slice(vecs.res);
            let f_old = f;
            f = f_new;
            gradient(y, vecs.delta, shape, grad);
            lambda_blocks(y, vecs.delta, shape, lambda);
            grad_norm = libm::sqrt(inner(grad, grad));
            if (f_old - f) / libm::fabs(f_old).max(1e-300) < opts.rel_decrease_tol {
                break RtrStop::RelativeDecrease;
            }
            if step < opts.step_tol {
                break RtrStop::StepSize;
            }
        } else if out.out_of_budget {
            break RtrStop::Budget;
        } else if step < opts.step_tol * 1e-6 && radius < opts.step_tol * 1e-6 {
            break RtrStop::RadiusCollapsed;
        } else if model_decrease < guard {
            // The model promises less than the cost's rounding: no shorter step can be measured
            // to decrease F either (without this, a polishing round with step_tol = 0 shrank the
            // radius about 500 times, down to 1e-300, one product each).
            break RtrStop::RadiusCollapsed;
        }
        ctx.problem.iteration(iterations, grad_norm);
        if out.out_of_budget {
            break RtrStop::Budget;
        }
    };
    Ok(RtrResult {
        cost: f,
        grad_norm,
        stop,
        iterations,
    })
}
