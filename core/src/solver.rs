//! SE-Sync (Algorithm 3): staircase, verification, rounding, translations, and bounds that are true.
//!
//! Two claims are kept apart: `sdp_certified` (lambda_min(S) >= -eta was proven, so the relaxation
//! is solved and `lower_bound` is valid) and `certified` (in addition the rounded estimate is within
//! the gap tolerance of that bound, so it is proven globally optimal).

use crate::certificate::{rounding_floor, test_shift, EigScratch, ShiftTest};
use crate::chordal::{chordal_initialization, ChordalError};
use crate::error::{Buffer, GraphError};
use crate::graph::{connected_components, extract_component, Edge, Graph, Pose};
use crate::matrices::{
    connection_laplacian_lambda_max, connection_laplacian_norm_bound, fill_rotational,
    DataMatrices, Factor, FactorSizes, Kind, MatrixError,
};
use crate::rounding::round_solution;
use crate::sparse::SparseError;
use crate::staircase::{evaluate, riemannian_staircase, StairCtx, StairEnd, StairOptions};
use crate::stiefel::{lift, random_point, Rng, Shape};
use crate::trust_region::{
    rtr, Clock, Counters, NoClock, OptError, Problem, RtrOptions, RtrScratch, WorkLimits,
};
use crate::workspace::{Arena, OutOfMemory};

/// Starting point of the staircase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Initialization {
    /// Chordal relaxation lifted to rank r0 (default).
    Chordal,
    /// A uniformly random point of St(d, r0)^n from this seed.
    Random(u64),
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

/// Solver options; defaults follow the reference implementation.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// First staircase rank (>= d).
    pub r0: usize,
    /// Last staircase rank (<= [`crate::dense::MAX_SMALL`]).
    pub r_max: usize,
    /// Starting point.
    pub init: Initialization,
    /// Preconditioner.
    pub preconditioner: Preconditioner,
    /// Trust-region settings.
    pub rtr: RtrOptions,
    /// Hard limits on total work.
    pub limits: WorkLimits,
    /// Certification threshold: sdp_certified means lambda_min(S) >= -eta was proven.
    pub eta: f64,
    /// Relative suboptimality within which the rounded estimate is called certified.
    pub gap_tol: f64,
    /// Absolute suboptimality (objective units) that also counts as certified: for costs near
    /// zero (noise-free data) no relative bound is possible. Default 1e-9.
    pub gap_abs_tol: f64,
    /// Eigen-solver iterations per saddle escape.
    pub eig_max_iterations: u64,
    /// Eigen-solver relative residual tolerance.
    pub eig_tol: f64,
    /// LOBPCG block size (1 ..= [`crate::certificate::MAX_EIG_BLOCK`]); larger blocks converge in
    /// fewer iterations at more products and memory per iteration.
    pub eig_block_size: usize,
    /// Extra trust-region rounds at tighter tolerance to sharpen the bound.
    pub polish_rounds: usize,
    /// Seed for the eigen-solver start (and nothing else: output is deterministic).
    pub seed: u64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            r0: 5,
            r_max: 10,
            init: Initialization::Chordal,
            preconditioner: Preconditioner::RegularizedCholesky,
            rtr: RtrOptions::default(),
            limits: WorkLimits::UNLIMITED,
            eta: 1e-3,
            gap_tol: 1e-6,
            gap_abs_tol: 1e-9,
            eig_max_iterations: 1000,
            eig_tol: 1e-4,
            eig_block_size: 1,
            polish_rounds: 3,
            seed: 0x5e5e_5e5e,
        }
    }
}

/// What the solver could establish.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Status {
    /// The estimate is proven globally optimal (within `gap_tol`).
    GloballyOptimal,
    /// The relaxation is solved (valid lower bound) but rounding leaves a real gap: the rounded
    /// cost exceeds the SDP value F(Y) by more than the gap tolerance (the relaxation is not exact).
    RelaxationNotExact,
    /// The relaxation is solved and rounding attains the SDP value, but the provable bound is looser
    /// than the gap tolerance (the floating-point floor of the factorization, or the budget, did not
    /// allow a small enough shift). Cost and lower bound are both true; optimality is not proven.
    GapAboveTolerance,
    /// The certificate failed at the largest allowed rank.
    MaxRankReached,
    /// A work limit ran out first.
    BudgetExhausted,
    /// No usable direction of negative curvature was found after a failed certificate.
    EigenSolverFailed,
}

