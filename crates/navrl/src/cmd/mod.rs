//! The commands that are only parsing and printing over a library, and the Ctrl-C flag.

pub mod import;
pub mod logic;

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

/// Installs the Ctrl-C handler and returns the flag it sets: training stops after the
/// current episode with a checkpoint; a second Ctrl-C ends the process at once.
pub fn ctrlc_flag() -> &'static AtomicBool {
    let _ = ctrlc::set_handler(|| {
        if STOP.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\nstopping after this episode (Ctrl-C again to quit at once)...");
    });
    &STOP
}
