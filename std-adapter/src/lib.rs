//! Host side of SE-Sync: g2o files into exactly-sized `Vec` storage for the core, and back out.
//!
//! [`read_graph`] makes two passes over the bytes: the first counts edge lines, distinct vertex ids
//! and the longest line so every buffer is allocated at its exact size; the second runs the core's
//! streaming reader ([`sesync_core::g2o::read_g2o`]) into those buffers.
//!
//! Solve a bundled fixture, then read its certificate:
//!
//! ```
//! use sesync_core::solver::{Options, Status};
//! use sesync_std::solve::solve_graph;
//! use sesync_std::{read_graph, ReadOptions};
//!
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/grid2d_s8.g2o");
//! let loaded = read_graph(path, &ReadOptions::default())?;
//! let graph = loaded.graph();
//! let solution = solve_graph(&graph, &Options::default()).expect("a connected graph solves");
//!
//! let report = &solution.report;
//! // Proven: lambda_min(S) >= -proven_eta, hence cost >= optimum >= lower_bound, and the gap is
//! // within the tolerance.
//! assert_eq!(report.status, Status::GloballyOptimal);
//! assert!(report.certified && report.sdp_certified);
//! assert!(report.lower_bound <= report.cost);
//! assert!(report.relative_gap <= Options::default().gap_tol);
//! assert_eq!(solution.poses.len(), graph.n());
//! println!("{} <= optimum <= {}", report.lower_bound, report.cost);
//! # Ok::<(), sesync_std::LoadError>(())
//! ```

pub mod export;
pub mod plot;
pub mod progress;
pub mod solve;
pub mod trajectory;

use std::collections::HashSet;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

use sesync_core::g2o::{
    self, WriteError, TAG_EDGE_SE2, TAG_EDGE_SE3, TAG_VERTEX_SE2, TAG_VERTEX_SE3,
};
use sesync_core::graph::id_table_len;
use sesync_core::{Buffer, Edge, Graph, GraphError, GraphStorage, ParseErrorKind, Pose, Weight};

pub use sesync_core::g2o::{ReadOptions, ReadSummary};

/// A graph read from a file, owning exactly-sized storage; [`LoadedGraph::graph`] is the solver's view.
#[derive(Clone, Debug)]
pub struct LoadedGraph {
    d: usize,
    edges: Vec<Edge>,
    ids: Vec<u64>,
    poses: Vec<Option<Pose>>,
    summary: ReadSummary,
}

impl LoadedGraph {
    /// The validated graph view over the owned buffers.
    pub fn graph(&self) -> Graph<'_> {
        // The same slices passed `GraphStorage::finish` (which runs `Graph::new`) when this value was
        // built, and validation is deterministic, so this cannot fail.
        Graph::new(self.d, self.ids.len(), &self.edges, &self.ids, &self.poses)
            .expect("LoadedGraph holds a graph that was validated when it was read")
    }

    /// Dimension (2 or 3).
    pub fn d(&self) -> usize {
        self.d
    }

    /// Number of poses.
    pub fn n(&self) -> usize {
        self.ids.len()
    }

    /// Number of edges.
    pub fn m(&self) -> usize {
        self.edges.len()
    }

    /// Whether the file carried `VERTEX_*` lines (an initial guess).
    pub fn has_initial_guess(&self) -> bool {
        !self.poses.is_empty()
    }

    /// Line counts from the reader (blank, comment, skipped lines...).
    pub fn summary(&self) -> &ReadSummary {
        &self.summary
    }
}

/// What went wrong while loading.
#[derive(Debug)]
pub enum LoadProblem {
    /// The file could not be read.
    Io(io::Error),
    /// A line of the file is malformed.
    Parse(ParseErrorKind),
    /// The file as a whole is not a usable graph (e.g. no edges).
    Graph(GraphError),
}

/// A load failure: which file, which line (0: the whole file), what problem.
#[derive(Debug)]
pub struct LoadError {
    /// The file, `None` when reading from bytes.
    pub path: Option<PathBuf>,
    /// 1-based line number, 0 when the problem is not about one line.
    pub line: usize,
    /// What was wrong.
    pub problem: LoadProblem,
}

