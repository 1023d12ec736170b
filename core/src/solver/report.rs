//! What a solve established: its [`Status`], the [`Report`] and the phase [`Timings`].
//!
//! Two claims are kept apart: `sdp_certified` (lambda_min(S) >= -eta was proven, so the relaxation
//! is solved and `lower_bound` is valid) and `certified` (in addition the rounded estimate is within
//! the gap tolerance of that bound, so it is proven globally optimal).

use crate::matrices::FactorSizes;
use crate::staircase::StairEnd;
use crate::trust_region::Counters;

/// What the solver could establish.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Status {
    /// The estimate is proven globally optimal (within `gap_tol`).
    GloballyOptimal,
    /// The relaxation is solved (valid lower bound) but rounding leaves a real gap: the rounded
    /// cost exceeds the SDP value F(Y) by more than the gap tolerance, as when the relaxation is
    /// not exact (which this does not prove; a `solution_rank` above d is the evidence).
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

/// Microseconds per phase, from the caller's [`crate::problem::Clock`] (all zero with
/// [`crate::problem::NoClock`]).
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
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Report {
    /// What was established.
    pub status: Status,
    /// lambda_min(S) >= -eta proven: `lower_bound` is valid and the relaxation is solved.
    pub sdp_certified: bool,
    /// The estimate is proven globally optimal: `sdp_certified` and `gap <= allowed_gap`. For a
    /// graph of several components: every component is certified within its own allowance.
    pub certified: bool,
    /// The suboptimality gap that counts as certified: max(gap_tol |cost|, gap_abs_tol), summed
    /// over the components of a disconnected graph.
    pub allowed_gap: f64,
    /// Problem 1 of the returned estimate, summed edge by edge.
    pub cost: f64,
    /// Problem 1 of the best rounded estimate over the staircase's levels; `cost` is lower when
    /// the local refinement (uncertified results only) improved on it.
    pub rounded_cost: f64,
    /// F(Q~ Y^T Y) at the final staircase point (an upper bound on p*_SDP).
    pub sdp_value: f64,
    /// A proven lower bound on the optimum (negative infinity when none was proven).
    pub lower_bound: f64,
    /// The shift eta (rounding bound included) for which lambda_min(S) >= -eta was proven.
    pub proven_eta: f64,
    /// The part of `proven_eta` that bounds the factorization's rounding error.
    pub rounding_floor: f64,
    /// A lower bound that also covers the amplification of translational rounding through the
    /// Schur complement: fully rigorous in floating point. From a factorization with the
    /// translational floor subtracted when the bound closed the gap (as tight as `lower_bound` on
    /// graphs of small extent, looser on long outdoor trajectories), else by norm bounds (far
    /// looser).
    pub rigorous_lower_bound: f64,
    /// `sdp_certified` and `cost - rigorous_lower_bound <= allowed_gap`: proven globally optimal
    /// within the gap tolerance in floating point, the Schur complement's amplification included.
    pub rigorous_certified: bool,
    /// Tighter trust-region rounds run to sharpen the bound.
    pub polish_rounds: usize,
    /// cost - lower_bound.
    pub gap: f64,
    /// (cost - lower_bound) / |cost|.
    pub relative_gap: f64,
    /// Final staircase rank.
    pub rank: usize,
    /// The largest rank the staircase could climb to: `r_max`, or less when the memory held less.
    pub max_rank: usize,
    /// Numerical rank of the final Y (singular values above 1e-6 of the largest).
    pub solution_rank: usize,
    /// Whether a saddle escape was attempted from the final rank (the eigen-solver failed, or
    /// after verification no usable direction was found): its memory is part of the high-water.
    pub final_escape: bool,
    /// Work done.
    pub counters: Counters,
    /// Factor sizes (translational, rotational, certificate).
    pub factors: [FactorSizes; 3],
    /// Time per phase.
    pub timings: Timings,
}

impl Report {
    /// The report of an isolated pose (a component without edges): cost 0, proven optimal.
    pub const ISOLATED: Report = Report {
        status: Status::GloballyOptimal,
        sdp_certified: true,
        certified: true,
        allowed_gap: 0.0,
        cost: 0.0,
        rounded_cost: 0.0,
        sdp_value: 0.0,
        lower_bound: 0.0,
        proven_eta: 0.0,
        rounding_floor: 0.0,
        rigorous_lower_bound: 0.0,
        rigorous_certified: true,
        polish_rounds: 0,
        gap: 0.0,
        relative_gap: 0.0,
        ..Report::BLANK
    };

    /// A placeholder (no solve yet): nothing certified, no bound, zero work.
    pub const BLANK: Report = Report {
        status: Status::BudgetExhausted,
        sdp_certified: false,
        certified: false,
        allowed_gap: 0.0,
        cost: f64::NAN,
        rounded_cost: f64::NAN,
        sdp_value: f64::NAN,
        lower_bound: f64::NEG_INFINITY,
        proven_eta: f64::INFINITY,
        rounding_floor: 0.0,
        rigorous_lower_bound: f64::NEG_INFINITY,
        rigorous_certified: false,
        polish_rounds: 0,
        gap: f64::INFINITY,
        relative_gap: f64::INFINITY,
        rank: 0,
        max_rank: 0,
        solution_rank: 0,
        final_escape: false,
        counters: Counters {
            staircase_levels: 0,
            rtr_iterations: 0,
            rejected_steps: 0,
            hvps: 0,
            cg_iterations: 0,
            q_products: 0,
            eig_iterations: 0,
            certificate_factorizations: 0,
            rigorous_factorizations: 0,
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

impl Status {
    /// The status of an estimate: proven optimal when `certified`, else why not, from how the
    /// staircase ended and whether rounding left more than the allowed gap above F(Y) (`inexact`).
    pub(super) fn of(certified: bool, end: StairEnd, inexact: bool) -> Status {
        if certified {
            Status::GloballyOptimal
        } else {
            match end {
                StairEnd::Verified if inexact => Status::RelaxationNotExact,
                StairEnd::Verified => Status::GapAboveTolerance,
                StairEnd::MaxRank => Status::MaxRankReached,
                StairEnd::Budget => Status::BudgetExhausted,
                StairEnd::EigenSolver => Status::EigenSolverFailed,
            }
        }
    }
}
