//! The bad-input catalogue as data (issue #13): every file under `fixtures/bad/` is a row of
//! `fixtures/bad/catalogue.tsv` with its expected error and line, or (under `accepted/`) the graph
//! and the reader's warnings it must give.
//!
//! Each file is read three ways: by the core's streaming reader into fixed buffers (the firmware
//! path), by `sesync_std::read_graph` (the loader the CLI uses), and by the `sesync` binary itself
//! (exit status 2 and one `FILE:LINE: problem` line on stderr for every bad file, never a panic's
//! 101). The binary belongs to another package, so it is found beside this test's own executable
//! (`target/<profile>/sesync`, built by `cargo test --workspace`) or at `$SESYNC_BIN`; when it is
//! absent the CLI check is skipped with a message, except under `CI=true`, where it fails.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use sesync_core::g2o::embedded_io::{ErrorType, Read};
use sesync_core::g2o::{read_g2o, ReadOptions, ReadSummary, DEFAULT_LINE_CAPACITY};
use sesync_core::graph::{connected_components, id_table_len};
use sesync_core::{Buffer, Edge, GraphError, GraphStorage, ParseError, ParseErrorKind};
use sesync_std::{read_graph, LoadProblem};

/// Core buffer sizes of one row (`-` in the catalogue: roomy).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Buffers {
    edges: usize,
    vertices: usize,
    line: usize,
}

const ROOMY: Buffers = Buffers {
    edges: 1024,
    vertices: 1024,
    line: DEFAULT_LINE_CAPACITY,
};

/// What a row expects.
#[derive(Debug)]
enum Expect {
    /// An error: 1-based line (0: the whole file) and the `ParseErrorKind` in Debug form.
    Error { line: usize, kind: String },
    /// An accepted file: `key=value` pairs (n, m, components, blank, coupling, ignored).
    Accept(Vec<(String, String)>),
}

#[derive(Debug)]
struct Row {
    file: String,
    expect: Expect,
    buffers: Buffers,
    roomy: bool,
}

fn bad_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/bad")
}

fn parse_buffers(text: &str) -> Buffers {
    let mut b = ROOMY;
    for kv in text.split_whitespace() {
        let (k, v) = kv.split_once('=').expect("buffers are key=value");
        let v: usize = v.parse().expect("a buffer size");
        match k {
            "edges" => b.edges = v,
            "vertices" => b.vertices = v,
            "line" => b.line = v,
            other => panic!("unknown buffer {other}"),
        }
    }
    b
}

fn catalogue() -> Vec<Row> {
    let text = std::fs::read_to_string(bad_dir().join("catalogue.tsv")).unwrap();
    let mut rows = Vec::new();
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let cols: Vec<&str> = line.split('\t').collect();
        assert!(cols.len() >= 4, "catalogue row {line:?}");
        let (file, at, expected, buffers) = (cols[0], cols[1], cols[2], cols[3]);
        let expect = if at == "-" {
            let kv = expected
                .split_whitespace()
                .map(|p| {
                    let (k, v) = p.split_once('=').expect("key=value");
                    (k.to_string(), v.to_string())
                })
                .collect();
            Expect::Accept(kv)
        } else {
            Expect::Error {
                line: at.parse().expect("a line number"),
                kind: expected.to_string(),
            }
        };
        let roomy = buffers == "-";
        rows.push(Row {
            file: file.to_string(),
            expect,
            buffers: if roomy { ROOMY } else { parse_buffers(buffers) },
            roomy,
        });
    }
    rows
}

/// What the core made of a file: the summary, n, m and the number of components.
#[derive(Debug)]
struct CoreRead {
    summary: ReadSummary,
    n: usize,
    m: usize,
    components: usize,
}

