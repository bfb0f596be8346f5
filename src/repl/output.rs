//! What the REPL hands back for a line: [`Output`] (results and diagnostics) with its
//! [`Status`], the [`Table`] of a run, and the [`Interrupt`] between Ctrl-C and a running
//! simulation.

use crate::ir::format_number;
use std::sync::atomic::{AtomicBool, Ordering};

/// What became of a line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Done, no error.
    Ok,
    /// Done, and an error was reported.
    Failed,
    /// The input is not finished (an open `{` or `(`, a trailing operator): send the next line.
    More,
    /// `:quit`.
    Quit,
}

/// What a line produced: text for stdout (results), text for stderr (diagnostics and notes).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Output {
    /// Results: plots, tables, DOT, messages.
    pub text: String,
    /// Diagnostics, rendered like `rnnc check`'s, and warnings.
    pub diags: String,
    /// How it went.
    pub status: Status,
}

impl Output {
    pub(super) fn new() -> Self {
        Output { text: String::new(), diags: String::new(), status: Status::Ok }
    }

    pub(super) fn say(&mut self, s: impl AsRef<str>) {
        self.text.push_str(s.as_ref());
        if !self.text.ends_with('\n') {
            self.text.push('\n');
        }
    }

    pub(super) fn merge(&mut self, other: Output) {
        self.text.push_str(&other.text);
        self.diags.push_str(&other.diags);
        if other.status != Status::Ok {
            self.status = other.status;
        }
    }
}

/// Ctrl-C between the front end's signal handler and a running simulation: the request itself
/// is [`crate::interrupt`]'s, which every run polls; this knows whether one is running.
#[derive(Debug, Default)]
pub struct Interrupt {
    pub(super) running: AtomicBool,
}

impl Interrupt {
    /// Asks the running simulation to stop; false when none is running.
    pub fn request(&self) -> bool {
        crate::interrupt::request();
        self.running.load(Ordering::SeqCst)
    }

    /// Whether a simulation is running.
    pub fn running(&self) -> bool {
        self.running.load(Ordering::SeqCst)
    }
}

/// The values of a run: time and every neuron at every sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    /// Neuron names, the column order.
    pub names: Vec<String>,
    /// Sample times.
    pub t: Vec<f64>,
    /// Row-major values, `names.len()` per sample.
    pub values: Vec<f64>,
}

impl Table {
    /// Number of samples.
    pub fn rows(&self) -> usize {
        self.t.len()
    }

    /// The values of column `j` over time.
    pub fn column(&self, j: usize) -> Vec<f64> {
        let n = self.names.len();
        (0..self.rows()).map(|i| self.values[i * n + j]).collect()
    }

    /// The values at sample `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        let n = self.names.len();
        &self.values[i * n..(i + 1) * n]
    }

    /// The CSV text of the columns `cols`, as `rnnc run` writes it.
    pub fn csv(&self, cols: &[usize]) -> String {
        let mut s = String::with_capacity(self.rows() * (cols.len() + 1) * 20);
        s.push('t');
        for &j in cols {
            s.push(',');
            s.push_str(&self.names[j]);
        }
        s.push('\n');
        for i in 0..self.rows() {
            s.push_str(&format_number(self.t[i]));
            let row = self.row(i);
            for &j in cols {
                s.push(',');
                s.push_str(&format_number(row[j]));
            }
            s.push('\n');
        }
        s
    }
}
