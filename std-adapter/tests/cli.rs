//! Runs the `sesync` binary on small files written to a temporary directory.

mod common;

use std::path::PathBuf;
use std::process::{Command, Output};

/// A fresh directory for `test`, removed when it passes.
fn temp_dir(test: &str) -> common::TempDir {
    common::TempDir::new("sesync-cli", test)
}

fn sesync(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sesync"))
        .args(args)
        .output()
        .unwrap()
}

/// Two components: a triangle 0-1-2 and an edge 10-11; one unknown tag (a landmark), a comment
/// and a blank line.
const VALID: &str = "\
# test graph
VERTEX_SE2 0 0 0 0
EDGE_SE2 0 1 1 0 0 4 1 0 2 0 7
EDGE_SE2 1 2 1 0 0 10 0 0 10 0 100

VERTEX_XY 7 1 2
EDGE_SE2 2 0 1 0 0 10 0 0 10 0 100
EDGE_SE2 10 11 1 0 0 10 0 0 10 0 3
";

#[test]
fn info_json_reports_sizes_components_weights_and_skips() {
    let dir = temp_dir("json");
    let file = dir.join("g.g2o");
    std::fs::write(&file, VALID).unwrap();
    let out = sesync(&[
        "info".as_ref(),
        file.as_os_str(),
        "--json".as_ref(),
        "--skip-unknown".as_ref(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["d"], 2);
    assert_eq!(v["poses"], 5);
    assert_eq!(v["edges"], 4);
    assert_eq!(v["components"], 2);
    assert_eq!(v["skipped"], 1);
    assert_eq!(v["blank_lines"], 1);
    assert_eq!(v["comment_lines"], 1);
    assert_eq!(v["kappa_min"], 3.0);
    assert_eq!(v["kappa_max"], 100.0);
    // Edge 0 has tau = 2 / tr([[4,1],[1,2]]^-1) = 7/3; the others 10.
    let tau_min = v["tau_min"].as_f64().unwrap();
    assert!((tau_min - 7.0 / 3.0).abs() < 1e-14, "{tau_min}");
    assert_eq!(v["tau_max"], 10.0);
}

#[test]
fn info_text_and_unknown_tag_without_skip() {
    let dir = temp_dir("text");
    let file = dir.join("g.g2o");
    std::fs::write(&file, VALID).unwrap();
    let out = sesync(&["info".as_ref(), file.as_os_str(), "--skip-unknown".as_ref()]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("dimension: 2\n"), "{text}");
    assert!(text.contains("poses: 5\n"), "{text}");
    assert!(text.contains("edges: 4\n"), "{text}");
    assert!(text.contains("connected components: 2\n"), "{text}");
    assert!(text.contains("1 skipped unknown"), "{text}");
    // Without --skip-unknown the landmark line is an error on line 6.
    let out = sesync(&["info".as_ref(), file.as_os_str()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with(&format!("{}:6: unknown tag", file.display())),
        "{err}"
    );
}

#[test]
fn malformed_file_exits_2_with_file_and_line() {
    let dir = temp_dir("bad");
    let file = dir.join("bad.g2o");
    std::fs::write(
        &file,
        "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n\nEDGE_SE2 1 2 1 0 0 1 0 0 1 0 nan\n",
    )
    .unwrap();
    let out = sesync(&["info".as_ref(), file.as_os_str()]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(
        err.trim_end(),
        format!("{}:3: field 11 is NaN or infinite", file.display())
    );
    assert!(out.stdout.is_empty());
}

#[test]
fn missing_empty_and_binary_files_exit_2_without_panicking() {
    let dir = temp_dir("odd");
    let missing = dir.join("missing.g2o");
    let out = sesync(&["info".as_ref(), missing.as_os_str()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.starts_with(&format!("{}: cannot read", missing.display())),
        "{err}"
    );

    let empty = dir.join("empty.g2o");
    std::fs::write(&empty, "").unwrap();
    let out = sesync(&["info".as_ref(), empty.as_os_str(), "--json".as_ref()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.trim_end(), format!("{}: no edges", empty.display()));

    let binary = dir.join("binary.g2o");
    // Starts with a byte that is not text, then pseudo-random bytes.
    let bytes: Vec<u8> = std::iter::once(0xfe)
        .chain((0..4096u32).map(|k| (k.wrapping_mul(2654435761) >> 13) as u8))
        .collect();
    std::fs::write(&binary, bytes).unwrap();
    let out = sesync(&["info".as_ref(), binary.as_os_str()]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.starts_with(&format!("{}:1: ", binary.display())),
        "{err}"
    );
}

#[test]
fn usage_errors_exit_2() {
    let out = sesync(&["frobnicate".as_ref()]);
    assert_eq!(out.status.code(), Some(2));
    let out = sesync(&["info".as_ref()]);
    assert_eq!(out.status.code(), Some(2));
}

/// `--preconditioner` reaches the solver: each certifies the fixture, with different work.
#[test]
fn preconditioner_flag_selects_the_preconditioner() {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fixtures/grid2d_s8.g2o");
    let mut hvps = Vec::new();
    for p in ["cholesky", "jacobi", "identity"] {
        let args = [
            "solve".as_ref(),
            file.as_os_str(),
            "--json".as_ref(),
            "--preconditioner".as_ref(),
            p.as_ref(),
        ];
        let out = sesync(&args);
        assert_eq!(out.status.code(), Some(0), "{p}");
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["status"], "globally_optimal", "{p}");
        hvps.push(v["hvps"].as_u64().unwrap());
    }
    assert!(hvps[0] < hvps[1] && hvps[0] < hvps[2], "{hvps:?}");
    let out = sesync(&[
        "solve".as_ref(),
        file.as_os_str(),
        "--preconditioner".as_ref(),
        "lu".as_ref(),
    ]);
    assert_eq!(out.status.code(), Some(2));
}

/// Accepted with a warning: a `FIX` line (the gauge is free in SE-Sync) is skipped without
/// `--skip-unknown`, warned about once on stderr with its line, and counted in `--json`.
#[test]
fn fix_lines_are_skipped_with_one_warning() {
    let dir = temp_dir("fix");
    let file = dir.join("fix.g2o");
    std::fs::write(
        &file,
        "EDGE_SE2 0 1 1 0 0 10 0 0 10 0 100\nFIX 0\nEDGE_SE2 1 2 1 0 0 10 0 0 10 0 100\n",
    )
    .unwrap();
    let out = sesync(&["solve".as_ref(), file.as_os_str(), "--json".as_ref()]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["warnings"], 1);
    assert_eq!(v["edges"], 2);
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("warning") && err.contains("line 2"), "{err}");
}
