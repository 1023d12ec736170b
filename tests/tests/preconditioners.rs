//! Every trust-region preconditioner (regularized Cholesky, Jacobi, identity) certifies the same
//! instances, the bundled fixtures and the small benchmark datasets, with default budgets, and
//! the certificates agree: each cost is within the other runs' certified gaps. (The costs are not
//! equal to 1e-8: the trust region stops at its gradient tolerance, and estimates certified within
//! a 1e-6 gap differ by up to 4e-8 relative.) Prints the work each one needs (trust-region
//! iterations, Hessian products) per instance: the numbers a firmware default is chosen from, and
//! checks that the preconditioners do differ (the Cholesky one needs far fewer products).

use std::path::PathBuf;

use sesync_core::solver::{Options, Preconditioner, Status};
use sesync_std::solve::solve_graph;
use sesync_std::{read_graph, ReadOptions};
use sesync_tests::{datasets_dir, g2o_files};

/// The preconditioners, the default first (the others are compared with it).
const PRECONDITIONERS: [Preconditioner; 3] = [
    Preconditioner::RegularizedCholesky,
    Preconditioner::Jacobi,
    Preconditioner::Identity,
];

/// The small datasets (the large ones take too long without a good preconditioner).
const DATASETS: [&str; 6] = [
    "tinyGrid3D.g2o",
    "pose3example.g2o",
    "smallGrid3D.g2o",
    "MIT.g2o",
    "CSAIL.g2o",
    "intel.g2o",
];

/// The bundled fixtures, then the small datasets when present (a skip is reported, and fails
/// under CI=true).
fn instances() -> Vec<PathBuf> {
    let fixtures = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fixtures");
    let mut files = g2o_files(&fixtures);
    assert!(
        files.len() >= 6,
        "fixtures missing in {}",
        fixtures.display()
    );
    if let Some(dir) = datasets_dir() {
        files.extend(DATASETS.iter().map(|f| dir.join(f)));
    }
    files
}

#[test]
fn every_preconditioner_certifies_the_same_instances() {
    println!(
        "{:<22} {:<20} {:>6} {:>7} {:>7} {:>18} {:>9}",
        "instance", "preconditioner", "rtr", "hvps", "cg", "cost", "time (s)"
    );
    let mut failures = vec![];
    let mut hvps = [0u64; 3];
    let mut worst_rel = 0.0f64;
    for path in instances() {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let loaded = read_graph(&path, &ReadOptions::default()).expect("instance parses");
        let graph = loaded.graph();
        let mut runs = vec![];
        for (k, p) in PRECONDITIONERS.into_iter().enumerate() {
            let opts = Options {
                preconditioner: p,
                ..Options::default()
            };
            let t = std::time::Instant::now();
            let r = solve_graph(&graph, &opts).expect("solve").report;
            let c = r.counters;
            println!(
                "{name:<22} {:<20} {:>6} {:>7} {:>7} {:>18.10} {:>9.3}",
                format!("{p:?}"),
                c.rtr_iterations,
                c.hvps,
                c.cg_iterations,
                r.cost,
                t.elapsed().as_secs_f64()
            );
            hvps[k] += c.hvps;
            if r.status != Status::GloballyOptimal || !r.certified {
                failures.push(format!("{name} {p:?}: {:?}", r.status));
            }
            runs.push((p, r.cost, r.lower_bound));
        }
        // Each lower bound is below every run's cost (all bound the same optimum from below).
        for &(p, cost, _) in &runs {
            for &(q, _, lb) in &runs {
                if lb > cost {
                    failures.push(format!(
                        "{name}: {q:?}'s lower bound {lb} above {p:?}'s cost {cost}"
                    ));
                }
            }
            worst_rel = worst_rel.max((cost - runs[0].1).abs() / runs[0].1.abs());
        }
    }
    println!("largest relative cost difference to the Cholesky run: {worst_rel:.1e}");
    println!("Hessian products in all, by preconditioner: {hvps:?}");
    assert!(failures.is_empty(), "{failures:#?}");
    // The option takes effect, and the default earns its place: Jacobi and the identity need
    // several times the Hessian products of the regularized Cholesky preconditioner.
    for k in 1..3 {
        assert!(
            hvps[k] > 3 * hvps[0],
            "{:?} needs {} Hessian products, Cholesky {}",
            PRECONDITIONERS[k],
            hvps[k],
            hvps[0]
        );
    }
}
