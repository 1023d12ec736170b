//! Issue 4 acceptance: the project's certificates checked against an independent interior-point
//! solution of Problem 7 (the SDP (32), Clarabel) on random small graphs, from exact data to far
//! beyond exactness. Zero false certificates; lower bounds never above the SDP optimum.

use sesync_core::solver::{Options, Status};
use sesync_core::trust_region::WorkLimits;
use sesync_std::solve::solve_graph;
use sesync_tests::random::random_graph;
use sesync_tests::sdp::{solve_sdp_graph, SdpOptions};

struct Level {
    name: &'static str,
    kappa: f64,
    tau: f64,
}

const LEVELS: [Level; 5] = [
    Level {
        name: "exact",
        kappa: f64::INFINITY,
        tau: f64::INFINITY,
    },
    Level {
        name: "low (kappa 100)",
        kappa: 100.0,
        tau: 100.0,
    },
    Level {
        name: "paper (kappa 16.67)",
        kappa: 16.67,
        tau: 75.0,
    },
    Level {
        name: "high (kappa 2)",
        kappa: 2.0,
        tau: 10.0,
    },
    Level {
        name: "extreme (kappa 0.3)",
        kappa: 0.3,
        tau: 1.0,
    },
];

#[test]
fn certificates_agree_with_interior_point_sdp() {
    let sdp_opts = SdpOptions {
        refine_sweeps: 2000,
        ..SdpOptions::default()
    };
    let mut table = vec![];
    let mut total = 0;
    for level in &LEVELS {
        let (mut certified, mut sdp_certified, mut graphs, mut exact_by_oracle) = (0, 0, 0, 0);
        for d in [2usize, 3] {
            for k in 0..6u64 {
                let n = 6 + (k as usize * 2) % 10; // 6..14 poses
                let seed = 1000 * d as u64 + 17 * k + level.kappa.min(1e6) as u64;
                let g = random_graph(
                    d,
                    n,
                    n / 2 + k as usize,
                    level.kappa,
                    level.tau,
                    seed,
                    k % 3 == 0,
                );
                let graph = g.graph();
                let ours = solve_graph(&graph, &Options::default()).expect("solver runs");
                let r = ours.report;
                let sdp = solve_sdp_graph(d, n, &g.edges, &sdp_opts);
                assert!(
                    sdp.solved(),
                    "oracle failed on {} d={d} k={k}: {:?}",
                    level.name,
                    sdp.status
                );
                graphs += 1;
                let scale = r.cost.abs().max(1e-9);
                // p*_SDP <= sdp.value (a feasible Z): a lower bound above it would be false.
                assert!(
                    r.lower_bound <= sdp.value + 1e-8 * scale + 1e-10,
                    "{} d={d} k={k}: lower bound {} exceeds the SDP optimum {}",
                    level.name,
                    r.lower_bound,
                    sdp.value
                );
                // And the oracle's certified lower bound can never exceed our feasible cost.
                assert!(sdp.lower_bound <= r.cost + 1e-8 * scale + 1e-10);
                if r.certified {
                    certified += 1;
                    // Certified means the estimate attains p*_SDP = p*_MLE within the tolerance.
                    assert!(
                        (r.cost - sdp.value).abs() <= 1e-6 * scale + 1e-9,
                        "{} d={d} k={k}: FALSE CERTIFICATE? cost {} vs SDP {}",
                        level.name,
                        r.cost,
                        sdp.value
                    );
                }
                if r.sdp_certified {
                    sdp_certified += 1;
                }
                if level.kappa.is_infinite() && !r.certified {
                    println!(
                        "uncertified exact graph d={d} n={n} k={k}: {:?} cost {:e} lb {:e} eta {:e} floor {:e} rank {}",
                        r.status, r.cost, r.lower_bound, r.proven_eta, r.rounding_floor, r.solution_rank
                    );
                }
                if sdp.rank(1e-5) == d && sdp.relative_bracket() < 1e-6 {
                    exact_by_oracle += 1;
                }
                assert!(
                    !(r.certified && r.status != Status::GloballyOptimal),
                    "certified implies the GloballyOptimal status"
                );
            }
        }
        total += graphs;
        table.push((
            level.name,
            graphs,
            certified,
            sdp_certified,
            exact_by_oracle,
        ));
    }
    println!(
        "{:<22} {:>6} {:>10} {:>14} {:>16}",
        "noise", "graphs", "certified", "sdp_certified", "exact (oracle)"
    );
    for (name, g, c, s, e) in &table {
        println!("{name:<22} {g:>6} {c:>10} {s:>14} {e:>16}");
    }
    assert!(total >= 50);
    // Exact data must always certify.
    assert_eq!(
        table[0].2, table[0].1,
        "every noise-free graph must be certified"
    );
}

/// A relaxation that is solved but not exact: a long 2D chain with few loop closures and heavy
/// rotation noise, where the SDP optimum has rank above d and rounding leaves a real gap.
#[test]
fn inexact_relaxation_is_reported_with_true_bounds() {
    let sdp_opts = SdpOptions {
        refine_sweeps: 2000,
        ..SdpOptions::default()
    };
    let mut found = None;
    for seed in 0..60u64 {
        let g = random_graph(2, 14, 3, 0.5, 20.0, 7000 + seed, false);
        let graph = g.graph();
        let r = solve_graph(&graph, &Options::default())
            .expect("solver runs")
            .report;
        if r.status == Status::RelaxationNotExact {
            found = Some((g, r));
            break;
        }
    }
    let (g, r) = found.expect("no inexact instance found among 60 seeds");
    assert!(r.sdp_certified);
    assert!(!r.certified);
    assert!(r.cost > r.lower_bound);
    let sdp = solve_sdp_graph(2, g.n, &g.edges, &sdp_opts);
    assert!(sdp.solved());
    assert!(
        sdp.rank(1e-5) > 2,
        "the oracle's Z should have rank above d"
    );
    // The proven bound is true and tight against the SDP optimum.
    assert!(r.lower_bound <= sdp.value + 1e-8 * sdp.value.abs());
    assert!(
        (sdp.value - r.lower_bound) <= 1e-4 * sdp.value.abs(),
        "bound {} vs SDP {}",
        r.lower_bound,
        sdp.value
    );
    println!(
        "inexact: cost {} lower bound {} SDP {} rank {}",
        r.cost,
        r.lower_bound,
        sdp.value,
        sdp.rank(1e-5)
    );
}

/// A deliberately early stop: the certificate must not be claimed, and any bound reported is true.
#[test]
fn early_stop_is_not_certified_and_bound_is_true() {
    let g = random_graph(3, 12, 8, 5.0, 30.0, 99, false);
    let graph = g.graph();
    let opts = Options {
        init: sesync_core::solver::Initialization::Random(3),
        limits: WorkLimits {
            hvps: 2,
            ..WorkLimits::UNLIMITED
        },
        ..Options::default()
    };
    let sol = solve_graph(&graph, &opts).expect("solver runs");
    let r = sol.report;
    assert!(r.counters.hvps <= 2, "budget is a hard limit");
    assert!(!r.certified);
    let sdp = solve_sdp_graph(3, g.n, &g.edges, &SdpOptions::default());
    assert!(r.lower_bound <= sdp.value + 1e-8 * sdp.value.abs());
    assert!(r.cost >= sdp.lower_bound - 1e-8 * sdp.value.abs());
}