/// Microseconds per phase, from the caller's [`Clock`] (all zero with [`NoClock`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Timings {
    /// Data matrices, symbolic and numeric factorizations, initialization, preconditioner.
    pub init_us: u64,
    /// Staircase optimization (trust region and saddle escapes), without verification.
    pub optimize_us: u64,
    /// Certificate factorizations and eigen-solves.
    pub verify_us: u64,
    /// Rounding, translation recovery and the rounded cost.
    pub round_us: u64,
}

/// Result of one connected component (or a whole connected graph).
#[derive(Clone, Copy, Debug)]
pub struct Report {
    /// What was established.
    pub status: Status,
    /// lambda_min(S) >= -eta proven: `lower_bound` is valid and the relaxation is solved.
    pub sdp_certified: bool,
    /// The estimate is proven globally optimal within `gap_tol`.
    pub certified: bool,
    /// Objective (11) of the returned estimate, F(Q~ R^T R).
    pub cost: f64,
    /// F(Q~ Y^T Y) at the final staircase point (an upper bound on p*_SDP).
    pub sdp_value: f64,
    /// A proven lower bound on the optimum (negative infinity when none was proven).
    pub lower_bound: f64,
    /// The shift eta (rounding bound included) for which lambda_min(S) >= -eta was proven.
    pub proven_eta: f64,
    /// The part of `proven_eta` that bounds the factorization's rounding error.
    pub rounding_floor: f64,
    /// A lower bound that also covers the amplification of translational rounding through the
    /// Schur complement (by norm bounds): fully rigorous in floating point, usually far looser.
    pub rigorous_lower_bound: f64,
    /// Tighter trust-region rounds run to sharpen the bound.
    pub polish_rounds: usize,
    /// cost - lower_bound.
    pub gap: f64,
    /// (cost - lower_bound) / |cost|.
    pub relative_gap: f64,
    /// Final staircase rank.
    pub rank: usize,
    /// Numerical rank of the final Y (singular values above 1e-6 of the largest).
    pub solution_rank: usize,
    /// Work done.
    pub counters: Counters,
    /// Factor sizes (translational, rotational, certificate).
    pub factors: [FactorSizes; 3],
    /// Time per phase.
    pub timings: Timings,
}

impl Report {
    /// A placeholder (no solve yet): nothing certified, no bound, zero work.
    pub const BLANK: Report = Report {
        status: Status::BudgetExhausted,
        sdp_certified: false,
        certified: false,
        cost: f64::NAN,
        sdp_value: f64::NAN,
        lower_bound: f64::NEG_INFINITY,
        proven_eta: f64::INFINITY,
        rounding_floor: 0.0,
        rigorous_lower_bound: f64::NEG_INFINITY,
        polish_rounds: 0,
        gap: f64::INFINITY,
        relative_gap: f64::INFINITY,
        rank: 0,
        solution_rank: 0,
        counters: Counters {
            staircase_levels: 0,
            rtr_iterations: 0,
            hvps: 0,
            cg_iterations: 0,
            q_products: 0,
            eig_iterations: 0,
        },
        factors: [FactorSizes {
            dim: 0,
            nnz_a: 0,
            nnz_l: 0,
        }; 3],
        timings: Timings {
            init_us: 0,
            optimize_us: 0,
            verify_us: 0,
            round_us: 0,
        },
    };
}

/// Errors that prevent producing an estimate at all.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SolveError {
    /// Options out of range (which field, as a short name).
    BadOptions(&'static str),
    /// Workspace too small.
    OutOfMemory(OutOfMemory),
    /// A sparse routine failed unexpectedly.
    Sparse(SparseError),
    /// The graph is unusable.
    Graph(GraphError),
    /// Bad numbers reached the optimizer.
    Numerical(OptError),
    /// The output buffer is too short.
    Output { needed: usize, found: usize },
}

