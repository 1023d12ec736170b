//! The project's certificates checked against an independent interior-point solution of Problem 7
//! (the SDP (32), Clarabel) on random small graphs, from exact data to far beyond exactness
//! (issues #4, #13, #14): zero false certificates, lower bounds never above the SDP optimum, and
//! no missed certificate where the oracle finds the relaxation exact. A CI-sized subset runs by
//! default; `-- --ignored` runs the full campaign.

use sesync_core::solver::{Options, Status};
use sesync_core::trust_region::WorkLimits;
use sesync_std::solve::solve_graph;
use sesync_tests::random::{generate, random_graph, RandomGraph, Spec, Tree};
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

/// Graph shapes of the campaign.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Family {
    /// A random tree and about n/2 extra edges.
    Random,
    /// A random tree and n extra edges that may repeat a pair (either orientation).
    Parallel,
    /// A spanning tree alone (random or a chain): cost 0, certified trivially.
    Tree,
    /// Odometry with one or two loop closures and weights spread over a factor of e^6.
    WeakChain,
    /// A random tree and 2n extra edges.
    Dense,
}

const FAMILIES: [Family; 5] = [
    Family::Random,
    Family::Parallel,
    Family::Tree,
    Family::WeakChain,
    Family::Dense,
];

/// One instance of the campaign: family, dimension, noise level, pose count, seed.
fn instance(family: Family, d: usize, level: &Level, n: usize, seed: u64) -> RandomGraph {
    let mut spec = Spec::new(d, n, 0, 1.0, 1.0, seed);
    match family {
        Family::Random => spec.extra_edges = n / 2,
        Family::Parallel => {
            spec.extra_edges = n;
            spec.parallel_edges = true;
        }
        Family::Tree => {
            if seed.is_multiple_of(2) {
                spec.tree = Tree::Chain;
            }
        }
        Family::WeakChain => {
            spec.tree = Tree::Chain;
            spec.extra_edges = 1 + (seed % 2) as usize;
            spec.weight_spread = 3.0;
        }
        Family::Dense => spec.extra_edges = 2 * n,
    }
    if level.kappa.is_finite() {
        (spec.kappa, spec.tau) = (level.kappa, level.tau);
    } else {
        (spec.kappa, spec.tau) = (10.0, 10.0);
        (spec.rotation_noise, spec.translation_noise) = (false, false);
    }
    generate(&spec)
}

/// Counts for one noise level.
#[derive(Default)]
struct Tally {
    graphs: usize,
    certified: usize,
    sdp_certified: usize,
    exact_by_oracle: usize,
    missed: usize,
}

