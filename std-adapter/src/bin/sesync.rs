//! The `sesync` command-line tool. One subcommand per variant of [`Command`], so `solve`, `gen`
//! and others slot in beside `info`. Failures print one `FILE:LINE: problem` line on stderr and exit
//! with status 2; a panic on any input is a bug.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use sesync_core::graph::connected_components;
use sesync_std::{read_graph, ReadOptions};

/// Exit status for bad input or a failed operation (clap also uses 2 for usage errors).
const EXIT_FAILURE: u8 = 2;

/// Certifiably correct pose-graph optimization (SE-Sync).
#[derive(Parser, Debug)]
#[command(name = "sesync", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
enum Command {
    /// Summarise a g2o pose graph: dimension, sizes, components, weight ranges.
    Info(InfoArgs),
    /// Solve a pose graph with SE-Sync and report the certificate.
    Solve(SolveArgs),
    /// Generate a synthetic graph.
    #[command(subcommand)]
    Gen(GenCommand),
}

/// Options of `sesync solve`.
#[derive(Args, Debug)]
struct SolveArgs {
    /// The g2o file.
    file: PathBuf,
    /// Write the estimate (VERTEX lines with the original ids) to this g2o file.
    #[arg(short = 'o', long = "output")]
    output: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Skip lines with unknown tags instead of failing.
    #[arg(long)]
    skip_unknown: bool,
    /// First staircase rank.
    #[arg(long, default_value_t = 5)]
    r0: usize,
    /// Largest staircase rank.
    #[arg(long, default_value_t = 10)]
    r_max: usize,
    /// Certification threshold eta on lambda_min(S).
    #[arg(long, default_value_t = 1e-3)]
    eta: f64,
    /// Relative gap within which the estimate is called globally optimal.
    #[arg(long, default_value_t = 1e-6)]
    gap_tol: f64,
    /// Start from a random point with this seed instead of the chordal initialization.
    #[arg(long)]
    random_init: Option<u64>,
    /// Trust-region iteration budget (hard limit).
    #[arg(long)]
    max_iterations: Option<u64>,
    /// Hessian-vector product budget (hard limit).
    #[arg(long)]
    max_hvps: Option<u64>,
    /// LOBPCG block size for the saddle-escape eigen-solver (1 to 5).
    #[arg(long, default_value_t = 1)]
    eig_block: usize,
}

/// `sesync gen` generators.
#[derive(Subcommand, Debug)]
enum GenCommand {
    /// The cube of Section 6.1 (3D: side^3 poses; --2d: a side x side grid).
    Cube(CubeArgs),
}

/// Options of `sesync gen cube`.
#[derive(Args, Debug)]
struct CubeArgs {
    /// Poses per side.
    #[arg(long, default_value_t = 10)]
    side: usize,
    /// Loop-closure probability between lattice neighbours.
    #[arg(long, default_value_t = 0.1)]
    p_lc: f64,
    /// Rotational concentration kappa.
    #[arg(long, default_value_t = 16.67)]
    kappa: f64,
    /// Translational precision tau.
    #[arg(long, default_value_t = 75.0)]
    tau: f64,
    /// Seed (output is deterministic for a seed).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// A 2D grid instead of the 3D cube.
    #[arg(long = "2d")]
    two_d: bool,
    /// Write here instead of standard output.
    #[arg(short = 'o', long = "output")]
    output: Option<PathBuf>,
}

/// Options of `sesync info`.
#[derive(Args, Debug)]
struct InfoArgs {
    /// The g2o file.
    file: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Skip lines with unknown tags (e.g. FIX, landmarks) instead of failing.
    #[arg(long)]
    skip_unknown: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Info(args) => info(args),
        Command::Solve(args) => solve(args),
        Command::Gen(GenCommand::Cube(args)) => gen_cube(args),
    };
    match result {
        Ok(text) => {
            let mut out = std::io::stdout().lock();
            // A closed stdout (e.g. `| head`) is not worth a panic or a message.
            if out
                .write_all(text.as_bytes())
                .and_then(|_| out.flush())
                .is_err()
            {
                return ExitCode::from(EXIT_FAILURE);
            }
            ExitCode::SUCCESS
        }
        Err(message) => {
            let _ = writeln!(std::io::stderr(), "{message}");
            ExitCode::from(EXIT_FAILURE)
        }
    }
}

