//! Thread pools: every parallel section runs inside a rayon pool of the requested size, so
//! `--jobs` is honoured, and results never depend on it (work is split by index, not by thread).

use crate::error::{Error, Result};

/// Runs `work` in a rayon pool of `jobs` threads (0 = rayon's default).
pub fn install<T: Send>(jobs: usize, work: impl FnOnce() -> Result<T> + Send) -> Result<T> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::Other(format!("cannot start {jobs} worker threads: {e}")))?;
    pool.install(work)
}
