//! The command line: `rnnc check`, `rnnc run`, `rnnc graph`, `rnnc repl` (DESIGN.md §2 is the contract).
//!
//! Exit codes: 0 success, 1 an error in the user's program or files, 2 a usage error (clap's).

mod args;
mod check;
mod graph;
mod inputs;
mod nnm;
mod np;
mod output;
mod robot;
mod run;

use crate::diag::{Diag, render};
use crate::source::SourceMap;
use clap::Parser;
use std::io::{IsTerminal, Write};
use std::process::ExitCode;

pub use args::{Cli, Command};

/// Everything a command reports: diagnostics (errors and warnings) and the sources they point into.
pub struct Report {
    /// Every source text loaded.
    pub map: SourceMap,
    /// What to show on stderr.
    pub diags: Vec<Diag>,
}

impl Report {
    /// An empty report.
    pub fn new() -> Self {
        Report { map: SourceMap::new(), diags: Vec::new() }
    }
}

impl Default for Report {
    fn default() -> Self {
        Self::new()
    }
}

/// Reads a source file into the map; a missing or unreadable file becomes a diagnostic.
pub(crate) fn load_file(report: &mut Report, path: &std::path::Path) -> Option<crate::source::FileId> {
    let name = path.display().to_string();
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => {
            report.diags.push(
                Diag::error("rnnc::io", format!("cannot read `{name}`: {e}"))
                    .help("check the path and the file's permissions"),
            );
            return None;
        }
    };
    match std::str::from_utf8(&bytes) {
        Ok(text) => Some(report.map.add(name, text)),
        Err(_) => {
            // Keep a readable copy so the marker can still point at the bad byte.
            let text = String::from_utf8_lossy(&bytes).into_owned();
            let id = report.map.add(name, text);
            if let Err(e) = crate::syntax::decode(id, &bytes) {
                report.diags.push(e.to_diag());
            }
            None
        }
    }
}

fn use_color() -> bool {
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none()
}

/// Parses the arguments, runs the command on a thread with a large stack, prints diagnostics.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = e.exit_code();
            let _ = e.print();
            return ExitCode::from(code.clamp(0, 255) as u8);
        }
    };
    // Deep but legal programs (long sums, 1,000-level nesting) recurse in the checker; give the
    // work a generous stack instead of the main thread's few megabytes.
    let worker = std::thread::Builder::new().stack_size(512 << 20).spawn(move || {
        let mut report = Report::new();
        let ok = run_command(&cli.command, &mut report);
        (ok, report)
    });
    let (ok, report) = match worker.map(|h| h.join()) {
        Ok(Ok(r)) => r,
        _ => {
            eprintln!("error: rnnc stopped unexpectedly; please report this with the input that caused it");
            return ExitCode::from(101);
        }
    };
    let color = use_color();
    let mut err = std::io::stderr().lock();
    for d in &report.diags {
        let _ = write!(err, "{}", render(d, &report.map, color));
    }
    if ok { ExitCode::SUCCESS } else { ExitCode::from(1) }
}

/// Runs one command; `false` when it failed (its diagnostics are in `report`).
pub fn run_command(cmd: &Command, report: &mut Report) -> bool {
    match cmd {
        Command::Check { files } => check::check(files, report),
        Command::Run(args) => run::run(args, report),
        Command::Np { spec, resume } => np::np(spec, *resume, report),
        Command::Nnm(args) => nnm::nnm(args, report),
        Command::Robot { robot, ports } => robot::describe(robot, *ports, report),
        Command::Graph { file, circuit } => graph::graph(file, circuit.as_deref(), report),
        Command::Repl { file } => crate::repl::run(file.as_deref(), report),
    }
}
