//! Side-by-side benchmark table: SE-Sync (this project) on every `*.g2o` of the datasets directory,
//! against the reference figures of its README and against factrs's Levenberg-Marquardt from the
//! file's initial guess; then the growth of time and workspace on cube graphs.
//!
//! Every measurement runs in a child process (this binary re-executed with `--child ...`), so each
//! data set's peak RSS (`VmHWM`) is its own and not the running maximum of the whole bench.
//! Single-threaded. Asserts nothing: speed figures live here, not in the tests.
//!
//! `cargo bench --manifest-path tests/bench/Cargo.toml -- [--quick] [--reps N] [--no-factrs]
//! [--no-growth] [--no-datasets] [--sides 5,8,10] [FILTER...]`: see README.md.

use std::cell::RefCell;
use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::rc::Rc;
use std::time::Instant;

use factrs::core::{
    BetweenResidual, GaussianNoise, Graph as FGraph, LevenMarquardt, PriorResidual,
};
use factrs::core::{Values, SE2, SE3, SO3};
use factrs::linalg::{Const, ForwardProp, Numeric, Vector3, Vector6, VectorX};
use factrs::optimizers::{LevenParams, OptError, OptObserver};
use factrs::residuals::Residual2;
use factrs::traits::Optimizer;
use factrs::variables::MatrixLieGroup;
use factrs::{assign_symbols, fac};
use sesync_bench_table::{
    load_references, loglog_slope, median, parse_result, peak_rss_bytes, result_line, Reference,
};
use sesync_core::g2o::{quaternion_to_rotation, rotation_to_quaternion};
use sesync_core::matrices::objective;
use sesync_core::solver::Options;
use sesync_core::{Edge, Graph};
use sesync_std::gen::{cube, CubeParams, Frame as Pose};
use sesync_std::solve::{solve_graph, status_name, HostSolution};
use sesync_std::{read_graph, ReadOptions};

assign_symbols!(X: SE2, SE3);

/// Default cube sides of the growth run (125 to 4096 poses).
const SIDES: [usize; 5] = [5, 8, 10, 13, 16];
/// A factrs run longer than this (seconds) is not repeated.
const FACTRS_REPEAT_LIMIT_S: f64 = 20.0;

struct Config {
    reps: usize,
    factrs: bool,
    /// factrs with its own `BetweenResidual` instead of the chordal residual.
    between: bool,
    /// LM's iteration limit (factrs's default: 100).
    lm_iters: usize,
    growth: bool,
    datasets: bool,
    sides: Vec<usize>,
    filters: Vec<String>,
}

fn usage() -> ! {
    eprintln!(
        "usage: table [--quick] [--reps N] [--no-factrs] [--factrs-between] [--lm-iters N] [--no-growth] [--no-datasets] \
         [--sides 5,8,10] [FILTER...]\n\
         FILTER: run only the data sets whose file name contains one of them.\n\
         Environment: SESYNC_DATASETS (default <repo>/../shared/datasets), SESYNC_BENCH_REPS."
    );
    std::process::exit(2);
}

fn parse_config(args: &[String]) -> Config {
    let reps_env = std::env::var("SESYNC_BENCH_REPS")
        .ok()
        .and_then(|s| s.parse().ok());
    let mut c = Config {
        reps: reps_env.unwrap_or(3),
        factrs: true,
        between: false,
        lm_iters: LevenParams::default().base.max_iterations,
        growth: true,
        datasets: true,
        sides: SIDES.to_vec(),
        filters: vec![],
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            // cargo bench passes --bench to harness-less targets.
            "--bench" => {}
            "--quick" => {
                c.reps = 1;
                c.sides = vec![5, 8, 10];
            }
            "--reps" => match it.next().and_then(|s| s.parse().ok()) {
                Some(r) if r >= 1 => c.reps = r,
                _ => usage(),
            },
            "--sides" => {
                let parsed: Option<Vec<usize>> = it
                    .next()
                    .map(|s| s.split(',').map(|x| x.trim().parse().ok()).collect())
                    .unwrap_or(None);
                match parsed {
                    Some(v) if v.iter().all(|&s| s >= 2) => c.sides = v,
                    _ => usage(),
                }
            }
            "--no-factrs" => c.factrs = false,
            "--factrs-between" => c.between = true,
            "--lm-iters" => match it.next().and_then(|s| s.parse().ok()) {
                Some(k) if k >= 1 => c.lm_iters = k,
                _ => usage(),
            },
            "--no-growth" => c.growth = false,
            "--no-datasets" => c.datasets = false,
            "-h" | "--help" => usage(),
            s if s.starts_with('-') => usage(),
            s => c.filters.push(s.to_string()),
        }
    }
    c
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--child") {
        std::process::exit(child(&args[1..]));
    }
    let cfg = parse_config(&args);
    println!(
        "# SE-Sync benchmark table: single thread, {} repetition(s) per measurement, medians",
        cfg.reps
    );
    if cfg.datasets {
        run_datasets(&cfg);
    }
    if cfg.growth {
        run_growth(&cfg);
    }
}

