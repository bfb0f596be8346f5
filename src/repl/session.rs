//! The REPL's session: the circuits being built, the last compile, the last result, and the
//! evaluation of one line ([`Session::eval_line`]). No terminal here: the front ends in
//! [`super::editor`] read lines and print the [`Output`]s.

use super::command::{self, Cmd};
use super::plot::{self, PlotOptions, short};
use super::store::{self, Change, CircuitDef, Key, Synth};
use crate::diag::{Diag, Severity, render};
use crate::exec::jit::Jit;
use crate::exec::{Backend, Inputs, Interp};
use crate::ir::{self, Bound, Expr, Role, format_number};
use crate::sema::{self, CheckError, suggest};
use crate::sim::{SimError, SimOptions, simulate};
use crate::solve::Method;
use crate::source::{FileId, SourceMap, Span};
use std::cell::RefCell;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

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
    fn new() -> Self {
        Output { text: String::new(), diags: String::new(), status: Status::Ok }
    }

    fn say(&mut self, s: impl AsRef<str>) {
        self.text.push_str(s.as_ref());
        if !self.text.ends_with('\n') {
            self.text.push('\n');
        }
    }

    fn merge(&mut self, other: Output) {
        self.text.push_str(&other.text);
        self.diags.push_str(&other.diags);
        if other.status != Status::Ok {
            self.status = other.status;
        }
    }
}

/// Ctrl-C between the front end's signal handler and a running simulation.
#[derive(Debug, Default)]
pub struct Interrupt {
    cancel: AtomicBool,
    running: AtomicBool,
}

impl Interrupt {
    /// Asks the running simulation to stop; false when none is running.
    pub fn request(&self) -> bool {
        self.cancel.store(true, Ordering::SeqCst);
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

/// The arguments of `:run`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSpec {
    /// End time.
    pub duration: f64,
    /// Step.
    pub dt: f64,
    /// Sample interval (default: the step).
    pub sample: Option<f64>,
    /// Integration method.
    pub method: Method,
}

impl RunSpec {
    fn method_name(&self) -> &'static str {
        match self.method {
            Method::Euler => "euler",
            Method::Dopri5 { .. } => "dopri5",
            _ => "rk4",
        }
    }

    /// The command that asks for this run.
    pub fn command(&self) -> String {
        let num = |v: f64| {
            let s = format_number(v);
            s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
        };
        let mut s = format!(":run {}", num(self.duration));
        if self.dt != 1e-3 || self.sample.is_some() {
            let _ = write!(s, " {}", num(self.dt));
        }
        if let Some(sample) = self.sample {
            let _ = write!(s, " {}", num(sample));
        }
        if self.method_name() != "rk4" {
            let _ = write!(s, " {}", self.method_name());
        }
        if let Method::Dopri5 { rtol, atol } = self.method {
            if rtol != 1e-6 {
                let _ = write!(s, " rtol={}", num(rtol));
            }
            if atol != 1e-9 {
                let _ = write!(s, " atol={}", num(atol));
            }
        }
        s
    }
}

/// More steps than `rnnc run` allows.
const MAX_STEPS: f64 = 1e11;
/// The most values one result may hold (8 bytes each): past that, ask for a coarser sample.
const MAX_VALUES: f64 = 2e8;
/// Changes `:undo` can take back.
const MAX_UNDO: usize = 200;
/// Name of the circuit a session starts with.
const FIRST_CIRCUIT: &str = "main";

/// Input ports held at values the session can change between runs without rebuilding the JIT.
struct SharedInputs(Rc<RefCell<Vec<f64>>>);

impl Inputs for SharedInputs {
    fn at(&mut self, _t: f64, out: &mut [f64]) {
        out.copy_from_slice(&self.0.borrow());
    }
}

/// Circuits, in order, and which one is current.
#[derive(Clone, Debug, PartialEq)]
struct State {
    circuits: Vec<CircuitDef>,
    current: usize,
}