fn core_read_from<R: Read>(reader: R, b: Buffers) -> Result<CoreRead, ParseError> {
    let mut edges = vec![Edge::ZERO; b.edges];
    let mut ids = vec![0u64; b.vertices];
    let mut poses = vec![None; b.vertices];
    let mut table = vec![0u32; id_table_len(b.vertices)];
    let mut buf = vec![0u8; b.line];
    let mut storage = GraphStorage::new(&mut edges, &mut ids, &mut poses, &mut table).unwrap();
    let summary = read_g2o(reader, &mut buf, &mut storage, &ReadOptions::default())?;
    let whole = |g: GraphError| ParseError {
        line: 0,
        kind: ParseErrorKind::Graph(g),
    };
    let g = storage.finish().map_err(whole)?;
    let (mut parent, mut label) = (vec![0u32; g.n()], vec![0u32; g.n()]);
    let components = connected_components(&g, &mut parent, &mut label).map_err(whole)?;
    Ok(CoreRead {
        summary,
        n: g.n(),
        m: g.m(),
        components,
    })
}

fn core_read(path: &Path, b: Buffers) -> Result<CoreRead, ParseError> {
    let bytes = std::fs::read(path).unwrap();
    core_read_from(bytes.as_slice(), b)
}

/// The ParseErrorKind that a `sesync_std` load problem corresponds to, in Debug form.
fn std_kind(p: &LoadProblem) -> String {
    match p {
        LoadProblem::Parse(k) => format!("{k:?}"),
        LoadProblem::Graph(g) => format!("{:?}", ParseErrorKind::Graph(*g)),
        LoadProblem::Io(e) => format!("Io({e})"),
    }
}

#[test]
fn the_catalogue_lists_every_file_and_has_at_least_40_errors() {
    let rows = catalogue();
    let errors = rows
        .iter()
        .filter(|r| matches!(r.expect, Expect::Error { .. }))
        .count();
    let accepted = rows.len() - errors;
    println!("catalogue: {errors} bad inputs, {accepted} accepted inputs");
    assert!(errors >= 40, "{errors} error cases");
    assert!(accepted >= 4, "{accepted} accepted cases");
    let listed: BTreeSet<String> = rows.iter().map(|r| r.file.clone()).collect();
    assert_eq!(listed.len(), rows.len(), "a file is listed twice");
    let mut on_disk = BTreeSet::new();
    for sub in ["", "accepted"] {
        for entry in std::fs::read_dir(bad_dir().join(sub)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "g2o") {
                let name = path.file_name().unwrap().to_string_lossy().into_owned();
                on_disk.insert(if sub.is_empty() {
                    name
                } else {
                    format!("{sub}/{name}")
                });
            }
        }
    }
    assert_eq!(listed, on_disk, "catalogue.tsv and fixtures/bad/ disagree");
    for r in &rows {
        let in_accepted = r.file.starts_with("accepted/");
        assert_eq!(in_accepted, matches!(r.expect, Expect::Accept(_)), "{r:?}");
    }
}

#[test]
fn every_bad_file_gives_its_error_and_line_in_the_core() {
    for r in catalogue() {
        let Expect::Error { line, kind } = &r.expect else {
            continue;
        };
        let got = core_read(&bad_dir().join(&r.file), r.buffers);
        let err = got.map(|c| c.summary).unwrap_err();
        assert_eq!(
            (err.line, format!("{:?}", err.kind)),
            (*line, kind.clone()),
            "{}",
            r.file
        );
    }
}

/// `sesync_std::read_graph` on a bad file: the core's error, at the same line, in one line.
fn check_std_error(path: &Path, line: usize, kind: &str) {
    let err = read_graph(path, &ReadOptions::default()).unwrap_err();
    assert_eq!(
        (err.line, std_kind(&err.problem)),
        (line, kind.to_string()),
        "{}",
        path.display()
    );
    let text = err.to_string();
    assert!(!text.contains('\n'), "{text}");
    let prefix = match line {
        0 => format!("{}: ", path.display()),
        l => format!("{}:{l}: ", path.display()),
    };
    assert!(text.starts_with(&prefix), "{text}");
}

#[test]
fn every_bad_file_gives_the_same_error_in_one_line_through_sesync_std() {
    for r in catalogue().into_iter().filter(|r| r.roomy) {
        let Expect::Error { line, kind } = &r.expect else {
            continue;
        };
        check_std_error(&bad_dir().join(&r.file), *line, kind);
    }
}