// ------------------------------------------------------------------------------------------------
// Children: one measurement each, printed as one RESULT line.

fn child(args: &[String]) -> i32 {
    let (Some(kind), Some(what), Some(reps)) = (
        args.first(),
        args.get(1),
        args.get(2).and_then(|s| s.parse::<usize>().ok()),
    ) else {
        eprintln!("child: expected KIND TARGET REPS");
        return 2;
    };
    let result = match kind.as_str() {
        "sesync" => child_sesync(Path::new(what), reps),
        "factrs" | "factrs-between" => {
            let model = if kind == "factrs" {
                Model::Chordal
            } else {
                Model::Between
            };
            let iters = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(100);
            child_factrs(Path::new(what), reps, model, iters)
        }
        "cube" => match what.parse() {
            Ok(side) => child_cube(side, reps),
            Err(_) => Err(format!("bad cube side {what}")),
        },
        _ => Err(format!("unknown child kind {kind}")),
    };
    match result {
        Ok(mut fields) => {
            let rss = peak_rss_bytes().map_or("nan".into(), |b| b.to_string());
            fields.push(("rss", rss));
            println!("{}", result_line(&fields));
            0
        }
        Err(e) => {
            println!("{}", result_line(&[("error", e)]));
            1
        }
    }
}

type Fields = Vec<(&'static str, String)>;

fn secs(us: u64) -> f64 {
    us as f64 * 1e-6
}

/// Per-phase medians and the last solution's figures.
fn solve_fields(times: &[[f64; 7]], sol: &HostSolution) -> Fields {
    let col = |k: usize| median(&times.iter().map(|t| t[k]).collect::<Vec<_>>());
    let r = &sol.report;
    let names = ["read", "plan", "init", "opt", "verify", "round", "total"];
    let mut f: Fields = names
        .iter()
        .enumerate()
        .map(|(k, n)| (*n, format!("{:e}", col(k))))
        .collect();
    f.extend([
        ("poses", sol.plan.n.to_string()),
        ("edges", sol.plan.m.to_string()),
        ("iters", r.counters.rtr_iterations.to_string()),
        ("hvps", r.counters.hvps.to_string()),
        ("ws", sol.plan.bytes().to_string()),
        ("cost", format!("{:e}", r.cost)),
        ("certified", r.certified.to_string()),
        ("status", status_name(r.status).to_string()),
        ("relgap", format!("{:e}", r.relative_gap)),
    ]);
    f
}

fn phase_times(read_s: f64, sol: &HostSolution) -> [f64; 7] {
    let t = &sol.report.timings;
    [
        read_s,
        sol.plan_s,
        secs(t.init_us),
        secs(t.optimize_us),
        secs(t.verify_us),
        secs(t.round_us),
        read_s + sol.plan_s + sol.solve_s,
    ]
}

fn child_sesync(path: &Path, reps: usize) -> Result<Fields, String> {
    let mut times = vec![];
    let mut last = None;
    for _ in 0..reps {
        let t0 = Instant::now();
        let loaded = read_graph(path, &ReadOptions::default()).map_err(|e| e.to_string())?;
        let read_s = t0.elapsed().as_secs_f64();
        let sol =
            solve_graph(&loaded.graph(), &Options::default()).map_err(|e| format!("{e:?}"))?;
        times.push(phase_times(read_s, &sol));
        last = Some(sol);
    }
    let sol = last.ok_or("no repetitions")?;
    Ok(solve_fields(&times, &sol))
}

fn child_cube(side: usize, reps: usize) -> Result<Fields, String> {
    let c = cube(&CubeParams::new(3, side, 0));
    let g = Graph::new(3, c.n, &c.edges, &[], &[]).map_err(|e| format!("{e:?}"))?;
    let mut times = vec![];
    let mut last = None;
    for _ in 0..reps {
        let sol = solve_graph(&g, &Options::default()).map_err(|e| format!("{e:?}"))?;
        times.push(phase_times(0.0, &sol));
        last = Some(sol);
    }
    let sol = last.ok_or("no repetitions")?;
    Ok(solve_fields(&times, &sol))
}

// ------------------------------------------------------------------------------------------------
// factrs: the graph of a g2o file as factrs factors, LM, and Problem 1 on its result.

/// Column-major d x d product a b (leading dimension d).
fn mat_mul(d: usize, a: &[f64], b: &[f64]) -> [f64; 9] {
    let mut c = [0.0; 9];
    for col in 0..d {
        for row in 0..d {
            c[col * d + row] = (0..d).map(|k| a[k * d + row] * b[col * d + k]).sum();
        }
    }
    c
}

/// a v for a column-major d x d matrix.
fn mat_vec(d: usize, a: &[f64], v: &[f64]) -> [f64; 3] {
    let mut out = [0.0; 3];
    for (row, o) in out.iter_mut().enumerate().take(d) {
        *o = (0..d).map(|k| a[k * d + row] * v[k]).sum();
    }
    out
}

fn transpose(d: usize, a: &[f64]) -> [f64; 9] {
    let mut t = [0.0; 9];
    for col in 0..d {
        for row in 0..d {
            t[row * d + col] = a[col * d + row];
        }
    }
    t
}

/// Initial guess by composing measurements along a breadth-first spanning tree from each
/// component's first pose (identity there).
fn odometry_guess(d: usize, n: usize, edges: &[Edge]) -> Vec<Pose> {
    let mut adj: Vec<Vec<usize>> = vec![vec![]; n];
    for (k, e) in edges.iter().enumerate() {
        adj[e.i as usize].push(k);
        adj[e.j as usize].push(k);
    }
    let mut poses: Vec<Option<Pose>> = vec![None; n];
    for root in 0..n {
        if poses[root].is_some() {
            continue;
        }
        poses[root] = Some(Pose::of(d, &sesync_core::Pose::identity(d)));
        let mut queue = VecDeque::from([root]);
        while let Some(v) = queue.pop_front() {
            let Some(pv) = poses[v] else { continue };
            for &k in &adj[v] {
                let e = &edges[k];
                let (i, j) = (e.i as usize, e.j as usize);
                let (other, pose) = if i == v {
                    // x_j = x_i z_ij
                    let rt = mat_vec(d, &pv.r, &e.t);
                    let mut t = pv.t;
                    (0..d).for_each(|a| t[a] += rt[a]);
                    (
                        j,
                        Pose {
                            r: mat_mul(d, &pv.r, &e.rotation(d)),
                            t,
                        },
                    )
                } else {
                    // x_i = x_j z_ij^-1: R_i = R_j R~^T, t_i = t_j - R_i t~
                    let r = mat_mul(d, &pv.r, &transpose(d, &e.rotation(d)));
                    let rt = mat_vec(d, &r, &e.t);
                    let mut t = pv.t;
                    (0..d).for_each(|a| t[a] -= rt[a]);
                    (i, Pose { r, t })
                };
                if poses[other].is_none() {
                    poses[other] = Some(pose);
                    queue.push_back(other);
                }
            }
        }
    }
    poses
        .into_iter()
        .map(|p| p.unwrap_or(Pose::of(d, &sesync_core::Pose::identity(d))))
        .collect()
}

fn se2_of(p: &Pose) -> SE2 {
    SE2::new(p.r[1].atan2(p.r[0]), p.t[0], p.t[1])
}

fn se3_of(p: &Pose) -> SE3 {
    let [x, y, z, w] = rotation_to_quaternion(&p.r);
    SE3::from_rot_trans(
        SO3::from_xyzw(x, y, z, w),
        Vector3::new(p.t[0], p.t[1], p.t[2]),
    )
}

/// Problem 1's term of one 3D edge as a factrs residual: sqrt(kappa) vec(R_j - R_i R~_ij) and
/// sqrt(tau) (t_j - t_i - R_i t~_ij), so that LM's sum of squares is exactly SE-Sync's objective.
#[derive(Clone, Debug)]
struct Chordal3 {
    /// R~_ij, column-major.
    r: [f64; 9],
    t: [f64; 3],
    sqrt_kappa: f64,
    sqrt_tau: f64,
}

/// The same for a 2D edge (4 rotational and 2 translational entries).
#[derive(Clone, Debug)]
struct Chordal2 {
    r: [f64; 4],
    t: [f64; 2],
    sqrt_kappa: f64,
    sqrt_tau: f64,
}

/// sqrt(kappa) vec(R_j - R_i R~) then sqrt(tau) (t_j - t_i - R_i t~), for d x d matrices given as
/// entry functions (row, col).
#[allow(clippy::too_many_arguments)]
fn chordal_terms<T: Numeric>(
    d: usize,
    ri: impl Fn(usize, usize) -> T,
    rj: impl Fn(usize, usize) -> T,
    ti: impl Fn(usize) -> T,
    tj: impl Fn(usize) -> T,
    r: &[f64],
    t: &[f64],
    sqrt_kappa: f64,
    sqrt_tau: f64,
) -> VectorX<T> {
    let mut out = Vec::with_capacity(d * d + d);
    for col in 0..d {
        for row in 0..d {
            let mut s = T::from(0.0);
            for k in 0..d {
                s += ri(row, k) * T::from(r[col * d + k]);
            }
            out.push((rj(row, col) - s) * T::from(sqrt_kappa));
        }
    }
    for row in 0..d {
        let mut s = T::from(0.0);
        for (k, &tk) in t.iter().enumerate().take(d) {
            s += ri(row, k) * T::from(tk);
        }
        out.push((tj(row) - ti(row) - s) * T::from(sqrt_tau));
    }
    VectorX::from_vec(out)
}

/// The factrs residual of one measurement type: Problem 1's terms on (R, t) of its two poses.
macro_rules! chordal_residual {
    ($ty:ident, $group:ident, $dof:literal, $d:literal, $xyz:ident) => {
        #[factrs::mark]
        impl Residual2 for $ty {
            type Differ = ForwardProp<Const<$dof>>;
            type V1 = $group;
            type V2 = $group;
            type DimIn = Const<$dof>;
            type DimOut = Const<$dof>;

            fn residual2<T: Numeric>(&self, v1: $group<T>, v2: $group<T>) -> VectorX<T> {
                let (ri, rj) = (v1.rot().to_matrix(), v2.rot().to_matrix());
                let (ti, tj) = (v1.$xyz(), v2.$xyz());
                chordal_terms(
                    $d,
                    |a, b| ri[(a, b)],
                    |a, b| rj[(a, b)],
                    |a| ti[a],
                    |a| tj[a],
                    &self.r,
                    &self.t,
                    self.sqrt_kappa,
                    self.sqrt_tau,
                )
            }
        }
    };
}

chordal_residual!(Chordal3, SE3, 12, 3, xyz);
chordal_residual!(Chordal2, SE2, 6, 2, xy);

/// Which residual the factrs graph uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Model {
    /// [`Chordal2`] / [`Chordal3`]: LM minimizes Problem 1 itself (the default).
    Chordal,
    /// factrs's `BetweenResidual` (geodesic error on SE(d)) with diagonal information: 2 kappa on
    /// rotation (||R - I||_F^2 = 2 theta^2 + O(theta^4)), tau on translation; factrs orders the
    /// tangent rotation first. Problem 1 to second order only.
    Between,
}

