//! Disconnected graphs: every connected component is solved on its own (each with its own gauge)
//! and the reports are combined.

use super::lent::HeldAnalyses;
use super::Options;
use super::{solve_connected_into, Report, SolveError, Status, Timings};
use crate::error::{Buffer, GraphError};
use crate::graph::{connected_components, extract_component, Edge, Graph, Pose};
use crate::trust_region::{Clock, NoClock};
use crate::workspace::{Arena, OutOfMemory};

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
#[inline]
pub fn solve_timed(
    graph: &Graph<'_>,
    opts: &Options,
    arena: &mut Arena<'_>,
    edge_scratch: &mut [Edge],
    poses: &mut [Pose],
    component_reports: &mut [Report],
    clock: &mut dyn Clock,
) -> Result<(Report, usize), SolveError> {
    solve_lent(
        graph,
        opts,
        arena,
        edge_scratch,
        poses,
        component_reports,
        clock,
        None,
    )
}

/// [`solve_timed`] with the held analyses of a connected graph lent from outside the arena
/// ([`HeldAnalyses`], made by a host's plan: [`crate::plan::Plan::compute_lent`]): the solve
/// makes none of them, and its arena is the plan's, smaller by what they keep. Analyses made for
/// another graph (other edges) or for options that hold other analyses are an error; a
/// disconnected graph is an error too (its components are analysed one by one).
#[allow(clippy::too_many_arguments)]
pub fn solve_lent(
    graph: &Graph<'_>,
    opts: &Options,
    arena: &mut Arena<'_>,
    edge_scratch: &mut [Edge],
    poses: &mut [Pose],
    component_reports: &mut [Report],
    clock: &mut dyn Clock,
    lent: Option<&HeldAnalyses<'_>>,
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
    if count != 1 && lent.is_some() {
        return Err(SolveError::BadOptions(
            "lent analyses: the graph is not connected",
        ));
    }
    let result = if count == 1 {
        let rep = solve_connected_into(graph, opts, &mut scope, poses, None, clock, lent)?;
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
    // The work limits are totals over the whole solve: each component gets what is left.
    let start_us = clock.micros();
    let mut left = *opts;
    for c in 0..count as u32 {
        let (nc, mc) = extract_component(graph, label, c, local, members, edge_scratch)
            .map_err(SolveError::Graph)?;
        if mc == 0 {
            // An isolated pose: nothing constrains it; it keeps the identity (its own gauge), which
            // is optimal (cost 0) and proven so trivially.
            poses[members[0] as usize] = Pose::identity(d);
            if let Some(slot) = reports.get_mut(c as usize) {
                *slot = Report::ISOLATED;
            }
            continue;
        }
        let sub = Graph::new(d, nc, &edge_scratch[..mc], &[], &[]).map_err(SolveError::Graph)?;
        let mut scope = arena.scope();
        let rep = solve_connected_into(
            &sub,
            &left,
            &mut scope,
            poses,
            Some(&members[..nc]),
            clock,
            None,
        )?;
        let used = rep.counters;
        let l = &mut left.limits;
        l.rtr_iterations = l.rtr_iterations.saturating_sub(used.rtr_iterations);
        l.hvps = l.hvps.saturating_sub(used.hvps);
        l.cg_iterations = l.cg_iterations.saturating_sub(used.cg_iterations);
        l.eig_iterations = l.eig_iterations.saturating_sub(used.eig_iterations);
        if opts.limits.time_us != u64::MAX {
            let spent = clock.micros().saturating_sub(start_us);
            l.time_us = opts.limits.time_us.saturating_sub(spent);
        }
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
    // Each component is certified within its own allowance, so the sum of the gaps is within the
    // sum of the allowances.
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
    counters.rejected_steps += b.counters.rejected_steps;
    counters.hvps += b.counters.hvps;
    counters.cg_iterations += b.counters.cg_iterations;
    counters.q_products += b.counters.q_products;
    counters.eig_iterations += b.counters.eig_iterations;
    counters.certificate_factorizations += b.counters.certificate_factorizations;
    counters.rigorous_factorizations += b.counters.rigorous_factorizations;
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
        allowed_gap: a.allowed_gap + b.allowed_gap,
        cost,
        sdp_value: a.sdp_value + b.sdp_value,
        rounded_cost: a.rounded_cost + b.rounded_cost,
        lower_bound,
        proven_eta: a.proven_eta.max(b.proven_eta),
        rounding_floor: a.rounding_floor.max(b.rounding_floor),
        rigorous_lower_bound: a.rigorous_lower_bound + b.rigorous_lower_bound,
        rigorous_certified: a.rigorous_certified && b.rigorous_certified,
        polish_rounds: a.polish_rounds.max(b.polish_rounds),
        gap,
        relative_gap,
        rank: a.rank.max(b.rank),
        max_rank: a.max_rank.min(b.max_rank),
        solution_rank: a.solution_rank.max(b.solution_rank),
        final_escape: a.final_escape || b.final_escape,
        counters,
        factors: a.factors,
        timings,
    }
}