impl From<OutOfMemory> for SolveError {
    fn from(e: OutOfMemory) -> Self {
        SolveError::OutOfMemory(e)
    }
}
impl From<MatrixError> for SolveError {
    fn from(e: MatrixError) -> Self {
        match e {
            MatrixError::Sparse(SparseError::OutOfMemory {
                buffer,
                requested,
                available,
            }) => SolveError::OutOfMemory(OutOfMemory {
                buffer,
                requested,
                available,
            }),
            MatrixError::Sparse(s) => SolveError::Sparse(s),
            MatrixError::Graph(g) => SolveError::Graph(g),
        }
    }
}
impl From<OptError> for SolveError {
    fn from(e: OptError) -> Self {
        SolveError::Numerical(e)
    }
}
impl From<ChordalError> for SolveError {
    fn from(e: ChordalError) -> Self {
        match e {
            ChordalError::Sparse(s) => SolveError::Sparse(s),
            ChordalError::Dense(d) => SolveError::Numerical(OptError::Dense(d)),
        }
    }
}

impl Options {
    /// The suboptimality gap within which an estimate of cost `cost` counts as certified.
    pub fn allowed_gap(&self, cost: f64) -> f64 {
        (self.gap_tol * libm::fabs(cost)).max(self.gap_abs_tol)
    }

    /// Check ranges (r0, r_max, eta, tolerances) for dimension d.
    pub fn validate(&self, d: usize) -> Result<(), SolveError> {
        if self.r0 < d {
            return Err(SolveError::BadOptions("r0 must be at least d"));
        }
        if self.r_max < self.r0 || self.r_max > crate::dense::MAX_SMALL {
            return Err(SolveError::BadOptions("r_max must be in [r0, 16]"));
        }
        if !(self.eta >= 0.0 && self.eta.is_finite()) {
            return Err(SolveError::BadOptions("eta must be finite and >= 0"));
        }
        if !(self.gap_tol >= 0.0) || !(self.gap_abs_tol >= 0.0) {
            return Err(SolveError::BadOptions("gap tolerances must be >= 0"));
        }
        if self.eig_block_size == 0 || self.eig_block_size > crate::certificate::MAX_EIG_BLOCK {
            return Err(SolveError::BadOptions("eig_block_size must be in [1, 5]"));
        }
        if !(self.rtr.initial_radius > 0.0) {
            return Err(SolveError::BadOptions("initial radius must be > 0"));
        }
        Ok(())
    }
}

/// The SE-Sync instance of the optimizer's problem: products with Q~ and the preconditioner.
struct SeSync<'s, 'a, 'g> {
    dm: &'s mut DataMatrices<'a, 'g>,
    precond: &'s mut Factor<'a>,
    kind: Preconditioner,
    jacobi: &'s [f64],
    clock: &'s mut dyn Clock,
    deadline_us: u64,
}

impl Problem for SeSync<'_, '_, '_> {
    fn now_us(&mut self) -> u64 {
        self.clock.micros()
    }

    fn out_of_time(&mut self) -> bool {
        self.deadline_us != u64::MAX && self.clock.micros() >= self.deadline_us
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
                    .solve(&mut out[..len], shape.r)
                    .map_err(|_| OptError::Solve)?;
            }
        }
        Ok(())
    }
}

/// Solve a connected graph. `poses` receives the estimate (length n).
pub fn solve_connected(
    graph: &Graph<'_>,
    opts: &Options,
    arena: &mut Arena<'_>,
    poses: &mut [Pose],
) -> Result<Report, SolveError> {
    solve_connected_into(graph, opts, arena, poses, None, &mut NoClock)
}