impl fmt::Display for LoadError {
    /// One line, `FILE:LINE: problem`, so editors and CI logs can jump to it.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.path {
            Some(p) => write!(f, "{}", p.display())?,
            None => f.write_str("<input>")?,
        }
        if self.line > 0 {
            write!(f, ":{}", self.line)?;
        }
        match &self.problem {
            LoadProblem::Io(e) => write!(f, ": cannot read: {e}"),
            LoadProblem::Parse(k) => write!(f, ": {}", describe_parse(k)),
            LoadProblem::Graph(g) => write!(f, ": {}", describe_graph(g)),
        }
    }
}

impl std::error::Error for LoadError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.problem {
            LoadProblem::Io(e) => Some(e),
            _ => None,
        }
    }
}

/// A save failure: which file and why.
#[derive(Debug)]
pub struct SaveError {
    /// The file being written.
    pub path: PathBuf,
    /// The underlying error (an I/O error, or the core writer's error wrapped as `Other`).
    pub error: io::Error,
}

impl fmt::Display for SaveError {
    /// One line, `FILE: problem`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: cannot write: {}", self.path.display(), self.error)
    }
}

impl std::error::Error for SaveError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.error)
    }
}

/// Human text for a line-level parse problem.
pub fn describe_parse(kind: &ParseErrorKind) -> String {
    match kind {
        ParseErrorKind::LineTooLong { capacity } => {
            format!("line longer than the {capacity}-byte line buffer")
        }
        ParseErrorKind::InvalidText => "line is not valid UTF-8 text".into(),
        ParseErrorKind::UnknownTag => "unknown tag (use --skip-unknown to skip it)".into(),
        ParseErrorKind::MissingField { index } => format!("missing field {index}"),
        ParseErrorKind::ExtraField { index } => format!("unexpected extra field {index}"),
        ParseErrorKind::BadNumber { index } => format!("field {index} is not a valid number"),
        ParseErrorKind::NonFinite { index } => format!("field {index} is NaN or infinite"),
        ParseErrorKind::SelfLoop { vertex } => format!("edge from vertex {vertex} to itself"),
        ParseErrorKind::MixedDimension { file_d, line_d } => {
            format!("{line_d}D tag in a {file_d}D file")
        }
        ParseErrorKind::InformationNotPositiveDefinite => {
            "information matrix is not symmetric positive definite".into()
        }
        ParseErrorKind::BadQuaternion => "quaternion is zero or not finite".into(),
        ParseErrorKind::BadWeight { weight } => {
            format!("{} is not positive and finite", weight_name(*weight))
        }
        ParseErrorKind::Graph(g) => describe_graph(g),
        ParseErrorKind::Io => "read error".into(),
    }
}

/// Name of a weight for messages.
fn weight_name(w: Weight) -> &'static str {
    match w {
        Weight::Kappa => "kappa (rotational weight)",
        Weight::Tau => "tau (translational weight)",
    }
}

/// Human text for a graph-level problem.
pub fn describe_graph(g: &GraphError) -> String {
    match g {
        GraphError::Capacity { buffer, capacity } => {
            let what = match buffer {
                Buffer::Edges => "edge",
                Buffer::Vertices => "vertex",
                Buffer::Poses => "pose",
                Buffer::IdTable => "vertex-id table",
                Buffer::Line => "line buffer",
                Buffer::F64 => "f64 workspace",
                Buffer::Index => "index workspace",
                Buffer::Workspace => "workspace (bytes)",
                Buffer::Output => "output",
            };
            format!("{what} storage full (capacity {capacity})")
        }
        GraphError::Empty => "no edges".into(),
        GraphError::SelfLoop { vertex, .. } => format!("edge from vertex {vertex} to itself"),
        other => format!("{other:?}"),
    }
}

