//! SE-Sync (Algorithm 3): staircase, verification, rounding, translations, and bounds that are true.
//!
//! [`solve_connected`] reads as the algorithm: construct (`setup`), initialize, the Riemannian
//! staircase ([`crate::staircase`]), verify and round (`verify`, with the bounds of `bounds`),
//! translations ([`crate::translations`]). [`solve`] splits a graph into its connected components
//! first (`components`). What the caller sets is [`Options`]; what it gets back is a [`Report`].
//!
//! The steps are `#[inline(always)]`: one frame, as when they were one function, keeps the
//! firmware's measured stack high-water (firmware-sim) close to where it was.

/// Run `$body` (a block returning `Result<_, SolveError>`) with `$s`, a scope of `$arena`; the
/// scope's memory returns to the arena afterwards and its high-water mark is folded back.
macro_rules! in_scope {
    ($arena:expr, |$s:ident| $body:block) => {{
        let (result, peak) = {
            let mut $s = $arena.scope();
            #[allow(clippy::redundant_closure_call)]
            let result = (|| -> Result<_, SolveError> { $body })();
            (result, $s.high_water())
        };
        $arena.absorb(peak);
        result
    }};
}

mod bounds;
mod components;
mod error;
mod lent;
pub mod memory;
mod options;
mod phases;
mod report;
mod setup;
mod verify;

pub use components::{solve, solve_lent, solve_timed};
pub use error::SolveError;
pub use lent::HeldAnalyses;
pub use memory::{Footprint, Phase};
pub use options::{Initialization, Options, Preconditioner};
pub use report::{Report, Status, Timings};

use crate::graph::{Graph, Pose};
use crate::staircase::{riemannian_staircase, StairEnd};
use crate::stiefel::Shape;
use crate::trust_region::{Clock, Counters, NoClock};
use crate::workspace::Arena;
use phases::Phases;
use setup::Persistent;
use verify::{verify_and_round, Estimate};

/// Solve a connected graph. `poses` receives the estimate (length n).
pub fn solve_connected(
    graph: &Graph<'_>,
    opts: &Options,
    arena: &mut Arena<'_>,
    poses: &mut [Pose],
) -> Result<Report, SolveError> {
    solve_connected_into(graph, opts, arena, poses, None, &mut NoClock, None)
}

/// As [`solve_connected`], writing pose k to `poses[map[k]]` when a map is given.
fn solve_connected_into<'a>(
    graph: &Graph<'_>,
    opts: &Options,
    arena: &mut Arena<'a>,
    poses: &mut [Pose],
    map: Option<&[u32]>,
    clock: &mut dyn Clock,
    lent: Option<&HeldAnalyses<'a>>,
) -> Result<Report, SolveError> {
    let t_start = clock.micros();
    let (d, n) = (graph.d(), graph.n());
    opts.validate(d)?;
    check_output(n, poses.len(), map)?;
    // Construct: analyses, the largest rank that fits, data matrices, Y.
    let mut p = Persistent::new(graph, opts, arena, lent)?;
    let factors = p.factor_sizes();
    // Initialize: Y0, the amplification bound, the preconditioner's regularization.
    let init = p.initialize(opts, arena)?;
    let mut write = |rot: &[f64], trans: &[f64]| write_poses(d, n, rot, trans, map, poses);
    let mut phases = Phases {
        arena,
        d,
        n,
        edges: p.edges,
        trans: p.trans,
        rot: p.rot,
        cert: p.cert,
        lambda: p.lambda,
        jacobi: p.jacobi,
        kind: opts.preconditioner,
        shift: init.shift,
        deadline_us: t_start.saturating_add(opts.limits.time_us),
        clock,
        limits: opts.limits,
        eig_block: opts.eig_block_size,
        residual_copy: opts.residual_copy,
        optimize_us: 0,
        verify_us: 0,
        write: &mut write,
        best: f64::INFINITY,
        opts: *opts,
        amplification: init.amplification,
        proof: None,
        candidate_rank: 0,
    };
    let t_init = phases.clock.micros();
    // Staircase (Algorithm 1), verifying at every rank, up to the rank the memory allows.
    let mut counters = Counters::default();
    let mut stair_opts = opts.staircase();
    stair_opts.r_max = p.r_top;
    let stair = riemannian_staircase(
        &mut phases,
        n,
        d,
        opts.first_rank(d),
        p.y,
        &stair_opts,
        &mut counters,
    )?;
    // Verify, round, translations (polished while the bound is loose and budget remains).
    let mut shape = Shape { r: stair.r, d, n };
    let verified = stair.end == StairEnd::Verified;
    let mut round_us = 0;
    // A caller that solves again at a larger r_max wants no tail after max_rank_reached.
    let stopped = stair.end == StairEnd::MaxRank && opts.stop_at_max_rank;
    let mut est = if stopped {
        Estimate::unbounded(&phases, &stair, opts)
    } else {
        verify_and_round(
            &mut phases,
            p.y,
            &mut shape,
            verified,
            stair.value,
            opts,
            &stair_opts,
            init.amplification,
            &mut counters,
            &mut round_us,
        )?
    };
    // Not proven optimal: refine the rounded estimate locally on SE(d)^n (the trust region at
    // rank d), within the budgets; the better of the two is returned.
    est.rounded_cost = est.cost;
    let proven = verified && est.cost - est.bound.lower_bound <= est.allowed;
    if !(stopped || proven) {
        phases.refine(p.y, shape, &opts.rtr, &mut counters)?;
        est.cost = phases.best;
        est.allowed = opts.allowed_gap(est.cost);
    }
    let timings = Timings {
        init_us: t_init.saturating_sub(t_start),
        optimize_us: phases.optimize_us,
        verify_us: phases.verify_us,
        round_us,
    };
    Ok(est.report(&stair, p.r_top, counters, factors, timings))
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

/// Pose k of the estimate (rotations d x dn, translations n x d) to `poses[map[k]]` (or `poses[k]`).
#[inline(always)]
fn write_poses(
    d: usize,
    n: usize,
    rot: &[f64],
    trans: &[f64],
    map: Option<&[u32]>,
    poses: &mut [Pose],
) {
    for k in 0..n {
        let mut r = [0.0; 9];
        r[..d * d].copy_from_slice(&rot[k * d * d..(k + 1) * d * d]);
        let mut t = [0.0; 3];
        t[..d].copy_from_slice(&trans[k * d..(k + 1) * d]);
        let slot = map.map_or(k, |m| m[k] as usize);
        poses[slot] = Pose::new(d, &r, t);
    }
}
