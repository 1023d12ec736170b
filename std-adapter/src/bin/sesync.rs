//! The `sesync` command-line tool. One subcommand per variant of [`Command`], so `solve`, `gen`
//! and others slot in beside `info`. Failures print one `FILE:LINE: problem` line on stderr and exit
//! with status 2; a panic on any input is a bug.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use sesync_core::graph::connected_components;
use sesync_core::solver::{Options, Preconditioner};
use sesync_core::trust_region::SolveEvent;
use sesync_std::plot::{Plane, PlotInput};
use sesync_std::progress::{Mode, Progress, ProgressEvent};
use sesync_std::solve::{describe_solve_error, report_json, solve_graph_observed, HostSolution};
use sesync_std::{read_graph, LoadedGraph, ReadOptions};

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
    /// Solve, then write the data matrices and the certificate as Matrix Market files.
    Export(ExportArgs),
    /// Generate a synthetic graph.
    #[command(subcommand)]
    Gen(GenCommand),
}

fn parse_preconditioner(s: &str) -> Result<Preconditioner, String> {
    match s {
        "cholesky" => Ok(Preconditioner::RegularizedCholesky),
        "jacobi" => Ok(Preconditioner::Jacobi),
        "identity" => Ok(Preconditioner::Identity),
        _ => Err(format!("{s}: expected cholesky, jacobi or identity")),
    }
}

/// How a graph is read and solved (shared by `solve` and `export`).
#[derive(Args, Debug)]
struct SolverArgs {
    /// Skip lines with unknown tags instead of failing.
    #[arg(long)]
    skip_unknown: bool,
    /// First staircase rank (0, the default: d; raised to d when below it).
    #[arg(long, default_value_t = 0)]
    r0: usize,
    /// Largest staircase rank.
    #[arg(long, default_value_t = 10)]
    r_max: usize,
    /// Preconditioner of the trust-region subproblem: cholesky (default), jacobi or identity.
    #[arg(long, default_value = "cholesky", value_parser = parse_preconditioner)]
    preconditioner: Preconditioner,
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
    #[arg(long, default_value_t = Options::default().eig_block_size)]
    eig_block: usize,
    /// The saddle escape's eigen-solver stops once its Ritz value is below -eta / 2 and fell by at
    /// most this fraction of itself in one iteration (0: only on a converged residual).
    #[arg(long, default_value_t = Options::default().eig_stall)]
    eig_stall: f64,
    /// Also prove the bound rigorously in floating point (Schur complement amplification
    /// included): up to this many more factorizations of the certificate matrix (shifts eta,
    /// 4 eta, 16 eta, ...), reported as rigorous_lower_bound and rigorous_certified.
    #[arg(long, default_value_t = Options::default().rigorous_tries)]
    rigorous: usize,
    /// Keep a copy of the certificate matrix from the first solve (its a posteriori rounding
    /// floor). Without this flag the copy is made only when a solve without it ends
    /// gap_above_tolerance, which is then solved again with it.
    #[arg(long)]
    residual_copy: bool,
}

impl SolverArgs {
    fn read_options(&self) -> ReadOptions {
        ReadOptions {
            skip_unknown: self.skip_unknown,
        }
    }

    fn options(&self) -> Options {
        let mut opts = Options {
            r0: self.r0,
            r_max: self.r_max,
            eta: self.eta,
            gap_tol: self.gap_tol,
            eig_block_size: self.eig_block,
            eig_stall: self.eig_stall,
            preconditioner: self.preconditioner,
            rigorous_tries: self.rigorous,
            residual_copy: self.residual_copy,
            ..Default::default()
        };
        if let Some(seed) = self.random_init {
            opts.init = sesync_core::solver::Initialization::Random(seed);
        }
        if let Some(k) = self.max_iterations {
            opts.limits.rtr_iterations = k;
        }
        if let Some(k) = self.max_hvps {
            opts.limits.hvps = k;
        }
        opts
    }
}

