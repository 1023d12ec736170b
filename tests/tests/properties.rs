//! Property tests (issue #13), with proptest over the random graphs of `sesync_tests::random`:
//! budgets are never exceeded; the same input and options give bit-identical output; the
//! high-water mark never exceeds the plan and equals `Plan::expected_high_water` for connected
//! graphs; renumbering vertices, reordering edges and reversing them with the measurement inverted
//! gives the same cost to 1e-9 (reversal where it is the same problem: see the test). Then the
//! degenerate cases: trees, identical and exact measurements.
//!
//! Case counts are modest (CI has two cores); `PROPTEST_CASES` raises them for a longer search.
//! The cases are the same on every run (seed [`SEED`]), so a red run is the change's, never the
//! draw's; `PROPTEST_RNG_SEED=N` draws others (a found failure then belongs in a deterministic
//! regression test, as `relabelling_regression_weak_escape_direction`).

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use sesync_core::plan::Plan;
use sesync_core::solver::{solve, Initialization, Options, Preconditioner, Report, Status};
use sesync_core::trust_region::WorkLimits;
use sesync_core::{Arena, Edge, Graph, Pose, Req};
use sesync_std::gen::Frame;
use sesync_tests::random::{disjoint_union, generate, relabelled, RandomGraph, Spec, Tree};

/// One solve: the plan, and the result in an arena of exactly the planned size whose buffers
/// start filled with `fill` (so a read of memory the solve did not write would show).
struct Run {
    plan: Plan,
    result: Result<Report, sesync_core::solver::SolveError>,
    poses: Vec<Pose>,
    high_water: Req,
}

fn run(g: &Graph<'_>, opts: &Options, fill: f64) -> Run {
    let sreq = Plan::scratch_req(g.d(), g.n(), g.m());
    let mut sf = vec![fill; sreq.buffer_len()];
    let mut scratch = Arena::new(&mut sf);
    let mut edge_scratch: Vec<Edge> = g.edges().to_vec();
    let plan = Plan::compute(g, opts, &mut scratch, &mut edge_scratch).expect("plan");
    let mut f = vec![fill; plan.total.buffer_len()];
    let mut arena = Arena::new(&mut f);
    let mut poses = vec![Pose::identity(g.d()); g.n()];
    let mut reports = vec![Report::BLANK; plan.components];
    edge_scratch.truncate(plan.edge_scratch);
    let result = solve(
        g,
        opts,
        &mut arena,
        &mut edge_scratch,
        &mut poses,
        &mut reports,
    )
    .map(|(r, _)| r);
    Run {
        plan,
        result,
        poses,
        high_water: arena.high_water(),
    }
}

/// Noise levels (kappa, tau); infinity means exact.
const NOISE: [(f64, f64); 5] = [
    (f64::INFINITY, f64::INFINITY),
    (100.0, 100.0),
    (16.67, 75.0),
    (2.0, 10.0),
    (0.3, 1.0),
];

/// A random graph: dimension, size, extra edges, noise level, tree shape, parallel edges, seed.
fn graph_strategy(max_n: usize) -> impl Strategy<Value = RandomGraph> {
    (
        prop::bool::ANY,
        3..=max_n,
        0usize..=12,
        0..NOISE.len(),
        prop::bool::ANY,
        prop::bool::ANY,
        0.0f64..2.0,
        any::<u64>(),
    )
        .prop_map(|(three, n, extra, level, chain, parallel, spread, seed)| {
            let (kappa, tau) = NOISE[level];
            let mut spec = Spec::new(if three { 3 } else { 2 }, n, extra, 1.0, 1.0, seed);
            spec.kappa = if kappa.is_finite() { kappa } else { 10.0 };
            spec.tau = if tau.is_finite() { tau } else { 10.0 };
            spec.rotation_noise = kappa.is_finite();
            spec.translation_noise = tau.is_finite();
            spec.tree = if chain { Tree::Chain } else { Tree::Random };
            spec.parallel_edges = parallel;
            spec.weight_spread = spread;
            generate(&spec)
        })
}