/// The measurement graph as factrs factors (one per edge, see [`Model`]) and a tight prior on
/// pose 0 at its initial value to fix the gauge. Returns the graph and the initial values.
fn factrs_problem(d: usize, edges: &[Edge], init: &[Pose], model: Model) -> (FGraph, Values) {
    let mut graph = FGraph::new();
    let mut values = Values::new();
    let wmax = edges
        .iter()
        .map(|e| (2.0 * e.kappa).max(e.tau))
        .fold(1.0, f64::max);
    let prior = 1e3 * wmax;
    for (k, p) in init.iter().enumerate() {
        let key = X(k as u32);
        if d == 2 {
            values.insert(key, se2_of(p));
        } else {
            values.insert(key, se3_of(p));
        }
    }
    if d == 2 {
        let noise = GaussianNoise::<3>::from_vec_inf(Vector3::repeat(prior).as_view());
        graph.add_factor(fac![PriorResidual::new(se2_of(&init[0])), X(0), noise]);
    } else {
        let noise = GaussianNoise::<6>::from_vec_inf(Vector6::repeat(prior).as_view());
        graph.add_factor(fac![PriorResidual::new(se3_of(&init[0])), X(0), noise]);
    }
    for e in edges {
        let (sk, st) = (e.kappa.sqrt(), e.tau.sqrt());
        let er = e.rotation(d);
        match (model, d) {
            (Model::Chordal, 2) => {
                let res = Chordal2 {
                    r: [er[0], er[1], er[2], er[3]],
                    t: [e.t[0], e.t[1]],
                    sqrt_kappa: sk,
                    sqrt_tau: st,
                };
                graph.add_factor(fac![res, (X(e.i), X(e.j))]);
            }
            (Model::Chordal, _) => {
                let res = Chordal3 {
                    r: er,
                    t: e.t,
                    sqrt_kappa: sk,
                    sqrt_tau: st,
                };
                graph.add_factor(fac![res, (X(e.i), X(e.j))]);
            }
            (Model::Between, 2) => {
                let z = se2_of(&Pose { r: er, t: e.t });
                let inf = Vector3::new(2.0 * e.kappa, e.tau, e.tau);
                let noise = GaussianNoise::<3>::from_vec_inf(inf.as_view());
                graph.add_factor(fac![BetweenResidual::new(z), (X(e.i), X(e.j)), noise]);
            }
            (Model::Between, _) => {
                let z = se3_of(&Pose { r: er, t: e.t });
                let rk = 2.0 * e.kappa;
                let inf = Vector6::new(rk, rk, rk, e.tau, e.tau, e.tau);
                let noise = GaussianNoise::<6>::from_vec_inf(inf.as_view());
                graph.add_factor(fac![BetweenResidual::new(z), (X(e.i), X(e.j)), noise]);
            }
        }
    }
    (graph, values)
}

