//! The core's top-level modules form a DAG: this test reads core/src/**/*.rs, collects every
//! `crate::X` reference (in `use` lines and in paths, `use crate::{X, Y}` groups included; comments
//! ignored) as an edge from the file's top-level module to X, prints the edges, and fails on a cycle.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

type Graph = BTreeMap<String, BTreeSet<String>>;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The source without comments (line comments, doc comments and block comments).
fn strip_comments(src: &str) -> String {
    let mut out = String::with_capacity(src.len());
    let b = src.as_bytes();
    let (mut i, mut in_str) = (0, false);
    while i < b.len() {
        if in_str {
            if b[i] == b'\\' {
                out.push_str(&src[i..(i + 2).min(b.len())]);
                i += 2;
                continue;
            }
            if b[i] == b'"' {
                in_str = false;
            }
        } else if b[i] == b'"' {
            in_str = true;
        } else if src[i..].starts_with("//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
            continue;
        } else if src[i..].starts_with("/*") {
            let end = src[i + 2..].find("*/").map_or(b.len(), |k| i + 2 + k + 2);
            i = end;
            continue;
        }
        let c = src[i..].chars().next().unwrap();
        out.push(c);
        i += c.len_utf8();
    }
    out
}

fn ident_at(s: &str) -> &str {
    let end = s
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    &s[..end]
}

/// The top-level modules named right after `crate::`, including those of a `crate::{..}` group.
fn crate_refs(code: &str) -> BTreeSet<String> {
    let mut refs = BTreeSet::new();
    let mut rest = code;
    while let Some(k) = rest.find("crate::") {
        // `$crate::` and `xcrate::` are other things.
        let before = rest[..k].chars().next_back();
        rest = &rest[k + "crate::".len()..];
        if before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_' || c == '$') {
            continue;
        }
        let rest_trim = rest.trim_start();
        if let Some(group) = rest_trim.strip_prefix('{') {
            // Top-level names of the group: the identifiers at brace depth 0.
            let (mut depth, mut at_name) = (0usize, true);
            for (p, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => at_name = true,
                    c if at_name && depth == 0 && (c.is_ascii_alphabetic() || c == '_') => {
                        refs.insert(ident_at(&group[p..]).to_string());
                        at_name = false;
                    }
                    _ => {}
                }
            }
        } else {
            let name = ident_at(rest_trim);
            if !name.is_empty() {
                refs.insert(name.to_string());
            }
        }
    }
    refs
}

/// The top-level module a file of `src` belongs to (`lib` for the crate root).
fn top_module(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap();
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

fn module_graph() -> Graph {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut modules = BTreeSet::new();
    for f in &files {
        modules.insert(top_module(&src, f));
    }
    modules.remove("lib");
    let mut graph: Graph = modules
        .iter()
        .map(|m| (m.clone(), BTreeSet::new()))
        .collect();
    for f in &files {
        let from = top_module(&src, f);
        if from == "lib" {
            continue;
        }
        let code = strip_comments(&fs::read_to_string(f).unwrap());
        for to in crate_refs(&code) {
            // Items of the crate root (e.g. `crate::Arena`) are re-exports, not modules.
            if to != from && modules.contains(&to) {
                graph.get_mut(&from).unwrap().insert(to);
            }
        }
    }
    graph
}

/// A cycle of the graph, if it has one (depth-first search; the path from the repeated node).
fn find_cycle(graph: &Graph) -> Option<Vec<String>> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        Open,
        Done,
    }
    fn visit(
        g: &Graph,
        m: &str,
        marks: &mut BTreeMap<String, Mark>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        marks.insert(m.to_string(), Mark::Open);
        path.push(m.to_string());
        for to in &g[m] {
            match marks[to.as_str()] {
                Mark::Open => {
                    let start = path.iter().position(|p| p == to).unwrap();
                    let mut cycle = path[start..].to_vec();
                    cycle.push(to.clone());
                    return Some(cycle);
                }
                Mark::New => {
                    if let Some(c) = visit(g, to, marks, path) {
                        return Some(c);
                    }
                }
                Mark::Done => {}
            }
        }
        path.pop();
        marks.insert(m.to_string(), Mark::Done);
        None
    }
    let mut marks: BTreeMap<String, Mark> = graph.keys().map(|k| (k.clone(), Mark::New)).collect();
    for m in graph.keys() {
        if marks[m.as_str()] == Mark::New {
            if let Some(c) = visit(graph, m, &mut marks, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

fn edges_text(graph: &Graph) -> String {
    let mut s = String::new();
    for (from, tos) in graph {
        let list: Vec<&str> = tos.iter().map(String::as_str).collect();
        s.push_str(&format!("  {from} -> {}\n", list.join(", ")));
    }
    s
}

#[test]
fn core_modules_have_no_import_cycle() {
    let graph = module_graph();
    let edges = edges_text(&graph);
    println!("use crate:: edges between the core's top-level modules:\n{edges}");
    // The scan must see the pipeline, or a broken parser would pass vacuously.
    for (from, to) in [
        ("solver", "staircase"),
        ("solver", "problem"),
        ("translations", "matrices"),
        ("trust_region", "stiefel"),
    ] {
        assert!(
            graph.get(from).is_some_and(|t| t.contains(to)),
            "expected edge {from} -> {to} not found; edges:\n{edges}"
        );
    }
    if let Some(cycle) = find_cycle(&graph) {
        panic!(
            "import cycle between core modules: {}\nedges:\n{edges}",
            cycle.join(" -> ")
        );
    }
}

#[test]
fn reference_parser_sees_groups_and_skips_comments() {
    let code = strip_comments(
        "use crate::{a::X, b, c::{d, e}};\n// crate::f\n/* crate::g */\nlet s = \"//\"; crate::h::y();\n$crate::i",
    );
    let refs: Vec<String> = crate_refs(&code).into_iter().collect();
    assert_eq!(refs, ["a", "b", "c", "h"]);
}
