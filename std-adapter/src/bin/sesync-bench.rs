//! Benchmark table over the datasets (`$SESYNC_DATASETS`, default `../shared/datasets`):
//! the data-matrix engine (plan bytes, nnz(L), factorization and one Q~ product, chordal
//! objective (11)) and the full solve (time per phase, iterations, HVPs, workspace, cost, gap).
//! Prints tables; asserts nothing (speed targets live here, not in tests).

use std::path::PathBuf;
use std::time::Instant;

use sesync_core::chordal::chordal_initialization;
use sesync_core::matrices::{objective, DataMatrices, Factor, Kind};
use sesync_core::solver::Options;
use sesync_core::Arena;
use sesync_std::solve::{solve_graph, status_name};
use sesync_std::{read_graph, ReadOptions};

fn datasets() -> Option<PathBuf> {
    let dir = std::env::var_os("SESYNC_DATASETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/datasets"));
    dir.is_dir().then_some(dir)
}

fn main() {
    let Some(dir) = datasets() else {
        eprintln!("datasets directory not found (set SESYNC_DATASETS)");
        std::process::exit(2);
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|x| x == "g2o"));
    files.sort();
    println!("## Data matrices (issue 3)");
    println!(
        "{:<20} {:>12} {:>9} {:>9} {:>10} {:>8} {:>8} {:>8} {:>14}",
        "file",
        "plan bytes",
        "nnzL(t)",
        "nnzL(r)",
        "nnzL(cert)",
        "plan ms",
        "fact ms",
        "Q ms",
        "chordal (11)"
    );
    let mut rows = vec![];
    for path in &files {
        let name = path
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        let loaded = match read_graph(path, &ReadOptions::default()) {
            Ok(l) => l,
            Err(e) => {
                println!("{name}: {e}");
                continue;
            }
        };
        let g = loaded.graph();
        let (d, n, edges) = (g.d(), g.n(), g.edges());
        let opts = Options::default();
        let sol = match solve_graph(&g, &opts) {
            Ok(s) => s,
            Err(e) => {
                println!("{name}: solve failed: {e:?}");
                continue;
            }
        };
        // Engine timings in a workspace sized from the plan.
        let mut f = vec![0.0f64; sol.plan.total.buffer_len()];
        let mut arena = Arena::new(&mut f);
        let t = Instant::now();
        let mut dm = DataMatrices::new(&g, opts.r_max, &mut arena).expect("data matrices");
        let mut rot_f = Factor::new(Kind::Rotational, d, n, edges, d, &mut arena).expect("factor");
        let plan_ms = t.elapsed().as_secs_f64() * 1e3;
        let mut rot = vec![0.0; d * d * n];
        let t = Instant::now();
        chordal_initialization(d, n, edges, &mut rot_f, &mut rot).expect("chordal");
        let fact_ms = t.elapsed().as_secs_f64() * 1e3;
        let mut tr = vec![0.0; d * n];
        dm.recover_translations(&rot, &mut tr)
            .expect("translations");
        let chordal_cost = objective(d, edges, &rot, &tr);
        let y: Vec<f64> = (0..5 * d * n).map(|k| ((k % 7) as f64) * 0.1).collect();
        let mut out = vec![0.0; y.len()];
        let t = Instant::now();
        dm.q_product(&y, 5, &mut out).expect("Q product");
        let q_ms = t.elapsed().as_secs_f64() * 1e3;
        let fs = sol.report.factors;
        println!(
            "{name:<20} {:>12} {:>9} {:>9} {:>10} {plan_ms:>8.2} {fact_ms:>8.2} {q_ms:>8.3} {chordal_cost:>14.6}",
            sol.plan.bytes(),
            fs[0].nnz_l,
            fs[1].nnz_l,
            fs[2].nnz_l
        );
        rows.push((name, sol));
    }
    println!();
    println!("## Solve (issue 4); times in seconds");
    println!(
        "{:<20} {:>6} {:>6} {:>6} {:>6} {:>6} {:>4} {:>5} {:>6} {:>12} {:>16} {:>9} {:>10}",
        "file",
        "plan",
        "init",
        "opt",
        "verify",
        "round",
        "rank",
        "iters",
        "hvps",
        "workspace",
        "cost",
        "rel gap",
        "status"
    );
    for (name, sol) in rows {
        let r = sol.report;
        let s = |us: u64| us as f64 * 1e-6;
        println!(
            "{name:<20} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>4} {:>5} {:>6} {:>12} {:>16.8} {:>9.2e} {:>10}",
            sol.plan_s,
            s(r.timings.init_us),
            s(r.timings.optimize_us),
            s(r.timings.verify_us),
            s(r.timings.round_us),
            r.rank,
            r.counters.rtr_iterations,
            r.counters.hvps,
            sol.high_water_bytes(),
            r.cost,
            r.relative_gap,
            status_name(r.status)
        );
    }
}