/// Options of `sesync solve`.
#[derive(Args, Debug)]
struct SolveArgs {
    /// The g2o file.
    file: PathBuf,
    /// Write the estimate as g2o: VERTEX lines with the original ids, then the input edges.
    #[arg(short = 'o', long = "output")]
    output: Option<PathBuf>,
    /// Write the estimate as a TUM trajectory (`id tx ty tz qx qy qz qw`, for evo).
    #[arg(long, value_name = "OUT.txt")]
    tum: Option<PathBuf>,
    /// Draw the estimate as SVG.
    #[arg(long, value_name = "OUT.svg")]
    plot: Option<PathBuf>,
    /// The plane the plot shows.
    #[arg(long, value_enum, default_value_t = Plane::Xy)]
    plane: Plane,
    /// Draw these poses faded behind the estimate in the plot.
    #[arg(long, value_enum)]
    background: Option<Background>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// No summary and no progress (errors still go to stderr; --json still prints).
    #[arg(short = 'q', long)]
    quiet: bool,
    #[command(flatten)]
    solver: SolverArgs,
}

/// What `--background` draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Background {
    /// The file's VERTEX lines.
    Initial,
    /// The chordal initialization with its optimal translations.
    Chordal,
}

/// Options of `sesync export`.
#[derive(Args, Debug)]
struct ExportArgs {
    /// The g2o file (one connected graph).
    file: PathBuf,
    /// Directory for the .mtx files (created if missing).
    #[arg(long, value_name = "DIR")]
    matrices: PathBuf,
    #[command(flatten)]
    solver: SolverArgs,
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
        Command::Export(args) => export(args),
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
    // The arena a solve needs, one column per option set. A host solve allocates the first
    // rank's, and r_max's only if the staircase climbs (`solve_graph_observed`).
    let host = Options::default();
    let first_rank = Options {
        r_max: host.first_rank(g.d()),
        ..host
    };
    let columns = [
        ("host_first_rank", first_rank),
        ("host_defaults", host),
        ("firmware_defaults", Options::firmware(g.d())),
    ];
    let mut plans = Vec::new();
    for (label, opts) in &columns {
        // Firmware makes its analyses in the arena (core's plan); the host lends them.
        let plan = if *label == "firmware_defaults" {
            sesync_std::solve::plan_graph_as_firmware(&g, opts)
        } else {
            sesync_std::solve::plan_graph(&g, opts)
        };
        let plan =
            plan.map_err(|e| format!("{}: {}", args.file.display(), describe_solve_error(&e)))?;
        plans.push((*label, plan.bytes(), opts.r_max));
    }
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
            "ignored_tags": s.ignored_tags.count,
            "blank_lines": s.blank,
            "comment_lines": s.comments,
            "vertex_lines": s.vertices,
            "lines": s.lines,
            "initial_guess": loaded.has_initial_guess(),
            "plan_bytes": plans
                .iter()
                .map(|(label, bytes, _)| (label.to_string(), serde_json::json!(bytes)))
                .collect::<serde_json::Map<_, _>>(),
        });
        Ok(format!("{v}\n"))
    } else {
        let plan_lines: String = plans
            .iter()
            .map(|(label, bytes, r_max)| {
                format!(
                    "workspace plan: {bytes} bytes ({}, r_max {r_max})\n",
                    label.replace('_', " ")
                )
            })
            .collect();
        Ok(format!(
            "file: {}\n\
             dimension: {}\n\
             poses: {}\n\
             edges: {}\n\
             connected components: {}\n\
             kappa: {} .. {}\n\
             tau: {} .. {}\n\
             initial guess: {}\n\
             lines: {} ({} vertex, {} blank, {} comment, {} skipped unknown, {} ignored tags)\n\
             {}",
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
            s.ignored_tags.count,
            plan_lines,
        ))
    }
}

/// Read and solve `file`, reporting phases to `progress`; also returns the seconds spent reading.
fn read_and_solve(
    file: &std::path::Path,
    args: &SolverArgs,
    progress: &mut Progress,
) -> Result<(LoadedGraph, HostSolution, f64), String> {
    let t0 = std::time::Instant::now();
    progress.event(ProgressEvent::Phase("reading"));
    let loaded = read_graph(file, &args.read_options()).map_err(|e| e.to_string())?;
    let read_s = t0.elapsed().as_secs_f64();
    let g = loaded.graph();
    progress.event(ProgressEvent::Phase(
        "planning and solving (staircase, verification)",
    ));
    // The solver's own events: staircase level, trust-region iteration, verification.
    let mut on_event = |e: SolveEvent| {
        progress.event(match e {
            SolveEvent::Level { rank } => ProgressEvent::Level { rank },
            SolveEvent::Iteration { k, grad_norm } => ProgressEvent::Iteration { k, grad_norm },
            SolveEvent::Verification { .. } => ProgressEvent::Verification,
        })
    };
    let sol = solve_graph_observed(&g, &args.options(), &mut on_event)
        .map_err(|e| format!("{}: {}", file.display(), describe_solve_error(&e)))?;
    Ok((loaded, sol, read_s))
}

