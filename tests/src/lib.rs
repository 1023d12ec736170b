//! Shared helpers for the cross-crate tests.

use std::path::{Path, PathBuf};

/// The benchmark datasets: `$SESYNC_DATASETS`, else `../shared/datasets` beside the workspace root.
/// `None` when the directory does not exist: the test then skips, saying why; under `CI=true`
/// (where a skip would leave the run green without testing anything) it panics instead.
pub fn datasets_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("SESYNC_DATASETS") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/datasets"),
    };
    if dir.is_dir() {
        return Some(dir);
    }
    skip_unless_ci(&format!(
        "no datasets directory at {} (set SESYNC_DATASETS)",
        dir.display()
    ));
    None
}

/// The `.g2o` files of a directory, sorted by name.
pub fn g2o_files(dir: &Path) -> Vec<PathBuf> {
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "g2o"))
        .collect();
    files.sort();
    files
}

/// Whether this run is CI (`CI=true`), where a test must fail rather than skip.
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true")
}

/// Reports a skipped test: prints the reason, or panics with it under `CI=true`.
pub fn skip_unless_ci(reason: &str) {
    skip_or_fail(reason, in_ci());
}

/// [`skip_unless_ci`] with the CI decision given.
fn skip_or_fail(reason: &str, ci: bool) {
    if ci {
        panic!("CI=true and a required input is missing: {reason}");
    }
    eprintln!("skipping: {reason}");
}

#[cfg(test)]
mod tests {
    #[test]
    #[should_panic(expected = "CI=true and a required input is missing: no datasets")]
    fn a_missing_input_fails_under_ci() {
        super::skip_or_fail("no datasets directory at /nonexistent", true);
    }

    #[test]
    fn a_missing_input_skips_outside_ci() {
        super::skip_or_fail("no datasets directory at /nonexistent", false);
    }
}

pub mod dense;
pub mod drive;
pub mod random;
/// The interior-point SDP reference (Clarabel + system OpenBLAS): `--features sdp`.
#[cfg(feature = "sdp")]
pub mod sdp;
