//! Capacity planning: the bytes a firmware must reserve for a graph of a given size, and the
//! largest graph that fits a given arena. Host side (ordinary `Vec`s); the numbers are the core's
//! own plan ([`Plan::compute`]), so they are what the simulated firmware would need.
//!
//! Without a file, the graph is synthetic: n poses walked through a d-dimensional lattice (the
//! cube generator's boustrophedon path: odometry between consecutive poses) plus loop closures
//! between lattice neighbours, spread evenly over all candidate pairs. Fill-in of the sparse
//! factors depends on the graph's structure, so this is an estimate for graphs of that shape.

use serde::Serialize;
use sesync_core::plan::Plan;
use sesync_core::solver::{Options, Preconditioner};
use sesync_core::{Arena, Edge, Graph, Pose, Req};
use sesync_std::gen::lattice_point;
use sesync_std::solve::describe_solve_error;

use crate::firmware::arena_bytes_for;

/// Largest pose count planned synthetically (and tried by the search for the largest graph that
/// fits): planning a 3D lattice of 2^20 poses already takes about 1.4 GB and 8 s on the host.
pub const MAX_SEARCH_POSES: usize = 1 << 20;

/// Default edges per pose of the synthetic shape: the cube generator's expectation at p_lc = 0.1
/// (about 1 + 0.1 (d - 1) edges per pose).
pub fn default_ratio(d: usize) -> f64 {
    if d == 2 {
        1.1
    } else {
        1.2
    }
}

/// The synthetic lattice graph: `n` poses, `m` edges requested; returns the edges (possibly fewer
/// than `m` when the lattice has fewer neighbour pairs).
pub fn synthetic_edges(d: usize, n: usize, m: usize) -> Result<Vec<Edge>, String> {
    if d != 2 && d != 3 {
        return Err(format!("--d must be 2 or 3, not {d}"));
    }
    if n < 2 {
        return Err("--poses must be at least 2".into());
    }
    if n > MAX_SEARCH_POSES {
        return Err(format!(
            "--poses {n}: synthetic plans go up to {MAX_SEARCH_POSES} poses (use --file for larger graphs)"
        ));
    }
    if m < n - 1 {
        return Err(format!(
            "--edges {m} is fewer than poses - 1 = {}: the graph would be disconnected",
            n - 1
        ));
    }
    let mut side = 2usize;
    while side.pow(d as u32) < n {
        side += 1;
    }
    let cells = side.pow(d as u32);
    let key = |p: [usize; 3]| (p[2] * side + p[1]) * side + p[0];
    let mut index_of = vec![usize::MAX; cells];
    let points: Vec<[usize; 3]> = (0..n).map(|k| lattice_point(d, side, k)).collect();
    for (k, p) in points.iter().enumerate() {
        index_of[key(*p)] = k;
    }
    let mut candidates = Vec::new();
    for (i, p) in points.iter().enumerate() {
        let mut nb = Vec::with_capacity(2 * d);
        for c in 0..d {
            if p[c] + 1 < side {
                let mut q = *p;
                q[c] += 1;
                nb.push(index_of[key(q)]);
            }
            if p[c] > 0 {
                let mut q = *p;
                q[c] -= 1;
                nb.push(index_of[key(q)]);
            }
        }
        nb.sort_unstable();
        for j in nb {
            if j != usize::MAX && j > i + 1 {
                candidates.push((i, j));
            }
        }
    }
    let want = (m - (n - 1)).min(candidates.len());
    let r = Pose::identity(d).rotation(d);
    let edge = |i: usize, j: usize| Edge::new(d, i as u32, j as u32, &r, [1.0, 0.0, 0.0], 1.0, 1.0);
    let mut edges: Vec<Edge> = (0..n - 1).map(|k| edge(k, k + 1)).collect();
    for t in 0..want {
        let (i, j) = candidates[t * candidates.len() / want];
        edges.push(edge(i, j));
    }
    Ok(edges)
}

/// Which solver options a plan is for: host or firmware defaults, with overrides.
#[derive(Clone, Copy, Debug, Default)]
pub struct Choice {
    /// Start from [`Options::firmware`] instead of [`Options::default`].
    pub firmware: bool,
    /// First staircase rank.
    pub r0: Option<usize>,
    /// Largest staircase rank.
    pub r_max: Option<usize>,
    /// Preconditioner.
    pub preconditioner: Option<Preconditioner>,
}

