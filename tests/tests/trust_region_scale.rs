//! The trust region does not depend on the scale of the measurement weights. Scaling every kappa
//! and tau by 4^k is exact in floating point and scales F, its gradient, the preconditioner and
//! its norm (by 2^k); the first radius is a Euclidean length, so every iterate is the same and
//! every gradient norm is scaled by 4^k. A radius fixed in the preconditioner's norm (the rule
//! before) is 2^k times shorter or longer a step on the scaled graph, and the iterates differ.
//! Two rules are absolute, not relative: the gradient tolerance (0.01) and tCG's superlinear
//! target ||r0||^(1 + theta), which replaces kappa ||r0|| once ||r0|| < kappa^(1 / theta) = 0.1.
//! So an iteration is compared while every earlier one started from a gradient above 0.1 in
//! both runs.

use sesync_core::graph::Edge;
use sesync_core::solver::Options;
use sesync_core::trust_region::SolveEvent;
use sesync_core::Graph;
use sesync_std::gen::{cube, CubeParams};
use sesync_std::solve::solve_graph_observed;

/// Gradient norms of the first trust-region run (the first staircase level), one per iteration.
fn first_run_gradients(d: usize, n: usize, edges: &[Edge]) -> Vec<f64> {
    let g = Graph::new(d, n, edges, &[], &[]).unwrap();
    let mut events = Vec::new();
    let sol = solve_graph_observed(&g, &Options::default(), &mut |e| events.push(e)).unwrap();
    assert!(sol.report.certified, "{:?}", sol.report.status);
    events
        .iter()
        .take_while(|e| !matches!(e, SolveEvent::Verification { .. }))
        .filter_map(|e| match e {
            SolveEvent::Iteration { grad_norm, .. } => Some(*grad_norm),
            _ => None,
        })
        .collect()
}

#[test]
fn trust_region_iterates_do_not_depend_on_the_weights_scale() {
    for (d, side, seed) in [(3, 5, 1u64), (2, 12, 2)] {
        let c = cube(&CubeParams::new(d, side, seed));
        let base = first_run_gradients(d, c.n, &c.edges);
        for k in [-1i32, 2, 5] {
            let s = 4f64.powi(k);
            let scaled: Vec<Edge> = c
                .edges
                .iter()
                .map(|e| Edge {
                    kappa: e.kappa * s,
                    tau: e.tau * s,
                    ..*e
                })
                .collect();
            let other = first_run_gradients(d, c.n, &scaled);
            // Iteration i + 1 starts from the gradient after iteration i (event i).
            let common = (0..base.len().min(other.len()))
                .take_while(|&i| i == 0 || (base[i - 1] >= 0.1 && other[i - 1] >= 0.1))
                .count();
            assert!(common >= 3, "d {d} side {side}: {base:?} / {other:?}");
            for i in 0..common {
                let rel = (other[i] / s - base[i]).abs() / base[i];
                assert!(
                    rel <= 1e-9,
                    "d {d} side {side} scale 4^{k}, iteration {}: |grad| {} vs {} x 4^{k} (rel {rel:e})",
                    i + 1,
                    other[i],
                    base[i],
                );
            }
        }
    }
}