fn options_strategy() -> impl Strategy<Value = Options> {
    (0usize..3, prop::option::of(any::<u64>()), prop::bool::ANY).prop_map(|(p, init, low)| {
        let preconditioners = [
            Preconditioner::RegularizedCholesky,
            Preconditioner::Jacobi,
            Preconditioner::Identity,
        ];
        let (r0, r_max) = if low { (3, 6) } else { (5, 10) };
        Options {
            preconditioner: preconditioners[p],
            init: init.map_or(Initialization::Chordal, Initialization::Random),
            r0,
            r_max,
            ..Options::default()
        }
    })
}

/// The cases' seed unless `PROPTEST_RNG_SEED` gives another.
const SEED: u64 = 0x5e5_a11c;

fn env<T: std::str::FromStr>(name: &str) -> Option<T> {
    std::env::var(name).ok().and_then(|c| c.parse().ok())
}

fn config(cases: u32) -> Config {
    Config {
        cases: env("PROPTEST_CASES").unwrap_or(cases),
        rng_seed: RngSeed::Fixed(env("PROPTEST_RNG_SEED").unwrap_or(SEED)),
        failure_persistence: None,
        ..Config::default()
    }
}

/// The claims every report must keep.
fn check_report(r: &Report) {
    if r.certified {
        assert_eq!(r.status, Status::GloballyOptimal, "{r:?}");
        assert!(r.sdp_certified, "{r:?}");
        assert!(
            r.cost - r.lower_bound <= r.allowed_gap * (1.0 + 1e-12),
            "{r:?}"
        );
    }
    if r.sdp_certified {
        assert!(
            r.lower_bound <= r.cost + 1e-12 * r.cost.abs().max(1e-300),
            "{r:?}"
        );
    }
}

/// Relabelled pairs whose costs were compared (both certified).
static COMPARED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

proptest! {
    #![proptest_config(config(64))]

    /// Hard work limits and the memory limit hold for random graphs and random budgets.
    #[test]
    fn budgets_are_never_exceeded(
        g in graph_strategy(14),
        opts in options_strategy(),
        rtr in 1u64..60,
        hvps in 1u64..600,
        cg in 1u64..600,
        eig in 1u64..80,
        memory_share in 0.2f64..1.0,
    ) {
        let graph = g.graph();
        let full = run(&graph, &opts, 0.0);
        let mut opts = opts;
        opts.limits = WorkLimits {
            rtr_iterations: rtr,
            hvps,
            cg_iterations: cg,
            eig_iterations: eig,
            ..WorkLimits::UNLIMITED
        };
        opts.memory_limit = (memory_share * full.plan.bytes() as f64) as usize;
        let limited = run(&graph, &opts, 0.0);
        match limited.result {
            Ok(r) => {
                let c = r.counters;
                prop_assert!(c.rtr_iterations <= rtr, "{:?} > {}", c, rtr);
                prop_assert!(c.hvps <= hvps, "{:?} > {}", c, hvps);
                prop_assert!(c.cg_iterations <= cg, "{:?} > {}", c, cg);
                prop_assert!(c.eig_iterations <= eig, "{:?} > {}", c, eig);
                prop_assert!(
                    limited.high_water.bytes() <= opts.memory_limit,
                    "high water {} above the memory limit {}",
                    limited.high_water.bytes(),
                    opts.memory_limit
                );
                check_report(&r);
            }
            // Too little memory for even r0 is a typed error before any work.
            Err(e) => prop_assert!(
                matches!(e, sesync_core::solver::SolveError::OutOfMemory(_)),
                "{:?}",
                e
            ),
        }
    }

    /// Same input and options: bit-identical report and estimate, whatever the arena held before.
    #[test]
    fn output_is_bit_identical_across_runs(g in graph_strategy(12), opts in options_strategy()) {
        let graph = g.graph();
        let a = run(&graph, &opts, 0.0);
        let b = run(&graph, &opts, f64::from_bits(u64::MAX));
        let (ra, rb) = (a.result.unwrap(), b.result.unwrap());
        prop_assert_eq!(format!("{ra:?}"), format!("{rb:?}"));
        prop_assert_eq!(ra.cost.to_bits(), rb.cost.to_bits());
        prop_assert_eq!(ra.lower_bound.to_bits(), rb.lower_bound.to_bits());
        for (p, q) in a.poses.iter().zip(&b.poses) {
            let bits = |x: &Pose| x.q.iter().chain(&x.t).map(|v| v.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(p), bits(q));
        }
        prop_assert_eq!(a.high_water, b.high_water);
        check_report(&ra);
    }

    /// The high-water mark never exceeds the plan, and for a connected graph it is the plan's
    /// peak for the rank reached; a disconnected graph stays within the plan too.
    #[test]
    fn high_water_stays_within_the_plan(
        g in graph_strategy(12),
        h in graph_strategy(8),
        opts in options_strategy(),
    ) {
        let graph = g.graph();
        let one = run(&graph, &opts, 0.0);
        let r = one.result.unwrap();
        prop_assert!(one.high_water.bytes() <= one.plan.total.bytes());
        prop_assert_eq!(one.plan.components, 1);
        prop_assert_eq!(
            Some(one.high_water.bytes()),
            one.plan.expected_high_water(&r).map(|q| q.bytes())
        );
        if h.d == g.d {
            let both = disjoint_union(&g, &h);
            let graph = both.graph();
            let two = run(&graph, &opts, 0.0);
            prop_assert!(two.result.is_ok());
            prop_assert_eq!(two.plan.components, 2);
            prop_assert!(two.high_water.bytes() <= two.plan.total.bytes());
        }
    }
}

