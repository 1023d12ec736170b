//! Shared by the integration tests: a temporary directory that is removed when the test passes.

use std::path::PathBuf;

/// A fresh directory under the system temp dir, unique per test and process, removed on drop
/// unless the test is panicking (so a failure leaves its files to look at).
pub struct TempDir(PathBuf);

impl TempDir {
    /// `<temp>/<prefix>-<pid>-<test>`, emptied first.
    pub fn new(prefix: &str, test: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("{prefix}-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }
}

impl std::ops::Deref for TempDir {
    type Target = PathBuf;
    fn deref(&self) -> &PathBuf {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}