/// As [`solve_connected`], writing pose k to `poses[map[k]]` when a map is given.
fn solve_connected_into(
    graph: &Graph<'_>,
    opts: &Options,
    arena: &mut Arena<'_>,
    poses: &mut [Pose],
    map: Option<&[u32]>,
    clock: &mut dyn Clock,
) -> Result<Report, SolveError> {
    let t_start = clock.micros();
    let (d, n, edges) = (graph.d(), graph.n(), graph.edges());
    opts.validate(d)?;
    let needed = match map {
        Some(m) if m.len() < n => {
            return Err(SolveError::Output {
                needed: n,
                found: m.len(),
            })
        }
        Some(m) => m[..n].iter().map(|&k| k as usize + 1).max().unwrap_or(0),
        None => n,
    };
    if poses.len() < needed {
        return Err(SolveError::Output {
            needed,
            found: poses.len(),
        });
    }
    let r_max = opts.r_max;
    let mut dm = DataMatrices::new(graph, r_max, arena).map_err(|e| match e {
        // The pinned translational Laplacian is singular exactly when the graph is disconnected.
        MatrixError::Sparse(SparseError::NotPositiveDefinite { .. }) => {
            SolveError::Graph(GraphError::Empty)
        }
        other => other.into(),
    })?;
    let mut rotf = Factor::new(Kind::Rotational, d, n, edges, r_max, arena)?;
    let mut cert = Factor::new(Kind::Certificate, d, n, edges, 1, arena)?;
    let len = r_max * d * n;
    let y = arena.f64s(len)?;
    let y2 = arena.f64s(len)?;
    let yq = arena.f64s(len)?;
    let lambda = arena.f64s(n * d * d)?;
    let rot = arena.f64s(n * d * d)?;
    let trans = arena.f64s(n * d)?;
    let jacobi = arena.f64s(n)?;
    let mut rtr_s = RtrScratch::new(r_max, d, n, arena)?;
    let mut eig_s = EigScratch::new(d, n, opts.eig_block_size, arena)?;
    let factors = [dm.translational.sizes(), rotf.sizes(), cert.sizes()];

    // Initialization (before the rotational factor becomes the preconditioner).
    let r0 = opts.r0;
    let shape0 = Shape { r: r0, d, n };
    match opts.init {
        Initialization::Chordal => {
            chordal_initialization(d, n, edges, &mut rotf, rot)?;
            // Y0 = [R; 0]: R is d x dn column-major, i.e. shape (d, d, n).
            lift(rot, Shape { r: d, d, n }, r0, &mut y[..shape0.len()]);
        }
        Initialization::Random(seed) => {
            let mut rng = Rng::new(seed);
            random_point(&mut rng, shape0, &mut y[..shape0.len()]).map_err(OptError::Dense)?;
        }
    }
    // y2 is free until the staircase: scratch for the certificate's amplification bound.
    let amplification = dm.amplification_bound(y2).map_err(SolveError::Sparse)?;
    // The reference's regularization: lambda_max(L(G~rho)) / 1e6, lambda_max by power iteration
    // (falling back to the Gershgorin bound if the estimate is not positive).
    let estimate = {
        let (v, w) = y2.split_at_mut(d * n);
        connection_laplacian_lambda_max(d, n, edges, 30, v, w)
    };
    let lam_max = if estimate > 0.0 && estimate.is_finite() {
        estimate
    } else {
        connection_laplacian_norm_bound(d, n, edges, jacobi)
    };
    fill_rotational(&rotf.pattern, d, n, edges, lam_max / 1e6, rotf.values);
    rotf.factor().map_err(SolveError::Sparse)?;
    jacobi.fill(0.0);
    for e in edges {
        jacobi[e.i as usize] += e.kappa;
        jacobi[e.j as usize] += e.kappa;
    }
    let mut counters = Counters::default();
    let stair_opts = StairOptions {
        r_max,
        eta: opts.eta,
        rtr: opts.rtr,
        limits: opts.limits,
        eig_max_iterations: opts.eig_max_iterations,
        eig_tol: opts.eig_tol,
        seed: opts.seed,
    };
    let mut problem = SeSync {
        dm: &mut dm,
        precond: &mut rotf,
        kind: opts.preconditioner,
        jacobi,
        deadline_us: t_start.saturating_add(opts.limits.time_us),
        clock,
    };
    let t_init = problem.now_us();
    let mut ctx = StairCtx {
        cert: &mut cert,
        rtr: &mut rtr_s,
        eig: &mut eig_s,
        yq,
        lambda,
        y2,
        verify_us: 0,
    };
    let stair = riemannian_staircase(
        &mut problem,
        edges,
        d,
        n,
        r0,
        y,
        &stair_opts,
        &mut counters,
        &mut ctx,
    )?;
    let t_stair = problem.now_us();
    let mut timings = Timings {
        init_us: t_init.saturating_sub(t_start),
        optimize_us: t_stair.saturating_sub(t_init).saturating_sub(ctx.verify_us),
        verify_us: ctx.verify_us,
        round_us: 0,
    };
    let r = stair.r;
    let shape = Shape { r, d, n };
    let dn = (d * n) as f64;
    // Bound and rounding, polished while the bound is loose and budget remains.
    let mut polish = 0usize;
    let mut last_eta = f64::INFINITY;
    let mut allowed;
    let (
        mut cost,
        mut sdp_value,
        mut lower_bound,
        mut proven_eta,
        mut rounding_floor,
        mut rigorous_lower_bound,
        mut solution_rank,
    );
    loop {
        sdp_value = evaluate(&mut problem, y, shape, &mut ctx, &mut counters)?;
        let t0 = problem.now_us();
        let spectrum = round_solution(&y[..shape.len()], shape, rot).map_err(OptError::Dense)?;
        solution_rank = spectrum.rank(1e-6);
        problem
            .dm
            .recover_translations(rot, trans)
            .map_err(SolveError::Sparse)?;
        cost = rounded_cost(&mut problem, rot, d, n, ctx.y2)?;
        let t1 = problem.now_us();
        timings.round_us += t1.saturating_sub(t0);
        allowed = opts.allowed_gap(cost);
        let bound = best_bound(
            &mut ctx,
            edges,
            d,
            n,
            sdp_value,
            cost,
            opts,
            stair.end == StairEnd::Verified,
            polish == 0,
            allowed,
            amplification,
        );
        timings.verify_us += problem.now_us().saturating_sub(t1);
        let b = bound?;
        lower_bound = b.lower_bound;
        proven_eta = b.proven_eta;
        rounding_floor = b.floor;
        rigorous_lower_bound = b.rigorous_lower_bound;
        let verified = stair.end == StairEnd::Verified;
        let closed = cost - lower_bound <= allowed;
        // Polishing does not help when the factorization's rounding floor alone exceeds the budget
        // (the bound is then limited by floating point, not by how stationary Y is) ...
        let floor_bound =
            rounding_floor * dn >= 0.9 * allowed.max(opts.gap_tol * libm::fabs(sdp_value));
        // ... and a round that did not halve the provable shift will not be helped by another.
        let stalled = proven_eta > 0.5 * last_eta;
        last_eta = proven_eta;
        if !verified || closed || polish >= opts.polish_rounds || floor_bound || stalled {
            break;
        }
        polish += 1;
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
        let before = counters;
        let t0 = problem.now_us();
        rtr(
            &mut problem,
            y,
            shape,
            &tight,
            opts.limits,
            &mut counters,
            ctx.rtr,
        )?;
        timings.optimize_us += problem.now_us().saturating_sub(t0);
        if counters.rtr_iterations == before.rtr_iterations {
            // Nothing moved (budget or already stationary): the next round would repeat this one.
            sdp_value = evaluate(&mut problem, y, shape, &mut ctx, &mut counters)?;
            break;
        }
    }
    let sdp_certified = stair.end == StairEnd::Verified && lower_bound.is_finite();
    let gap = cost - lower_bound;
    let relative_gap = gap / libm::fabs(cost).max(1e-300);
    let certified = sdp_certified && gap <= allowed;
    let status = if certified {
        Status::GloballyOptimal
    } else {
        match stair.end {
            StairEnd::Verified if (cost - sdp_value) > allowed => Status::RelaxationNotExact,
            StairEnd::Verified => Status::GapAboveTolerance,
            StairEnd::MaxRank => Status::MaxRankReached,
            StairEnd::Budget => Status::BudgetExhausted,
            StairEnd::EigenSolver => Status::EigenSolverFailed,
        }
    };
    for k in 0..n {
        let mut pose = Pose {
            r: [0.0; 9],
            t: [0.0; 3],
        };
        pose.r[..d * d].copy_from_slice(&rot[k * d * d..(k + 1) * d * d]);
        pose.t[..d].copy_from_slice(&trans[k * d..(k + 1) * d]);
        let slot = map.map_or(k, |m| m[k] as usize);
        poses[slot] = pose;
    }
    Ok(Report {
        status,
        sdp_certified,
        certified,
        cost,
        sdp_value,
        lower_bound,
        proven_eta,
        rounding_floor,
        rigorous_lower_bound,
        polish_rounds: polish,
        gap,
        relative_gap,
        rank: r,
        solution_rank,
        counters,
        factors,
        timings,
    })
}