/// Renumbering the vertices and reordering the edges is the same problem, and so is
/// reversing an edge with its measurement inverted when its translation is zero: the same
/// certified cost to 1e-9. (With a translation, reversal is a different problem in the model
/// (10): tau ||t_j - t_i - R_i t_ij||^2 becomes tau ||t_j - t_i - R_j R_ij^T t_ij||^2, equal
/// only where R_j = R_i R_ij; the reversed edges therefore get t_ij = 0 in both problems.)
fn relabelled_case(g: RandomGraph, perm_seed: u64) -> Result<(), TestCaseError> {
    let (n, m) = (g.n, g.edges.len());
    let mut rng = sesync_std::gen::SplitMix64::new(perm_seed);
    let mut perm: Vec<usize> = (0..n).collect();
    let mut order: Vec<usize> = (0..m).collect();
    for v in [&mut perm, &mut order] {
        for k in (1..v.len()).rev() {
            v.swap(k, rng.below(k as u64 + 1) as usize);
        }
    }
    // flip[q] reverses edge q of the relabelled list, which is edge order[q] of g.
    let flip: Vec<bool> = (0..m).map(|_| rng.uniform() < 0.5).collect();
    let mut g = g;
    for (q, &f) in flip.iter().enumerate() {
        if f {
            g.edges[order[q]].t = [0.0; 3];
        }
    }
    let no_flip = vec![false; m];
    // The default tolerances stop within 1e-6 of the optimum; 1e-9 needs a tighter optimizer.
    let mut opts = Options::default();
    opts.rtr.grad_tol = 1e-10;
    opts.rtr.precon_grad_tol = 1e-12;
    opts.rtr.rel_decrease_tol = 1e-15;
    opts.rtr.step_tol = 1e-12;
    let a = run(&g.graph(), &opts, 0.0).result.unwrap();
    check_report(&a);
    for flips in [&no_flip, &flip] {
        let h = relabelled(&g, &perm, &order, flips);
        let b = run(&h.graph(), &opts, 0.0).result.unwrap();
        check_report(&b);
        if a.certified {
            COMPARED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            prop_assert!(b.certified, "{:?} vs {:?}", a, b);
            let scale = a.cost.abs().max(1e-3);
            prop_assert!(
                (a.cost - b.cost).abs() <= 1e-9 * scale,
                "cost {} vs {} ({:e} relative)",
                a.cost,
                b.cost,
                (a.cost - b.cost).abs() / scale
            );
        }
    }
    Ok(())
}

#[test]
fn relabelling_and_reversing_edges_keep_the_cost() {
    let mut runner = proptest::test_runner::TestRunner::new(config(64));
    let cases = runner.config().cases as usize;
    runner
        .run(&(graph_strategy(12), any::<u64>()), |(g, seed)| {
            relabelled_case(g, seed)
        })
        .unwrap();
    // Two comparisons a case when the original certifies; most do.
    let compared = COMPARED.load(std::sync::atomic::Ordering::Relaxed);
    println!("{compared} relabelled problems compared over {cases} cases");
    assert!(
        compared >= cases,
        "only {compared} comparisons in {cases} cases"
    );
}

