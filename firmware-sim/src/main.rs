//! `firmware-sim`: the host program that plays a flight or compute firmware linking `sesync-core`.
//!
//! - `firmware-sim [run] [--budget FILE] [--json]`: every graph of a budget file on the simulated
//!   target (one fixed arena, fixed graph buffers, a painted fixed-size stack, the graph streamed
//!   through the core's `embedded_io` reader, hard work limits, a counting allocator proving the core
//!   never allocates), with a report per graph. Without `--budget`, the bundled fixtures with their
//!   budgets (`fixtures/budget.toml`, embedded at build time).
//! - `firmware-sim plan --poses N --edges M --d D [--arena BYTES]` or `plan --file F.g2o`: the
//!   bytes a firmware must reserve, and the largest graph that fits an arena.
//! - `firmware-sim gen-fixtures [--out DIR]`: regenerate the fixture graphs.
//!
//! Exit status: 0 all checks passed; 1 a check failed (a graph that must certify did not, a counter
//! exceeded its budget, a golden differs, the core allocated, a graph does not fit...); 2 the run
//! could not be set up (bad arguments, unreadable or invalid budget file, missing graph file).

mod alloc_count;
mod budget;
mod capacity;
mod firmware;
mod fixtures;
mod image;
mod report;
mod source;
mod stack;

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use sesync_core::solver::Preconditioner;

#[global_allocator]
static ALLOC: alloc_count::CountingAlloc = alloc_count::CountingAlloc;

/// The bundled fixtures' budget file, embedded so the default run works from any directory.
const EMBEDDED_BUDGET: &str = include_str!("../../fixtures/budget.toml");

const EXIT_CHECK_FAILED: u8 = 1;
const EXIT_SETUP: u8 = 2;

/// Plays a firmware that links sesync-core: fixed arena, fixed stack, hard budgets, memory report.
#[derive(Parser, Debug)]
#[command(
    name = "firmware-sim",
    version,
    about,
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run every graph of a budget file on the simulated target (the default).
    Run(RunArgs),
    /// Capacity planning: bytes to reserve for a graph size, and the largest graph that fits.
    Plan(PlanArgs),
    /// Regenerate the fixture graphs with the cube generator.
    GenFixtures(GenArgs),
    /// The lines the Cortex-M7 image must print for its embedded graphs (solved here on the host),
    /// and the arena it must reserve.
    Image,
}

#[derive(Args, Debug, Clone, Default)]
struct RunArgs {
    /// Budget file (TOML). Default: the bundled fixtures' budget (fixtures/budget.toml, embedded).
    #[arg(long)]
    budget: Option<PathBuf>,
    /// Directory that `dataset:` paths resolve against (default: $SESYNC_DATASETS, else
    /// `<repo>/../shared/datasets`).
    #[arg(long)]
    datasets: Option<PathBuf>,
    /// Only the graphs with these names (repeatable).
    #[arg(long)]
    only: Vec<String>,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    json: bool,
    /// Re-record the goldens (cost and status of every solved graph) into the budget file given
    /// with --budget, keeping everything else; the golden checks of this run are then ignored.
    #[arg(long, requires = "budget")]
    write_goldens: bool,
}

