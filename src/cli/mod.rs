//! The command line: `rnnc check`, `run`, `graph`, `repl`, `robot`, `np`, `train`, `nnm`, `walk`.
//!
//! Exit codes: 0 success, 1 an error in the user's program or files, 2 a usage error (clap's, and
//! options that clap cannot check alone, such as rates that do not divide), 130 after Ctrl-C
//! (having written what was made).

mod args;
mod check;
mod graph;
mod inputs;
mod nnm;
mod np;
mod output;
mod robot;
mod run;
mod train;
mod walk;
mod words;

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

/// How a command ended, and so the process's exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exit {
    /// Done (0).
    Ok,
    /// An error in the user's program, files or data (1).
    Failed,
    /// Options that do not fit together (2, as clap's own usage errors).
    Usage,
    /// Stopped by Ctrl-C after writing what was made (130).
    Interrupted,
}

impl Exit {
    /// `Ok` or `Failed`.
    pub fn from_ok(ok: bool) -> Exit {
        if ok { Exit::Ok } else { Exit::Failed }
    }

    fn code(self) -> u8 {
        match self {
            Exit::Ok => 0,
            Exit::Failed => 1,
            Exit::Usage => 2,
            Exit::Interrupted => 130,
        }
    }
}

/// Reads a source file into the map; a missing or unreadable file becomes a diagnostic.
pub(crate) fn load_file(report: &mut Report, path: &std::path::Path) -> Option<crate::source::FileId> {
    match crate::syntax::read_file(&mut report.map, path) {
        Ok(id) => Some(id),
        Err(d) => {
            report.diags.push(d);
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
    // Ctrl-C asks long runs to stop and keep what they made (the REPL installs its own).
    if !matches!(cli.command, Command::Repl { .. }) {
        crate::interrupt::install();
    }
    let worker = std::thread::Builder::new().stack_size(512 << 20).spawn(move || {
        let mut report = Report::new();
        let exit = run_command(&cli.command, &mut report);
        (exit, report)
    });
    let (exit, report) = match worker.map(|h| h.join()) {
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
    ExitCode::from(exit.code())
}

/// Runs one command; its diagnostics are left in `report`.
pub fn run_command(cmd: &Command, report: &mut Report) -> Exit {
    match cmd {
        Command::Check { files, info } => Exit::from_ok(check::check(files, *info, report)),
        Command::Run(args) => run::run(args, report),
        Command::Np { spec, resume } => np::np(spec, *resume, report),
        Command::Train { spec, resume, stop_after } => train::train(spec, *resume, *stop_after, report),
        Command::Nnm(args) => nnm::nnm(args, report),
        Command::Walk(args) => walk::walk(args, report),
        Command::Robot { robot, ports } => Exit::from_ok(robot::describe(robot, *ports, report)),
        Command::Graph { file, circuit } => Exit::from_ok(graph::graph(file, circuit.as_deref(), report)),
        Command::Repl { file } => Exit::from_ok(crate::repl::run(file.as_deref())),
    }
}
