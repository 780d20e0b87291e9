//! Interruption by signals: SIGINT (Ctrl-C), SIGTERM (`kill`, Slurm at the time limit) and
//! SIGUSR1 (Slurm's warning before the limit, `sbatch --signal=B:USR1@<grace>`).
//!
//! Nothing runs inside a signal handler: [`install`] starts a watcher thread (signal-hook's
//! iterator) that records the signal. Work that can stop cleanly, a calibration that writes a
//! checkpoint between batches, holds a [`Cooperation`] guard and polls [`requested`]; it then
//! returns [`crate::Error::Interrupted`] and the binary exits with [`Signal::exit_code`].
//! When no such work is running, or when a second signal arrives, the watcher runs the clean-ups
//! registered with [`register_cleanup`] and ends the process at once with the same exit code.
//! The modules above register their own: the atomic writes remove the temporary files they still
//! hold (`crate::atomic`), so that an interrupted import never leaves a partial `.shoal-tmp-*`
//! file behind, and the pipeline's leases are released (`crate::pipeline::lease`). This module
//! depends on no other of shoal's.

use std::sync::atomic::{AtomicI32, AtomicUsize, Ordering};
use std::sync::{Mutex, Once};

/// A signal that asks shoal to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// SIGINT: Ctrl-C in a terminal.
    Interrupt,
    /// SIGTERM: `kill`, or a scheduler ending the job.
    Terminate,
    /// SIGUSR1: a scheduler's warning that the time limit is near.
    User1,
}

impl Signal {
    /// The signal's number.
    pub fn number(self) -> i32 {
        match self {
            Signal::Interrupt => libc::SIGINT,
            Signal::Terminate => libc::SIGTERM,
            Signal::User1 => libc::SIGUSR1,
        }
    }

    /// The exit code of a process that stopped because of it: 128 + the signal's number, the
    /// shell's convention (130 for Ctrl-C, 143 for SIGTERM, 138 for SIGUSR1).
    pub fn exit_code(self) -> i32 {
        128 + self.number()
    }

    /// The signal's usual name.
    pub fn name(self) -> &'static str {
        match self {
            Signal::Interrupt => "SIGINT",
            Signal::Terminate => "SIGTERM",
            Signal::User1 => "SIGUSR1",
        }
    }

    fn from_number(n: i32) -> Option<Signal> {
        [Signal::Interrupt, Signal::Terminate, Signal::User1].into_iter().find(|s| s.number() == n)
    }
}

impl std::fmt::Display for Signal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The first signal received (0: none).
static REQUESTED: AtomicI32 = AtomicI32::new(0);
/// How many [`Cooperation`] guards are alive.
static COOPERATING: AtomicUsize = AtomicUsize::new(0);
static INSTALL: Once = Once::new();
/// What to run before a signal ends the process, in the order registered.
static CLEANUPS: Mutex<Vec<fn()>> = Mutex::new(Vec::new());

/// Registers `cleanup` to run when a signal ends the process (not when it only sets
/// [`requested`]). Modules that hold something a sudden exit would leave behind register once,
/// before they first hold it (a function registered twice runs twice).
pub fn register_cleanup(cleanup: fn()) {
    CLEANUPS.lock().unwrap_or_else(|e| e.into_inner()).push(cleanup);
}

/// Starts the watcher thread for SIGINT, SIGTERM and SIGUSR1. Idempotent. A library user who
/// never calls it keeps the default signal behaviour; [`requested`] then stays `None`.
pub fn install() -> std::io::Result<()> {
    let mut result = Ok(());
    INSTALL.call_once(|| {
        let signals =
            signal_hook::iterator::Signals::new([libc::SIGINT, libc::SIGTERM, libc::SIGUSR1]);
        match signals {
            Ok(mut signals) => {
                let spawned =
                    std::thread::Builder::new().name("shoal-signals".into()).spawn(move || {
                        for n in signals.forever() {
                            if let Some(signal) = Signal::from_number(n) {
                                on_signal(signal);
                            }
                        }
                    });
                if let Err(e) = spawned {
                    result = Err(e);
                }
            }
            Err(e) => result = Err(e),
        }
    });
    result
}

fn on_signal(signal: Signal) {
    let first =
        REQUESTED.compare_exchange(0, signal.number(), Ordering::SeqCst, Ordering::SeqCst).is_ok();
    if first && COOPERATING.load(Ordering::SeqCst) > 0 {
        eprintln!("\n{signal} received: writing a checkpoint, then stopping (again to stop now)");
        return;
    }
    let cleanups = CLEANUPS.lock().unwrap_or_else(|e| e.into_inner()).clone();
    for cleanup in cleanups {
        cleanup();
    }
    eprintln!("\n{signal} received: stopped");
    std::process::exit(signal.exit_code());
}

/// The signal that asked shoal to stop, if any.
pub fn requested() -> Option<Signal> {
    Signal::from_number(REQUESTED.load(Ordering::SeqCst))
}

/// While alive, a signal only sets [`requested`] instead of ending the process: the holder
/// promises to poll it and stop cleanly soon (within one batch of work).
#[derive(Debug)]
pub struct Cooperation(());

impl Cooperation {
    /// Declares that the current work polls [`requested`].
    pub fn begin() -> Cooperation {
        COOPERATING.fetch_add(1, Ordering::SeqCst);
        Cooperation(())
    }
}

impl Drop for Cooperation {
    fn drop(&mut self) {
        COOPERATING.fetch_sub(1, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_codes_follow_the_shell_convention() {
        assert_eq!(Signal::Interrupt.exit_code(), 130);
        assert_eq!(Signal::Terminate.exit_code(), 143);
        assert_eq!(Signal::User1.exit_code(), 128 + libc::SIGUSR1);
        for s in [Signal::Interrupt, Signal::Terminate, Signal::User1] {
            assert_eq!(Signal::from_number(s.number()), Some(s));
        }
        assert_eq!(Signal::from_number(0), None);
    }
}
