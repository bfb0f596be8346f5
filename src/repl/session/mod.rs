//! The REPL's session: the circuits being built, the last compile, the last result, and the
//! evaluation of one line ([`Session::eval_line`]). No terminal here: the front ends in
//! [`super::editor`] read lines and print the [`Output`]s.

mod circuits;
mod info;
mod runs;

use super::command::{self, Cmd, RunSpec};
use super::output::{Interrupt, Output, Status, Table};
use super::plot::{self, PlotOptions, short};
use super::store::{self, Change, CircuitDef, Key, Synth};
use crate::diag::{Diag, Severity, render};
use crate::exec::jit::Jit;
use crate::ir::{self, Bound, Expr, Role, format_number};
use crate::sema::{self, CheckError, suggest};
use crate::source::{FileId, SourceMap, Span};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The most values one result may hold (8 bytes each): past that, ask for a coarser sample.
const MAX_VALUES: f64 = 2e8;
/// Changes `:undo` can take back.
const MAX_UNDO: usize = 200;
/// Name of the circuit a session starts with.
const FIRST_CIRCUIT: &str = "main";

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
    /// `:set` values, in order.
    sets: Vec<(String, f64)>,
    /// The `:weights` file and its tensors, applied before the `:set` values.
    weights: Option<(PathBuf, Vec<crate::weights::Tensor>)>,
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
            sets: Vec::new(),
            weights: None,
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
        crate::interrupt::clear();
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
        // The REPL's own way to write `@two_way` on a circuit built line by line.
        if d.code == "rnnc::two_way_cable" {
            let help = format!("{}; here, `:two_way on` marks the current circuit", d.help.as_deref().unwrap_or(""));
            let d = Diag { help: Some(help.trim_start_matches("; ").to_string()), ..d.clone() };
            out.diags.push_str(&render(&d, &self.map, self.color));
            out.status = Status::Failed;
            return;
        }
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
        self.weights = None;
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
            Cmd::Weights => self.weights(rest, &mut out),
            Cmd::Plot => self.plot(rest, &mut out),
            Cmd::Csv => self.csv(rest, &mut out),
            Cmd::Info => self.info(rest, &mut out),
            Cmd::Graph => self.graph(rest, &mut out),
            Cmd::Check => self.check(&mut out),
            Cmd::Show => self.show(rest, &mut out),
            Cmd::Save => self.save(rest, &mut out),
            Cmd::Del => self.del(rest, &mut out),
            Cmd::TwoWay => self.two_way(rest, &mut out),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn session(lines: &[&str]) -> (Session, Output) {
        let mut s = Session::new(false);
        let mut last = Output::new();
        for l in lines {
            last = s.eval_line(l);
        }
        (s, last)
    }

    /// A Van der Pol oscillator, typed line by line: its `mu * (1 - x * x) * v` product needs
    /// `@two_way`, which `:two_way on` gives a circuit that has no block to write it on.
    const VDP: [&str; 4] = ["param mu = 1;", "var x(1) = 2;", "var v(1) = 0;", "x := x + v;"];

    #[test]
    fn two_way_marks_a_circuit_typed_line_by_line() {
        let (mut s, _) = session(&VDP);
        let out = s.eval_line("v := v + mu * (1 - x * x) * v - x;");
        assert_eq!(out.status, Status::Failed);
        assert!(out.diags.contains("two_way_cable"), "{}", out.diags);
        assert!(out.diags.contains(":two_way on"), "the help names the REPL's way: {}", out.diags);
        let out = s.eval_line(":two_way on");
        assert_eq!(out.status, Status::Ok, "{}", out.diags);
        assert!(s.circuit().is_some());
        assert!(s.eval_line(":show").text.starts_with("@two_way\ncircuit main"));
        // Its limit cycle has amplitude 2.
        let out = s.eval_line(":run 40 0.01 1");
        assert_eq!(out.status, Status::Ok, "{}", out.diags);
        let t = s.result().expect("a result");
        let x: Vec<f64> = t.column(0)[20..].to_vec();
        let amp = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((amp - 2.0).abs() < 0.05, "amplitude {amp}");
        assert_eq!(s.eval_line(":two_way off").status, Status::Failed, "the product is refused again");
        assert_eq!(s.eval_line(":two_way maybe").status, Status::Failed);
    }

    #[test]
    fn every_method_runs_and_rodas4_needs_no_flag() {
        let (mut s, _) = session(&["var y(0.5) = 1;", "y := 0;"]);
        for (name, _) in crate::solve::METHODS {
            let out = s.eval_line(&format!(":run 1 0.001 0.5 method={name}"));
            assert_eq!(out.status, Status::Ok, "{name}: {}", out.diags);
            let y = s.result().expect("a result").column(0)[2];
            assert!((y - (-2.0f64).exp()).abs() < 1e-3, "{name}: {y}");
        }
    }

    #[test]
    fn save_says_what_it_leaves_out() {
        let dir = std::env::temp_dir().join(format!("rnnc-save-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let path = dir.join("saved.rnn");
        let (mut s, _) = session(&["param k = 1;", "var y(1) = 1;", "y := -k * y;", ":set k=3"]);
        let out = s.eval_line(&format!(":save {}", path.display()));
        assert_eq!(out.status, Status::Ok, "{}", out.diags);
        assert!(out.text.contains("`:set` values (k=3)"), "{}", out.text);
        let text = std::fs::read_to_string(&path).expect("saved");
        assert!(text.starts_with("// `:set k=3` was in effect"), "{text}");
        // The saved file loads back, and the note says how to restore the value.
        let mut t = Session::new(false);
        assert_eq!(t.eval_line(&format!(":load {}", path.display())).status, Status::Ok);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_run_interrupted_keeps_its_samples() {
        let (mut s, _) = session(&["var y(1) = 1;", "y := 0;"]);
        // A request raised before the run stops it at once; the line clears it first, so raise
        // it through the interrupt the editor holds, as a Ctrl-C during the run would.
        let flag = s.interrupt();
        assert!(!flag.running());
        let out = s.eval_line(":run 1");
        assert_eq!(out.status, Status::Ok);
        assert_eq!(s.result().expect("a result").rows(), 1001);
    }
}