/// F(Q~ R^T R) for the rounded rotations (R as a rank-d point), using `buf` (>= d * dn) as scratch.
fn rounded_cost<P: Problem>(
    problem: &mut P,
    rot: &[f64],
    d: usize,
    n: usize,
    buf: &mut [f64],
) -> Result<f64, OptError> {
    let shape = Shape { r: d, d, n };
    let len = shape.len();
    problem.q_product(&rot[..len], shape, &mut buf[..len])?;
    let f = crate::stiefel::inner(&rot[..len], &buf[..len]);
    if f.is_finite() {
        Ok(f)
    } else {
        Err(OptError::NonFinite)
    }
}

/// A proven bound and the shift behind it.
#[derive(Clone, Copy, Debug)]
struct Bound {
    lower_bound: f64,
    proven_eta: f64,
    floor: f64,
    rigorous_lower_bound: f64,
}

impl Bound {
    const NONE: Bound = Bound {
        lower_bound: f64::NEG_INFINITY,
        proven_eta: f64::INFINITY,
        floor: 0.0,
        rigorous_lower_bound: f64::NEG_INFINITY,
    };
}

/// The smallest provable shift and its lower bound F(Y) - eta_proven d n (notes-certificate.md).
///
/// When the certificate at opts.eta held, shifts down to the one the gap tolerance needs are tried
/// (log-bisection, each a numeric refactorization of the same symbolic analysis). When it did not,
/// larger shifts are tried so that even an uncertified result carries a true (loose) bound.
#[allow(clippy::too_many_arguments)]
fn best_bound(
    ctx: &mut StairCtx<'_, '_>,
    edges: &[Edge],
    d: usize,
    n: usize,
    sdp_value: f64,
    cost: f64,
    opts: &Options,
    verified: bool,
    fresh: bool,
    allowed: f64,
    amplification: f64,
) -> Result<Bound, SolveError> {
    let dn = (d * n) as f64;
    // The gap budget asks for eta d n + floor d n + (cost - F(Y)) <= allowed; 10% of it is left for
    // the rounding gap cost - F(Y) (at roundoff level when the relaxation is exact).
    let room = 0.9 * allowed - (cost - sdp_value).max(0.0);
    // `last`: the shift of the factorization now held by the certificate factor, if it succeeded.
    let last: core::cell::Cell<Option<f64>> = core::cell::Cell::new(None);
    let test = |eta: f64, ctx: &mut StairCtx<'_, '_>| -> Result<bool, SolveError> {
        let r =
            test_shift(ctx.cert, d, n, edges, ctx.lambda, eta, None).map_err(SolveError::Sparse)?;
        let ok = matches!(r, ShiftTest::Proven { .. });
        last.set(ok.then_some(eta));
        Ok(ok)
    };
    let mut best: Option<f64> = None;
    if verified {
        // Aim at 80% of the room so that a small a priori floor fits beside the shift. When the
        // rounding gap alone exceeds the budget (inexact relaxation), still sharpen the bound on
        // p*_SDP to the gap tolerance relative to F(Y).
        let want = if room > 0.0 {
            0.8 * room
        } else {
            0.9 * opts.gap_tol * libm::fabs(sdp_value)
        };
        let target = (want / dn).min(opts.eta).max(opts.eta * 1e-14);
        let mut hi = opts.eta;
        // The staircase proved eta at this very point unless polishing has moved it since.
        if fresh || test(hi, ctx)? {
            best = Some(hi);
            if target < hi {
                if test(target, ctx)? {
                    best = Some(target);
                } else {
                    let mut lo = target; // failed
                    for _ in 0..6 {
                        let mid = libm::sqrt(lo * hi);
                        if test(mid, ctx)? {
                            hi = mid;
                            best = Some(mid);
                        } else {
                            lo = mid;
                        }
                    }
                }
            }
        }
    } else {
        // No certificate at eta: larger shifts still give a true (loose) bound.
        let mut eta = opts.eta.max(1e-6) * 10.0;
        let scale = libm::fabs(sdp_value).max(1.0);
        for _ in 0..12 {
            if test(eta, ctx)? {
                best = Some(eta);
                break;
            }
            eta *= 10.0;
            if eta > 1e12 * scale {
                break;
            }
        }
    }
    let Some(eta) = best else {
        return Ok(Bound::NONE);
    };
    // The floor belongs to the factorization at `eta`: refactor only if another one came after
    // (deterministic: it succeeds again).
    if last.get() != Some(eta) && !test(eta, ctx)? {
        return Ok(Bound::NONE);
    }
    // The floor of the explicit matrix is what the bound uses; the floor carried through the Schur
    // complement by norm bounds (floor_schur) is fully rigorous but far looser, reported apart.
    // A floor below half of what the budget leaves beside eta needs no a posteriori residual.
    let enough = 0.5 * (room / dn - eta).max(0.0);
    let (floor, floor_schur) = rounding_floor(
        ctx.cert,
        d,
        n,
        edges,
        ctx.lambda,
        eta,
        amplification,
        enough,
    );
    let mut bound = (eta + floor, floor, eta + floor_schur);
    // If the floor pushed the bound past the budget, try once more with the floor taken off the
    // shift (the floor hardly depends on the shift).
    let eta2 = room / dn - 1.1 * floor;
    if verified && bound.0 * dn > room && eta2 > 0.0 && eta2 < eta {
        if let ShiftTest::Proven {
            eta,
            floor,
            floor_schur,
        } = test_shift(
            ctx.cert,
            d,
            n,
            edges,
            ctx.lambda,
            eta2,
            Some((amplification, 0.0)),
        )
        .map_err(SolveError::Sparse)?
        {
            if eta + floor < bound.0 {
                bound = (eta + floor, floor, eta + floor_schur);
            }
        }
    }
    Ok(Bound {
        lower_bound: sdp_value - bound.0 * dn,
        proven_eta: bound.0,
        floor: bound.1,
        rigorous_lower_bound: sdp_value - bound.2 * dn,
    })
}