#[derive(Args, Debug)]
struct PlanArgs {
    /// Poses of the graph to plan for (synthetic lattice shape).
    #[arg(long, conflicts_with = "file")]
    poses: Option<usize>,
    /// Edges (default: poses x edges-per-pose).
    #[arg(long, conflicts_with = "file")]
    edges: Option<usize>,
    /// Dimension, 2 or 3.
    #[arg(long, conflicts_with = "file")]
    d: Option<usize>,
    /// Edges per pose for the largest-graph search (default: edges/poses when both are given,
    /// else 1.1 in 2D and 1.2 in 3D, the cube generator's expectation at p_lc = 0.1).
    #[arg(long)]
    edges_per_pose: Option<f64>,
    /// Plan exactly for this g2o file instead.
    #[arg(long)]
    file: Option<PathBuf>,
    /// An arena size in bytes: does the graph fit, and what is the largest graph that does?
    #[arg(long)]
    arena: Option<usize>,
    /// Plan for the firmware defaults (sesync_core::solver::Options::firmware: r0 = r_max = d,
    /// Jacobi preconditioner) instead of the host defaults.
    #[arg(long)]
    firmware: bool,
    /// First staircase rank (default: d, the smallest; raised to d when below it).
    #[arg(long)]
    r0: Option<usize>,
    /// Largest staircase rank (default: 10 on the host, d with --firmware).
    #[arg(long)]
    r_max: Option<usize>,
    /// Preconditioner: cholesky, jacobi or identity (default: cholesky on the host, jacobi with
    /// --firmware).
    #[arg(long, value_parser = parse_preconditioner)]
    preconditioner: Option<Preconditioner>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

fn parse_preconditioner(s: &str) -> Result<Preconditioner, String> {
    match s {
        "cholesky" => Ok(Preconditioner::RegularizedCholesky),
        "jacobi" => Ok(Preconditioner::Jacobi),
        "identity" => Ok(Preconditioner::Identity),
        _ => Err(format!("{s}: expected cholesky, jacobi or identity")),
    }
}

impl PlanArgs {
    fn choice(&self) -> capacity::Choice {
        capacity::Choice {
            firmware: self.firmware,
            r0: self.r0,
            r_max: self.r_max,
            preconditioner: self.preconditioner,
        }
    }
}

#[derive(Args, Debug)]
struct GenArgs {
    /// Output directory.
    #[arg(long, default_value = "fixtures")]
    out: PathBuf,
}

/// A failure to set up: message and exit status 2.
struct Setup(String);

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => run(&cli.run),
        Some(Command::Run(a)) => run(&a),
        Some(Command::Plan(a)) => plan(&a),
        Some(Command::GenFixtures(a)) => gen_fixtures(&a),
        Some(Command::Image) => image::expected()
            .map(|(lines, needs)| {
                let note = format!(
                    "# arena_words={} max_n={} max_m={}\n",
                    needs.arena_words, needs.max_n, needs.max_m
                );
                (lines + &note, 0)
            })
            .map_err(Setup),
    };
    match result {
        Ok((text, code)) => {
            let mut out = std::io::stdout().lock();
            if out
                .write_all(text.as_bytes())
                .and_then(|_| out.flush())
                .is_err()
            {
                return ExitCode::from(EXIT_SETUP);
            }
            ExitCode::from(code)
        }
        Err(Setup(message)) => {
            let _ = writeln!(std::io::stderr(), "firmware-sim: {message}");
            ExitCode::from(EXIT_SETUP)
        }
    }
}

fn run(args: &RunArgs) -> Result<(String, u8), Setup> {
    let t0 = Instant::now();
    // The zero-allocation proof is void unless the counting allocator really sees allocations.
    let (_, probe) = alloc_count::count(|| std::hint::black_box(Vec::<u8>::with_capacity(16)));
    if probe.allocs == 0 {
        return Err(Setup(
            "the counting allocator saw no allocation in its self-test: cannot prove that the \
             core does not allocate"
                .into(),
        ));
    }
    let datasets = args
        .datasets
        .clone()
        .unwrap_or_else(budget::default_datasets_dir);
    let (source, specs) = match &args.budget {
        Some(path) => (
            path.display().to_string(),
            budget::load(path, &datasets).map_err(|e| Setup(e.to_string()))?,
        ),
        None => {
            let base = budget::repo_root().join("fixtures");
            let source = format!("{} (embedded)", base.join("budget.toml").display());
            let specs = budget::parse(EMBEDDED_BUDGET, &source, &base, &datasets)
                .map_err(|e| Setup(e.to_string()))?;
            (source, specs)
        }
    };
    let specs: Vec<_> = if args.only.is_empty() {
        specs
    } else {
        for name in &args.only {
            if !specs.iter().any(|s| &s.name == name) {
                return Err(Setup(format!("--only {name}: no such graph in {source}")));
            }
        }
        specs
            .into_iter()
            .filter(|s| args.only.contains(&s.name))
            .collect()
    };
    // The flash images: every graph file, read before anything runs (a missing one is a setup error).
    let mut flash = Vec::with_capacity(specs.len());
    for s in &specs {
        let bytes = std::fs::read(&s.path).map_err(|e| {
            let hint = if s.file.starts_with("dataset:") {
                format!(
                    " (datasets directory {}; set SESYNC_DATASETS or --datasets)",
                    datasets.display()
                )
            } else {
                String::new()
            };
            Setup(format!(
                "graph `{}`: cannot read {}: {e}{hint}",
                s.name,
                s.path.display()
            ))
        })?;
        flash.push(bytes);
    }
    let mut results = Vec::with_capacity(specs.len());
    for (s, bytes) in specs.iter().zip(&flash) {
        let r = firmware::run(&s.budget, bytes);
        results.push(report::build(s, r));
    }
    let total = t0.elapsed().as_secs_f64();
    let mut pass = results.iter().all(|g| g.pass);
    if args.write_goldens {
        pass = write_goldens(args, &specs, &results)?;
    }
    let text = if args.json {
        let v = report::json(&source, &results, total);
        format!(
            "{}\n",
            serde_json::to_string_pretty(&v).map_err(|e| Setup(e.to_string()))?
        )
    } else {
        report::text(&source, &results, total)
    };
    Ok((text, if pass { 0 } else { EXIT_CHECK_FAILED }))
}

