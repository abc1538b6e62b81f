//! Helpers shared by the unit tests.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, Ordering};

/// A unique path in the temp dir, removed on drop.
pub struct TempPath(pub PathBuf);

impl TempPath {
    /// `mimic-<tag>-<pid>-<n>.<ext>` in the temp dir.
    pub fn with_ext(tag: &str, ext: &str) -> TempPath {
        static N: AtomicU32 = AtomicU32::new(0);
        TempPath(std::env::temp_dir().join(format!(
            "mimic-{tag}-{}-{}.{ext}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        )))
    }

    /// An `.mcap` path.
    pub fn new(tag: &str) -> TempPath {
        Self::with_ext(tag, "mcap")
    }
}

impl Drop for TempPath {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}