/// `sesync info`: the report as text (or JSON), or the one-line error.
fn info(args: &InfoArgs) -> Result<String, String> {
    let opts = ReadOptions {
        skip_unknown: args.skip_unknown,
    };
    let loaded = read_graph(&args.file, &opts).map_err(|e| e.to_string())?;
    let g = loaded.graph();
    let mut parent = vec![0u32; g.n()];
    let mut label = vec![0u32; g.n()];
    let components = connected_components(&g, &mut parent, &mut label)
        .map_err(|e| format!("{}: {e}", args.file.display()))?;
    let ((kappa_min, kappa_max), (tau_min, tau_max)) = g.weight_ranges();
    let s = loaded.summary();
    if args.json {
        let v = serde_json::json!({
            "file": args.file.display().to_string(),
            "d": g.d(),
            "poses": g.n(),
            "edges": g.m(),
            "components": components,
            "kappa_min": kappa_min,
            "kappa_max": kappa_max,
            "tau_min": tau_min,
            "tau_max": tau_max,
            "skipped": s.skipped,
            "blank_lines": s.blank,
            "comment_lines": s.comments,
            "vertex_lines": s.vertices,
            "lines": s.lines,
            "initial_guess": loaded.has_initial_guess(),
        });
        Ok(format!("{v}\n"))
    } else {
        Ok(format!(
            "file: {}\n\
             dimension: {}\n\
             poses: {}\n\
             edges: {}\n\
             connected components: {}\n\
             kappa: {} .. {}\n\
             tau: {} .. {}\n\
             initial guess: {}\n\
             lines: {} ({} vertex, {} blank, {} comment, {} skipped unknown)\n",
            args.file.display(),
            g.d(),
            g.n(),
            g.m(),
            components,
            kappa_min,
            kappa_max,
            tau_min,
            tau_max,
            if loaded.has_initial_guess() {
                "yes"
            } else {
                "no"
            },
            s.lines,
            s.vertices,
            s.blank,
            s.comments,
            s.skipped,
        ))
    }
}

/// `sesync solve`: solve, optionally write the estimate, report as text or JSON.
fn solve(args: &SolveArgs) -> Result<String, String> {
    let t0 = std::time::Instant::now();
    let ropts = ReadOptions {
        skip_unknown: args.skip_unknown,
    };
    let loaded = read_graph(&args.file, &ropts).map_err(|e| e.to_string())?;
    let g = loaded.graph();
    let read_s = t0.elapsed().as_secs_f64();
    let mut opts = sesync_core::solver::Options {
        r0: args.r0,
        r_max: args.r_max,
        eta: args.eta,
        gap_tol: args.gap_tol,
        eig_block_size: args.eig_block,
        ..Default::default()
    };
    if let Some(seed) = args.random_init {
        opts.init = sesync_core::solver::Initialization::Random(seed);
    }
    if let Some(k) = args.max_iterations {
        opts.limits.rtr_iterations = k;
    }
    if let Some(k) = args.max_hvps {
        opts.limits.hvps = k;
    }
    let name = args.file.display();
    let sol = sesync_std::solve::solve_graph(&g, &opts)
        .map_err(|e| format!("{name}: {}", sesync_std::solve::describe_solve_error(&e)))?;
    if let Some(out) = &args.output {
        sesync_std::write_g2o(out, &g, Some(&sol.poses), false)
            .map_err(|e| format!("{}: {e}", out.display()))?;
    }
    let json = sesync_std::solve::report_json(&g, &sol, read_s);
    if args.json {
        return Ok(format!("{json}\n"));
    }
    let r = &sol.report;
    Ok(format!(
        "{name}: d={} poses={} edges={} components={}\n\
         status:        {}\n\
         certified:     {} (sdp_certified: {})\n\
         cost:          {:.10}\n\
         sdp value:     {:.10}\n\
         lower bound:   {:.10}\n\
         suboptimality: {:.3e} (relative), proven lambda_min(S) >= -{:.3e} (rounding floor {:.1e})\n\
         rank:          {} (solution rank {})\n\
         work:          {} levels, {} RTR iterations, {} HVPs, {} eigen-solver iterations\n\
         workspace:     {} bytes (plan), {} bytes used\n\
         time:          {:.3} s\n",
        g.d(),
        g.n(),
        g.m(),
        sol.plan.components,
        sesync_std::solve::status_name(r.status),
        r.certified,
        r.sdp_certified,
        r.cost,
        r.sdp_value,
        r.lower_bound,
        r.relative_gap,
        r.proven_eta,
        r.rounding_floor,
        r.rank,
        r.solution_rank,
        r.counters.staircase_levels,
        r.counters.rtr_iterations,
        r.counters.hvps,
        r.counters.eig_iterations,
        sol.plan.bytes(),
        sol.high_water.bytes(),
        json["time_s"].as_f64().unwrap_or(0.0),
    ))
}

/// `sesync gen cube`: write a cube (or 2D grid) as g2o.
fn gen_cube(args: &CubeArgs) -> Result<String, String> {
    let d = if args.two_d { 2 } else { 3 };
    if args.side < 2 {
        return Err("gen cube: --side must be at least 2".into());
    }
    // Written as positive ranges so that NaN fails them too.
    let valid = (0.0..=1.0).contains(&args.p_lc)
        && args.kappa.is_finite()
        && args.kappa > 0.0
        && args.tau.is_finite()
        && args.tau > 0.0;
    if !valid {
        return Err("gen cube: need 0 <= p_lc <= 1, kappa > 0, tau > 0".into());
    }
    let mut params = sesync_std::gen::CubeParams::new(d, args.side, args.seed);
    params.p_lc = args.p_lc;
    params.kappa = args.kappa;
    params.tau = args.tau;
    let mut buf = Vec::new();
    sesync_std::gen::write_cube_g2o(&params, &mut buf).map_err(|e| format!("gen cube: {e}"))?;
    match &args.output {
        Some(path) => {
            std::fs::write(path, &buf).map_err(|e| format!("{}: {e}", path.display()))?;
            Ok(String::new())
        }
        None => String::from_utf8(buf).map_err(|e| format!("gen cube: {e}")),
    }
}