/// Write the goldens of the solved graphs into the budget file; whether every other check passed.
fn write_goldens(
    args: &RunArgs,
    specs: &[budget::GraphSpec],
    results: &[report::GraphResult],
) -> Result<bool, Setup> {
    let path = args
        .budget
        .as_ref()
        .ok_or_else(|| Setup("--write-goldens needs --budget FILE".into()))?;
    let text = std::fs::read_to_string(path)
        .map_err(|e| Setup(format!("{}: cannot read: {e}", path.display())))?;
    let goldens: Vec<(usize, f64, &str)> = specs
        .iter()
        .zip(results)
        .filter_map(|(s, g)| g.result.as_ref().map(|r| (s.index, r.cost, r.status)))
        .collect();
    let new = budget::rewrite_goldens(&text, &goldens);
    std::fs::write(path, new)
        .map_err(|e| Setup(format!("{}: cannot write: {e}", path.display())))?;
    let _ = writeln!(
        std::io::stderr(),
        "firmware-sim: goldens of {} graph(s) written to {}",
        goldens.len(),
        path.display()
    );
    Ok(results.iter().all(|g| {
        g.checks
            .iter()
            .all(|c| c.ok || !c.fatal || c.name.starts_with("golden_"))
    }))
}

fn bytes_h(b: usize) -> String {
    format!("{b} bytes ({:.2} MiB)", b as f64 / (1 << 20) as f64)
}

fn estimate_text(e: &capacity::Estimate, exact: bool) -> String {
    let mut s = String::new();
    let kind = if exact {
        "exact for this graph"
    } else {
        "estimate"
    };
    s += &format!(
        "d = {}, poses = {}, edges = {}, components = {}, r0 = {}, r_max = {}, {} ({kind})\n",
        e.d, e.poses, e.edges, e.components, e.r0, e.r_max, e.preconditioner
    );
    s += &format!(
        "  arena (workspace)   {}\n      solve: {} f64 + {} indices; planning scratch: {} f64 + {} indices (same arena, before the solve)\n",
        bytes_h(e.arena_bytes),
        e.solve_f64s,
        e.solve_indices,
        e.scratch_f64s,
        e.scratch_indices
    );
    s += &format!(
        "  edge storage        {}\n  vertex storage      {} (ids + reader's id table)\n  edge scratch        {}\n  pose output         {}\n  line buffer         {}\n",
        bytes_h(e.edge_storage_bytes),
        bytes_h(e.vertex_storage_bytes),
        bytes_h(e.edge_scratch_bytes),
        bytes_h(e.pose_output_bytes),
        bytes_h(e.line_bytes)
    );
    s += &format!("  total static RAM    {}\n", bytes_h(e.total_bytes));
    s += &format!(
        "  by phase (arena, largest component, staircase up to r_max; peak: {}):\n",
        e.peak_phase
    );
    for (name, bytes) in &e.phases {
        let mark = if *name == e.peak_phase {
            "  <- peak"
        } else {
            ""
        };
        s += &format!("      {name:<10} {bytes:>12}{mark}\n");
    }
    s += "  arena by top rank of the staircase:";
    for (r, bytes) in &e.arena_by_rank {
        s += &format!(" r{r} {bytes}");
    }
    s += "\n";
    s
}

const SYNTHETIC_NOTE: &str = "Capacity plan (estimate): a synthetic graph shaped like the cube \
    generator's (odometry along a lattice path plus loop closures between lattice neighbours). \
    Fill-in depends on the graph's structure: graphs of other shapes may need more or less; plan \
    with --file for an exact figure.\n";

