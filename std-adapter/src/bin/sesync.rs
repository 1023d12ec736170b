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
