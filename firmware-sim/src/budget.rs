//! Budget files (TOML): the memory and compute a firmware has, and what each graph must achieve.
//!
//! ```toml
//! [defaults]            # applies to every graph; any key below may also be set per graph
//! arena_bytes = 2_000_000
//! stack_bytes = 262_144
//! max_vertices = 1100
//! max_edges = 1500
//! must_certify = true
//!
//! [[graph]]
//! name = "cube3d_s4"
//! file = "cube3d_s4.g2o"        # relative to this file, or "dataset:intel.g2o"
//! golden_cost = 123.456
//! golden_status = "globally_optimal"
//! ```
//!
//! Keys (all optional in `[defaults]`; `file` is required per graph):
//! - memory: `arena_bytes`, `stack_bytes`, `max_vertices`, `max_edges`, `line_bytes` (512),
//!   `edge_scratch` (0: connected graphs only), `max_components` (1);
//! - compute: `r_max` (10), `rtr_iterations`, `hvps`, `cg_iterations` (unlimited), `eig_iterations`
//!   (1000 per possible saddle escape), `time_ms` (unlimited; for the whole solve);
//! - expectations: `must_certify`, `must_sdp_certify` (false), `max_relative_gap`, `golden_cost`,
//!   `golden_status`, `golden_rel_tol` (1e-9), `reference_cost` (an external value, reported),
//!   `reference_rel_tol` (checked only when set).
//!
//! `arena_bytes`, `stack_bytes`, `max_vertices` and `max_edges` have no built-in default: a firmware
//! must decide them.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::stack::MIN_STACK;

/// The budgets' first staircase rank: the reference's 5 (the solver's own default is d, with the same
/// results from the chordal start), lowered to `r_max` when that is smaller.
pub const R0: usize = 5;

/// Status names a golden may name (as printed in the report).
pub const STATUS_NAMES: [&str; 6] = [
    "globally_optimal",
    "relaxation_not_exact",
    "gap_above_tolerance",
    "max_rank_reached",
    "budget_exhausted",
    "eigen_solver_failed",
];

/// One table of the file: `[defaults]` or one `[[graph]]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    name: Option<String>,
    file: Option<String>,
    arena_bytes: Option<u64>,
    stack_bytes: Option<u64>,
    max_vertices: Option<u64>,
    max_edges: Option<u64>,
    line_bytes: Option<u64>,
    edge_scratch: Option<u64>,
    max_components: Option<u64>,
    r_max: Option<u64>,
    rtr_iterations: Option<u64>,
    hvps: Option<u64>,
    cg_iterations: Option<u64>,
    eig_iterations: Option<u64>,
    time_ms: Option<u64>,
    must_certify: Option<bool>,
    must_sdp_certify: Option<bool>,
    max_relative_gap: Option<f64>,
    golden_cost: Option<f64>,
    golden_status: Option<String>,
    golden_rel_tol: Option<f64>,
    reference_cost: Option<f64>,
    reference_rel_tol: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(default)]
    defaults: Entry,
    #[serde(default)]
    graph: Vec<Entry>,
}

/// The resolved budget of one graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Budget {
    /// Bytes of the one workspace arena (f64 and index parts together).
    pub arena_bytes: usize,
    /// Bytes of the solve thread's stack.
    pub stack_bytes: usize,
    /// Capacity of the graph's vertex storage.
    pub max_vertices: usize,
    /// Capacity of the graph's edge storage.
    pub max_edges: usize,
    /// The reader's line buffer.
    pub line_bytes: usize,
    /// Edges of scratch for splitting a disconnected graph into components.
    pub edge_scratch: usize,
    /// Per-component report slots.
    pub max_components: usize,
    /// Largest staircase rank.
    pub r_max: usize,
    /// Trust-region iterations (in total over all components; `u64::MAX`: unlimited).
    pub rtr_iterations: u64,
    /// Hessian-vector products (in total).
    pub hvps: u64,
    /// tCG iterations (in total).
    pub cg_iterations: u64,
    /// Eigen-solver iterations (in total).
    pub eig_iterations: u64,
    /// Wall time in milliseconds (the whole solve; `u64::MAX`: unlimited).
    pub time_ms: u64,
}

impl Budget {
    /// The staircase's first rank under this budget.
    pub fn r0(&self) -> usize {
        R0.min(self.r_max)
    }

    /// Saddle escapes the staircase can make at most (one per rank step).
    pub fn max_escapes(&self) -> u64 {
        (self.r_max - self.r0()) as u64
    }
}

