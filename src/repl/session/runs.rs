//! Running the current circuit through the engine, and the result: `:run`, `:set`, `:unset`,
//! `:plot`, `:csv`.

use super::*;
use crate::exec::{BackendKind, Engine, EngineOptions, InputSource, Note, SimError, SimOptions, check_steps};

/// A run that stopped early, in the REPL's words (`:run`'s arguments, not `rnnc run`'s flags).
fn sim_diag(e: &SimError) -> Diag {
    let d = Diag::error("rnnc::run", e.to_string());
    match e {
        SimError::Diverged { .. } => d.help(
            "check the circuit's weights for runaway feedback, or use a smaller dt (`:run T DT`): an explicit method is unstable when dt is large against the smallest eps",
        ),
        SimError::StepTooSmall { .. } => d.help("loosen the tolerances (`:run ... rtol=R atol=A`), or try rodas4 for a stiff circuit"),
        SimError::TooManySteps { .. } => d.help(
            "the circuit may be stiff (try method=rodas4), the tolerances too tight, or the samples too far apart (`sample=S`)",
        ),
        SimError::Sink(_) | SimError::Interrupted { .. } => d,
    }
}

impl Session {
    /// Params and initial values with the `:set` values, for the current circuit. Sets that no
    /// longer name anything are dropped, with a warning.
    pub(super) fn bind(&mut self, out: &mut Output) -> Option<Bound> {
        let c = self.circuit.as_ref()?;
        let (keep, gone): (Vec<_>, Vec<_>) =
            self.sets.iter().cloned().partition(|(n, _)| c.param(n).is_some() || c.neuron(n).is_some());
        for (n, _) in &gone {
            let msg = format!("`:set {n}` is dropped: the circuit has no param or neuron `{n}` now");
            self.emit(out, &Diag::warning("rnnc::repl", msg));
        }
        self.sets = keep;
        let mut overrides = match &self.weights {
            Some((path, tensors)) => match crate::weights::overrides(c, tensors, &path.display().to_string()) {
                Ok(o) => o,
                Err(diags) => {
                    for d in diags {
                        let help = format!("{}; `:weights off` drops the file", d.help.as_deref().unwrap_or(""));
                        self.emit(out, &Diag { help: Some(help.trim_start_matches("; ").to_string()), ..d });
                    }
                    return None;
                }
            },
            None => Vec::new(),
        };
        match sema::overrides(c, &self.sets) {
            Ok(o) => overrides.extend(o),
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

    pub(super) fn no_circuit(&self, out: &mut Output) {
        for d in &self.errors {
            self.emit(out, d);
        }
        let msg = format!("circuit `{}` cannot run until the errors above are fixed", self.current());
        self.emit(out, &Diag::error("rnnc::repl", msg).help("redefine the statements they point at, or `:undo`"));
    }

    /// Simulates the current circuit through the engine and keeps the result. `rerun`: the note
    /// of a `:set`. The JIT is compiled once per check that changed the code, and rebound after.
    pub(super) fn run(&mut self, spec: RunSpec, rerun: Option<String>, out: &mut Output) {
        if self.circuit.is_none() {
            return self.no_circuit(out);
        }
        let Some(bound) = self.bind(out) else { return };
        let sample = spec.sample.unwrap_or(spec.dt);
        let opts = SimOptions { duration: spec.duration, dt: Some(spec.dt), sample, method: spec.method };
        let Some(c) = self.circuit.as_ref() else { return };
        let rows = spec.duration / sample + 2.0;
        if let Err(e) = check_steps(spec.method, spec.duration, spec.dt, sample) {
            let msg = format!("`{}`: {e}", spec.command());
            return self
                .emit(out, &Diag::error("rnnc::too_long", msg).help("shorten the run, or enlarge dt or the sample"));
        }
        if rows * (c.neurons.len() + 1) as f64 > MAX_VALUES {
            let msg =
                format!("{} would keep {:.0} samples of {} neurons in memory", spec.command(), rows, c.neurons.len());
            let help = "give a coarser sample interval: `:run T DT SAMPLE`";
            return self.emit(out, &Diag::error("rnnc::too_long", msg).help(help));
        }
        let mut compile_time = None;
        let cached = if spec.backend == BackendKind::Jit { self.jit.take() } else { None };
        let reused = cached.is_some();
        let mut engine = match cached {
            Some(j) => Engine::from_compiled(c, &bound, j, spec.method),
            None => {
                let backend = if self.jit_failed { BackendKind::Interp } else { spec.backend };
                let start = Instant::now();
                let e =
                    Engine::new(c, &bound, InputSource::defaults(c, &bound), &EngineOptions::new(backend, spec.method));
                if e.backend_kind() == BackendKind::Jit {
                    self.jit_code = Some(CodeSig::of(c));
                    compile_time = Some(start.elapsed());
                }
                e
            }
        };
        // Inputs run at their defaults, or at their `:set` values (a `:set` of an input is its init).
        for (slot, n) in engine.held_inputs().iter_mut().zip(c.inputs()) {
            *slot = bound.init[n];
        }
        if let Some(Note::JitFallback(e)) = engine.take_note() {
            self.jit_failed = true;
            let d = Diag::warning("rnnc::jit_fallback", format!("the JIT could not compile this circuit: {e}"))
                .help("running it with the interpreter instead (same results, slower); please report this circuit");
            self.emit(out, &d);
        }
        let n = c.neurons.len();
        let mut table = Table {
            names: c.neurons.iter().map(|x| x.name.clone()).collect(),
            t: Vec::with_capacity(rows as usize),
            values: Vec::with_capacity(rows as usize * n),
        };
        let flag = Arc::clone(&self.interrupt);
        flag.running.store(true, std::sync::atomic::Ordering::SeqCst);
        let start = Instant::now();
        let result = engine.simulate(&opts, |t, values| {
            table.t.push(t);
            table.values.extend_from_slice(values);
            Ok(())
        });
        flag.running.store(false, std::sync::atomic::Ordering::SeqCst);
        crate::interrupt::clear();
        let took = start.elapsed();
        if let Some(j) = engine.into_compiled() {
            self.jit = Some(j);
        }
        let name = c.name.clone();
        let ok = match result {
            Ok(_) => true,
            Err(SimError::Interrupted { .. }) => {
                let at = table.t.last().map_or("0".into(), |t| short(*t));
                let _ = writeln!(out.diags, "cancelled at t = {at}; kept the {} samples made", table.rows());
                false
            }
            Err(e) => {
                self.emit(out, &sim_diag(&e));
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
                spec.method.name(),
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

    pub(super) fn set(&mut self, rest: &str, out: &mut Output) {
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

    /// `:weights FILE` reads a weights file and sets the params it names (before the `:set`
    /// values), running the last `:run` again; `:weights` says which file is in effect;
    /// `:weights off` drops it.
    pub(super) fn weights(&mut self, rest: &str, out: &mut Output) {
        let rest = rest.trim();
        if rest.is_empty() {
            match &self.weights {
                Some((p, t)) => out.say(format!("weights from `{}` ({} arrays)", p.display(), t.len())),
                None => out.say("no weights file (`:weights FILE` sets params from one)"),
            }
            return;
        }
        if rest == "off" {
            return match self.weights.take() {
                Some((p, _)) => out.say(format!("dropped the weights from `{}`", p.display())),
                None => self.usage(out, "no weights file is in effect", "`:weights FILE` sets params from one"),
            };
        }
        let path = PathBuf::from(rest);
        let tensors = match crate::weights::read(&path) {
            Ok(t) => t,
            Err(e) => return self.emit(out, &e.to_diag()),
        };
        let Some(c) = &self.circuit else { return self.no_circuit(out) };
        let values = match crate::weights::overrides(c, &tensors, rest) {
            Ok(o) => o.len(),
            Err(diags) => {
                for d in diags {
                    self.emit(out, &d);
                }
                return;
            }
        };
        let arrays = tensors.len();
        let old = self.weights.replace((path, tensors));
        let mut check = Output::new();
        let bound = self.bind(&mut check);
        let failed = check.status == Status::Failed || bound.is_none();
        out.merge(check);
        if failed {
            self.weights = old;
            out.status = Status::Failed;
            return;
        }
        let note = format!("{values} values from `{rest}` ({arrays} arrays)");
        match self.last_run {
            Some(spec) => self.run(spec, Some(note), out),
            None => out.say(format!("set {note}; `:run T` simulates")),
        }
    }

    pub(super) fn unset(&mut self, rest: &str, out: &mut Output) {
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
    pub(super) fn columns(&self, rest: &str, limit: usize, out: &mut Output) -> Option<Vec<usize>> {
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

    pub(super) fn stale_note(&self, out: &mut Output) {
        if self.stale {
            let _ = writeln!(out.diags, "note: this result is from before the last change; `:run` again to refresh it");
        }
    }

    pub(super) fn plot(&mut self, rest: &str, out: &mut Output) {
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

    pub(super) fn csv(&mut self, rest: &str, out: &mut Output) {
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
}
