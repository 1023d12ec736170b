//! The wall-time budget is a hard limit inside the trust region and truncated CG, not only between
//! staircase levels: a deterministic clock that advances one microsecond per reading stops the
//! solver after a bounded amount of work, with an honest status and a true bound.

use sesync_core::plan::Plan;
use sesync_core::solver::{solve_timed, Initialization, Options, Report, Status};
use sesync_core::trust_region::{Clock, WorkLimits};
use sesync_core::{Arena, Graph, Pose};
use sesync_std::solve::plan_graph;
use sesync_std::{read_graph, ReadOptions};

/// Advances by one microsecond every time it is read: time is the number of clock checks.
struct Ticks(u64);

impl Clock for Ticks {
    fn micros(&mut self) -> u64 {
        self.0 += 1;
        self.0
    }
}

fn fixture(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("fixtures")
        .join(name)
}

fn solve_with(g: &Graph<'_>, opts: &Options) -> Report {
    let plan: Plan = plan_graph(g, opts).expect("plan");
    let mut f = vec![0.0f64; plan.total.buffer_len()];
    let mut arena = Arena::new(&mut f);
    let mut poses = vec![Pose::identity(g.d()); g.n()];
    let mut edges = g.edges().to_vec();
    let (report, _) = solve_timed(
        g,
        opts,
        &mut arena,
        &mut edges,
        &mut poses,
        &mut [],
        &mut Ticks(0),
    )
    .expect("solve");
    report
}

#[test]
fn a_tiny_time_budget_stops_the_trust_region_early() {
    let loaded = read_graph(fixture("cube3d_s6_lc03.g2o"), &ReadOptions::default()).unwrap();
    let g = loaded.graph();
    // A random start: the first trust-region run needs many iterations.
    let base = Options {
        init: Initialization::Random(3),
        ..Options::default()
    };
    let full = solve_with(&g, &base);
    assert!(full.certified, "{full:?}");
    assert!(full.counters.rtr_iterations >= 5, "{full:?}");
    for time_us in [0u64, 5, 20] {
        let opts = Options {
            limits: WorkLimits {
                time_us,
                ..WorkLimits::UNLIMITED
            },
            ..base
        };
        let r = solve_with(&g, &opts);
        assert!(
            r.counters.rtr_iterations < full.counters.rtr_iterations,
            "time_us {time_us}: {} iterations, unlimited {}",
            r.counters.rtr_iterations,
            full.counters.rtr_iterations
        );
        assert!(r.counters.hvps < full.counters.hvps);
        assert_eq!(r.status, Status::BudgetExhausted, "time_us {time_us}");
        assert!(!r.certified && !r.sdp_certified);
        // The estimate is feasible and its bound, when there is one, is true.
        assert!(r.cost.is_finite());
        assert!(r.lower_bound <= full.cost * (1.0 + 1e-9), "{r:?}");
    }
    // No time at all: not one trust-region iteration.
    let none = Options {
        limits: WorkLimits {
            time_us: 0,
            ..WorkLimits::UNLIMITED
        },
        ..base
    };
    assert_eq!(solve_with(&g, &none).counters.rtr_iterations, 0);
}