/// Check an accepted file's read against its row.
fn check_accepted(file: &str, kv: &[(String, String)], c: &CoreRead) {
    let s = &c.summary;
    for (k, v) in kv {
        let got = match k.as_str() {
            "n" => c.n.to_string(),
            "m" => c.m.to_string(),
            "components" => c.components.to_string(),
            "blank" => s.blank.to_string(),
            "coupling" => format!(
                "{}@{}",
                s.indefinite_coupling.count, s.indefinite_coupling.first_line
            ),
            "ignored" => format!("{}@{}", s.ignored_tags.count, s.ignored_tags.first_line),
            other => panic!("{file}: unknown key {other}"),
        };
        assert_eq!(&got, v, "{file}: {k}");
    }
    // Warnings not listed must be absent.
    for (key, w) in [
        ("coupling", s.indefinite_coupling),
        ("ignored", s.ignored_tags),
    ] {
        if !kv.iter().any(|(k, _)| k == key) {
            assert_eq!(w.count, 0, "{file}: unexpected {key} warnings");
        }
    }
}

#[test]
fn accepted_files_read_with_their_warnings_in_the_core() {
    for r in catalogue() {
        let Expect::Accept(kv) = &r.expect else {
            continue;
        };
        let c = core_read(&bad_dir().join(&r.file), r.buffers)
            .unwrap_or_else(|e| panic!("{}: {e}", r.file));
        check_accepted(&r.file, kv, &c);
    }
}

/// `sesync_std::read_graph` on an accepted file, checked against its row.
fn check_std_accepted(path: &Path, kv: &[(String, String)]) {
    let file = path.display().to_string();
    let loaded =
        read_graph(path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{file}: {e}"));
    let g = loaded.graph();
    let (mut parent, mut label) = (vec![0u32; g.n()], vec![0u32; g.n()]);
    let components = connected_components(&g, &mut parent, &mut label).unwrap();
    let c = CoreRead {
        summary: *loaded.summary(),
        n: g.n(),
        m: g.m(),
        components,
    };
    check_accepted(&file, kv, &c);
}

/// Including the files with ignored tags (`FIX`, ...), which `sesync_std`'s first pass (`count`
/// in std-adapter/src/lib.rs) once stopped at, sizing the buffers from the lines before them.
#[test]
fn accepted_files_read_through_sesync_std() {
    for r in catalogue() {
        if let Expect::Accept(kv) = &r.expect {
            check_std_accepted(&bad_dir().join(&r.file), kv);
        }
    }
}

/// Endless edge lines `EDGE_SE2 k k+1 ...`, `limit` of them.
struct EndlessChain {
    next: u64,
    limit: u64,
    pending: Vec<u8>,
    served: usize,
}

impl ErrorType for EndlessChain {
    type Error = core::convert::Infallible;
}

impl Read for EndlessChain {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        if self.pending.is_empty() && self.next < self.limit {
            let k = self.next;
            self.pending = format!("EDGE_SE2 {k} {} 1 0 0 1 0 0 1 0 1\n", k + 1).into_bytes();
            self.next += 1;
        }
        let n = buf.len().min(self.pending.len());
        buf[..n].copy_from_slice(&self.pending[..n]);
        self.pending.drain(..n);
        self.served += n;
        Ok(n)
    }
}

/// Stream ten million chain edges (a file of about 400 MB) into capacity for `edges` edges and
/// `vertices` vertices: the error, and the bytes the reader consumed.
fn stream_huge_chain(edges: usize, vertices: usize) -> (ParseError, usize) {
    let mut src = EndlessChain {
        next: 0,
        limit: 10_000_000,
        pending: Vec::new(),
        served: 0,
    };
    let b = Buffers {
        edges,
        vertices,
        line: 64,
    };
    let err = core_read_from(&mut src, b).unwrap_err();
    (err, src.served)
}

