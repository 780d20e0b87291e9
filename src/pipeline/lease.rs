//! Safe concurrency between shoal processes working on one project, on one machine or on nodes
//! that share a filesystem (NFS, Lustre mounted with `flock`):
//!
//! - every read-modify-write of `derived/shoal.lock` happens under an exclusive `flock` on
//!   `derived/shoal.lock.flock` ([`exclusive`]);
//! - a unit being run holds a lease, `derived/leases/<unit>.lease`, naming the holder's pid and
//!   host ([`try_acquire`]). Other processes wait for it or skip it. A lease whose holder is dead
//!   is taken over: on the same host when its pid no longer exists, on any host when its file has
//!   not been touched for [`EXPIRY`] (a thread of the holder touches it every [`HEARTBEAT`]),
//!   because a pid cannot be checked from another node.

use super::UnitId;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, Once};
use std::time::{Duration, SystemTime};

/// How often a holder touches its leases.
pub const HEARTBEAT: Duration = Duration::from_secs(10);
/// A lease untouched for this long belongs to a dead holder (on another node, or a pid reused).
pub const EXPIRY: Duration = Duration::from_secs(60);

/// `flock` excludes open files, fcntl emulations of it (NFS) exclude processes: this mutex
/// also excludes the threads of one process.
static IN_PROCESS: Mutex<()> = Mutex::new(());

/// An exclusive lock on the project's lock file, released on drop.
pub struct ProjectLock {
    _file: File,
    _guard: MutexGuard<'static, ()>,
}

/// The file beside `lock_path` that [`exclusive`] locks.
pub fn flock_path(lock_path: &Path) -> PathBuf {
    let mut name = lock_path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".flock");
    lock_path.with_file_name(name)
}

/// Takes the exclusive lock beside `lock_path` (`derived/shoal.lock`), waiting for it.
pub fn exclusive(lock_path: &Path) -> Result<ProjectLock> {
    let guard = IN_PROCESS.lock().unwrap_or_else(|e| e.into_inner());
    let path = flock_path(lock_path);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| Error::io(&path, e))?;
    loop {
        // SAFETY: flock on a descriptor this function owns.
        let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX) };
        if rc == 0 {
            break;
        }
        let err = std::io::Error::last_os_error();
        if err.kind() != std::io::ErrorKind::Interrupted {
            return Err(Error::io(&path, err));
        }
    }
    Ok(ProjectLock { _file: file, _guard: guard })
}

/// Who holds a lease.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Holder {
    /// The unit.
    pub unit: String,
    /// Process id.
    pub pid: u32,
    /// Host name.
    pub host: String,
    /// When the lease was taken (seconds since the epoch).
    pub started_unix: u64,
}

impl std::fmt::Display for Holder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "pid {} on {}", self.pid, self.host)
    }
}

/// This machine's host name.
pub fn host_name() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: the buffer is valid for its length; gethostname NUL-terminates within it or
    // truncates, and the last byte stays 0.
    let rc = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len() - 1) };
    if rc != 0 {
        return "unknown-host".into();
    }
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    String::from_utf8_lossy(&buf[..end]).into_owned()
}

fn now_unix() -> u64 {
    SystemTime::now().duration_since(SystemTime::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0)
}

fn ours() -> Holder {
    Holder { unit: String::new(), pid: std::process::id(), host: host_name(), started_unix: 0 }
}

/// The lease file of `unit` under `derived`.
pub fn lease_path(derived: &Path, unit: &str) -> PathBuf {
    derived.join("leases").join(format!("{}.lease", unit.replace('/', ".")))
}

/// Whether the process `pid` exists on this machine.
fn pid_alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else { return false };
    // SAFETY: signal 0 only checks that the process exists.
    let rc = unsafe { libc::kill(pid, 0) };
    rc == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// The live holder of the lease at `path`, or None when there is none or it is dead.
fn live_holder(path: &Path) -> Option<Holder> {
    let bytes = std::fs::read(path).ok()?;
    // An unreadable lease (a holder killed while writing it is impossible: it is written
    // atomically) is treated as dead.
    let holder: Holder = serde_json::from_slice(&bytes).ok()?;
    let age = std::fs::metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| SystemTime::now().duration_since(t).ok())
        .unwrap_or_default();
    if age > EXPIRY {
        return None;
    }
    let me = ours();
    if holder.host == me.host && !pid_alive(holder.pid) {
        return None;
    }
    Some(holder)
}

/// The leases this process holds (for the heartbeat and for cleanup at a signal).
static HELD: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
static HEARTBEAT_THREAD: Once = Once::new();
/// [`release_all_held`] registered with the signal watcher.
static CLEANUP: Once = Once::new();

fn held() -> MutexGuard<'static, Vec<PathBuf>> {
    HELD.lock().unwrap_or_else(|e| e.into_inner())
}

fn start_heartbeat() {
    HEARTBEAT_THREAD.call_once(|| {
        let _ = std::thread::Builder::new().name("shoal-leases".into()).spawn(|| loop {
            std::thread::sleep(HEARTBEAT);
            let paths = held().clone();
            for p in paths {
                if let Ok(f) = std::fs::OpenOptions::new().write(true).open(&p) {
                    let _ = f.set_modified(SystemTime::now());
                }
            }
        });
    });
}

/// A lease held by this process; released (its file removed) on drop.
#[derive(Debug)]
pub struct Lease {
    path: PathBuf,
    lock_path: PathBuf,
}

/// The outcome of [`try_acquire`].
#[derive(Debug)]
pub enum Acquired {
    /// This process now holds the unit.
    Taken(Lease),
    /// Another live process holds it.
    HeldBy(Holder),
}