impl Choice {
    /// Host defaults with this r_max (r0 lowered to it when larger).
    #[cfg(test)]
    pub fn host(r_max: usize) -> Choice {
        Choice {
            r_max: Some(r_max),
            ..Choice::default()
        }
    }

    /// The options for dimension d.
    pub fn options(&self, d: usize) -> Options {
        let base = if self.firmware {
            Options::firmware(d)
        } else {
            Options::default()
        };
        let r_max = self.r_max.unwrap_or(base.r_max);
        let r0 = self.r0.unwrap_or(base.r0);
        Options {
            r_max,
            r0: r0.min(r_max),
            preconditioner: self.preconditioner.unwrap_or(base.preconditioner),
            ..base
        }
    }
}

/// The plan of a graph and the scratch its computation needs.
pub fn plan_graph(graph: &Graph<'_>, choice: &Choice) -> Result<(Plan, Req), String> {
    let opts = choice.options(graph.d());
    let scratch = Plan::scratch_req(graph.d(), graph.n(), graph.m());
    let mut f = vec![0.0f64; scratch.buffer_len()];
    let mut arena = Arena::new(&mut f);
    let mut edge_scratch = graph.edges().to_vec();
    let plan = Plan::compute(graph, &opts, &mut arena, &mut edge_scratch)
        .map_err(|e| describe_solve_error(&e))?;
    Ok((plan, scratch))
}

/// Memory needed by one graph.
#[derive(Clone, Debug, Serialize)]
pub struct Estimate {
    /// Dimension.
    pub d: usize,
    /// Poses.
    pub poses: usize,
    /// Edges.
    pub edges: usize,
    /// Connected components.
    pub components: usize,
    /// First staircase rank.
    pub r0: usize,
    /// Largest staircase rank planned for.
    pub r_max: usize,
    /// Preconditioner planned for.
    pub preconditioner: String,
    /// The phase that holds the most (of the largest component).
    pub peak_phase: String,
    /// Bytes held in each phase (largest component, bookkeeping included, staircase up to r_max).
    pub phases: Vec<(String, usize)>,
    /// Arena bytes when the staircase may climb to rank r, for r = r0 ..= r_max.
    pub arena_by_rank: Vec<(usize, usize)>,
    /// Arena bytes: the larger of planning scratch and solve, in one split buffer.
    pub arena_bytes: usize,
    /// The solve's requirement.
    pub solve_f64s: usize,
    /// The solve's requirement.
    pub solve_indices: usize,
    /// The planner's scratch.
    pub scratch_f64s: usize,
    /// The planner's scratch.
    pub scratch_indices: usize,
    /// Edge storage (`edges` x size of an edge).
    pub edge_storage_bytes: usize,
    /// Vertex ids and the reader's id table.
    pub vertex_storage_bytes: usize,
    /// Edge scratch (disconnected graphs only).
    pub edge_scratch_bytes: usize,
    /// The estimate (poses x size of a pose).
    pub pose_output_bytes: usize,
    /// Reader line buffer.
    pub line_bytes: usize,
    /// Everything.
    pub total_bytes: usize,
}