/// Solve every connected component of `graph` independently (each with its own gauge).
/// `edge_scratch` needs `graph.m()` entries when the graph is disconnected (none otherwise);
/// `poses` receives n poses; `component_reports` receives one report per component (up to its
/// length; the count is returned with the combined report).
pub fn solve(
    graph: &Graph<'_>,
    opts: &Options,
    arena: &mut Arena<'_>,
    edge_scratch: &mut [Edge],
    poses: &mut [Pose],
    component_reports: &mut [Report],
) -> Result<(Report, usize), SolveError> {
    solve_timed(
        graph,
        opts,
        arena,
        edge_scratch,
        poses,
        component_reports,
        &mut NoClock,
    )
}

/// [`solve`] with a clock for phase timings.
pub fn solve_timed(
    graph: &Graph<'_>,
    opts: &Options,
    arena: &mut Arena<'_>,
    edge_scratch: &mut [Edge],
    poses: &mut [Pose],
    component_reports: &mut [Report],
    clock: &mut dyn Clock,
) -> Result<(Report, usize), SolveError> {
    let n = graph.n();
    if poses.len() < n {
        return Err(SolveError::Output {
            needed: n,
            found: poses.len(),
        });
    }
    let mut scope = arena.scope();
    let parent = scope.idx(n)?;
    let label = scope.idx(n)?;
    let count = connected_components(graph, parent, label).map_err(SolveError::Graph)?;
    let result = if count == 1 {
        let rep = solve_connected_into(graph, opts, &mut scope, poses, None, clock)?;
        if let Some(slot) = component_reports.first_mut() {
            *slot = rep;
        }
        (rep, 1)
    } else {
        solve_components(
            graph,
            opts,
            &mut scope,
            label,
            count,
            edge_scratch,
            poses,
            component_reports,
            clock,
        )?
    };
    let peak = scope.high_water();
    arena.absorb(peak);
    Ok(result)
}