/// A huge file overflows capacity: the reader stops at the first line past it, having read only
/// that far.
#[test]
fn a_huge_stream_overflows_capacity_at_the_first_line_past_it() {
    let capacity =
        |buffer, capacity| ParseErrorKind::Graph(GraphError::Capacity { buffer, capacity });
    let (err, served) = stream_huge_chain(10_000, 20_000);
    assert_eq!(
        err,
        ParseError {
            line: 10_001,
            kind: capacity(Buffer::Edges, 10_000)
        }
    );
    assert!(served < 10_002 * 48, "{served} bytes read");
    // Vertex capacity runs out first when it is the smaller one (line k brings vertex k).
    let (err, _) = stream_huge_chain(20_000, 5_000);
    assert_eq!(
        err,
        ParseError {
            line: 5_000,
            kind: capacity(Buffer::Vertices, 5_000)
        }
    );
}

/// The `sesync` binary: `$SESYNC_BIN`, else beside this test executable's `deps/` directory.
fn sesync_binary() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("SESYNC_BIN") {
        return Some(PathBuf::from(p));
    }
    let exe = std::env::current_exe().ok()?;
    let profile_dir = exe.parent()?.parent()?;
    let bin = profile_dir.join(format!("sesync{}", std::env::consts::EXE_SUFFIX));
    bin.is_file().then_some(bin)
}

fn sesync_or_skip() -> Option<PathBuf> {
    let bin = sesync_binary();
    match &bin {
        Some(b) => println!("CLI checks use {}", b.display()),
        None if std::env::var("CI").as_deref() == Ok("true") => {
            panic!("the sesync binary was not found beside this test (build the workspace, or set SESYNC_BIN)")
        }
        None => println!(
            "SKIPPED: the sesync binary was not found (cargo build --release -p sesync-std, or set SESYNC_BIN)"
        ),
    }
    bin
}

#[test]
fn the_cli_exits_2_with_one_line_for_every_bad_file() {
    let Some(bin) = sesync_or_skip() else {
        return;
    };
    let mut checked = 0;
    for r in catalogue().into_iter().filter(|r| r.roomy) {
        let Expect::Error { line, .. } = &r.expect else {
            continue;
        };
        let path = bad_dir().join(&r.file);
        for cmd in [&["info"][..], &["solve", "--json"][..]] {
            let out = Command::new(&bin)
                .arg(cmd[0])
                .arg(&path)
                .args(&cmd[1..])
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{} {cmd:?}: {err}", r.file);
            assert!(out.stdout.is_empty(), "{} {cmd:?}", r.file);
            assert_eq!(err.lines().count(), 1, "{} {cmd:?}: {err}", r.file);
            let prefix = match line {
                0 => format!("{}: ", path.display()),
                l => format!("{}:{l}: ", path.display()),
            };
            assert!(err.starts_with(&prefix), "{} {cmd:?}: {err}", r.file);
            checked += 1;
        }
    }
    println!("{checked} CLI runs on bad files, all exit 2 with one line");
}

#[test]
fn the_cli_solves_accepted_files() {
    let Some(bin) = sesync_or_skip() else {
        return;
    };
    for r in catalogue() {
        let Expect::Accept(kv) = &r.expect else {
            continue;
        };
        let path = bad_dir().join(&r.file);
        let out = Command::new(&bin)
            .arg("solve")
            .arg(&path)
            .arg("--json")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{}: {err}", r.file);
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert!(v["certified"].as_bool().unwrap(), "{}: {v}", r.file);
        // The reader's warnings (coupling and ignored tags) are counted in `warnings`, and said
        // once per kind on stderr.
        let count = |key: &str| {
            kv.iter().find(|(k, _)| k == key).map_or(0, |(_, v)| {
                v.split('@').next().unwrap().parse::<u64>().unwrap()
            })
        };
        let warnings = count("coupling") + count("ignored");
        assert_eq!(v["warnings"].as_u64(), Some(warnings), "{}: {v}", r.file);
        let kinds = (count("coupling") > 0) as usize + (count("ignored") > 0) as usize;
        let said = err.lines().filter(|l| l.contains("warning")).count();
        assert_eq!(said, kinds, "{}: {err}", r.file);
    }
}
