//! SE-Sync (Algorithm 3): staircase, verification, rounding, translations, and bounds that are true.
//!
//! [`solve_connected`] reads as the algorithm: construct (`setup`), initialize, the Riemannian
//! staircase ([`crate::staircase`]), verify and round (`verify`, with the bounds of `bounds`),
//! translations ([`crate::translations`]). [`solve`] splits a graph into its connected components
//! first (`components`). What the caller sets is [`Options`]; what it gets back is a [`Report`].
//!
//! The steps are `#[inline(always)]`: one frame, as when they were one function, keeps the
//! firmware's measured stack high-water (firmware-sim) close to where it was.

mod bounds;
mod components;
mod error;
mod options;
mod report;
mod setup;
mod verify;

pub use components::{solve, solve_timed};
pub use error::SolveError;
pub use options::{Initialization, Options, Preconditioner};
pub use report::{Report, Status, Timings};

use crate::graph::{Graph, Pose};
use crate::problem::{prepare_preconditioner, Problem, SeSync};
use crate::staircase::{riemannian_staircase, StairCtx, StairEnd};
use crate::stiefel::Shape;
use crate::trust_region::{Clock, Counters, NoClock};
use crate::workspace::Arena;
use setup::Buffers;
use verify::{verify_and_round, Rounded};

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
    check_output(n, poses.len(), map)?;
    // Construct: data matrices, factors, buffers.
    let mut b = Buffers::new(graph, opts, arena)?;
    let factors = b.factor_sizes();
    // Initialize: Y0; then the amplification bound and the preconditioner (y2 is scratch until
    // the staircase).
    b.initialize(opts, d, n, edges)?;
    let amplification = b.dm.amplification_bound(b.y2).map_err(SolveError::Sparse)?;
    prepare_preconditioner(d, n, edges, &mut b.rotf, b.jacobi, b.y2).map_err(SolveError::Sparse)?;
    let mut problem = SeSync {
        dm: &mut b.dm,
        precond: &mut b.rotf,
        kind: opts.preconditioner,
        jacobi: b.jacobi,
        deadline_us: t_start.saturating_add(opts.limits.time_us),
        clock,
    };
    let t_init = problem.now_us();
    // Staircase (Algorithm 1), verifying at every rank.
    let mut ctx = StairCtx {
        cert: &mut b.cert,
        rtr: &mut b.rtr,
        eig: &mut b.eig,
        yq: b.yq,
        lambda: b.lambda,
        y2: b.y2,
        verify_us: 0,
    };
    let mut counters = Counters::default();
    let stair_opts = opts.staircase();
    let stair = riemannian_staircase(
        &mut problem,
        edges,
        d,
        n,
        opts.r0,
        b.y,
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
    // Verify, round, translations (polished while the bound is loose and budget remains).
    let shape = Shape { r: stair.r, d, n };
    let verified = stair.end == StairEnd::Verified;
    let mut out = Rounded {
        rot: b.rot,
        trans: b.trans,
    };
    let est = verify_and_round(
        &mut problem,
        &mut ctx,
        edges,
        b.y,
        shape,
        verified,
        opts,
        amplification,
        &mut out,
        &mut counters,
        &mut timings,
    )?;
    write_poses(d, n, &out, map, poses);
    let sdp_certified = verified && est.bound.lower_bound.is_finite();
    let gap = est.cost - est.bound.lower_bound;
    let certified = sdp_certified && gap <= est.allowed;
    Ok(Report {
        status: Status::of(
            certified,
            stair.end,
            (est.cost - est.sdp_value) > est.allowed,
        ),
        sdp_certified,
        certified,
        cost: est.cost,
        sdp_value: est.sdp_value,
        lower_bound: est.bound.lower_bound,
        proven_eta: est.bound.proven_eta,
        rounding_floor: est.bound.floor,
        rigorous_lower_bound: est.bound.rigorous_lower_bound,
        polish_rounds: est.polish,
        gap,
        relative_gap: gap / libm::fabs(est.cost).max(1e-300),
        rank: stair.r,
        solution_rank: est.solution_rank,
        counters,
        factors,
        timings,
    })
}

/// `poses` must hold every slot the estimate is written to.
#[inline(always)]
fn check_output(n: usize, poses: usize, map: Option<&[u32]>) -> Result<(), SolveError> {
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
    if poses < needed {
        return Err(SolveError::Output {
            needed,
            found: poses,
        });
    }
    Ok(())
}

/// Pose k of the estimate to `poses[map[k]]` (or `poses[k]`).
#[inline(always)]
fn write_poses(d: usize, n: usize, est: &Rounded<'_>, map: Option<&[u32]>, poses: &mut [Pose]) {
    for k in 0..n {
        let mut pose = Pose {
            r: [0.0; 9],
            t: [0.0; 3],
        };
        pose.r[..d * d].copy_from_slice(&est.rot[k * d * d..(k + 1) * d * d]);
        pose.t[..d].copy_from_slice(&est.trans[k * d..(k + 1) * d]);
        let slot = map.map_or(k, |m| m[k] as usize);
        poses[slot] = pose;
    }
}