/// Rotations and translations (the layout of [`objective`]) of factrs values.
fn arrays_of(d: usize, n: usize, values: &Values) -> Result<(Vec<f64>, Vec<f64>), String> {
    let mut rot = vec![0.0; d * d * n];
    let mut t = vec![0.0; d * n];
    for k in 0..n {
        let key = X(k as u32);
        let (r, tr) = if d == 2 {
            let p: &SE2 = values.get(key).ok_or("missing SE2 value")?;
            let (s, c) = p.theta().sin_cos();
            ([c, s, -s, c, 0.0, 0.0, 0.0, 0.0, 0.0], [p.x(), p.y(), 0.0])
        } else {
            let p: &SE3 = values.get(key).ok_or("missing SE3 value")?;
            let q = p.rot();
            let xyz = p.xyz();
            (
                quaternion_to_rotation([q.x(), q.y(), q.z(), q.w()])
                    .ok_or("non-finite SE3 rotation")?,
                [xyz[0], xyz[1], xyz[2]],
            )
        };
        rot[k * d * d..(k + 1) * d * d].copy_from_slice(&r[..d * d]);
        t[k * d..(k + 1) * d].copy_from_slice(&tr[..d]);
    }
    Ok((rot, t))
}

/// The last values an LM run produced, and its iteration count (factrs drops the values when a
/// step fails to decrease the cost).
#[derive(Clone, Default)]
struct Last(Rc<RefCell<(usize, Option<Values>)>>);