/// `sesync solve`: solve, write the requested outputs, report as text or JSON.
fn solve(args: &SolveArgs) -> Result<String, String> {
    let mut progress = Progress::new(Mode::from_env(args.quiet));
    let (loaded, sol, read_s) = read_and_solve(&args.file, &args.solver, &mut progress)?;
    let g = loaded.graph();
    let name = args.file.display().to_string();
    let summary = *loaded.summary();
    // Accepted with a warning, once each (#9): coupling terms the model does not use, and
    // standard tags that do not change it.
    let warn = |what: &str, w: &sesync_core::g2o::LineWarnings| {
        if w.count > 0 && !args.quiet {
            eprintln!(
                "{name}: warning: {} {what} (first at line {})",
                w.count, w.first_line
            );
        }
    };
    warn(
        "edges with an indefinite rotation-translation coupling (only the diagonal blocks are used)",
        &summary.indefinite_coupling,
    );
    warn(
        "lines with a standard tag that does not change the model, skipped",
        &summary.ignored_tags,
    );
    let mut json = report_json(&g, &sol, read_s);
    json["warnings"] = summary.warnings().into();
    json["rounded_cost"] = sol.report.rounded_cost.into();
    progress.event(ProgressEvent::Phase("writing"));
    let cannot = |p: &PathBuf, e: &dyn std::fmt::Display| format!("{}: {e}", p.display());
    if let Some(out) = &args.output {
        sesync_std::write_g2o(out, &g, Some(&sol.poses), true).map_err(|e| e.to_string())?;
    }
    if let Some(out) = &args.tum {
        std::fs::File::create(out)
            .and_then(|f| {
                sesync_std::trajectory::write_tum(std::io::BufWriter::new(f), &g, &sol.poses)
            })
            .map_err(|e| cannot(out, &e))?;
    }
    if let Some(out) = &args.plot {
        let behind = match args.background {
            None => None,
            Some(Background::Chordal) => Some((
                sesync_std::export::chordal_poses(&g, &sol.plan).map_err(|e| cannot(out, &e))?,
                "chordal initialization",
            )),
            Some(Background::Initial) => Some((
                initial_guess(&loaded).ok_or_else(|| {
                    format!("{name}: --background initial: the file has no VERTEX lines")
                })?,
                "initial guess",
            )),
        };
        let r = &sol.report;
        let title = format!(
            "{}: {}, gap {:.1e}",
            args.file.file_name().unwrap_or_default().to_string_lossy(),
            sesync_std::solve::status_name(r.status).replace('_', " "),
            r.relative_gap
        );
        let input = PlotInput {
            graph: &g,
            poses: &sol.poses,
            background: behind.as_ref().map(|(p, n)| (p.as_slice(), *n)),
            plane: args.plane,
            title: &title,
        };
        sesync_std::plot::write_svg(out, &input)?;
    }
    progress.finish();
    if args.json {
        Ok(format!("{json}\n"))
    } else if args.quiet {
        Ok(String::new())
    } else {
        Ok(sesync_std::solve::summary_text(&name, &sol, &json))
    }
}

/// The file's initial guess, dense order (poses without a VERTEX line at the identity).
fn initial_guess(loaded: &LoadedGraph) -> Option<Vec<sesync_core::Pose>> {
    let g = loaded.graph();
    loaded.has_initial_guess().then(|| {
        (0..g.n())
            .map(|k| {
                g.initial_pose(k)
                    .unwrap_or_else(|| sesync_core::Pose::identity(g.d()))
            })
            .collect()
    })
}

/// `sesync export`: solve, then write the matrices.
fn export(args: &ExportArgs) -> Result<String, String> {
    let mut progress = Progress::new(Mode::from_env(false));
    let (loaded, sol, _) = read_and_solve(&args.file, &args.solver, &mut progress)?;
    progress.event(ProgressEvent::Phase("writing matrices"));
    let written =
        sesync_std::export::export_matrices(&args.matrices, &loaded.graph(), &sol.plan, &sol.poses)
            .map_err(|e| format!("{}: {e}", args.file.display()))?;
    progress.finish();
    let mut text = String::new();
    for w in written {
        text += &format!(
            "{}: {} x {}, {} entries\n",
            w.path.display(),
            w.rows,
            w.cols,
            w.entries
        );
    }
    Ok(text)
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