/// What a graph must achieve.
#[derive(Clone, Debug, PartialEq)]
pub struct Expect {
    /// Must be certified globally optimal (within the solver's gap tolerance).
    pub must_certify: bool,
    /// Must have the relaxation certified (a valid lower bound).
    pub must_sdp_certify: bool,
    /// Largest acceptable relative gap.
    pub max_relative_gap: Option<f64>,
    /// Regression golden of the cost.
    pub golden_cost: Option<f64>,
    /// Regression golden of the status.
    pub golden_status: Option<String>,
    /// Relative tolerance of `golden_cost`.
    pub golden_rel_tol: f64,
    /// An external reference cost (e.g. the published optimum), reported.
    pub reference_cost: Option<f64>,
    /// Relative tolerance against `reference_cost`, checked only when set.
    pub reference_rel_tol: Option<f64>,
}

/// One graph to run.
#[derive(Clone, Debug)]
pub struct GraphSpec {
    /// Position among the file's `[[graph]]` tables (0-based).
    pub index: usize,
    /// Short name.
    pub name: String,
    /// The `file` value as written.
    pub file: String,
    /// Where it resolved to.
    pub path: PathBuf,
    /// Budget.
    pub budget: Budget,
    /// Expectations.
    pub expect: Expect,
}

/// A budget file that cannot be used.
#[derive(Debug)]
pub enum BudgetError {
    /// The file could not be read.
    Read {
        path: PathBuf,
        error: std::io::Error,
    },
    /// Not valid TOML, or not the expected keys and types.
    Parse { source: String, message: String },
    /// Valid TOML with a value that makes no sense.
    Invalid { source: String, message: String },
}

impl fmt::Display for BudgetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BudgetError::Read { path, error } => {
                write!(f, "{}: cannot read budget file: {error}", path.display())
            }
            BudgetError::Parse { source, message } => {
                write!(f, "{source}: bad budget file: {}", message.trim_end())
            }
            BudgetError::Invalid { source, message } => write!(f, "{source}: {message}"),
        }
    }
}

impl std::error::Error for BudgetError {}

/// Where `dataset:` paths point: `SESYNC_DATASETS`, else `<repo>/../shared/datasets`.
pub fn default_datasets_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("SESYNC_DATASETS") {
        return PathBuf::from(dir);
    }
    repo_root().join("..").join("shared").join("datasets")
}

/// The workspace root this binary was built from.
pub fn repo_root() -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    manifest.parent().unwrap_or(manifest).to_path_buf()
}

/// Read and resolve a budget file from disk.
pub fn load(path: &Path, datasets: &Path) -> Result<Vec<GraphSpec>, BudgetError> {
    let text = std::fs::read_to_string(path).map_err(|error| BudgetError::Read {
        path: path.to_path_buf(),
        error,
    })?;
    let base = path.parent().unwrap_or(Path::new("."));
    parse(&text, &path.display().to_string(), base, datasets)
}

fn to_usize(v: u64, key: &str, who: &str, source: &str) -> Result<usize, BudgetError> {
    usize::try_from(v).map_err(|_| BudgetError::Invalid {
        source: source.to_string(),
        message: format!("{who}: {key} = {v} does not fit this host's usize"),
    })
}