impl OptObserver for Last {
    fn on_step(&self, values: &Values, idx: i64) {
        *self.0.borrow_mut() = (idx.max(0) as usize, Some(values.clone()));
    }
}

fn child_factrs(
    path: &Path,
    reps: usize,
    model: Model,
    max_iterations: usize,
) -> Result<Fields, String> {
    let loaded = read_graph(path, &ReadOptions::default()).map_err(|e| e.to_string())?;
    let g = loaded.graph();
    let (d, n, edges) = (g.d(), g.n(), g.edges());
    let from_vertices = (0..n).all(|k| g.initial_pose(k).is_some());
    let init: Vec<Pose> = if from_vertices {
        (0..n)
            .filter_map(|k| g.initial_pose(k))
            .map(|p| Pose::of(d, &p))
            .collect()
    } else {
        odometry_guess(d, n, edges)
    };
    let f_init = {
        let rot: Vec<f64> = init.iter().flat_map(|p| p.r[..d * d].to_vec()).collect();
        let t: Vec<f64> = init.iter().flat_map(|p| p.t[..d].to_vec()).collect();
        objective(d, edges, &rot, &t)
    };
    let mut times = vec![];
    let mut outcome = None;
    for _ in 0..reps {
        let (graph, values) = factrs_problem(d, edges, &init, model);
        let initial = values.clone();
        let mut params = LevenParams::default();
        params.base.max_iterations = max_iterations;
        let mut opt = LevenMarquardt::new(params, graph);
        let last = Last::default();
        opt.observers_mut().add(last.clone());
        let t0 = Instant::now();
        let result = opt.optimize(values);
        times.push(t0.elapsed().as_secs_f64());
        let (iters, seen) = last.0.borrow_mut().clone();
        let (status, values) = match result {
            Ok(v) => ("converged", v),
            Err(OptError::MaxIterations(v)) => ("max_iterations", v),
            Err(OptError::FailedToStep) => ("failed_step", seen.unwrap_or(initial)),
            Err(OptError::InvalidSystem) => ("invalid_system", seen.unwrap_or(initial)),
        };
        outcome = Some((status, iters, values));
        if times.iter().sum::<f64>() > FACTRS_REPEAT_LIMIT_S {
            break;
        }
    }
    let (status, iters, values) = outcome.ok_or("no repetitions")?;
    let (rot, t) = arrays_of(d, n, &values)?;
    Ok(vec![
        (
            "init",
            if from_vertices { "vertex" } else { "odometry" }.into(),
        ),
        ("f_init", format!("{f_init:e}")),
        ("lm", format!("{:e}", median(&times))),
        ("runs", times.len().to_string()),
        ("lm_iters", iters.to_string()),
        ("lm_status", status.into()),
        ("f_lm", format!("{:e}", objective(d, edges, &rot, &t))),
    ])
}