/// Relative pose x_i^-1 x_j of an estimate: (R_i^T R_j, R_i^T (t_j - t_i)).
fn relative(d: usize, a: &Frame, b: &Frame) -> ([f64; 9], [f64; 3]) {
    let mut r = [0.0; 9];
    let mut t = [0.0; 3];
    for row in 0..d {
        for col in 0..d {
            r[col * d + row] = (0..d).map(|k| a.r[row * d + k] * b.r[col * d + k]).sum();
        }
        t[row] = (0..d).map(|k| a.r[row * d + k] * (b.t[k] - a.t[k])).sum();
    }
    (r, t)
}

/// A spanning tree with any noise is fit exactly: cost 0, certified.
#[test]
fn trees_have_cost_zero_and_are_certified() {
    for d in [2, 3] {
        for (k, &(kappa, tau)) in NOISE.iter().enumerate() {
            for tree in [Tree::Chain, Tree::Random] {
                let mut spec = Spec::new(d, 12, 0, 1.0, 1.0, 40 + k as u64);
                spec.tree = tree;
                if kappa.is_finite() {
                    (spec.kappa, spec.tau) = (kappa, tau);
                } else {
                    (spec.rotation_noise, spec.translation_noise) = (false, false);
                }
                spec.weight_spread = 1.5;
                let g = generate(&spec);
                assert_eq!(g.edges.len(), 11);
                let r = run(&g.graph(), &Options::default(), 0.0).result.unwrap();
                check_report(&r);
                assert!(r.certified, "d={d} level {k} {tree:?}: {r:?}");
                assert!(r.cost.abs() <= 1e-9, "d={d} level {k}: cost {}", r.cost);
            }
        }
    }
}

/// Every edge carries the same measurement: between one pair of poses (consistent, cost 0), and
/// on a graph with cycles (inconsistent: whatever the status, the claims hold).
#[test]
fn identical_measurements() {
    for d in [2, 3] {
        let base = generate(&Spec::new(d, 8, 6, 20.0, 20.0, 5));
        let e0 = base.edges[0];
        // Five parallel copies of one measurement between poses 0 and 1.
        let pair: Vec<Edge> = (0..5).map(|_| Edge { i: 0, j: 1, ..e0 }).collect();
        let g = Graph::new(d, 2, &pair, &[], &[]).unwrap();
        let r = run(&g, &Options::default(), 0.0).result.unwrap();
        check_report(&r);
        assert!(r.certified && r.cost.abs() <= 1e-9, "{r:?}");
        // The same measurement on every edge of a graph with cycles.
        let same: Vec<Edge> = base
            .edges
            .iter()
            .map(|e| Edge {
                q: e0.q,
                t: e0.t,
                ..*e
            })
            .collect();
        let g = Graph::new(d, base.n, &same, &[], &[]).unwrap();
        let a = run(&g, &Options::default(), 0.0);
        let r = a.result.unwrap();
        check_report(&r);
        assert_eq!(
            Some(a.high_water.bytes()),
            a.plan.expected_high_water(&r).map(|q| q.bytes())
        );
        println!(
            "d={d}: identical measurements on cycles: {:?}, cost {}",
            r.status, r.cost
        );
    }
}

/// Exact measurements: certified at cost 0, and the estimate is the truth up to the gauge.
#[test]
fn exact_measurements_recover_the_truth() {
    for d in [2, 3] {
        for seed in 0..4 {
            let mut spec = Spec::new(d, 10, 8, 5.0, 5.0, 900 + seed);
            (spec.rotation_noise, spec.translation_noise) = (false, false);
            spec.parallel_edges = seed % 2 == 0;
            spec.translation_scale = 10.0;
            let g = generate(&spec);
            let out = run(&g.graph(), &Options::default(), 0.0);
            let r = out.result.unwrap();
            check_report(&r);
            assert!(r.certified, "{r:?}");
            assert!(r.cost.abs() <= 1e-9, "{}", r.cost);
            for e in &g.edges {
                let (i, j) = (e.i as usize, e.j as usize);
                let (pi, pj) = (Frame::of(d, &out.poses[i]), Frame::of(d, &out.poses[j]));
                let (re, te) = relative(d, &pi, &pj);
                let (rt, tt) = relative(d, &g.truth[i], &g.truth[j]);
                for (a, b) in re.iter().zip(&rt) {
                    assert!((a - b).abs() < 1e-6, "d={d} seed {seed}");
                }
                for (a, b) in te.iter().zip(&tt) {
                    assert!((a - b).abs() < 1e-5, "d={d} seed {seed}");
                }
            }
        }
    }
}

