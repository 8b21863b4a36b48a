//! Interrupts: SIGINT, SIGTERM and SIGHUP remove the library's live temporary files
//! (`gridmap::output::atomic::remove_live_temps`) and end the process with the shell's status
//! for the signal. The binary installs this; the library never exits a process, so a Python
//! interpreter that loads it keeps its own signal handling.

/// The exit status of a run ended by `signal`: 128 + its number, as shells report it.
#[cfg(unix)]
fn interrupt_exit_code(signal: nix::sys::signal::Signal) -> i32 {
    128 + signal as i32
}

/// Installs, once per process, the handler that removes the live temporary files and exits
/// 130 on SIGINT, 143 on SIGTERM (129 on SIGHUP). Call it at the start of `main`, before any
/// other thread exists: it blocks those signals in the calling thread, every thread started
/// later inherits the mask, and one thread of its own waits for them (`sigwait`), so the
/// cleanup runs as ordinary code, not in a signal handler. Child processes that
/// `std::process::Command` starts get the default mask back.
///
/// (The `ctrlc` crate is not used: its handler is not told which signal arrived, and the
/// exit status must say.)
#[cfg(unix)]
pub fn install() {
    use nix::sys::signal::{SigSet, Signal};
    use std::sync::Once;
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let mut set = SigSet::empty();
        for s in [Signal::SIGINT, Signal::SIGTERM, Signal::SIGHUP] {
            set.add(s);
        }
        if set.thread_block().is_err() {
            return;
        }
        let waiter = std::thread::Builder::new()
            .name("gridmap-interrupts".into())
            .spawn(move || {
                loop {
                    if let Ok(signal) = set.wait() {
                        gridmap::output::atomic::remove_live_temps();
                        remove_folders();
                        std::process::exit(interrupt_exit_code(signal));
                    }
                }
            });
        if waiter.is_err() {
            // No thread to wait: let the signals kill the process as before.
            let _ = set.thread_unblock();
        }
    });
}

/// Folders an interrupt removes with everything in them (`gridmap serve`'s uploads).
static FOLDERS: std::sync::Mutex<Vec<std::path::PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Registers a temporary folder of this process: an interrupt removes it before exiting.
pub(crate) fn remove_on_interrupt(folder: &std::path::Path) {
    FOLDERS
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
        .push(folder.to_path_buf());
}

/// Removes the registered folders (and forgets them).
pub(crate) fn remove_folders() {
    let mut folders = FOLDERS.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    for f in folders.drain(..) {
        let _ = std::fs::remove_dir_all(f);
    }
}

/// Elsewhere the default handling stays: an interrupt ends the run, and a temporary file may
/// remain beside its target (its name says what it was).
#[cfg(not(unix))]
pub fn install() {}