// ------------------------------------------------------------------------------------------------
// The parent: run the children, print the tables.

type Row = HashMap<String, String>;

fn run_child(kind: &str, target: &str, reps: usize, extra: &[String]) -> Result<Row, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let out = Command::new(exe)
        .args(["--child", kind, target, &reps.to_string()])
        .args(extra)
        .output()
        .map_err(|e| e.to_string())?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let row = parse_result(&stdout).ok_or_else(|| {
        let stderr = String::from_utf8_lossy(&out.stderr);
        let tail: String = stderr.lines().rev().take(3).collect::<Vec<_>>().join(" / ");
        format!("child {kind} exited with {} ({tail})", out.status)
    })?;
    match row.get("error") {
        Some(e) => Err(e.clone()),
        None => Ok(row),
    }
}

fn num(row: &Row, key: &str) -> f64 {
    row.get(key)
        .and_then(|s| s.parse::<f64>().ok())
        .unwrap_or(f64::NAN)
}

fn text<'a>(row: &'a Row, key: &str) -> &'a str {
    row.get(key).map_or("-", String::as_str)
}

/// Seconds, or "-" for NaN.
fn fs(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3}")
    } else {
        "-".into()
    }
}

fn ratio(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2}")
    } else {
        "-".into()
    }
}

fn mb(bytes: f64) -> f64 {
    bytes / 1e6
}

fn datasets_dir() -> PathBuf {
    std::env::var_os("SESYNC_DATASETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/datasets")
        })
}

struct DataRow {
    name: String,
    sesync: Result<Row, String>,
    factrs: Option<Result<Row, String>>,
    reference: Reference,
}

fn run_datasets(cfg: &Config) {
    let dir = datasets_dir();
    if !dir.is_dir() {
        println!(
            "\nData sets skipped: {} is not a directory (set SESYNC_DATASETS).",
            dir.display()
        );
        return;
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|x| x == "g2o"));
    let name_of = |p: &Path| {
        p.file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default()
    };
    files.retain(|p| cfg.filters.is_empty() || cfg.filters.iter().any(|f| name_of(p).contains(f)));
    files.sort_by_key(|p| std::fs::metadata(p).map_or(0, |m| m.len()));
    let refs = load_references(&dir);
    let dir = dir.canonicalize().unwrap_or(dir);
    println!("\nData sets: {} file(s) in {}", files.len(), dir.display());
    let mut rows = vec![];
    for path in &files {
        let name = name_of(path);
        let target = path.to_string_lossy().to_string();
        eprintln!("[bench] {name}: SE-Sync x{}", cfg.reps);
        let sesync = run_child("sesync", &target, cfg.reps, &[]);
        let factrs = cfg.factrs.then(|| {
            eprintln!("[bench] {name}: factrs LM x{}", cfg.reps);
            let kind = if cfg.between {
                "factrs-between"
            } else {
                "factrs"
            };
            run_child(kind, &target, cfg.reps, &[cfg.lm_iters.to_string()])
        });
        let reference = refs.get(&name).cloned().unwrap_or_default();
        rows.push(DataRow {
            name,
            sesync,
            factrs,
            reference,
        });
    }
    print_tables(&rows, cfg);
}