/// Takes the lease of `unit` unless a live process holds it. `lock_path` is the project's
/// `derived/shoal.lock`; the lease goes to `derived/leases/`. A dead holder's lease is taken over
/// (with a message), so that the unit resumes from its checkpoint.
pub fn try_acquire(lock_path: &Path, unit: &UnitId) -> Result<Acquired> {
    let derived = lock_path.parent().unwrap_or(Path::new("."));
    let path = lease_path(derived, &unit.to_string());
    let _lock = exclusive(lock_path)?;
    if let Some(holder) = live_holder(&path) {
        return Ok(Acquired::HeldBy(holder));
    }
    if let Ok(bytes) = std::fs::read(&path) {
        if let Ok(dead) = serde_json::from_slice::<Holder>(&bytes) {
            eprintln!("{unit}: taking over the lease of {dead}, which is no longer running");
        }
    }
    let me = Holder { unit: unit.to_string(), started_unix: now_unix(), ..ours() };
    let json = serde_json::to_vec_pretty(&me).map_err(|e| Error::Other(e.to_string()))?;
    CLEANUP.call_once(|| crate::interrupt::register_cleanup(release_all_held));
    crate::atomic::write_atomic(&path, &json)?;
    held().push(path.clone());
    start_heartbeat();
    Ok(Acquired::Taken(Lease { path, lock_path: lock_path.to_path_buf() }))
}

/// The live holder of `unit`'s lease, if any (for `shoal status` and `shoal slurm status`).
pub fn holder(lock_path: &Path, unit: &UnitId) -> Option<Holder> {
    let derived = lock_path.parent().unwrap_or(Path::new("."));
    live_holder(&lease_path(derived, &unit.to_string()))
}

/// Waits until no live process holds `unit`'s lease.
pub fn wait_until_free(lock_path: &Path, unit: &UnitId) {
    let derived = lock_path.parent().unwrap_or(Path::new("."));
    let path = lease_path(derived, &unit.to_string());
    let mut delay = Duration::from_millis(50);
    while live_holder(&path).is_some() {
        std::thread::sleep(delay);
        delay = (delay * 2).min(Duration::from_millis(500));
    }
}

fn remove_if_ours(path: &Path) {
    let me = ours();
    let mine = std::fs::read(path)
        .ok()
        .and_then(|b| serde_json::from_slice::<Holder>(&b).ok())
        .is_some_and(|h| h.pid == me.pid && h.host == me.host);
    if mine {
        let _ = std::fs::remove_file(path);
    }
}

impl Drop for Lease {
    fn drop(&mut self) {
        held().retain(|p| p != &self.path);
        match exclusive(&self.lock_path) {
            Ok(_lock) => remove_if_ours(&self.path),
            Err(_) => remove_if_ours(&self.path),
        }
    }
}

/// Removes every lease this process holds, without waiting for the project lock: called when a
/// signal ends the process, so that others need not wait for the expiry.
pub fn release_all_held() {
    let paths = std::mem::take(&mut *held());
    for p in paths {
        remove_if_ours(&p);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(text: &str) -> UnitId {
        text.parse().unwrap()
    }

    #[test]
    fn a_held_lease_is_refused_and_free_again_after_release() {
        let dir = tempfile::tempdir().unwrap();
        let lock = dir.path().join("derived").join("shoal.lock");
        let first = match try_acquire(&lock, &id("calibrate/cma-es/run-1")).unwrap() {
            Acquired::Taken(l) => l,
            Acquired::HeldBy(h) => panic!("held by {h}"),
        };
        match try_acquire(&lock, &id("calibrate/cma-es/run-1")).unwrap() {
            Acquired::HeldBy(h) => assert_eq!(h.pid, std::process::id()),
            Acquired::Taken(_) => panic!("a held lease was given twice"),
        }
        assert!(matches!(
            try_acquire(&lock, &id("calibrate/cma-es/run-10")).unwrap(),
            Acquired::Taken(_)
        ));
        drop(first);
        assert!(holder(&lock, &id("calibrate/cma-es/run-1")).is_none());
        assert!(matches!(
            try_acquire(&lock, &id("calibrate/cma-es/run-1")).unwrap(),
            Acquired::Taken(_)
        ));
    }

    #[test]
    fn a_dead_holders_lease_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        let lock = dir.path().join("derived").join("shoal.lock");
        // A child that has exited: its pid is dead.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        let dead = Holder { unit: "clean".into(), pid, host: host_name(), started_unix: 0 };
        let path = lease_path(&dir.path().join("derived"), "clean");
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, serde_json::to_vec(&dead).unwrap()).unwrap();
        assert!(holder(&lock, &id("clean")).is_none());
        assert!(matches!(try_acquire(&lock, &id("clean")).unwrap(), Acquired::Taken(_)));
    }

    #[test]
    fn a_lease_of_another_host_expires_only_when_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let lock = dir.path().join("derived").join("shoal.lock");
        let other =
            Holder { unit: "metrics".into(), pid: 1, host: "elsewhere".into(), started_unix: 0 };
        let path = lease_path(&dir.path().join("derived"), "metrics");
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, serde_json::to_vec(&other).unwrap()).unwrap();
        assert_eq!(holder(&lock, &id("metrics")), Some(other));
        let old = SystemTime::now() - EXPIRY - Duration::from_secs(5);
        std::fs::OpenOptions::new().write(true).open(&path).unwrap().set_modified(old).unwrap();
        assert!(holder(&lock, &id("metrics")).is_none());
    }
}
