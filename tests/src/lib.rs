//! Shared helpers for the cross-crate tests.

use std::path::PathBuf;

/// The benchmark datasets: `$SESYNC_DATASETS`, else `../shared/datasets` beside the workspace root;
/// `None` (tests then skip) when the directory does not exist.
pub fn datasets_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("SESYNC_DATASETS") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/datasets"),
    };
    dir.is_dir().then_some(dir)
}

pub mod dense;
pub mod random;
/// The interior-point SDP reference (Clarabel + system OpenBLAS): `--features sdp`.
#[cfg(feature = "sdp")]
pub mod sdp;