fn print_tables(rows: &[DataRow], cfg: &Config) {
    let w = rows.iter().map(|r| r.name.len()).max().unwrap_or(4).max(4);
    println!("\n## SE-Sync: size, time per phase (s), work, result");
    println!(
        "{:<w$} {:>6} {:>6} | {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>7} | {:>5} {:>6} | {:>10} {:>15} {:>4} {:>8}",
        "file", "poses", "edges", "read", "plan", "init", "opt", "verify", "round", "total",
        "iters", "HVPs", "ws bytes", "cost", "cert", "rel gap"
    );
    for r in rows {
        match &r.sesync {
            Ok(s) => println!(
                "{:<w$} {:>6} {:>6} | {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>7} | {:>5} {:>6} | {:>10} {:>15.8e} {:>4} {:>8.1e}",
                r.name,
                text(s, "poses"),
                text(s, "edges"),
                fs(num(s, "read")),
                fs(num(s, "plan")),
                fs(num(s, "init")),
                fs(num(s, "opt")),
                fs(num(s, "verify")),
                fs(num(s, "round")),
                fs(num(s, "total")),
                text(s, "iters"),
                text(s, "hvps"),
                text(s, "ws"),
                num(s, "cost"),
                if text(s, "certified") == "true" { "yes" } else { "NO" },
                num(s, "relgap"),
            ),
            Err(e) => println!("{:<w$} SE-Sync failed: {e}", r.name),
        }
    }

    println!("\n## SE-Sync against the reference (README): time excludes reading; memory in MB");
    println!(
        "{:<w$} {:>7} {:>7} {:>6} {:>6} | {:>7} {:>7} {:>7} {:>7} {:>7} | {:<7}",
        "file",
        "ours s",
        "ref s",
        "ratio",
        "slow",
        "ws MB",
        "RSS MB",
        "ref MB",
        "RSS/ref",
        "ws/ref",
        "status"
    );
    let mut midpoint = false;
    for r in rows {
        let Ok(s) = &r.sesync else { continue };
        let ours = num(s, "total") - num(s, "read");
        let rf = &r.reference;
        let ref_t = rf.time_s.unwrap_or(f64::NAN);
        midpoint |= rf.time_is_midpoint;
        let ref_mb = rf.rss_mb.unwrap_or(f64::NAN);
        let phases = ["read", "plan", "init", "opt", "verify", "round"];
        let slowest = phases
            .iter()
            .copied()
            .max_by(|a, b| num(s, a).total_cmp(&num(s, b)))
            .unwrap_or("-");
        println!(
            "{:<w$} {:>7} {:>6}{} {:>6} {:>6} | {:>7.2} {:>7.1} {:>7} {:>7} {:>7} | {:<7}",
            r.name,
            fs(ours),
            fs(ref_t),
            if rf.time_is_midpoint { "*" } else { " " },
            ratio(ours / ref_t),
            slowest,
            mb(num(s, "ws")),
            mb(num(s, "rss")),
            rf.rss_mb.map_or("-".into(), |x| format!("{x:.0}")),
            ratio(mb(num(s, "rss")) / ref_mb),
            ratio(mb(num(s, "ws")) / ref_mb),
            text(s, "status"),
        );
    }
    if midpoint {
        println!("(* the reference time is a range in the README; its midpoint is used)");
    }
    println!("ratio = ours / reference (below 1: faster); slow = our slowest phase");

    if rows.iter().all(|r| r.factrs.is_none()) {
        return;
    }
    let model = if cfg.between {
        "factrs BetweenResidual, information diag(2 kappa, tau): Problem 1 to second order"
    } else {
        "chordal residual: LM minimizes Problem 1 itself"
    };
    println!(
        "\n## factrs LM (one thread, LevenParams default but at most {} iterations, {model}) from the file's initial \
         guess, against SE-Sync; F = Problem 1",
        cfg.lm_iters
    );
    println!(
        "{:<w$} {:<8} {:>8} {:>8} {:>5} {:<14} {:>7} | {:>15} {:>15} {:>15} {:>9} {:>5}",
        "file",
        "init",
        "LM s",
        "SE-Sync s",
        "iters",
        "LM status",
        "MB",
        "F(init)",
        "F(LM)",
        "F*",
        "F(LM)/F*-1",
        "local"
    );
    for r in rows {
        let Some(f) = &r.factrs else { continue };
        let f = match f {
            Ok(f) => f,
            Err(e) => {
                println!("{:<w$} factrs failed: {e}", r.name);
                continue;
            }
        };
        let ours = r
            .sesync
            .as_ref()
            .map_or(f64::NAN, |s| num(s, "total") - num(s, "read"));
        let f_lm = num(f, "f_lm");
        let f_star = r.reference.f_star.unwrap_or(f64::NAN);
        let excess = f_lm / f_star - 1.0;
        // Above F* by more than the certified gap allows (1e-6 relative plus slack): a local
        // minimum or an unfinished run.
        let local = if !excess.is_finite() {
            "-"
        } else if excess <= 1e-4 {
            "no"
        } else if text(f, "lm_status") == "max_iterations" {
            "unfin"
        } else {
            "YES"
        };
        println!(
            "{:<w$} {:<8} {:>8} {:>9} {:>5} {:<14} {:>7.1} | {:>15.8e} {:>15.8e} {:>15.8e} {:>9.1e} {:>5}",
            r.name,
            text(f, "init"),
            fs(num(f, "lm")),
            fs(ours),
            text(f, "lm_iters"),
            text(f, "lm_status"),
            mb(num(f, "rss")),
            num(f, "f_init"),
            f_lm,
            f_star,
            excess,
            local,
        );
    }
    println!(
        "init: vertex = the file's VERTEX lines, odometry = measurements composed along a \
         spanning tree (no VERTEX lines); SE-Sync s excludes reading; local = F(LM) above F* \
         by more than 1e-4 relative after LM stopped on its own (unfin: at its iteration limit); MB = factrs child's peak RSS"
    );
}