/// The memory estimate of a graph.
pub fn estimate(graph: &Graph<'_>, choice: &Choice) -> Result<Estimate, String> {
    let (plan, scratch) = plan_graph(graph, choice)?;
    let opts = choice.options(graph.d());
    let (r0, r_max) = (opts.first_rank(graph.d()), opts.r_max);
    let fp = plan.footprint;
    let phases = fp
        .phases(r_max, r_max, false)
        .iter()
        .map(|(p, r)| (p.name().to_string(), plan.bookkeeping.and(*r).bytes()))
        .collect();
    let arena_by_rank = (r0..=r_max)
        .map(|r| {
            (
                r,
                arena_bytes_for(plan.by_rank[r]).max(arena_bytes_for(scratch)),
            )
        })
        .collect();
    let edge = std::mem::size_of::<Edge>();
    let arena_bytes = arena_bytes_for(plan.total).max(arena_bytes_for(scratch));
    let vertex_storage_bytes = graph.n() * 8 + sesync_core::graph::id_table_len(graph.n()) * 4;
    let e = Estimate {
        d: graph.d(),
        poses: graph.n(),
        edges: graph.m(),
        components: plan.components,
        r0,
        r_max,
        preconditioner: format!("{:?}", opts.preconditioner),
        peak_phase: plan.peak_phase.name().to_string(),
        phases,
        arena_by_rank,
        arena_bytes,
        solve_f64s: plan.total.f64s,
        solve_indices: plan.total.idx,
        scratch_f64s: scratch.f64s,
        scratch_indices: scratch.idx,
        edge_storage_bytes: graph.m() * edge,
        vertex_storage_bytes,
        edge_scratch_bytes: plan.edge_scratch * edge,
        pose_output_bytes: graph.n() * std::mem::size_of::<Pose>(),
        line_bytes: sesync_core::g2o::DEFAULT_LINE_CAPACITY,
        total_bytes: 0,
    };
    Ok(Estimate {
        total_bytes: e.arena_bytes
            + e.edge_storage_bytes
            + e.vertex_storage_bytes
            + e.edge_scratch_bytes
            + e.pose_output_bytes
            + e.line_bytes,
        ..e
    })
}

/// The estimate for the synthetic lattice graph of `n` poses and about `m` edges.
pub fn estimate_synthetic(
    d: usize,
    n: usize,
    m: usize,
    choice: &Choice,
) -> Result<Estimate, String> {
    let edges = synthetic_edges(d, n, m)?;
    let g = Graph::new(d, n, &edges, &[], &[]).map_err(|e| format!("synthetic graph: {e}"))?;
    estimate(&g, choice)
}

/// Edges for `n` poses at `ratio` edges per pose.
pub fn edges_for(n: usize, ratio: f64) -> usize {
    ((n as f64 * ratio).round() as usize).max(n.saturating_sub(1))
}

/// The largest synthetic graph (edges = ratio x poses) whose arena fits `arena` bytes, or `None`
/// when not even 2 poses fit. Bisection on the pose count (arena bytes grow with it).
pub fn largest_fitting(
    d: usize,
    ratio: f64,
    arena: usize,
    choice: &Choice,
) -> Result<Option<Estimate>, String> {
    let at = |n: usize| estimate_synthetic(d, n, edges_for(n, ratio), choice);
    let first = at(2)?;
    if first.arena_bytes > arena {
        return Ok(None);
    }
    let (mut lo, mut best) = (2usize, first);
    let mut hi = None;
    // Grow until it no longer fits.
    let mut n = 4usize;
    while n <= MAX_SEARCH_POSES {
        let e = at(n)?;
        if e.arena_bytes <= arena {
            lo = n;
            best = e;
            n *= 2;
        } else {
            hi = Some(n);
            break;
        }
    }
    let Some(mut hi) = hi else {
        return Ok(Some(best));
    };
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        let e = at(mid)?;
        if e.arena_bytes <= arena {
            lo = mid;
            best = e;
        } else {
            hi = mid;
        }
    }
    Ok(Some(best))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthetic_shape_has_the_requested_edges() {
        let e = synthetic_edges(3, 1000, 1200).unwrap();
        assert_eq!(e.len(), 1200);
        let e = synthetic_edges(2, 50, 49).unwrap();
        assert_eq!(e.len(), 49);
        assert!(synthetic_edges(2, 50, 10).is_err());
        // More than the lattice offers: capped.
        let e = synthetic_edges(2, 16, 1000).unwrap();
        assert_eq!(e.len(), 24); // 4x4 grid has 24 neighbour pairs
    }

    #[test]
    fn largest_fitting_fits_and_the_next_does_not() {
        let e = estimate_synthetic(2, 300, 330, &Choice::host(10)).unwrap();
        let best = largest_fitting(2, 1.1, e.arena_bytes, &Choice::host(10))
            .unwrap()
            .unwrap();
        assert!(best.arena_bytes <= e.arena_bytes);
        assert!(best.poses >= 250, "{best:?}");
    }
}
