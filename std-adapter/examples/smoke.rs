use sesync_core::solver::{solve, Options};
use sesync_core::{Arena, Pose};
use sesync_std::{read_graph, ReadOptions};
use std::time::Instant;

fn main() {
    let path = std::env::args().nth(1).expect("file");
    let g = read_graph(&path, &ReadOptions::default()).expect("read");
    let graph = g.graph();
    let mut f = vec![0.0f64; 40_000_000];
    let mut i = vec![0u32; 20_000_000];
    let mut arena = Arena::new(&mut f, &mut i);
    let mut poses = vec![Pose::IDENTITY; graph.n()];
    let mut edges = vec![graph.edges()[0]; graph.m()];
    let mut reps = vec![];
    let t = Instant::now();
    let r = solve(
        &graph,
        &Options::default(),
        &mut arena,
        &mut edges,
        &mut poses,
        &mut reps,
    );
    println!("{:?}", r);
    println!(
        "time {:.3}s high water {:?}",
        t.elapsed().as_secs_f64(),
        arena.high_water()
    );
}