/// The campaign: every family, d = 2 and 3, every noise level, `seeds` seeds, n cycling through
/// `sizes`. Asserts, per instance: a certified cost equals the SDP optimum to 1e-6 relative; the
/// lower bounds (`lower_bound`, `rigorous_lower_bound`) are never above the SDP optimum beyond 1e-8
/// relative; the oracle's certified lower bound is never above our cost. Counts the missed
/// certificates (#14: the oracle finds the relaxation exact, rounding attaining the SDP optimum
/// to 1e-6, but the project does not certify) and fails when there are more than `max_missed`.
/// Returns the number of instances.
fn campaign(seeds: u64, sizes: &[usize], max_missed: usize) -> usize {
    let sdp_opts = SdpOptions {
        refine_sweeps: 2000,
        ..SdpOptions::default()
    };
    let mut table: Vec<(&str, Tally)> = LEVELS.iter().map(|l| (l.name, Tally::default())).collect();
    let mut missed = Vec::new();
    let mut k = 0usize;
    for (li, level) in LEVELS.iter().enumerate() {
        for family in FAMILIES {
            for d in [2usize, 3] {
                for s in 0..seeds {
                    let n = sizes[k % sizes.len()];
                    k += 1;
                    let seed = 10_000 * d as u64 + 1000 * li as u64 + 100 * family as u64 + s;
                    let g = instance(family, d, level, n, seed);
                    let what = format!("{} {family:?} d={d} n={n} seed={seed}", level.name);
                    // With the rigorous tries, so that rigorous_lower_bound is the factorized one.
                    let opts = Options {
                        rigorous_tries: 6,
                        ..Options::default()
                    };
                    let r = solve_graph(&g.graph(), &opts).expect("solver runs").report;
                    let sdp = solve_sdp_graph(d, n, &g.edges, &sdp_opts);
                    assert!(sdp.solved(), "oracle failed on {what}: {:?}", sdp.status);
                    let t = &mut table[li].1;
                    t.graphs += 1;
                    // p*_SDP <= both the solver's primal value and the rounded feasible value.
                    let p_sdp_above = sdp.value.min(sdp.upper_bound);
                    let scale = r.cost.abs().max(sdp.value.abs()).max(1e-9);
                    for (name, bound) in [
                        ("lower_bound", r.lower_bound),
                        ("rigorous_lower_bound", r.rigorous_lower_bound),
                    ] {
                        assert!(
                            bound <= p_sdp_above + 1e-8 * scale + 1e-10,
                            "{what}: {name} {bound} exceeds the SDP optimum {p_sdp_above}"
                        );
                    }
                    assert!(
                        sdp.lower_bound <= r.cost + 1e-8 * scale + 1e-10,
                        "{what}: our cost {} below the oracle's certified bound {}",
                        r.cost,
                        sdp.lower_bound
                    );
                    assert!(
                        !(r.certified && r.status != Status::GloballyOptimal),
                        "{what}: certified implies GloballyOptimal"
                    );
                    // Certified: the cost equals p*_SDP, known to lie in [sdp.lower_bound,
                    // p_sdp_above], to 1e-6 relative (1e-9 absolute: the project's own gap floor).
                    let tol = 1e-6 * scale + 1e-9;
                    if r.certified {
                        t.certified += 1;
                        assert!(
                            r.cost <= p_sdp_above + tol && r.cost >= sdp.lower_bound - tol,
                            "{what}: FALSE CERTIFICATE? cost {} vs SDP in [{}, {}]",
                            r.cost,
                            sdp.lower_bound,
                            p_sdp_above
                        );
                    }
                    if r.sdp_certified {
                        t.sdp_certified += 1;
                    }
                    // The oracle finds the relaxation exact when its rounded, polished rotations
                    // attain its certified lower bound within the project's allowed gap.
                    let bracket = sdp.upper_bound - sdp.lower_bound;
                    if bracket <= (1e-6 * sdp.upper_bound.abs()).max(1e-9) {
                        t.exact_by_oracle += 1;
                        if !r.certified {
                            t.missed += 1;
                            missed.push(format!(
                                "{what}: oracle exact (bracket {:.1e}, rank {}) but {:?}: cost {} lb {} SDP {} eta {:.1e} floor {:.1e}",
                                sdp.relative_bracket(),
                                sdp.rank(1e-5),
                                r.status,
                                r.cost,
                                r.lower_bound,
                                sdp.value,
                                r.proven_eta,
                                r.rounding_floor
                            ));
                        }
                    }
                    if family == Family::Tree {
                        assert!(r.certified, "{what}: a tree must certify: {r:?}");
                    }
                }
            }
        }
    }
    println!(
        "{:<22} {:>6} {:>10} {:>9} {:>14} {:>15} {:>7}",
        "noise", "graphs", "certified", "fraction", "sdp_certified", "exact (oracle)", "missed"
    );
    let mut total = 0;
    for (name, t) in &table {
        total += t.graphs;
        println!(
            "{name:<22} {:>6} {:>10} {:>9.3} {:>14} {:>15} {:>7}",
            t.graphs,
            t.certified,
            t.certified as f64 / t.graphs.max(1) as f64,
            t.sdp_certified,
            t.exact_by_oracle,
            t.missed
        );
    }
    println!(
        "{total} instances cross-checked, {} missed certificates",
        missed.len()
    );
    for m in &missed {
        println!("  missed: {m}");
    }
    assert!(
        missed.len() <= max_missed,
        "{} missed certificates (at most {max_missed} allowed)",
        missed.len()
    );
    // Exact data must always certify.
    assert_eq!(
        table[0].1.certified, table[0].1.graphs,
        "every noise-free graph must be certified"
    );
    total
}

/// The CI-sized subset: 50 instances, 5 to 12 poses.
#[test]
fn certificates_agree_with_interior_point_sdp() {
    let total = campaign(1, &[5, 8, 10, 12, 6, 9, 11], 0);
    assert!(total >= 50);
}

/// The full campaign: 250 instances up to 20 poses (about 15 minutes on two busy cores). Run it with
/// `cargo test -p sesync-tests --release --features sdp --test sdp_crosscheck -- --ignored`.
#[test]
#[ignore = "the full SDP campaign (minutes): run with -- --ignored"]
fn certificates_agree_with_interior_point_sdp_full() {
    let total = campaign(5, &[6, 10, 14, 18, 20, 8, 12, 16], 0);
    assert!(total >= 200);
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