fn run_growth(cfg: &Config) {
    println!(
        "\n## Growth: cube graphs (sesync_std::gen::cube, d = 3, p_lc = 0.1, seed 0); time = \
         plan + solve"
    );
    println!(
        "{:>5} {:>6} {:>6} {:>8} {:>11} {:>7} {:>5} {:>6} {:>5}  status",
        "side", "poses", "edges", "time s", "ws bytes", "RSS MB", "iters", "HVPs", "cert"
    );
    let mut time_pts = vec![];
    let mut byte_pts = vec![];
    for &side in &cfg.sides {
        eprintln!("[bench] cube side {side}: SE-Sync x{}", cfg.reps);
        match run_child("cube", &side.to_string(), cfg.reps, &[]) {
            Ok(s) => {
                let n = num(&s, "poses");
                let certified = text(&s, "certified") == "true";
                time_pts.push((n, num(&s, "total"), certified));
                byte_pts.push((n, num(&s, "ws"), certified));
                println!(
                    "{:>5} {:>6} {:>6} {:>8} {:>11} {:>7.1} {:>5} {:>6} {:>5}  {}",
                    side,
                    text(&s, "poses"),
                    text(&s, "edges"),
                    fs(num(&s, "total")),
                    text(&s, "ws"),
                    mb(num(&s, "rss")),
                    text(&s, "iters"),
                    text(&s, "hvps"),
                    if certified { "yes" } else { "NO" },
                    text(&s, "status"),
                );
            }
            Err(e) => println!("{side:>5} failed: {e}"),
        }
    }
    let fit = |pts: &[(f64, f64, bool)], only_certified: bool| {
        let xy: Vec<(f64, f64)> = pts
            .iter()
            .filter(|p| p.2 || !only_certified)
            .map(|p| (p.0, p.1))
            .collect();
        (loglog_slope(&xy), xy.len())
    };
    let ((te, tn), (be, _)) = (fit(&time_pts, false), fit(&byte_pts, false));
    println!(
        "fitted exponents (least squares on log-log, {tn} sizes): time ~ n^{te:.2}, \
         workspace bytes ~ n^{be:.2}"
    );
    if time_pts.iter().any(|p| !p.2) {
        let ((te, tn), (be, _)) = (fit(&time_pts, true), fit(&byte_pts, true));
        println!(
            "  over the {tn} certified sizes only: time ~ n^{te:.2}, workspace bytes ~ n^{be:.2}"
        );
    }
}