/// An error as it was shown, to tell new errors from those already seen.
type Seen = (&'static str, String, Option<Span>);

/// A REPL session.
pub struct Session {
    map: SourceMap,
    color: bool,
    state: State,
    /// The session still holds only the empty circuit it started with.
    pristine: bool,
    undo: Vec<State>,
    /// Physical lines read so far (a typed line is named after its number).
    lines: usize,
    pending: String,
    pending_line: usize,
    /// The current circuit, checked, when the session's circuits have no error.
    circuit: Option<ir::Circuit>,
    /// The errors of the last check.
    errors: Vec<Diag>,
    /// The compiled current circuit, made on the first run after a check that changed its code.
    jit: Option<Jit<'static>>,
    /// What `jit` was compiled from.
    jit_code: Option<CodeSig>,
    jit_failed: bool,
    input_values: Rc<RefCell<Vec<f64>>>,
    /// `:set` values, in order.
    sets: Vec<(String, f64)>,
    last_run: Option<RunSpec>,
    result: Option<Table>,
    /// The circuit changed after the result was made.
    stale: bool,
    loaded: Option<PathBuf>,
    interrupt: Arc<Interrupt>,
}

impl Default for Session {
    fn default() -> Self {
        Self::new(false)
    }
}

impl Session {
    /// A session with one empty circuit, `main`. `color`: ANSI colours in diagnostics and plots.
    pub fn new(color: bool) -> Session {
        let mut map = SourceMap::new();
        // The checker looks the stdlib up by these names; having them first keeps the lookups
        // short and their ids the same in every check.
        for f in crate::stdlib::FILES {
            map.add(format!("<stdlib>/{}.rnn", f.name), f.source);
        }
        let mut s = Session {
            map,
            color,
            state: State { circuits: vec![CircuitDef::empty(FIRST_CIRCUIT)], current: 0 },
            pristine: true,
            undo: Vec::new(),
            lines: 0,
            pending: String::new(),
            pending_line: 0,
            circuit: None,
            errors: Vec::new(),
            jit: None,
            jit_code: None,
            jit_failed: false,
            input_values: Rc::new(RefCell::new(Vec::new())),
            sets: Vec::new(),
            last_run: None,
            result: None,
            stale: false,
            loaded: None,
            interrupt: Arc::new(Interrupt::default()),
        };
        let _ = s.recheck();
        s
    }

    /// The flag a Ctrl-C handler sets to stop a running simulation.
    pub fn interrupt(&self) -> Arc<Interrupt> {
        Arc::clone(&self.interrupt)
    }

    /// The name of the current circuit.
    pub fn current(&self) -> &str {
        self.state.circuits[self.state.current].name()
    }

    /// The prompt: the current circuit's name, or a continuation mark inside an unfinished input.
    pub fn prompt(&self) -> String {
        if self.pending.is_empty() {
            format!("{}> ", self.current())
        } else {
            format!("{}| ", " ".repeat(self.current().chars().count()))
        }
    }

    /// The current circuit, checked, when the session has no errors.
    pub fn circuit(&self) -> Option<&ir::Circuit> {
        self.circuit.as_ref()
    }

    /// The last result.
    pub fn result(&self) -> Option<&Table> {
        self.result.as_ref()
    }

    /// Words to complete at the prompt: neurons, params, instances, circuits, builtins, keywords.
    pub fn words(&self) -> Vec<String> {
        let mut w: Vec<String> = Vec::new();
        if let Some(c) = &self.circuit {
            w.extend(c.neurons.iter().map(|n| n.name.clone()));
            w.extend(c.params.iter().map(|p| p.name.clone()));
        }
        for c in &self.state.circuits {
            w.push(c.name().to_string());
        }
        w.extend(self.state.circuits[self.state.current].stmts.iter().map(|s| s.key.name().to_string()));
        w.extend(crate::stdlib::FILES.iter().map(|f| f.name.to_string()));
        w.extend(ir::Func::ALL.iter().map(|f| f.name().to_string()));
        w.extend(["circuit", "var", "param", "input", "output", "inst", "two_way"].map(String::from));
        w.sort();
        w.dedup();
        w
    }

    /// The names of the session's circuits.
    pub fn circuit_names(&self) -> Vec<String> {
        self.state.circuits.iter().map(|c| c.name().to_string()).collect()
    }

    /// Evaluates one line (or several, from a multi-line editor): a `:command`, statements, or
    /// `circuit` blocks. An unfinished input returns [`Status::More`] and waits for more lines.
    pub fn eval_line(&mut self, line: &str) -> Output {
        // A Ctrl-C from now on stops this line's run, even one that has not started yet.
        self.interrupt.cancel.store(false, Ordering::SeqCst);
        let line = line.strip_suffix('\n').unwrap_or(line);
        let first = self.lines + 1;
        self.lines += line.matches('\n').count() + 1;
        if store::is_command(line) {
            // A command also ends an unfinished input.
            let mut out = self.finish();
            if out.status == Status::Failed {
                out.diags.push_str("(the unfinished input above was dropped)\n");
            }
            out.merge(self.command(line.trim()));
            return out;
        }
        if self.pending.is_empty() {
            if store::is_blank(line) {
                return Output::new();
            }
            self.pending_line = first;
        }
        self.pending.push_str(line);
        self.pending.push('\n');
        if !store::is_complete(&self.pending) {
            return Output { status: Status::More, ..Output::new() };
        }
        self.finish()
    }

    /// Evaluates whatever unfinished input is left (at the end of the input).
    pub fn finish(&mut self) -> Output {
        if self.pending.is_empty() {
            return Output::new();
        }
        let text = std::mem::take(&mut self.pending);
        let text = text.strip_suffix('\n').unwrap_or(&text).to_string();
        self.code(text, self.pending_line)
    }

    /// Drops an unfinished input (Ctrl-C at the prompt); true when there was one.
    pub fn discard(&mut self) -> bool {
        let had = !self.pending.is_empty();
        self.pending.clear();
        had
    }

    fn emit(&self, out: &mut Output, d: &Diag) {
        out.diags.push_str(&render(d, &self.map, self.color));
        if d.severity == Severity::Error {
            out.status = Status::Failed;
        }
    }

    fn usage(&self, out: &mut Output, message: impl Into<String>, help: &str) {
        self.emit(out, &Diag::error("rnnc::repl", message).help(help));
    }

    /// Statements or circuit blocks.
    fn code(&mut self, text: String, line: usize) -> Output {
        let mut out = Output::new();
        let id = self.map.add(format!("<repl:{line}>"), text);
        let change = match store::parse_input(&self.map, id) {
            Ok(c) => c,
            Err(diags) => {
                for d in &diags {
                    self.emit(&mut out, d);
                }
                return out;
            }
        };
        self.save_undo();
        match change {
            Change::Circuits(defs) => {
                let names: Vec<String> = defs.iter().map(|d| d.name().to_string()).collect();
                self.put_circuits(defs, None);
                self.recheck_into(&mut out);
                self.describe(&mut out, &names);
            }
            Change::Stmts(stmts) => {
                let cur = self.state.current;
                for s in stmts {
                    if let Key::Decl(name) = &s.key {
                        self.sets.retain(|(n, _)| n != name);
                    }
                    self.state.circuits[cur].upsert(s);
                }
                self.pristine = false;
                self.recheck_into(&mut out);
            }
        }
        out
    }

    /// Puts circuits into the session, each in place of the one of its name; the last (or
    /// `keep`, if it still exists) becomes current.
    fn put_circuits(&mut self, defs: Vec<CircuitDef>, keep: Option<String>) {
        if self.pristine && self.state.circuits.len() == 1 && self.state.circuits[0].stmts.is_empty() {
            self.state.circuits.clear();
        }
        self.pristine = false;
        let mut last = 0;
        for d in defs {
            last = match self.state.circuits.iter().position(|c| c.name() == d.name()) {
                Some(i) => {
                    self.state.circuits[i] = d;
                    i
                }
                None => {
                    self.state.circuits.push(d);
                    self.state.circuits.len() - 1
                }
            };
        }
        self.state.current = keep.and_then(|k| self.state.circuits.iter().position(|c| c.name() == k)).unwrap_or(last);
        self.sets.clear();
    }

    fn save_undo(&mut self) {
        if self.undo.len() == MAX_UNDO {
            self.undo.remove(0);
        }
        self.undo.push(self.state.clone());
    }

    /// A line per circuit: its size.
    fn describe(&self, out: &mut Output, names: &[String]) {
        let Some(c) = &self.circuit else { return };
        for n in names {
            if n == &c.name {
                out.say(format!("circuit `{n}`: {} (current)", sizes(c)));
            } else {
                out.say(format!("circuit `{n}`"));
            }
        }
    }

    /// Checks the session's circuits again, and shows the errors not shown before.
    fn recheck_into(&mut self, out: &mut Output) {
        let before: Vec<Seen> = self.errors.iter().map(seen).collect();
        let diags = self.recheck();
        let mut old = 0;
        self.touch();
        for d in &diags {
            if before.contains(&seen(d)) {
                if d.severity == Severity::Error {
                    old += 1;
                }
                continue;
            }
            self.emit(out, d);
        }
        if old > 0 {
            let what = if old == 1 { "error remains" } else { "errors remain" };
            let _ = writeln!(out.diags, "({old} earlier {what}; `:check` shows all)");
            out.status = Status::Failed;
        }
    }

    /// Checks every circuit of the session; keeps the current one when all are valid. Returns
    /// the diagnostics, with their spans on what was typed or loaded.
    fn recheck(&mut self) -> Vec<Diag> {
        let synth = Synth::new(&self.state.circuits);
        let mut scratch = self.map.clone();
        let syn = scratch.add("<session>", synth.text.clone());
        let name = self.current().to_string();
        let result = sema::compile(&mut scratch, syn, Some(&name));
        let mut session_file: Option<FileId> = None;
        let mut fix = |span: Span, map: &mut SourceMap| -> Span {
            if span.file != syn {
                return span;
            }
            if let Some(s) = synth.map(span, map) {
                return s;
            }
            let f = *session_file.get_or_insert_with(|| map.add("<session>", synth.text.clone()));
            Span { file: f, ..span }
        };
        self.jit_failed = false;
        match result {
            Ok(mut c) => {
                // Delays, initial values and params are runtime data: when only they changed,
                // the compiled code still fits and is rebound at the next run.
                if self.jit_code.as_ref() != Some(&CodeSig::of(&c)) {
                    self.jit = None;
                    self.jit_code = None;
                }
                for n in &mut c.neurons {
                    n.span = fix(n.span, &mut self.map);
                    n.eq_span = n.eq_span.map(|s| fix(s, &mut self.map));
                }
                for p in &mut c.params {
                    p.span = fix(p.span, &mut self.map);
                }
                self.circuit = Some(c);
                self.errors.clear();
                Vec::new()
            }
            Err(mut diags) => {
                for d in &mut diags {
                    for l in &mut d.labels {
                        l.span = fix(l.span, &mut self.map);
                    }
                }
                // The JIT is kept: fixing the error may well bring back the same code.
                self.circuit = None;
                self.errors = diags.iter().filter(|d| d.severity == Severity::Error).cloned().collect();
                diags
            }
        }
    }

    fn command(&mut self, line: &str) -> Output {
        let mut out = Output::new();
        let (name, rest) = command::split(line);
        let cmd = match command::lookup(name) {
            Ok(c) => c,
            Err(suggestion) => {
                let help = match suggestion {
                    Some(s) => format!("did you mean `:{s}`? `:help` lists the commands"),
                    None => "`:help` lists the commands".into(),
                };
                self.emit(&mut out, &Diag::error("rnnc::repl", format!("unknown command `:{name}`")).help(help));
                return out;
            }
        };
        match cmd {
            Cmd::Help => out.say(command::help()),
            Cmd::Quit => out.status = Status::Quit,
            Cmd::Load => self.load(rest, false, &mut out),
            Cmd::Reload => self.load(rest, true, &mut out),
            Cmd::Use => self.use_circuit(rest, false, &mut out),
            Cmd::New => self.use_circuit(rest, true, &mut out),
            Cmd::Run => match command::parse_run(rest) {
                Ok(spec) => self.run(spec, None, &mut out),
                Err(e) => self.usage(&mut out, e, command::usage(cmd)),
            },
            Cmd::Set => self.set(rest, &mut out),
            Cmd::Unset => self.unset(rest, &mut out),
            Cmd::Plot => self.plot(rest, &mut out),
            Cmd::Csv => self.csv(rest, &mut out),
            Cmd::Info => self.info(rest, &mut out),
            Cmd::Graph => self.graph(rest, &mut out),
            Cmd::Check => self.check(&mut out),
            Cmd::Show => self.show(rest, &mut out),
            Cmd::Save => self.save(rest, &mut out),
            Cmd::Del => self.del(rest, &mut out),
            Cmd::Undo => match self.undo.pop() {
                Some(s) => {
                    self.state = s;
                    self.recheck_into(&mut out);
                    out.say(format!("undone; current circuit `{}`", self.current()));
                }
                None => self.usage(&mut out, "nothing to undo", "`:undo` takes back statements, blocks and loads"),
            },
        }
        out
    }

    fn load(&mut self, rest: &str, reload: bool, out: &mut Output) {
        let path = if reload {
            if !rest.is_empty() {
                return self.usage(out, "`:reload` takes no argument", command::usage(Cmd::Reload));
            }
            match &self.loaded {
                Some(p) => p.clone(),
                None => return self.usage(out, "no file loaded yet", command::usage(Cmd::Load)),
            }
        } else {
            if rest.is_empty() {
                return self.usage(out, "`:load` needs a file", command::usage(Cmd::Load));
            }
            PathBuf::from(rest)
        };
        let Some(id) = read_source(&mut self.map, &path, out, self.color) else { return };
        let defs = match store::parse_blocks(id, &self.map.get(id).text.clone()) {
            Ok(d) => d,
            Err(diags) => {
                for d in &diags {
                    self.emit(out, d);
                }
                return;
            }
        };
        if defs.is_empty() {
            self.emit(out, &CheckError::NoCircuit { span: Span::new(id, 0, 0) }.to_diag());
            return;
        }
        self.save_undo();
        let names: Vec<String> = defs.iter().map(|d| d.name().to_string()).collect();
        let keep = reload.then(|| self.current().to_string());
        self.put_circuits(defs, keep);
        self.loaded = Some(path.clone());
        self.recheck_into(out);
        out.say(format!(
            "{} {}: {}",
            if reload { "reloaded" } else { "loaded" },
            path.display(),
            names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
        ));
        self.describe(out, &[self.current().to_string()]);
    }

    fn use_circuit(&mut self, rest: &str, new: bool, out: &mut Output) {
        let cmd = if new { Cmd::New } else { Cmd::Use };
        if rest.is_empty() && !new {
            let list: Vec<String> = self
                .state
                .circuits
                .iter()
                .enumerate()
                .map(|(i, c)| if i == self.state.current { format!("{} (current)", c.name()) } else { c.name().into() })
                .collect();
            out.say(format!("circuits: {}", list.join(", ")));
            return;
        }
        if !is_name(rest) {
            return self.usage(out, format!("`{rest}` is not a circuit name"), command::usage(cmd));
        }
        let at = self.state.circuits.iter().position(|c| c.name() == rest);
        match (at, new) {
            (Some(_), true) => {
                self.usage(out, format!("circuit `{rest}` exists already"), "`:use NAME` switches to it");
            }
            (None, false) => {
                let s = suggest(rest, self.state.circuits.iter().map(|c| c.name()));
                let help = match s {
                    Some(s) => format!("did you mean `{s}`? (`:new {rest}` starts an empty circuit)"),
                    None => format!("`:use` lists the circuits; `:new {rest}` starts an empty one"),
                };
                self.emit(out, &Diag::error("rnnc::repl", format!("no circuit `{rest}` in this session")).help(help));
            }
            (Some(i), false) => {
                self.state.current = i;
                self.sets.clear();
                self.recheck_into(out);
                self.describe(out, &[rest.to_string()]);
            }
            (None, true) => {
                self.save_undo();
                self.state.circuits.push(CircuitDef::empty(rest));
                self.state.current = self.state.circuits.len() - 1;
                self.pristine = false;
                self.sets.clear();
                self.recheck_into(out);
                out.say(format!("new empty circuit `{rest}`"));
            }
        }
    }

    fn del(&mut self, rest: &str, out: &mut Output) {
        if rest.is_empty() {
            return self.usage(out, "`:del` needs a name", command::usage(Cmd::Del));
        }
        let cur = self.state.current;
        let before = self.state.clone();
        let mut removed = Vec::new();
        for name in rest.split_whitespace() {
            let r = self.state.circuits[cur].remove(name);
            if r.is_empty() {
                let names = self.state.circuits[cur].stmts.iter().map(|s| s.key.name());
                let help = match suggest(name, names) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => "`:show` lists the statements".into(),
                };
                self.state = before;
                let msg = format!("circuit `{}` has no statement for `{name}`", self.current());
                return self.emit(out, &Diag::error("rnnc::repl", msg).help(help));
            }
            self.sets.retain(|(n, _)| n != name);
            removed.extend(r);
        }
        self.undo.push(before);
        self.recheck_into(out);
        let list: Vec<String> = removed
            .iter()
            .map(|k| match k {
                Key::Decl(n) => format!("the declaration of `{n}`"),
                Key::Eq(n) => format!("the equation of `{n}`"),
            })
            .collect();
        out.say(format!("removed {}", list.join(", ")));
    }

    /// Params and initial values with the `:set` values, for the current circuit. Sets that no
    /// longer name anything are dropped, with a warning.
    fn bind(&mut self, out: &mut Output) -> Option<Bound> {
        let c = self.circuit.as_ref()?;
        let (keep, gone): (Vec<_>, Vec<_>) =
            self.sets.iter().cloned().partition(|(n, _)| c.param(n).is_some() || c.neuron(n).is_some());
        for (n, _) in &gone {
            let msg = format!("`:set {n}` is dropped: the circuit has no param or neuron `{n}` now");
            self.emit(out, &Diag::warning("rnnc::repl", msg));
        }
        self.sets = keep;
        let overrides = match sema::overrides(c, &self.sets) {
            Ok(o) => o,
            Err(diags) => {
                for d in diags {
                    self.emit(out, &d);
                }
                return None;
            }
        };
        match c.bind(&overrides) {
            Ok(b) => Some(b),
            Err(e) => {
                self.emit(out, &e.to_diag(c));
                None
            }
        }
    }

    fn no_circuit(&self, out: &mut Output) {
        for d in &self.errors {
            self.emit(out, d);
        }
        let msg = format!("circuit `{}` cannot run until the errors above are fixed", self.current());
        self.emit(out, &Diag::error("rnnc::repl", msg).help("redefine the statements they point at, or `:undo`"));
    }

    /// Simulates the current circuit and keeps the result. `rerun`: the note of a `:set`.
    fn run(&mut self, spec: RunSpec, rerun: Option<String>, out: &mut Output) {
        if self.circuit.is_none() {
            return self.no_circuit(out);
        }
        let Some(bound) = self.bind(out) else { return };
        let sample = spec.sample.unwrap_or(spec.dt);
        let opts = SimOptions { duration: spec.duration, dt: Some(spec.dt), sample, method: spec.method };
        let Some(c) = self.circuit.as_ref() else { return };
        let rows = spec.duration / sample + 2.0;
        // Adaptive methods take no fixed steps; their rows are bounded below.
        if !spec.method.is_adaptive() && spec.duration / spec.dt.min(sample) > MAX_STEPS {
            let msg = format!("{} asks for more than 1e11 steps", spec.command());
            return self.emit(out, &Diag::error("rnnc::too_long", msg).help("shorten the run or enlarge dt"));
        }
        if rows * (c.neurons.len() + 1) as f64 > MAX_VALUES {
            let msg =
                format!("{} would keep {:.0} samples of {} neurons in memory", spec.command(), rows, c.neurons.len());
            let help = "give a coarser sample interval: `:run T DT SAMPLE`";
            return self.emit(out, &Diag::error("rnnc::too_long", msg).help(help));
        }
        *self.input_values.borrow_mut() = c.inputs().iter().map(|&n| bound.init[n]).collect();
        // The JIT is made once per check and rebound after that.
        let mut compile_time = None;
        let reused = self.jit.is_some();
        if let Some(j) = &mut self.jit {
            j.rebind(&bound);
        } else if !self.jit_failed {
            let start = Instant::now();
            match Jit::new(c, &bound, Box::new(SharedInputs(Rc::clone(&self.input_values)))) {
                Ok(j) => {
                    self.jit = Some(j);
                    self.jit_code = Some(CodeSig::of(c));
                    compile_time = Some(start.elapsed());
                }
                Err(e) => {
                    self.jit_failed = true;
                    let d = Diag::warning("rnnc::jit_fallback", format!("the JIT could not compile this circuit: {e}"))
                        .help("running it with the interpreter instead (same results, slower); please report this circuit");
                    self.emit(out, &d);
                }
            }
        }
        let mut interp;
        let backend: &mut dyn Backend = match &mut self.jit {
            Some(j) => j,
            None => {
                interp = Interp::new(c, &bound, Box::new(SharedInputs(Rc::clone(&self.input_values))));
                &mut interp
            }
        };
        let n = c.neurons.len();
        let mut table = Table {
            names: c.neurons.iter().map(|x| x.name.clone()).collect(),
            t: Vec::with_capacity(rows as usize),
            values: Vec::with_capacity(rows as usize * n),
        };
        let flag = Arc::clone(&self.interrupt);
        flag.running.store(true, Ordering::SeqCst);
        let start = Instant::now();
        let result = simulate(c, backend, &opts, |t, values| {
            if flag.cancel.load(Ordering::Relaxed) {
                return Err(std::io::Error::new(std::io::ErrorKind::Interrupted, "cancelled"));
            }
            table.t.push(t);
            table.values.extend_from_slice(values);
            Ok(())
        });
        flag.running.store(false, Ordering::SeqCst);
        flag.cancel.store(false, Ordering::SeqCst);
        let took = start.elapsed();
        let name = c.name.clone();
        let ok = match result {
            Ok(_) => true,
            Err(SimError::Sink(e)) if e.kind() == std::io::ErrorKind::Interrupted => {
                let at = table.t.last().map_or("0".into(), |t| short(*t));
                let _ = writeln!(out.diags, "cancelled at t = {at}; kept the {} samples made", table.rows());
                false
            }
            Err(e) => {
                // The help speaks of `rnnc run`'s options; say it with `:run`'s.
                let mut d = e.to_diag();
                d.help = d.help.map(|h| {
                    h.replace("--dt", "dt (`:run T DT`)").replace("--rtol/--atol", "`:run ... rtol=R atol=A`")
                });
                self.emit(out, &d);
                false
            }
        };
        if let Some(note) = rerun {
            let how = if reused { "rebound, no recompile" } else { "compiled" };
            out.say(format!("re-ran `{}` with {note} ({how})", spec.command()));
        }
        if ok {
            let mut line = format!(
                "ran `{name}` to t = {} ({}, dt = {}): {} of {} in {}",
                short(spec.duration),
                spec.method_name(),
                short(spec.dt),
                plural(table.rows(), "sample"),
                plural(n, "neuron"),
                ms(took)
            );
            if let Some(ct) = compile_time {
                let _ = write!(line, " (+{} JIT compile)", ms(ct));
            }
            out.say(line);
            out.say(last_values(&table, 6));
        }
        self.result = Some(table);
        self.stale = false;
        self.last_run = Some(spec);
    }

    fn set(&mut self, rest: &str, out: &mut Output) {
        let pairs = match command::parse_sets(rest) {
            Ok(p) => p,
            Err(e) => return self.usage(out, e, command::usage(Cmd::Set)),
        };
        if pairs.is_empty() {
            if self.sets.is_empty() {
                out.say("no values set (`:set NAME=VALUE` sets a param or an initial value)");
            } else {
                let list: Vec<String> = self.sets.iter().map(|(n, v)| format!("{n} = {}", short(*v))).collect();
                out.say(format!("set: {}", list.join(", ")));
            }
            return;
        }
        let Some(c) = &self.circuit else { return self.no_circuit(out) };
        if let Err(diags) = sema::overrides(c, &pairs) {
            for d in diags {
                self.emit(out, &Diag { message: d.message.replacen("--set ", ":set ", 1), ..d });
            }
            return;
        }
        let old = self.sets.clone();
        for (n, v) in &pairs {
            self.sets.retain(|(m, _)| m != n);
            self.sets.push((n.clone(), *v));
        }
        let mut check = Output::new();
        let bound = self.bind(&mut check);
        let failed = check.status == Status::Failed || bound.is_none();
        out.merge(check);
        if failed {
            self.sets = old;
            out.status = Status::Failed;
            return;
        }
        let note: Vec<String> = pairs.iter().map(|(n, v)| format!("{n} = {}", short(*v))).collect();
        let note = note.join(", ");
        match self.last_run {
            Some(spec) => self.run(spec, Some(note), out),
            None => out.say(format!("set {note}; `:run T` simulates")),
        }
    }

    fn unset(&mut self, rest: &str, out: &mut Output) {
        if rest.is_empty() {
            self.sets.clear();
            out.say("all `:set` values dropped");
            return;
        }
        for name in rest.split_whitespace() {
            let before = self.sets.len();
            self.sets.retain(|(n, _)| n != name);
            if self.sets.len() == before {
                return self.usage(out, format!("`{name}` is not set"), "`:set` lists the values set");
            }
        }
        out.say(format!("dropped `:set {rest}`"));
    }

    /// The result's columns named in `rest` (all when empty, up to `limit`).
    fn columns(&self, rest: &str, limit: usize, out: &mut Output) -> Option<Vec<usize>> {
        let Some(table) = &self.result else {
            self.usage(out, "nothing has run yet", "`:run T` simulates the current circuit");
            return None;
        };
        if rest.is_empty() {
            let n = table.names.len().min(limit);
            if n < table.names.len() {
                let _ = writeln!(
                    out.diags,
                    "showing the first {n} of {} neurons; name the ones you want",
                    table.names.len()
                );
            }
            return Some((0..n).collect());
        }
        let mut cols = Vec::new();
        for name in rest.split(|c: char| c.is_whitespace() || c == ',').filter(|s| !s.is_empty()) {
            match table.names.iter().position(|n| n == name) {
                Some(j) => cols.push(j),
                None => {
                    let help = match suggest(name, table.names.iter().map(String::as_str)) {
                        Some(s) => format!("did you mean `{s}`?"),
                        None => format!("the result has {}", list_names(&table.names, 12)),
                    };
                    let msg = format!("the last result has no neuron `{name}`");
                    self.emit(out, &Diag::error("rnnc::unknown_name", msg).help(help));
                    return None;
                }
            }
        }
        Some(cols)
    }

    fn stale_note(&self, out: &mut Output) {
        if self.stale {
            let _ = writeln!(out.diags, "note: this result is from before the last change; `:run` again to refresh it");
        }
    }

    fn plot(&mut self, rest: &str, out: &mut Output) {
        let Some(cols) = self.columns(rest, plot::MARKERS.len(), out) else { return };
        let Some(table) = &self.result else { return };
        let series: Vec<(String, Vec<f64>)> = cols.iter().map(|&j| (table.names[j].clone(), table.column(j))).collect();
        let spec = self.last_run.map(|s| s.command()).unwrap_or_default();
        out.say(format!(
            "{} from `{spec}`, t = 0 .. {} ({} samples)",
            series.iter().map(|s| s.0.as_str()).collect::<Vec<_>>().join(", "),
            table.t.last().map_or("0".into(), |t| short(*t)),
            table.rows()
        ));
        let opts = PlotOptions { color: self.color, ..PlotOptions::default() };
        out.text.push_str(&plot::render(&table.t, &series, &opts));
        self.stale_note(out);
    }

    fn csv(&mut self, rest: &str, out: &mut Output) {
        let (path, names) = match rest.split_once(char::is_whitespace) {
            Some((p, n)) => (p, n.trim()),
            None => (rest, ""),
        };
        if path.is_empty() {
            return self.usage(out, "`:csv` needs a file", command::usage(Cmd::Csv));
        }
        let Some(cols) = self.columns(names, usize::MAX, out) else { return };
        let Some(table) = &self.result else { return };
        let text = table.csv(&cols);
        match crate::atomic::write(Path::new(path), text.as_bytes()) {
            Ok(()) => {
                out.say(format!("wrote {} rows of t and {} columns to {path}", table.rows(), cols.len()));
                self.stale_note(out);
            }
            Err(e) => {
                let d = Diag::error("rnnc::io", format!("cannot write `{path}`: {e}"))
                    .help("check that the directory exists and is writable");
                self.emit(out, &d);
            }
        }
    }

    fn graph(&mut self, rest: &str, out: &mut Output) {
        let Some(c) = &self.circuit else { return self.no_circuit(out) };
        let dot = ir::to_dot(c);
        if rest.is_empty() {
            out.text.push_str(&dot);
            return;
        }
        match crate::atomic::write(Path::new(rest), dot.as_bytes()) {
            Ok(()) => out.say(format!("wrote the DOT graph of `{}` to {rest}", c.name)),
            Err(e) => {
                let d = Diag::error("rnnc::io", format!("cannot write `{rest}`: {e}"))
                    .help("check that the directory exists and is writable");
                self.emit(out, &d);
            }
        }
    }

    fn check(&mut self, out: &mut Output) {
        let diags = self.recheck();
        for d in &diags {
            self.emit(out, d);
        }
        if let Some(c) = &self.circuit {
            out.say(format!("ok: {}; current `{}`: {}", self.circuit_list(), c.name, sizes(c)));
        }
    }

    fn circuit_list(&self) -> String {
        let n = self.state.circuits.len();
        format!("{n} circuit{}", if n == 1 { "" } else { "s" })
    }

    fn show(&mut self, rest: &str, out: &mut Output) {
        let name = if rest.is_empty() { self.current().to_string() } else { rest.to_string() };
        match self.state.circuits.iter().find(|c| c.name() == name) {
            Some(c) => out.text.push_str(&c.source()),
            None => self.usage(out, format!("no circuit `{name}` in this session"), "`:use` lists the circuits"),
        }
    }

    fn save(&mut self, rest: &str, out: &mut Output) {
        if rest.is_empty() {
            return self.usage(out, "`:save` needs a file", command::usage(Cmd::Save));
        }
        let text: Vec<String> = self.state.circuits.iter().map(CircuitDef::source).collect();
        match crate::atomic::write(Path::new(rest), text.join("\n").as_bytes()) {
            Ok(()) => out.say(format!("saved {} to {rest}", self.circuit_list())),
            Err(e) => {
                let d = Diag::error("rnnc::io", format!("cannot write `{rest}`: {e}"))
                    .help("check that the directory exists and is writable");
                self.emit(out, &d);
            }
        }
    }

    fn info(&mut self, rest: &str, out: &mut Output) {
        if rest.is_empty() || rest.contains(char::is_whitespace) {
            return self.usage(out, "`:info` needs one name", command::usage(Cmd::Info));
        }
        if self.circuit.is_none() {
            return self.no_circuit(out);
        }
        let mut scratch = Output::new();
        let bound = self.bind(&mut scratch);
        let Some(c) = &self.circuit else { return };
        let shown = |v: f64, text: &str| {
            if text == format_number(v) || text == short(v) { String::new() } else { format!(" = {}", short(v)) }
        };
        let names = |ids: &[usize]| -> String {
            if ids.is_empty() {
                "nothing".into()
            } else {
                ids.iter().map(|&i| c.neurons[i].name.as_str()).collect::<Vec<_>>().join(", ")
            }
        };
        let mut s = String::new();
        if let Some(id) = c.neuron(rest) {
            let n = &c.neurons[id];
            let kind = match (n.role, n.output) {
                (Role::Input, _) => "input port (set from outside)",
                (Role::State, false) => "var, delayed (eps > 0)",
                (Role::State, true) => "output, delayed (eps > 0)",
                (Role::Dead, false) => "var, dead (eps = 0)",
                (Role::Dead, true) => "output, dead (eps = 0)",
            };
            let _ = writeln!(s, "{}: {kind}", n.name);
            if n.role != Role::Input {
                let eps = c.expr_to_string(n.eps);
                let e = bound.as_ref().map_or(String::new(), |b| shown(b.eps[id], &eps));
                let _ = writeln!(s, "  eps       {eps}{e}");
            }
            let init = c.expr_to_string(n.init);
            let i = bound.as_ref().map_or(String::new(), |b| shown(b.init[id], &init));
            let what = if n.role == Role::Input { "default" } else { "init" };
            let _ = writeln!(s, "  {what:<9} {init}{i}");
            match n.rhs {
                Some(rhs) => {
                    let _ = writeln!(s, "  equation  {} := {}", n.name, c.expr_to_string(rhs));
                    let _ = writeln!(s, "  reads     {}", names(&c.exprs.neurons_in(rhs)));
                }
                None if n.role == Role::Input => {}
                None => {
                    let _ = writeln!(s, "  equation  none: it holds its initial value");
                }
            }
            let _ = writeln!(s, "  read by   {}", names(&c.readers(id)));
            let _ = writeln!(s, "  declared  {}", self.place(n.span));
            if let Some(eq) = n.eq_span {
                let _ = writeln!(s, "  defined   {}", self.place(eq));
            }
            if let Some(t) = &self.result
                && let Some(j) = t.names.iter().position(|x| x == rest)
                && let Some(last) = t.t.last()
            {
                let v = t.row(t.rows() - 1)[j];
                let stale = if self.stale { ", before the last change" } else { "" };
                let _ = writeln!(s, "  last run  {} at t = {}{stale}", short(v), short(*last));
            }
        } else if let Some(id) = c.param(rest) {
            let p = &c.params[id];
            let value = c.expr_to_string(p.value);
            let v = bound.as_ref().map_or(String::new(), |b| format!(" = {}", short(b.params[id])));
            let set = if self.sets.iter().any(|(n, _)| n == rest) { " (set with `:set`)" } else { "" };
            let _ = writeln!(s, "{}: param{v}{set}", p.name);
            let _ = writeln!(s, "  default   {value}");
            let mut uses = Vec::new();
            let reads = |e: ir::ExprId| c.exprs.subtree(e).iter().any(|&x| c.exprs.get(x) == Expr::Param(id));
            for q in &c.params {
                if q.name != p.name && reads(q.value) {
                    uses.push(format!("{} (value)", q.name));
                }
            }
            for n in &c.neurons {
                let mut what = Vec::new();
                if reads(n.eps) {
                    what.push("eps");
                }
                if reads(n.init) {
                    what.push("init");
                }
                if n.rhs.is_some_and(reads) {
                    what.push("equation");
                }
                if !what.is_empty() {
                    uses.push(format!("{} ({})", n.name, what.join(", ")));
                }
            }
            let uses = if uses.is_empty() { "nothing".to_string() } else { uses.join(", ") };
            let _ = writeln!(s, "  used by   {uses}");
            let _ = writeln!(s, "  declared  {}", self.place(p.span));
        } else {
            let prefix = format!("{rest}.");
            let members: Vec<&str> =
                c.neurons.iter().map(|n| n.name.as_str()).filter(|n| n.starts_with(&prefix)).collect();
            if members.is_empty() {
                let all = c.neurons.iter().map(|n| n.name.as_str()).chain(c.params.iter().map(|p| p.name.as_str()));
                let help = match suggest(rest, all) {
                    Some(x) => format!("did you mean `{x}`?"),
                    None => format!("`{}` has {}", c.name, list_names(&self.result_names(), 12)),
                };
                let msg = format!("circuit `{}` has no neuron or param `{rest}`", c.name);
                return self.emit(out, &Diag::error("rnnc::unknown_name", msg).help(help));
            }
            let params: Vec<&str> =
                c.params.iter().map(|p| p.name.as_str()).filter(|n| n.starts_with(&prefix)).collect();
            let _ = writeln!(s, "{rest}: instance");
            let _ = writeln!(s, "  neurons   {}", members.join(", "));
            if !params.is_empty() {
                let _ = writeln!(s, "  params    {}", params.join(", "));
            }
        }
        out.merge(scratch);
        out.text.push_str(&s);
    }

    fn result_names(&self) -> Vec<String> {
        self.circuit.as_ref().map(|c| c.neurons.iter().map(|n| n.name.clone()).collect()).unwrap_or_default()
    }

    /// `file:line:col` of a span.
    fn place(&self, span: Span) -> String {
        let (line, col) = self.map.line_col(span.file, span.start);
        format!("{}:{line}:{col}", self.map.get(span.file).name)
    }

    /// Marks the result as older than the circuit (every change goes through `recheck_into`).
    fn touch(&mut self) {
        if self.result.is_some() {
            self.stale = true;
        }
    }
}

