//! The solver's events reach the host while it runs (the `sesync` progress display is fed by them):
//! a level, its trust-region iterations with their gradient norms, then verification.

use sesync_core::solver::Options;
use sesync_core::trust_region::SolveEvent;
use sesync_std::solve::{solve_graph, solve_graph_observed};
use sesync_std::{read_graph, ReadOptions};

#[test]
fn solver_events_arrive_in_order_and_change_nothing() {
    let f = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/cube3d_s4.g2o");
    let loaded = read_graph(f, &ReadOptions::default()).unwrap();
    let g = loaded.graph();
    let mut events = Vec::new();
    let sol = solve_graph_observed(&g, &Options::default(), &mut |e| events.push(e)).unwrap();
    // The default first rank is d (3 here).
    assert_eq!(events.first(), Some(&SolveEvent::Level { rank: 3 }));
    let iterations: Vec<_> = events
        .iter()
        .take_while(|e| !matches!(e, SolveEvent::Verification { .. }))
        .filter_map(|e| match e {
            SolveEvent::Iteration { k, grad_norm } => Some((*k, *grad_norm)),
            _ => None,
        })
        .collect();
    // Every iteration of the first trust-region run, numbered from 1, with a finite gradient.
    let ks: Vec<u64> = iterations.iter().map(|(k, _)| *k).collect();
    assert_eq!(ks, (1..=ks.len() as u64).collect::<Vec<_>>());
    assert!(ks.len() as u64 <= sol.report.counters.rtr_iterations && !ks.is_empty());
    assert!(iterations.iter().all(|(_, g)| g.is_finite()));
    assert!(events.contains(&SolveEvent::Verification { rank: 3 }));
    // Observing changes nothing.
    let plain = solve_graph(&g, &Options::default()).unwrap().report;
    assert_eq!(plain.cost.to_bits(), sol.report.cost.to_bits());
}
