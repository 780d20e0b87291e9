//! `derived/shoal.lock`: per unit of work, its fingerprint, the parameters it read, the hash of
//! every input and output, the profile and the shoal version. A unit is fresh when its
//! fingerprint and every output hash still match.

use crate::atomic::write_json;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Content hash of a file, with the size and modification time at which it was taken, so that an
/// unchanged file need not be read again (as dvc does).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileHash {
    /// blake3 of the content, hex.
    pub blake3: String,
    /// Size in bytes.
    pub size: u64,
    /// Modification time in nanoseconds since the epoch.
    pub mtime_ns: u128,
}

/// What the lock knows of one completed unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UnitRecord {
    /// The stage the unit belongs to.
    pub stage: String,
    /// Version of the stage's code.
    pub version: u32,
    /// Hash of the version, the parameters and the input hashes.
    pub fingerprint: String,
    /// Parameters read, by key path.
    pub params: BTreeMap<String, serde_json::Value>,
    /// Inputs (paths relative to the project root) and their hashes.
    pub inputs: BTreeMap<String, FileHash>,
    /// Outputs and their hashes.
    pub outputs: BTreeMap<String, FileHash>,
    /// Profile in effect when the unit ran.
    pub profile: String,
    /// shoal version that ran it.
    pub shoal_version: String,
    /// Wall-clock seconds the unit took.
    pub seconds: f64,
    /// When it finished (seconds since the epoch).
    pub finished_unix: u64,
}

/// The lock file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Lock {
    /// Units by id (`clean`, `calibrate/cma-es/run-3`, ...), parsed where the file is read: an
    /// unknown id makes the lock invalid, with the id in the message.
    pub units: BTreeMap<super::UnitId, UnitRecord>,
}

impl Lock {
    /// Reads the lock; a missing file is an empty lock.
    pub fn read(path: &Path) -> Result<Lock> {
        match std::fs::read(path) {
            Ok(bytes) => serde_json::from_slice(&bytes).map_err(|e| {
                Error::Other(format!(
                    "{}: the lock file is not valid ({e}); delete it to rebuild every stage",
                    path.display()
                ))
            }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Lock::default()),
            Err(e) => Err(Error::io(path, e)),
        }
    }

    /// Writes the lock atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        write_json(path, self)
    }

    /// Re-reads the lock on disk, applies `change` and writes it back, under an exclusive lock
    /// on the file beside it ([`super::lease::exclusive`]), so that separate processes (e.g.
    /// `shoal calibrate` jobs of an array finishing together) never drop each other's units.
    pub fn update(path: &Path, change: impl FnOnce(&mut Lock)) -> Result<Lock> {
        let _exclusive = super::lease::exclusive(path)?;
        let mut lock = Lock::read(path)?;
        change(&mut lock);
        lock.write(path)?;
        Ok(lock)
    }
}

/// Hashes a file, reusing `previous` when its size and modification time are unchanged.
pub fn hash_file(path: &Path, previous: Option<&FileHash>) -> Result<FileHash> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    let size = meta.len();
    let mtime_ns = meta
        .modified()
        .ok()
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    if let Some(p) = previous {
        if p.size == size && p.mtime_ns == mtime_ns && mtime_ns != 0 {
            return Ok(p.clone());
        }
    }
    let mut hasher = blake3::Hasher::new();
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    hasher.update_reader(file).map_err(|e| Error::io(path, e))?;
    Ok(FileHash { blake3: hasher.finalize().to_hex().to_string(), size, mtime_ns })
}

/// A path relative to `root` with `/` separators, for the lock.
pub fn relative(root: &Path, path: &Path) -> String {
    let rel: PathBuf = path.strip_prefix(root).map(Path::to_path_buf).unwrap_or(path.to_path_buf());
    rel.to_string_lossy().replace('\\', "/")
}
