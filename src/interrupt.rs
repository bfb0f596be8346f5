//! Ctrl-C as a request, not a kill: long loops (a simulation's samples, a robot's control ticks,
//! a search's trials, a training's iterations) poll [`requested`] and stop cleanly, so that what
//! they made so far is written and the user is told how to go on.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Installs the process's Ctrl-C handler for a command-line run: the first Ctrl-C raises the
/// request; a second one, if the first went unanswered, ends the process at once with the
/// shell's code for it (130). False when a handler was already installed.
pub fn install() -> bool {
    ctrlc::set_handler(|| {
        if REQUESTED.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    })
    .is_ok()
}

/// Raises the request (what the handler does; the REPL's own handler calls it too).
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Whether the user asked to stop.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// Forgets the request (the REPL does after answering it).
pub fn clear() {
    REQUESTED.store(false, Ordering::SeqCst);
}
