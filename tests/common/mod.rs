//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The shared real tracking data (`../shared/data` beside the repository).
///
/// Returns `None` (after printing why) when the folder is missing on a user's machine, so the
/// caller can skip; under CI (`CI=true`) a missing folder is a test failure.
pub fn shared_data() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if dir.is_dir() {
        return Some(dir);
    }
    if std::env::var("CI").map(|v| v == "true").unwrap_or(false) {
        panic!("CI=true but the shared tracking data is missing at {}", dir.display());
    }
    eprintln!("skipping: shared tracking data not found at {}", dir.display());
    None
}