/// Work limits are totals over the whole solve (WorkLimits: "in total"), also when the graph has
/// several components. Found by the pipeline fuzz target (eig_iterations 210 over a limit of 209
/// on a graph of two components): `solver/components.rs` gave every component the whole budget
/// (d = 2 here: rtr_iterations 18 > 10, hvps 115 > 66); now each gets what is left.
#[test]
fn budgets_hold_in_total_over_components() {
    for d in [2, 3] {
        let a = generate(&Spec::new(d, 10, 6, 2.0, 10.0, 71));
        let b = generate(&Spec::new(d, 9, 5, 2.0, 10.0, 72));
        let both = disjoint_union(&a, &b);
        let graph = both.graph();
        let unlimited = run(&graph, &Options::default(), 0.0).result.unwrap();
        let c = unlimited.counters;
        // Half of what the unlimited solve used: each component alone could stay within it.
        let limits = WorkLimits {
            rtr_iterations: (c.rtr_iterations / 2).max(1),
            hvps: (c.hvps / 2).max(1),
            cg_iterations: (c.cg_iterations / 2).max(1),
            ..WorkLimits::UNLIMITED
        };
        let opts = Options {
            limits,
            ..Options::default()
        };
        let r = run(&graph, &opts, 0.0).result.unwrap();
        let got = r.counters;
        println!("d={d}: unlimited {c:?}, limited {got:?} under {limits:?}");
        assert!(
            got.rtr_iterations <= limits.rtr_iterations,
            "{got:?} over {limits:?}"
        );
        assert!(got.hvps <= limits.hvps, "{got:?} over {limits:?}");
        assert!(
            got.cg_iterations <= limits.cg_iterations,
            "{got:?} over {limits:?}"
        );
    }
}

