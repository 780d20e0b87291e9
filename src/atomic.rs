//! Atomic writes: every artefact is written to a temporary file in its own directory, flushed,
//! then renamed over the destination, so an interrupted run never leaves a half-written file
//! under a final name.
//!
//! Temporary files are named `.shoal-tmp-<pid>-<random>` and listed while they live, so that
//! the signal watcher ([`crate::interrupt`], with which the first temporary registers
//! [`remove_live_temporaries`]) can remove them before the process ends.

use crate::error::{Error, Result};
use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Paths of the temporary files this process holds now.
static LIVE: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());
/// [`remove_live_temporaries`] registered with the signal watcher.
static CLEANUP: std::sync::Once = std::sync::Once::new();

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
    CLEANUP.call_once(|| crate::interrupt::register_cleanup(remove_live_temporaries));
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

/// A temporary file younger than this is never swept, whatever its pid says: on a filesystem
/// shared by several hosts, its pid may belong to a live process on another host.
pub const SWEEP_MIN_AGE: std::time::Duration = std::time::Duration::from_secs(60);

/// Whether a file name is one of shoal's temporaries left by a process that is gone:
/// `.shoal-tmp-<pid>-...` whose pid is not alive on this host, or, with `legacy`, the
/// `.tmpXXXXXX` / `.tmp-...` names of versions before the pid was recorded.
fn is_stale_temporary(name: &str, legacy: bool) -> bool {
    if let Some(rest) = name.strip_prefix(".shoal-tmp-") {
        let Some((pid, _)) = rest.split_once('-') else { return false };
        let Ok(pid) = pid.parse::<u32>() else { return false };
        return pid != std::process::id() && !process_alive(pid);
    }
    // tempfile's default names: `.tmp` and 6 alphanumeric characters.
    let old_default = name.len() == 10
        && name.starts_with(".tmp")
        && name[4..].bytes().all(|b| b.is_ascii_alphanumeric());
    legacy && (old_default || name.starts_with(".tmp-"))
}

/// Whether a process with this pid runs on this host (a pid we may not signal is alive).
fn process_alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else { return false };
    #[cfg(unix)]
    {
        // SAFETY: signal 0 checks for existence only and sends nothing.
        let r = unsafe { libc::kill(pid, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// Removes the stale temporaries (see [`is_stale_temporary`]) that shoal left in `dir` (and its
/// subfolders when `recursive`) when a process was killed before it could clean up (`kill -9`,
/// power loss), returning the paths removed. `legacy` also removes the names of older versions;
/// only for folders that shoal owns (`derived/`), since other programs use them too. Files
/// modified in the last [`SWEEP_MIN_AGE`] are kept. Errors are ignored: a sweep is tidying, and
/// must never stop a run.
pub fn sweep_stale_temporaries(dir: &Path, recursive: bool, legacy: bool) -> Vec<PathBuf> {
    let mut removed = Vec::new();
    let mut stack = vec![(dir.to_path_buf(), 0usize)];
    while let Some((dir, depth)) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for entry in entries.flatten() {
            let Ok(kind) = entry.file_type() else { continue };
            let path = entry.path();
            if kind.is_dir() && recursive && depth < 8 {
                stack.push((path, depth + 1));
                continue;
            }
            if !kind.is_file() {
                continue;
            }
            let name = entry.file_name();
            let Some(name) = name.to_str() else { continue };
            if !is_stale_temporary(name, legacy) {
                continue;
            }
            let old_enough = entry
                .metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age >= SWEEP_MIN_AGE);
            if old_enough && std::fs::remove_file(&path).is_ok() {
                removed.push(path);
            }
        }
    }
    removed.sort();
    removed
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

    #[cfg(unix)]
    #[test]
    fn artefacts_follow_the_umask() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        // SAFETY: umask only changes this process's file creation mask.
        let old = unsafe { libc::umask(0o022) };
        write_atomic(&p, b"x").unwrap();
        let with_022 = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        unsafe { libc::umask(0o027) };
        write_atomic(&p, b"y").unwrap();
        let with_027 = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        unsafe { libc::umask(old) };
        assert_eq!((with_022, with_027), (0o644, 0o640));
    }

    #[test]
    fn sweep_removes_old_temporaries_of_dead_processes_only() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("clean");
        std::fs::create_dir_all(&sub).unwrap();
        // A pid above the kernel's limit (4194304) is never alive.
        let dead = sub.join(".shoal-tmp-4999999-abc.csv");
        let mine = sub.join(format!("{}x", temporary_prefix()));
        let legacy = sub.join(".tmpAb12Cd");
        let other = sub.join(".tmp-not-ours.txt.swp");
        let fresh_dead = dir.path().join(".shoal-tmp-4999998-new");
        let keep = sub.join("trial.csv");
        let hour_ago = std::time::SystemTime::now() - std::time::Duration::from_secs(3600);
        for p in [&dead, &mine, &legacy, &other, &fresh_dead, &keep] {
            std::fs::write(p, b"partial").unwrap();
            if p != &fresh_dead {
                std::fs::File::options()
                    .write(true)
                    .open(p)
                    .unwrap()
                    .set_modified(hour_ago)
                    .unwrap();
            }
        }
        assert_eq!(sweep_stale_temporaries(dir.path(), true, false), vec![dead.clone()]);
        assert_eq!(sweep_stale_temporaries(dir.path(), true, true), vec![other, legacy]);
        assert!(mine.exists() && keep.exists() && fresh_dead.exists() && !dead.exists());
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