#[allow(clippy::too_many_arguments)]
fn solve_components(
    graph: &Graph<'_>,
    opts: &Options,
    arena: &mut Arena<'_>,
    label: &[u32],
    count: usize,
    edge_scratch: &mut [Edge],
    poses: &mut [Pose],
    reports: &mut [Report],
    clock: &mut dyn Clock,
) -> Result<(Report, usize), SolveError> {
    let (d, n) = (graph.d(), graph.n());
    let m = graph.m();
    if edge_scratch.len() < m {
        return Err(SolveError::OutOfMemory(OutOfMemory {
            buffer: Buffer::Edges,
            requested: m,
            available: edge_scratch.len(),
        }));
    }
    let local = arena.idx(n)?;
    let members = arena.idx(n)?;
    let mut total: Option<Report> = None;
    for c in 0..count as u32 {
        let (nc, mc) = extract_component(graph, label, c, local, members, edge_scratch)
            .map_err(SolveError::Graph)?;
        if mc == 0 {
            // An isolated pose: nothing constrains it; it keeps the identity (its own gauge).
            poses[members[0] as usize] = Pose::identity(d);
            continue;
        }
        let sub = Graph::new(d, nc, &edge_scratch[..mc], &[], &[]).map_err(SolveError::Graph)?;
        let mut scope = arena.scope();
        let rep = solve_connected_into(&sub, opts, &mut scope, poses, Some(&members[..nc]), clock)?;
        let peak = scope.high_water();
        arena.absorb(peak);
        if let Some(slot) = reports.get_mut(c as usize) {
            *slot = rep;
        }
        total = Some(match total {
            None => rep,
            Some(t) => combine(t, rep),
        });
    }
    let t = total.ok_or(SolveError::Graph(GraphError::Empty))?;
    Ok((t, count))
}

