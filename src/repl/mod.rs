//! `rnnc repl`: explore circuits interactively (docs/repl.md).
//!
//! - [`Session`] is the REPL without a terminal: the circuits being built, kept as source
//!   statements keyed by the name they declare or define ([`store`]), the last check, the JIT,
//!   the last result. [`Session::eval_line`] takes one line and returns an [`Output`]; tests and
//!   the benchmark drive it directly.
//! - `editor` holds the two front ends: rustyline (history, completion, multi-line input) on a
//!   terminal, plain line reading from a pipe, and the Ctrl-C handler.
//! - [`plot`] draws a result in braille; `command` parses the `:commands`.

mod command;
mod editor;
mod output;
pub mod plot;
mod session;
pub mod store;

pub use command::RunSpec;
pub use editor::history_path;
pub use output::{Interrupt, Output, Status, Table};
pub use session::Session;

use std::path::Path;

/// Runs the REPL on stdin and stdout, after loading `file`. Diagnostics are printed as they
/// come. True on a clean exit: always on a terminal; from a pipe, when no line failed.
pub fn run(file: Option<&Path>) -> bool {
    editor::main(file)
}