/// What the JIT's code depends on: the neurons in order with their roles and equations, the
/// params in order (not their values), the order of the dead neurons. Two circuits with the same
/// signature compute the same functions of the same buffers, so one's code serves the other.
#[derive(Clone, Debug, PartialEq)]
struct CodeSig {
    neurons: Vec<(String, Role, Option<String>)>,
    params: Vec<String>,
    dead_order: Vec<ir::NeuronId>,
}

impl CodeSig {
    fn of(c: &ir::Circuit) -> CodeSig {
        CodeSig {
            neurons: c.neurons.iter().map(|n| (n.name.clone(), n.role, n.rhs.map(|r| c.expr_to_string(r)))).collect(),
            params: c.params.iter().map(|p| p.name.clone()).collect(),
            dead_order: c.dead_order.clone(),
        }
    }
}

fn seen(d: &Diag) -> Seen {
    (d.code, d.message.clone(), d.primary())
}

fn is_name(s: &str) -> bool {
    let mut c = s.chars();
    c.next().is_some_and(|ch| ch.is_ascii_alphabetic() || ch == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

fn plural(n: usize, w: &str) -> String {
    format!("{n} {w}{}", if n == 1 { "" } else { "s" })
}

fn sizes(c: &ir::Circuit) -> String {
    let count = |r: Role| c.neurons.iter().filter(|n| n.role == r).count();
    format!(
        "{} ({} delayed, {} dead, {}), {}",
        plural(c.neurons.len(), "neuron"),
        count(Role::State),
        count(Role::Dead),
        plural(count(Role::Input), "input"),
        plural(c.params.len(), "param")
    )
}

fn list_names(names: &[String], limit: usize) -> String {
    if names.is_empty() {
        return "no neurons".into();
    }
    let shown: Vec<&str> = names.iter().take(limit).map(String::as_str).collect();
    let more = if names.len() > limit { format!(" and {} more", names.len() - limit) } else { String::new() };
    format!("{}{more}", shown.join(", "))
}

fn ms(d: Duration) -> String {
    let v = d.as_secs_f64() * 1e3;
    if v < 10.0 { format!("{v:.2} ms") } else { format!("{v:.0} ms") }
}

/// `t = T: a = 1, b = 2, ...` for the last sample.
fn last_values(t: &Table, limit: usize) -> String {
    let Some(&last) = t.t.last() else { return "no samples".into() };
    let row = t.row(t.rows() - 1);
    let mut parts: Vec<String> =
        t.names.iter().zip(row).take(limit).map(|(n, v)| format!("{n} = {}", short(*v))).collect();
    if t.names.len() > limit {
        parts.push(format!("... ({} more; `:plot NAME...`, `:csv PATH`)", t.names.len() - limit));
    }
    if parts.is_empty() {
        return format!("t = {}: the circuit has no neurons", short(last));
    }
    format!("t = {}: {}", short(last), parts.join(", "))
}

/// Reads a source file into the map; a missing or unreadable file becomes a diagnostic.
fn read_source(map: &mut SourceMap, path: &Path, out: &mut Output, color: bool) -> Option<FileId> {
    let name = path.display().to_string();
    let mut fail = |map: &SourceMap, d: Diag| {
        out.diags.push_str(&render(&d, map, color));
        out.status = Status::Failed;
    };
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => {
            let d = Diag::error("rnnc::io", format!("cannot read `{name}`: {e}"))
                .help("check the path and the file's permissions");
            fail(map, d);
            return None;
        }
    };
    match String::from_utf8(bytes) {
        Ok(text) => Some(map.add(name, text)),
        Err(e) => {
            let bytes = e.into_bytes();
            let id = map.add(name, String::from_utf8_lossy(&bytes).into_owned());
            if let Err(e) = crate::syntax::decode(id, &bytes) {
                fail(map, e.to_diag());
            }
            None
        }
    }
}
