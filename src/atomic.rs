//! Atomic writes: every artefact is written to a temporary file in its own directory, flushed,
//! then renamed over the destination, so an interrupted run never leaves a half-written file
//! under a final name.
//!
//! Temporary files are named `.shoal-tmp-<pid>-<random>` and listed while they live, so that
//! the signal watcher ([`crate::interrupt`]) can remove them before the process ends.

use crate::error::{Error, Result};
use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Paths of the temporary files this process holds now.
static LIVE: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());

/// The name prefix of this process's temporary files.
pub fn temporary_prefix() -> String {
    format!(".shoal-tmp-{}-", std::process::id())
}

/// Removes every temporary file this process still holds (called when a signal ends it).
pub fn remove_live_temporaries() {
    let live = match LIVE.lock() {
        Ok(guard) => guard,
        Err(poisoned) => poisoned.into_inner(),
    };
    for path in live.iter() {
        let _ = std::fs::remove_file(path);
    }
}

/// A temporary file beside its destination, listed in [`LIVE`] until it is persisted or dropped
/// (dropping removes it).
#[derive(Debug)]
pub struct Temporary {
    file: Option<tempfile::NamedTempFile>,
    path: PathBuf,
}

impl Temporary {
    /// The temporary file's path (for writers that take a path).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The open file.
    pub fn as_file(&self) -> &std::fs::File {
        self.file.as_ref().expect("a live temporary holds its file").as_file()
    }

    /// Renames the temporary file over `dest`.
    pub fn persist(mut self, dest: &Path) -> Result<()> {
        let file = self.file.take().expect("a live temporary holds its file");
        let persisted = file.persist(dest).map_err(|e| Error::io(dest, e.error));
        unlist(&self.path);
        persisted.map(|_| ())
    }
}

impl Drop for Temporary {
    fn drop(&mut self) {
        if let Some(file) = self.file.take() {
            drop(file);
            unlist(&self.path);
        }
    }
}

fn unlist(path: &Path) {
    let mut live = match LIVE.lock() {
        Ok(guard) => guard,
        Err(poisoned) => poisoned.into_inner(),
    };
    live.remove(path);
}

/// Writes `bytes` to `path` atomically, creating the parent directory.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes).map_err(|e| Error::io(path, e)))
}

/// Writes `path` atomically through a buffered writer given to `fill`.
pub fn write_atomic_with<F>(path: &Path, fill: F) -> Result<()>
where
    F: FnOnce(&mut dyn Write) -> Result<()>,
{
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let tmp = temporary_beside(dir, "")?;
    {
        let mut w = std::io::BufWriter::new(tmp.as_file());
        fill(&mut w)?;
        w.flush().map_err(|e| Error::io(path, e))?;
    }
    tmp.as_file().sync_all().map_err(|e| Error::io(path, e))?;
    tmp.persist(path)
}

/// A temporary file in `dir` (ending in `suffix`, for writers that pick a format from the
/// name), to be renamed over its destination with `persist`. It gets the usual permissions
/// (tempfile's default is owner-only, wrong for artefacts meant to be shared); the umask applies.
pub fn temporary_beside(dir: &Path, suffix: &str) -> Result<Temporary> {
    let prefix = temporary_prefix();
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(suffix);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut live = match LIVE.lock() {
        Ok(guard) => guard,
        Err(poisoned) => poisoned.into_inner(),
    };
    // Created while the list is locked, so that a signal never finds a file that is not listed.
    let file = builder.tempfile_in(dir).map_err(|e| Error::io(dir, e))?;
    let path = file.path().to_path_buf();
    live.insert(path.clone());
    Ok(Temporary { file: Some(file), path })
}

/// Serialises `value` as pretty JSON to `path`, atomically.
pub fn write_json<T: serde::Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    let bytes = serde_json::to_vec_pretty(value)
        .map_err(|e| Error::Other(format!("{}: cannot serialise: {e}", path.display())))?;
    write_atomic(path, &bytes)
}

/// Reads JSON written by [`write_json`].
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_slice(&bytes).map_err(|e| {
        Error::Data(crate::DataError::line(path, e.line() as u64, format!("invalid JSON: {e}")))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_atomic_replaces_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub/a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = std::fs::read_dir(p.parent().unwrap()).unwrap().collect();
        assert_eq!(names.len(), 1);
    }

    #[test]
    fn failed_fill_leaves_destination_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"keep").unwrap();
        let r = write_atomic_with(&p, |w| {
            w.write_all(b"partial").unwrap();
            Err(Error::Other("boom".into()))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"keep");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn live_temporaries_are_listed_until_persisted_or_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let listed = |p: &Path| LIVE.lock().unwrap().contains(p);
        let a = temporary_beside(dir.path(), ".csv").unwrap();
        let a_path = a.path().to_path_buf();
        assert!(a_path.file_name().unwrap().to_str().unwrap().starts_with(&temporary_prefix()));
        assert!(listed(&a_path));
        a.persist(&dir.path().join("a.csv")).unwrap();
        assert!(!listed(&a_path));
        let b = temporary_beside(dir.path(), "").unwrap();
        let b_path = b.path().to_path_buf();
        drop(b);
        assert!(!listed(&b_path) && !b_path.exists());
    }
}
