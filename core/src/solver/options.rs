//! Solver options: the starting point, the preconditioner, tolerances and hard work limits.

use super::SolveError;
use crate::staircase::StairOptions;
use crate::trust_region::{RtrOptions, WorkLimits};

pub use crate::problem::Preconditioner;

/// Starting point of the staircase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Initialization {
    /// Chordal relaxation lifted to rank r0 (default).
    Chordal,
    /// A uniformly random point of St(d, r0)^n from this seed.
    Random(u64),
}

/// Solver options; defaults follow the reference implementation, except the first rank (d, not 5:
/// see `r0`).
#[derive(Clone, Copy, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Options {
    /// First staircase rank, raised to d when below it ([`Options::first_rank`]). Default 0: rank
    /// d. From the chordal initialization [R; 0] a higher first rank only adds rows that stay
    /// exactly zero until a saddle escape (the same iterates, bit for bit, in more memory and
    /// work); a random start may want a higher one.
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
    /// The saddle escape's eigen-solver also stops once its Ritz value is below -eta / 2 and
    /// decreased by at most this fraction of itself in its last iteration (0: only on a converged
    /// residual; see [`crate::certificate::EigStop::escape`]).
    pub eig_stall: f64,
    /// LOBPCG block size (1 ..= [`crate::certificate::MAX_EIG_BLOCK`]); larger blocks converge in
    /// fewer iterations at more products and memory per iteration.
    pub eig_block_size: usize,
    /// Extra trust-region rounds at tighter tolerance to sharpen the bound.
    pub polish_rounds: usize,
    /// Seed for the eigen-solver start (and nothing else: output is deterministic).
    pub seed: u64,
    /// Bytes of workspace the solve may use (`usize::MAX`: all of the arena). The staircase climbs
    /// only as high as its phases fit in the smaller of this and the arena ([`super::Report::max_rank`]).
    pub memory_limit: usize,
    /// Keep a copy of the certificate matrix beside its factor, for the a posteriori residual
    /// C - L D L^T (a floating-point floor far tighter than the a priori one on long
    /// trajectories). Off by default: the factor then holds only L and D (A is filled into L's
    /// own storage), and the a priori floor is used. Without it the 12 datasets end with the same
    /// statuses and bounds bit for bit except kitti_00's (relative gap 8.1e-7 instead of 7.2e-7,
    /// certified), in 9-30% less workspace; a long weakly connected drive needs it to certify.
    /// The host adapter turns it on and solves again when a solve without it ends
    /// `gap_above_tolerance` (`sesync_std::solve::solve_graph`).
    pub residual_copy: bool,
    /// Hold the certificate matrix's symbolic analysis for the whole solve (true), or hold only
    /// its order (made once) and redo the rest of the analysis in that order inside every
    /// verification's scope, so that it is not held while the trust region runs: less memory at
    /// the optimize phase's peak, one more analysis (without ordering) per verification. Off in
    /// [`Options::firmware`].
    pub hold_certificate_analysis: bool,
    /// Shifts the rigorous bound tries (eta, 4 eta, 16 eta, ...; one factorization each, no
    /// memory beyond the certificate factor's) once the bound closes the gap: the factorization
    /// with the translational floor subtracted, which proves `rigorous_lower_bound` in floating
    /// point ([`crate::certificate::rigorous_shift_test`]); the a posteriori residual (with
    /// [`Options::residual_copy`]) only when the bound's a priori floor is too coarse for it.
    /// Default 0 (the norm bound alone): on sphere2500 and city10000 the tries double or triple
    /// the solve time (measured in the README).
    pub rigorous_tries: usize,
    /// Return as soon as the staircase ends at its largest rank with the certificate failed
    /// (`max_rank_reached`): no loose bound (its lower bound is -inf), no local refinement; the
    /// estimate is the best rounding of the levels. For a caller that then solves again with a
    /// larger r_max, as the host adapter does after its first solve in the first rank's
    /// workspace: the tail it skips would be thrown away. Off by default.
    pub stop_at_max_rank: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            r0: 0,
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
            eig_stall: 0.03,
            eig_block_size: 2,
            polish_rounds: 3,
            seed: 0x5e5e_5e5e,
            memory_limit: usize::MAX,
            residual_copy: false,
            hold_certificate_analysis: true,
            rigorous_tries: 0,
            stop_at_max_rank: false,
        }
    }
}

impl Options {
    /// Defaults for firmware, from the measurements in the README ("Linking into firmware"): the
    /// staircase held at rank d (r0 = r_max = d), and the Jacobi preconditioner, which needs no
    /// factor while optimizing (15-25% less memory on cube-shaped graphs, at 2-5 times the
    /// Hessian products; on long trajectories far more, so hosts keep the Cholesky default), and
    /// the certificate's analysis made per verification in its held order.
    ///
    /// Rank d: the certificate proves optimality at any rank (its bound tr(Lambda) - eta d n does
    /// not depend on r), and from the chordal initialization [R; 0] a rank above d adds rows that
    /// stay exactly zero until a saddle escape, so a level at d + 1 without escape computes what
    /// rank d does in more memory. Every fixture and dataset certifies at rank d (the same costs
    /// bit for bit on the fixtures). Raise r_max to let the staircase escape saddles where the
    /// arena holds the higher rank.
    pub fn firmware(d: usize) -> Options {
        Options {
            r0: d,
            r_max: d,
            preconditioner: Preconditioner::Jacobi,
            hold_certificate_analysis: false,
            ..Options::default()
        }
    }

    /// Whether the analysis of `kind` keeps C's pattern: only the certificate's, and only for
    /// the copy of A that the a posteriori residual reads ([`Options::residual_copy`]).
    pub fn keeps_pattern(&self, kind: crate::matrices::Kind) -> bool {
        kind == crate::matrices::Kind::Certificate && self.residual_copy
    }

    /// The suboptimality gap within which an estimate of cost `cost` counts as certified.
    pub fn allowed_gap(&self, cost: f64) -> f64 {
        (self.gap_tol * libm::fabs(cost)).max(self.gap_abs_tol)
    }

    /// The staircase's first rank for dimension d: r0, or d when r0 is below it.
    pub fn first_rank(&self, d: usize) -> usize {
        self.r0.max(d)
    }

    /// Check ranges (r0, r_max, eta, tolerances) for dimension d.
    pub fn validate(&self, d: usize) -> Result<(), SolveError> {
        if self.r_max < self.first_rank(d) || self.r_max > crate::dense::MAX_SMALL {
            return Err(SolveError::BadOptions("r_max must be in [max(r0, d), 16]"));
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
        if !(self.eig_stall >= 0.0 && self.eig_stall.is_finite()) {
            return Err(SolveError::BadOptions("eig_stall must be finite and >= 0"));
        }
        if !(self.rtr.initial_radius > 0.0) {
            return Err(SolveError::BadOptions("initial radius must be > 0"));
        }
        Ok(())
    }
}

impl Options {
    /// The staircase's share of the options.
    pub(super) fn staircase(&self) -> StairOptions {
        StairOptions {
            r_max: self.r_max,
            eta: self.eta,
            rtr: self.rtr,
            limits: self.limits,
            eig_max_iterations: self.eig_max_iterations,
            eig_tol: self.eig_tol,
            eig_stall: self.eig_stall,
            seed: self.seed,
        }
    }
}