/// Turn a core write error into an `io::Error` for std callers.
fn write_error(e: WriteError, last: Option<io::Error>) -> io::Error {
    match (e, last) {
        (WriteError::Io(_), Some(io)) => io,
        (e, _) => io::Error::other(e.to_string()),
    }
}

/// Map std's error kinds to embedded-io's (only the ones worth telling apart).
fn kind(e: &io::Error) -> embedded_io::ErrorKind {
    use embedded_io::ErrorKind as K;
    match e.kind() {
        io::ErrorKind::NotFound => K::NotFound,
        io::ErrorKind::PermissionDenied => K::PermissionDenied,
        io::ErrorKind::BrokenPipe => K::BrokenPipe,
        io::ErrorKind::InvalidData => K::InvalidData,
        io::ErrorKind::InvalidInput => K::InvalidInput,
        io::ErrorKind::TimedOut => K::TimedOut,
        io::ErrorKind::WriteZero => K::WriteZero,
        io::ErrorKind::OutOfMemory => K::OutOfMemory,
        _ => K::Other,
    }
}

/// `embedded_io::Read` over a `std::io::Read` (embedded-io 0.7 without its `std` feature has none);
/// keeps the last std error so callers can report it.
pub struct StdRead<R> {
    inner: R,
    /// The last error the inner reader returned.
    pub last_error: Option<io::Error>,
}

impl<R> StdRead<R> {
    /// Wrap a reader.
    pub fn new(inner: R) -> Self {
        StdRead {
            inner,
            last_error: None,
        }
    }
}

impl<R> embedded_io::ErrorType for StdRead<R> {
    type Error = embedded_io::ErrorKind;
}

impl<R: io::Read> embedded_io::Read for StdRead<R> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        loop {
            match self.inner.read(buf) {
                Ok(n) => return Ok(n),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    let k = kind(&e);
                    self.last_error = Some(e);
                    return Err(k);
                }
            }
        }
    }
}

/// `embedded_io::Write` over a `std::io::Write`; keeps the last std error so callers can report it.
pub struct StdWrite<W> {
    inner: W,
    /// The last error the inner writer returned.
    pub last_error: Option<io::Error>,
}

impl<W> StdWrite<W> {
    /// Wrap a writer.
    pub fn new(inner: W) -> Self {
        StdWrite {
            inner,
            last_error: None,
        }
    }

    /// The wrapped writer.
    pub fn into_inner(self) -> W {
        self.inner
    }
}

impl<W> embedded_io::ErrorType for StdWrite<W> {
    type Error = embedded_io::ErrorKind;
}

impl<W: io::Write> embedded_io::Write for StdWrite<W> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        loop {
            match self.inner.write(buf) {
                Ok(n) => return Ok(n),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    let k = kind(&e);
                    self.last_error = Some(e);
                    return Err(k);
                }
            }
        }
    }

    fn flush(&mut self) -> Result<(), Self::Error> {
        self.inner.flush().map_err(|e| {
            let k = kind(&e);
            self.last_error = Some(e);
            k
        })
    }
}

/// Read a g2o file into exactly-sized storage.
pub fn read_graph(path: impl AsRef<Path>, opts: &ReadOptions) -> Result<LoadedGraph, LoadError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| LoadError {
        path: Some(path.to_path_buf()),
        line: 0,
        problem: LoadProblem::Io(e),
    })?;
    read_graph_from_bytes(&bytes, opts).map_err(|mut e| {
        e.path = Some(path.to_path_buf());
        e
    })
}

/// Sizes found by the first pass.
struct Counts {
    edges: usize,
    vertices: usize,
    any_vertex_line: bool,
    longest_line: usize,
}