/// Parse budget text; relative `file`s resolve against `base`, `dataset:` ones against `datasets`.
pub fn parse(
    text: &str,
    source: &str,
    base: &Path,
    datasets: &Path,
) -> Result<Vec<GraphSpec>, BudgetError> {
    let file: File = toml::from_str(text).map_err(|e| BudgetError::Parse {
        source: source.to_string(),
        message: e.to_string(),
    })?;
    let invalid = |message: String| BudgetError::Invalid {
        source: source.to_string(),
        message,
    };
    let d = &file.defaults;
    for (key, set) in [
        ("name", d.name.is_some()),
        ("file", d.file.is_some()),
        ("golden_cost", d.golden_cost.is_some()),
        ("golden_status", d.golden_status.is_some()),
        ("reference_cost", d.reference_cost.is_some()),
    ] {
        if set {
            return Err(invalid(format!(
                "[defaults] cannot set `{key}` (it is per graph)"
            )));
        }
    }
    if file.graph.is_empty() {
        return Err(invalid("no [[graph]] entries".to_string()));
    }
    let mut out = Vec::with_capacity(file.graph.len());
    for (k, g) in file.graph.iter().enumerate() {
        let Some(file_value) = g.file.clone() else {
            return Err(invalid(format!("graph #{}: missing `file`", k + 1)));
        };
        let path = match file_value.strip_prefix("dataset:") {
            Some(rest) => datasets.join(rest),
            None => base.join(&file_value),
        };
        let name = g.name.clone().unwrap_or_else(|| {
            let plain = file_value.strip_prefix("dataset:").unwrap_or(&file_value);
            Path::new(plain)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| file_value.clone())
        });
        if out.iter().any(|s: &GraphSpec| s.name == name) {
            return Err(invalid(format!("graph name `{name}` appears twice")));
        }
        let who = format!("graph `{name}`");
        let required = |key: &str, v: Option<u64>| -> Result<usize, BudgetError> {
            match v {
                Some(v) => to_usize(v, key, &who, source),
                None => Err(invalid(format!(
                    "{who}: `{key}` is not set (neither for the graph nor in [defaults])"
                ))),
            }
        };
        let opt = |key: &str, v: Option<u64>, default: usize| -> Result<usize, BudgetError> {
            match v {
                Some(v) => to_usize(v, key, &who, source),
                None => Ok(default),
            }
        };
        let r_max = opt("r_max", g.r_max.or(d.r_max), 10)?;
        if !(2..=sesync_core::dense::MAX_SMALL).contains(&r_max) {
            return Err(invalid(format!(
                "{who}: r_max = {r_max} must be in [2, {}]",
                sesync_core::dense::MAX_SMALL
            )));
        }
        let mut budget = Budget {
            arena_bytes: required("arena_bytes", g.arena_bytes.or(d.arena_bytes))?,
            stack_bytes: required("stack_bytes", g.stack_bytes.or(d.stack_bytes))?,
            max_vertices: required("max_vertices", g.max_vertices.or(d.max_vertices))?,
            max_edges: required("max_edges", g.max_edges.or(d.max_edges))?,
            line_bytes: opt(
                "line_bytes",
                g.line_bytes.or(d.line_bytes),
                sesync_core::g2o::DEFAULT_LINE_CAPACITY,
            )?,
            edge_scratch: opt("edge_scratch", g.edge_scratch.or(d.edge_scratch), 0)?,
            max_components: opt("max_components", g.max_components.or(d.max_components), 1)?,
            r_max,
            rtr_iterations: g.rtr_iterations.or(d.rtr_iterations).unwrap_or(u64::MAX),
            hvps: g.hvps.or(d.hvps).unwrap_or(u64::MAX),
            cg_iterations: g.cg_iterations.or(d.cg_iterations).unwrap_or(u64::MAX),
            eig_iterations: 0,
            time_ms: g.time_ms.or(d.time_ms).unwrap_or(u64::MAX),
        };
        budget.eig_iterations = g
            .eig_iterations
            .or(d.eig_iterations)
            .unwrap_or(1000 * budget.max_escapes().max(1));
        if budget.stack_bytes < MIN_STACK {
            return Err(invalid(format!(
                "{who}: stack_bytes = {} is below the simulator's minimum of {MIN_STACK}",
                budget.stack_bytes
            )));
        }
        if budget.max_components == 0 {
            return Err(invalid(format!("{who}: max_components must be at least 1")));
        }
        if budget.line_bytes == 0 {
            return Err(invalid(format!("{who}: line_bytes must be at least 1")));
        }
        let tol = |key: &str, v: Option<f64>| -> Result<Option<f64>, BudgetError> {
            match v {
                Some(x) if !(x >= 0.0 && x.is_finite()) => Err(invalid(format!(
                    "{who}: {key} = {x} must be finite and >= 0"
                ))),
                other => Ok(other),
            }
        };
        let golden_status = g.golden_status.clone();
        if let Some(s) = &golden_status {
            if !STATUS_NAMES.contains(&s.as_str()) {
                return Err(invalid(format!(
                    "{who}: golden_status = \"{s}\" is not one of {}",
                    STATUS_NAMES.join(", ")
                )));
            }
        }
        for (key, v) in [
            ("golden_cost", g.golden_cost),
            ("reference_cost", g.reference_cost),
        ] {
            if let Some(x) = v {
                if !x.is_finite() {
                    return Err(invalid(format!("{who}: {key} = {x} must be finite")));
                }
            }
        }
        let expect = Expect {
            must_certify: g.must_certify.or(d.must_certify).unwrap_or(false),
            must_sdp_certify: g.must_sdp_certify.or(d.must_sdp_certify).unwrap_or(false),
            max_relative_gap: tol(
                "max_relative_gap",
                g.max_relative_gap.or(d.max_relative_gap),
            )?,
            golden_cost: g.golden_cost,
            golden_status,
            golden_rel_tol: tol("golden_rel_tol", g.golden_rel_tol.or(d.golden_rel_tol))?
                .unwrap_or(1e-9),
            reference_cost: g.reference_cost,
            reference_rel_tol: tol(
                "reference_rel_tol",
                g.reference_rel_tol.or(d.reference_rel_tol),
            )?,
        };
        out.push(GraphSpec {
            index: k,
            name,
            file: file_value,
            path,
            budget,
            expect,
        });
    }
    Ok(out)
}