/// A case the relabelling property found (`cargo test` draws new cases on every run): LOBPCG
/// met the relabelled problem's negative curvature at a Ritz value ten times weaker than the
/// original's, and under the property's tight gradient tolerance the escape's first step (10
/// grad_tol / |theta|) decreased the cost by less than F's rounding, as every smaller one did;
/// the solve ended `eigen_solver_failed`. `staircase::escape_saddle` now also tries longer steps.
#[test]
fn relabelling_regression_weak_escape_direction() {
    let edge = |i, j, q, t, kappa, tau| Edge {
        i,
        j,
        q,
        t,
        kappa,
        tau,
    };
    let edges = vec![
        edge(
            4,
            6,
            [0.5413509876759884, -0.8407967103540734, 0.0, 0.0],
            [-0.4319587360117769, -3.4951062754477733, 0.0],
            7.159672785186717,
            45.01976623904987,
        ),
        edge(
            7,
            6,
            [0.6550189949716881, 0.7556124113765467, 0.0, 0.0],
            [-0.3460947041502607, 2.3974313876148368, 0.0],
            7.95710799996485,
            163.1346524278507,
        ),
        edge(
            7,
            5,
            [-0.3741695212637203, -0.9273603233680413, 0.0, 0.0],
            [-1.443465179408355, -0.05602335701339976, 0.0],
            16.3790144686906,
            90.97161682759175,
        ),
        edge(
            5,
            4,
            [-0.6245340134244849, -0.7809976095199684, 0.0, 0.0],
            [-0.8630865404547147, -1.9979585816553258, 0.0],
            10.838390931130283,
            54.43309682941724,
        ),
        edge(
            8,
            7,
            [0.656671936028735, -0.7541763510163078, 0.0, 0.0],
            [-0.5402075335372472, -1.5775025730557926, 0.0],
            7.360362470394809,
            59.42006659662718,
        ),
        edge(
            3,
            4,
            [0.5725184057133507, -0.8198918679432327, 0.0, 0.0],
            [1.8448582132871187, -0.9427361657277078, 0.0],
            28.582887410594076,
            82.35627483036316,
        ),
        edge(
            2,
            1,
            [-0.5626273268403169, -0.8267106453242994, 0.0, 0.0],
            [0.1736743194732745, -0.5980025892640906, 0.0],
            31.063920576455278,
            60.19776527683099,
        ),
        edge(
            3,
            2,
            [-0.9973593185299686, 0.07262499391694827, 0.0, 0.0],
            [0.7591720831730214, -0.8563630197552747, 0.0],
            28.483602382412695,
            121.18142500420568,
        ),
        edge(
            6,
            5,
            [-0.7107651428491573, -0.7034293935503526, 0.0, 0.0],
            [-2.987688265001383, -0.9527754013888541, 0.0],
            26.04359708795592,
            36.743457129950414,
        ),
        edge(
            1,
            4,
            [-0.5245386690679218, -0.8513866246614714, 0.0, 0.0],
            [0.2656126217560334, -1.7364476256558772, 0.0],
            29.14787732382083,
            51.22425874623288,
        ),
        edge(
            7,
            1,
            [-0.642192733472714, -0.7665432101811639, 0.0, 0.0],
            [-1.592051148310735, 0.4072046374550237, 0.0],
            36.69388919838227,
            158.60412697315692,
        ),
        edge(
            7,
            2,
            [0.9970979998065468, -0.07612869880527144, 0.0, 0.0],
            [-1.8352583438709749, 0.9468063121995582, 0.0],
            7.262713647924052,
            79.28309037912358,
        ),
        edge(
            0,
            5,
            [0.11975857325766986, -0.9928030439776498, 0.0, 0.0],
            [1.0077453149906086, 0.034190243173674, 0.0],
            27.658909398664566,
            103.10971454857402,
        ),
        edge(
            0,
            1,
            [0.025931592750200905, -0.9996637197065011, 0.0, 0.0],
            [0.6214722511167715, 0.4767039254892811, 0.0],
            19.159395512632102,
            79.86821696242393,
        ),
        edge(
            6,
            8,
            [0.9924044288313141, 0.12301808662141135, 0.0, 0.0],
            [-1.073785505554483, -0.24895474581469035, 0.0],
            9.064760057025929,
            159.6615934233097,
        ),
    ];
    let truth = vec![
        Frame {
            r: [
                0.9741836234531276,
                -0.22575709910373792,
                0.22575709910373792,
                0.9741836234531276,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            t: [-0.9270289936074658, -0.32331079191916495, 0.0],
        },
        Frame {
            r: [
                -0.36304657839232224,
                -0.9317709922065762,
                0.9317709922065762,
                -0.36304657839232224,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            t: [-0.10543059955565848, 0.008903290437042584, 0.0],
        },
        Frame {
            r: [
                0.9999999907986559,
                0.0001356565083351696,
                -0.0001356565083351696,
                0.9999999907986559,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            t: [-0.36733252713589315, 0.525665634909996, 0.0],
        },
        Frame {
            r: [
                -0.9994778836837347,
                -0.03231037027152399,
                0.03231037027152399,
                -0.9994778836837347,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            t: [0.4166324816818304, -0.4387093272389104, 0.0],
        },
        Frame {
            r: [
                -0.6440349641380827,
                0.7649960555242481,
                -0.7649960555242481,
                -0.6440349641380827,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            t: [-1.8426397063757693, 0.3329716598306222, 0.0],
        },
        Frame {
            r: [
                0.0433207837947711,
                -0.9990612141863013,
                0.9990612141863013,
                0.0433207837947711,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            t: [0.20755286997145792, -0.5094454071847662, 0.0],
        },
        Frame {
            r: [
                0.5493891091214939,
                0.835566638143656,
                -0.835566638143656,
                0.5493891091214939,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            t: [0.9834320454368052, 2.261780698629596, 0.0],
        },
        Frame {
            r: [
                0.9861139705617609,
                0.16606997640428145,
                -0.16606997640428145,
                0.9861139705617609,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            t: [1.612322449786106, -0.15121077554256243, 0.0],
        },
        Frame {
            r: [
                0.5916940486583115,
                0.8061626093923828,
                -0.8061626093923828,
                0.5916940486583115,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            t: [0.5228411998297076, 1.2736728068877228, 0.0],
        },
    ];
    let g = RandomGraph {
        d: 2,
        n: 9,
        edges,
        truth,
    };
    relabelled_case(g, 13878643571942925299).unwrap();
}