fn combine(a: Report, b: Report) -> Report {
    let cost = a.cost + b.cost;
    let lower_bound = a.lower_bound + b.lower_bound;
    let gap = cost - lower_bound;
    let relative_gap = gap / libm::fabs(cost).max(1e-300);
    let sdp_certified = a.sdp_certified && b.sdp_certified;
    let certified = a.certified && b.certified;
    let worst = |s: Status| match s {
        Status::GloballyOptimal => 0,
        Status::GapAboveTolerance => 1,
        Status::RelaxationNotExact => 2,
        Status::MaxRankReached => 2,
        Status::EigenSolverFailed => 3,
        Status::BudgetExhausted => 4,
    };
    let status = if worst(a.status) >= worst(b.status) {
        a.status
    } else {
        b.status
    };
    let mut counters = a.counters;
    counters.staircase_levels += b.counters.staircase_levels;
    counters.rtr_iterations += b.counters.rtr_iterations;
    counters.hvps += b.counters.hvps;
    counters.cg_iterations += b.counters.cg_iterations;
    counters.q_products += b.counters.q_products;
    counters.eig_iterations += b.counters.eig_iterations;
    let timings = Timings {
        init_us: a.timings.init_us + b.timings.init_us,
        optimize_us: a.timings.optimize_us + b.timings.optimize_us,
        verify_us: a.timings.verify_us + b.timings.verify_us,
        round_us: a.timings.round_us + b.timings.round_us,
    };
    Report {
        status,
        sdp_certified,
        certified,
        cost,
        sdp_value: a.sdp_value + b.sdp_value,
        lower_bound,
        proven_eta: a.proven_eta.max(b.proven_eta),
        rounding_floor: a.rounding_floor.max(b.rounding_floor),
        rigorous_lower_bound: a.rigorous_lower_bound + b.rigorous_lower_bound,
        polish_rounds: a.polish_rounds.max(b.polish_rounds),
        gap,
        relative_gap,
        rank: a.rank.max(b.rank),
        solution_rank: a.solution_rank.max(b.solution_rank),
        counters,
        factors: a.factors,
        timings,
    }
}