/// Budget text with the golden lines of some graphs replaced: `goldens` holds (graph index, cost,
/// status). Existing `golden_cost` / `golden_status` lines of those graphs are dropped and new ones
/// written right after their `file = ...` line; everything else (comments included) is kept.
pub fn rewrite_goldens(text: &str, goldens: &[(usize, f64, &str)]) -> String {
    let mut out = String::with_capacity(text.len() + 64 * goldens.len());
    let mut graph: Option<usize> = None;
    let is_key = |line: &str, key: &str| {
        line.trim_start()
            .strip_prefix(key)
            .is_some_and(|rest| rest.trim_start().starts_with('='))
    };
    for line in text.split_inclusive('\n') {
        let trimmed = line.trim();
        if trimmed.starts_with('[') {
            graph = if trimmed.starts_with("[[graph]]") {
                Some(graph.map_or(0, |g| g + 1))
            } else {
                None
            };
        }
        let golden = graph.and_then(|g| goldens.iter().find(|x| x.0 == g));
        if let Some(&(_, cost, status)) = golden {
            if is_key(line, "golden_cost") || is_key(line, "golden_status") {
                continue;
            }
            out.push_str(line);
            if is_key(line, "file") {
                if !line.ends_with('\n') {
                    out.push('\n');
                }
                out.push_str(&format!(
                    "golden_cost = {cost:?}\ngolden_status = \"{status}\"\n"
                ));
            }
        } else {
            out.push_str(line);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = r#"
[defaults]
arena_bytes = 1000
stack_bytes = 1048576
max_vertices = 10
max_edges = 20
hvps = 50
must_certify = true

[[graph]]
file = "a.g2o"
golden_cost = 1.5
hvps = 7

[[graph]]
name = "b"
file = "dataset:b.g2o"
r_max = 5
"#;

    #[test]
    fn defaults_and_overrides() {
        let specs = parse(OK, "t", Path::new("/fx"), Path::new("/ds")).unwrap();
        assert_eq!(specs.len(), 2);
        assert_eq!(specs[0].name, "a");
        assert_eq!(specs[0].path, Path::new("/fx/a.g2o"));
        assert_eq!(specs[0].budget.hvps, 7);
        assert_eq!(specs[0].budget.rtr_iterations, u64::MAX);
        assert_eq!(specs[0].budget.eig_iterations, 5000);
        assert!(specs[0].expect.must_certify);
        assert_eq!(specs[1].path, Path::new("/ds/b.g2o"));
        assert_eq!(specs[1].budget.hvps, 50);
        assert_eq!(specs[1].budget.r0(), 5);
        assert_eq!(specs[1].budget.eig_iterations, 1000);
    }

    #[test]
    fn goldens_are_rewritten_in_place() {
        let text =
            "# keep\n[defaults]\narena_bytes = 1\n[[graph]]\nfile = \"a\"\ngolden_cost = 1.0\n\
                    # note\n[[graph]]\nfile = \"b\"\n";
        let new = rewrite_goldens(text, &[(0, 2.5, "globally_optimal"), (1, 0.1, "x")]);
        assert_eq!(
            new,
            "# keep\n[defaults]\narena_bytes = 1\n[[graph]]\nfile = \"a\"\ngolden_cost = 2.5\n\
             golden_status = \"globally_optimal\"\n# note\n[[graph]]\nfile = \"b\"\n\
             golden_cost = 0.1\ngolden_status = \"x\"\n"
        );
        let same = rewrite_goldens(text, &[]);
        assert_eq!(same, text);
    }

    #[test]
    fn typed_errors() {
        let bad = [
            ("[[graph]]\nfile = 3", "bad budget file"),
            ("[[graph]]\nfile = \"x\"\nbogus = 1", "unknown field"),
            ("[[graph]]\nfile = \"x\"", "arena_bytes"),
            (
                "[defaults]\narena_bytes = -5\n[[graph]]\nfile = \"x\"",
                "bad budget",
            ),
            (
                "[defaults]\nfile = \"x\"\n[[graph]]\nfile = \"x\"",
                "cannot set",
            ),
            ("", "no [[graph]]"),
        ];
        for (text, want) in bad {
            let e = parse(text, "t", Path::new("."), Path::new(".")).unwrap_err();
            let msg = e.to_string();
            assert!(msg.contains(want), "{text:?}: {msg}");
        }
    }
}
