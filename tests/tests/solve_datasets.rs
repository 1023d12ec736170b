//! Issue 4 acceptance on real data and on the paper's cubes: every benchmark dataset's relaxation
//! is proven solved and its cost matches the reference F*; cube graphs at the paper's noise certify.

use sesync_core::solver::{Options, Status};
use sesync_core::Graph;
use sesync_std::gen::{cube, CubeParams};
use sesync_std::solve::solve_graph;
use sesync_std::{read_graph, ReadOptions};
use sesync_tests::datasets_dir;

#[test]
fn datasets_are_solved_and_match_reference_values() {
    let Some(dir) = datasets_dir() else {
        return;
    };
    let tsv = std::fs::read_to_string(dir.join("reference.tsv")).expect("reference.tsv");
    println!(
        "{:<20} {:>14} {:>14} {:>10} {:>10} {:>9} {:>6}",
        "file", "cost", "F*", "rel diff", "rel gap", "status", "hvps"
    );
    let mut seen = 0;
    for line in tsv.lines().skip(1) {
        let cols: Vec<&str> = line.split('\t').collect();
        let (file, f_star) = (cols[0], cols[4].parse::<f64>().expect("F*"));
        let loaded = read_graph(dir.join(file), &ReadOptions::default()).expect("dataset parses");
        let g: Graph<'_> = loaded.graph();
        let sol = solve_graph(&g, &Options::default()).expect("solve");
        let r = sol.report;
        let rel_diff = (r.cost - f_star) / f_star;
        println!(
            "{file:<20} {:>14.8} {f_star:>14.8} {rel_diff:>10.2e} {:>10.2e} {:>9} {:>6}",
            r.cost,
            r.relative_gap,
            if r.certified { "certified" } else { "sdp-only" },
            r.counters.hvps
        );
        assert!(
            r.sdp_certified,
            "{file}: relaxation not proven solved ({:?})",
            r.status
        );
        assert!(r.lower_bound <= r.cost);
        // F* (reference.tsv) is the best known explicit objective, attained by estimates that are
        // certified to the same tolerance as ours: our cost agrees with it to 1e-6 relative and is
        // never below it by more than our certified gap, and our lower bound (a bound on the
        // optimum, which F* attains or exceeds) is not above it. F* is printed to 10 significant
        // digits: 1e-9 relative of slack for that.
        assert!(
            rel_diff.abs() <= 1e-6,
            "{file}: cost {} vs F* {f_star}: relative difference {rel_diff:.2e}",
            r.cost
        );
        let gap = r.cost - r.lower_bound;
        assert!(
            f_star - r.cost <= gap + 1e-9 * f_star,
            "{file}: cost {} below F* {f_star} by more than the certified gap {gap:e}",
            r.cost
        );
        assert!(
            r.lower_bound <= f_star * (1.0 + 1e-9),
            "{file}: lower bound {} above F* {f_star}, which is a feasible value",
            r.lower_bound
        );
        assert!(
            r.certified,
            "{file}: not certified ({:?}, gap {:e})",
            r.status, r.relative_gap
        );
        assert_eq!(r.status, Status::GloballyOptimal);
        assert!(r.relative_gap <= 1e-6);
        // The plan is exact: the high-water mark is the plan's peak for the rank reached, and the
        // plan's total (staircase up to r_max) bounds it.
        assert_eq!(
            Some(sol.high_water),
            sol.plan.expected_high_water(&r),
            "{file}: plan vs high-water mark"
        );
        assert!(sol.high_water.bytes() <= sol.plan.bytes());
        seen += 1;
    }
    assert_eq!(seen, 12);
}

#[test]
fn cubes_at_paper_noise_certify() {
    // Section 6.1: side 5 (125 poses), kappa = 16.67 (10 degrees RMS), tau = 75, p_lc = 0.1.
    let mut certified = 0;
    for seed in 0..20u64 {
        let params = CubeParams::new(3, 5, seed);
        assert_eq!((params.kappa, params.tau), (16.67, 75.0));
        let c = cube(&params);
        let g = Graph::new(3, c.n, &c.edges, &[], &[]).expect("valid cube");
        let r = solve_graph(&g, &Options::default()).expect("solve").report;
        assert!(r.lower_bound <= r.cost);
        if r.certified {
            certified += 1;
        } else {
            // Not a solver failure: the relaxation is proven solved and its optimum has rank > d,
            // so rounding leaves a real gap (seed 4: SDP rank 4 from chordal and random starts).
            println!(
                "seed {seed}: {:?} gap {:e} solution rank {}",
                r.status, r.relative_gap, r.solution_rank
            );
            assert!(r.sdp_certified);
            assert_eq!(r.status, Status::RelaxationNotExact);
            assert!(r.solution_rank > 3);
        }
    }
    println!("cubes certified: {certified} / 20");
    assert!(certified >= 19, "only {certified} of 20 cubes certified");
}

#[test]
fn disconnected_graph_solves_each_component() {
    // Two cubes side by side with disjoint vertex ids form a graph with two components.
    let a = cube(&CubeParams::new(3, 3, 1));
    let b = cube(&CubeParams::new(3, 3, 2));
    let mut edges = a.edges.clone();
    for e in &b.edges {
        let mut e = *e;
        e.i += a.n as u32;
        e.j += a.n as u32;
        edges.push(e);
    }
    let n = a.n + b.n;
    let g = Graph::new(3, n, &edges, &[], &[]).unwrap();
    let sol = solve_graph(&g, &Options::default()).expect("solve");
    assert_eq!(sol.plan.components, 2);
    let (ga, gb) = (
        Graph::new(3, a.n, &a.edges, &[], &[]).unwrap(),
        Graph::new(3, b.n, &b.edges, &[], &[]).unwrap(),
    );
    let sa = solve_graph(&ga, &Options::default()).unwrap();
    let sb = solve_graph(&gb, &Options::default()).unwrap();
    let (ra, rb) = (sa.report, sb.report);
    let r = sol.report;
    assert!(r.certified);
    assert!(((ra.cost + rb.cost) - r.cost).abs() <= 1e-9 * r.cost);
    assert!(r.lower_bound <= r.cost);
    assert_eq!(sol.components.len(), 2);
    assert!(sol.components.iter().all(|c| c.certified));
    assert!(sol.high_water.bytes() <= sol.plan.bytes());
    // Exact: the components run one after the other in the same memory, after the bookkeeping
    // (parent, label, local numbering, members: 4 n indices), each to its own plan's peak (the
    // plan with the orders in the arena: a component's solve makes its own).
    let peak = |s: &sesync_std::solve::HostSolution, g: &Graph<'_>| {
        let plan = sesync_std::solve::plan_graph_as_firmware(g, &Options::default()).unwrap();
        let esc = s.report.final_escape;
        plan.footprint.peak(s.report.max_rank, s.report.rank, esc)
    };
    let want = sesync_core::Req::idx(4 * n).and(peak(&sa, &ga).or(peak(&sb, &gb)));
    assert_eq!(sol.high_water.bytes(), want.bytes());
}
