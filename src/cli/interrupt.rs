//! Ctrl-C: the first sets a flag that the command polls (a mission ends early; a batch or a
//! sweep starts no new run and ends the runs under way); the second ends the process at once.

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The exit code of an interrupted command (128 + SIGINT, as shells report it).
pub const INTERRUPTED: u8 = 130;

/// The exit code of an interrupted command.
pub fn exit_code() -> ExitCode {
    ExitCode::from(INTERRUPTED)
}

/// Installs the Ctrl-C handler and returns its flag; `what` says what the first Ctrl-C does.
pub fn flag(what: &'static str) -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let installed = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(i32::from(INTERRUPTED));
        }
        eprintln!("interrupted: {what} (Ctrl-C again quits at once)");
    });
    if let Err(e) = installed {
        eprintln!("warning: Ctrl-C will end the process at once: {e}");
    }
    flag
}

/// Was the flag set?
pub fn is_set(flag: &AtomicBool) -> bool {
    flag.load(Ordering::SeqCst)
}

/// Blocks until the flag is set (a server that runs until Ctrl-C).
pub fn wait(flag: &AtomicBool) {
    while !is_set(flag) {
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
}