/// First pass: the same line and token rules as the core reader, counting instead of parsing.
fn count(bytes: &[u8], opts: &ReadOptions) -> Counts {
    let mut ids = HashSet::new();
    let mut c = Counts {
        edges: 0,
        vertices: 0,
        any_vertex_line: false,
        longest_line: 0,
    };
    let id = |tok: Option<&[u8]>| {
        tok.and_then(|t| std::str::from_utf8(t).ok())
            .and_then(|s| s.parse::<u64>().ok())
    };
    for line in bytes.split(|&b| b == b'\n') {
        c.longest_line = c.longest_line.max(line.len());
        let t = line.trim_ascii();
        if t.is_empty() || t.first() == Some(&b'#') {
            continue;
        }
        let mut tok = t
            .split(|b| b.is_ascii_whitespace())
            .filter(|s| !s.is_empty());
        let tag = tok.next().unwrap_or(&[]);
        if tag == TAG_EDGE_SE2.as_bytes() || tag == TAG_EDGE_SE3.as_bytes() {
            c.edges += 1;
            ids.extend(id(tok.next()));
            ids.extend(id(tok.next()));
        } else if tag == TAG_VERTEX_SE2.as_bytes() || tag == TAG_VERTEX_SE3.as_bytes() {
            c.any_vertex_line = true;
            ids.extend(id(tok.next()));
        } else if !opts.skip_unknown && !g2o::is_ignored_tag(tag) {
            // The second pass stops at this line (an unknown tag, not a standard one the core
            // skips, such as FIX); nothing after it needs room.
            break;
        }
    }
    c.vertices = ids.len();
    c
}

/// Read g2o text held in memory (errors carry no path).
pub fn read_graph_from_bytes(bytes: &[u8], opts: &ReadOptions) -> Result<LoadedGraph, LoadError> {
    let whole = |g: GraphError| LoadError {
        path: None,
        line: 0,
        problem: LoadProblem::Graph(g),
    };
    let c = count(bytes, opts);
    let blank = Edge::ZERO;
    let mut edges = vec![blank; c.edges];
    let mut ids = vec![0u64; c.vertices];
    let mut poses = if c.any_vertex_line {
        vec![None; c.vertices]
    } else {
        Vec::new()
    };
    let mut table = vec![0u32; id_table_len(c.vertices)];
    let mut line = vec![0u8; c.longest_line];
    let (d, n, m, summary) = {
        let mut storage =
            GraphStorage::new(&mut edges, &mut ids, &mut poses, &mut table).map_err(whole)?;
        let summary =
            g2o::read_g2o(bytes, &mut line, &mut storage, opts).map_err(|e| LoadError {
                path: None,
                line: e.line,
                problem: LoadProblem::Parse(e.kind),
            })?;
        let g = storage.finish().map_err(whole)?;
        (g.d(), g.n(), g.m(), summary)
    };
    // Exact for any file that reads without error; truncation is only a safety net.
    edges.truncate(m);
    ids.truncate(n);
    if !poses.is_empty() {
        poses.truncate(n);
    }
    Ok(LoadedGraph {
        d,
        edges,
        ids,
        poses,
        summary,
    })
}

/// Write `graph` as g2o: vertex lines from `poses` (dense order; `None`: the graph's initial
/// guesses), then the edges if `edges` is set.
pub fn write_g2o(
    path: impl AsRef<Path>,
    graph: &Graph<'_>,
    poses: Option<&[Pose]>,
    edges: bool,
) -> Result<(), SaveError> {
    let path = path.as_ref();
    let fail = |error| SaveError {
        path: path.to_path_buf(),
        error,
    };
    let file = std::fs::File::create(path).map_err(fail)?;
    let mut w = StdWrite::new(io::BufWriter::new(file));
    g2o::write_g2o(&mut w, graph, poses, edges)
        .map_err(|e| fail(write_error(e, w.last_error.take())))?;
    Ok(())
}

/// Write `graph` as g2o to any `std::io::Write` (see [`write_g2o`]).
pub fn write_g2o_to<W: io::Write>(
    out: W,
    graph: &Graph<'_>,
    poses: Option<&[Pose]>,
    edges: bool,
) -> io::Result<()> {
    let mut w = StdWrite::new(out);
    g2o::write_g2o(&mut w, graph, poses, edges).map_err(|e| write_error(e, w.last_error.take()))
}

pub mod gen;