fn plan(a: &PlanArgs) -> Result<(String, u8), Setup> {
    let mut out = String::new();
    let mut json = serde_json::Map::new();
    let (estimate, d, ratio) = if let Some(path) = &a.file {
        let loaded = sesync_std::read_graph(path, &sesync_std::ReadOptions::default())
            .map_err(|e| Setup(e.to_string()))?;
        let g = loaded.graph();
        let e = capacity::estimate(&g, &a.choice()).map_err(Setup)?;
        out += &format!("Capacity plan for {}\n", path.display());
        out += &estimate_text(&e, true);
        let ratio = a
            .edges_per_pose
            .unwrap_or(g.m() as f64 / g.n().max(1) as f64);
        (Some(e), g.d(), ratio)
    } else {
        let d =
            a.d.ok_or_else(|| Setup("plan needs --d (2 or 3) or --file".into()))?;
        if d != 2 && d != 3 {
            return Err(Setup(format!("--d must be 2 or 3, not {d}")));
        }
        let ratio = match (a.edges_per_pose, a.poses, a.edges) {
            (Some(r), _, _) => r,
            (None, Some(n), Some(m)) if n > 0 => m as f64 / n as f64,
            _ => capacity::default_ratio(d),
        };
        if !(ratio >= 1.0 && ratio.is_finite()) {
            return Err(Setup(format!(
                "edges per pose must be at least 1 (a connected chain), got {ratio}"
            )));
        }
        let e = match a.poses {
            Some(n) => {
                let m = a.edges.unwrap_or_else(|| capacity::edges_for(n, ratio));
                let e = capacity::estimate_synthetic(d, n, m, &a.choice()).map_err(Setup)?;
                out += SYNTHETIC_NOTE;
                if e.edges < m {
                    out += &format!(
                        "note: the lattice has room for only {} edges; planned with those\n",
                        e.edges
                    );
                }
                out += &estimate_text(&e, false);
                Some(e)
            }
            None if a.arena.is_some() => {
                out += SYNTHETIC_NOTE;
                None
            }
            None => return Err(Setup("plan needs --poses N (with --d) or --file".into())),
        };
        (e, d, ratio)
    };
    if let Some(e) = &estimate {
        json.insert(
            "estimate".into(),
            serde_json::to_value(e).unwrap_or_default(),
        );
        json.insert("exact".into(), serde_json::Value::Bool(a.file.is_some()));
    }
    if let Some(arena) = a.arena {
        if let Some(e) = &estimate {
            let fits = e.arena_bytes <= arena;
            out += &format!(
                "  --arena {arena}: {}\n",
                if fits {
                    format!("fits ({} bytes spare)", arena - e.arena_bytes)
                } else {
                    format!("does not fit (short by {} bytes)", e.arena_bytes - arena)
                }
            );
            json.insert("fits".into(), serde_json::Value::Bool(fits));
            // The staircase climbs only as high as the arena holds: which top rank fits.
            let top = e
                .arena_by_rank
                .iter()
                .rev()
                .find(|(_, b)| *b <= arena)
                .map(|(r, _)| *r);
            out += &match top {
                Some(r) => format!(
                    "  --arena {arena}: the staircase can climb to rank {r} (r_max that fits)\n"
                ),
                None => format!("  --arena {arena}: not even rank {} fits\n", e.r0),
            };
            json.insert(
                "fits_r_max".into(),
                top.map_or(serde_json::Value::Null, |r| r.into()),
            );
        }
        let best = capacity::largest_fitting(d, ratio, arena, &a.choice()).map_err(Setup)?;
        match &best {
            Some(b) => {
                out += &format!(
                    "Largest graph that fits an arena of {arena} bytes (estimate; {d}D lattice shape, \
                     {ratio:.3} edges per pose, searched up to {} poses):\n  {} poses, {} edges: \
                     arena {} bytes, total static RAM {} bytes\n",
                    capacity::MAX_SEARCH_POSES,
                    b.poses,
                    b.edges,
                    b.arena_bytes,
                    b.total_bytes
                );
            }
            None => {
                out += &format!("Not even a 2-pose graph fits an arena of {arena} bytes.\n");
            }
        }
        json.insert("arena".into(), arena.into());
        json.insert("edges_per_pose".into(), ratio.into());
        json.insert(
            "largest_fitting".into(),
            best.map(|b| serde_json::to_value(b).unwrap_or_default())
                .unwrap_or_default(),
        );
    }
    out += "The stack is not part of the plan: `firmware-sim run` measures it (painted stack).\n";
    if a.json {
        json.insert(
            "note".into(),
            "synthetic graphs are estimates: fill-in depends on the graph's structure".into(),
        );
        let text = serde_json::to_string_pretty(&serde_json::Value::Object(json))
            .map_err(|e| Setup(e.to_string()))?;
        return Ok((format!("{text}\n"), 0));
    }
    Ok((out, 0))
}

fn gen_fixtures(a: &GenArgs) -> Result<(String, u8), Setup> {
    let written = fixtures::write_all(Path::new(&a.out)).map_err(Setup)?;
    let mut s = String::new();
    for (name, len) in written {
        s += &format!("{}/{name}.g2o  {len} bytes\n", a.out.display());
    }
    Ok((s, 0))
}
