//! Developer smoke run: solve one g2o file with default options and print the report.
//! `POLISH=k` overrides the polish rounds.
use sesync_core::solver::{solve, Options};
use sesync_core::{Arena, Pose};
use sesync_std::{read_graph, ReadOptions};
use std::time::Instant;

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: smoke FILE.g2o");
        std::process::exit(2);
    };
    let g = match read_graph(&path, &ReadOptions::default()) {
        Ok(g) => g,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let graph = g.graph();
    let mut f = vec![0.0f64; 50_000_000];
    let mut arena = Arena::new(&mut f);
    let mut poses = vec![Pose::IDENTITY; graph.n()];
    let mut edges = vec![graph.edges()[0]; graph.m()];
    let mut reps = vec![];
    let mut o = Options::default();
    if let Some(p) = std::env::var("POLISH").ok().and_then(|p| p.parse().ok()) {
        o.polish_rounds = p;
    }
    let mut pf = vec![0.0f64; 50_000_000];
    let mut scratch = Arena::new(&mut pf);
    let plan = sesync_core::plan::Plan::compute(&graph, &o, &mut scratch, &mut edges);
    if let Ok(p) = &plan {
        println!(
            "plan total {:?} bytes {} scratch used {:?} (bound {:?})",
            p.total,
            p.bytes(),
            scratch.high_water(),
            sesync_core::plan::Plan::scratch_req(graph.d(), graph.n(), graph.m())
        );
    } else {
        println!("plan {plan:?}");
    }
    let t = Instant::now();
    let r = solve(&graph, &o, &mut arena, &mut edges, &mut poses, &mut reps);
    println!("{r:?}");
    println!(
        "time {:.3}s high water {:?}",
        t.elapsed().as_secs_f64(),
        arena.high_water()
    );
}

#[allow(dead_code)]
fn plan_check() {}
