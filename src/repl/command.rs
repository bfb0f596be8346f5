//! The `:commands`: names, help, and the parsing of their arguments.

use crate::exec::BackendKind;
use crate::ir::format_number;
use crate::solve::Method;
use std::fmt::Write as _;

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
    /// The back-end (the JIT unless `backend=interp`).
    pub backend: BackendKind,
}

impl RunSpec {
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
        if self.method != Method::Rk4 {
            let _ = write!(s, " {}", self.method.name());
        }
        if self.backend != BackendKind::Jit {
            let _ = write!(s, " backend={}", self.backend.name());
        }
        if let Method::Dopri5 { rtol, atol } | Method::Rodas4 { rtol, atol } = self.method {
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

/// A REPL command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cmd {
    /// `:load FILE`
    Load,
    /// `:reload`
    Reload,
    /// `:use [NAME]`
    Use,
    /// `:new NAME`
    New,
    /// `:run T [DT] [SAMPLE] [METHOD]`
    Run,
    /// `:set NAME=VALUE...`
    Set,
    /// `:unset [NAME...]`
    Unset,
    /// `:weights [FILE|off]`
    Weights,
    /// `:plot [NAME...]`
    Plot,
    /// `:csv PATH [NAME...]`
    Csv,
    /// `:info NAME`
    Info,
    /// `:graph [PATH]`
    Graph,
    /// `:check`
    Check,
    /// `:show [NAME]`
    Show,
    /// `:save PATH`
    Save,
    /// `:del NAME...`
    Del,
    /// `:two_way [on|off]`
    TwoWay,
    /// `:undo`
    Undo,
    /// `:help`
    Help,
    /// `:quit`
    Quit,
}

/// Every command: name, usage, what it does.
pub const COMMANDS: &[(&str, Cmd, &str, &str)] = &[
    ("load", Cmd::Load, ":load FILE", "load a file's circuits; the last one becomes current"),
    ("reload", Cmd::Reload, ":reload", "load the last loaded file again"),
    ("use", Cmd::Use, ":use [NAME]", "switch to another circuit (or list them)"),
    ("new", Cmd::New, ":new NAME", "start a new, empty circuit"),
    (
        "run",
        Cmd::Run,
        ":run T [DT] [SAMPLE] [METHOD]",
        "simulate to time T (dt 0.001, sample = dt, rk4; or euler, dopri5, rodas4)",
    ),
    ("set", Cmd::Set, ":set NAME=VALUE...", "set params or initial values; re-run without recompiling"),
    ("unset", Cmd::Unset, ":unset [NAME...]", "drop `:set` values (all, without a name)"),
    (
        "weights",
        Cmd::Weights,
        ":weights [FILE|off]",
        "set params from a weights file (.npz, .npy, .safetensors), as `:set` does; `off` drops it",
    ),
    ("plot", Cmd::Plot, ":plot [NAME...]", "plot the last result in the terminal"),
    ("csv", Cmd::Csv, ":csv PATH [NAME...]", "save the last result as CSV (all neurons, without names)"),
    ("info", Cmd::Info, ":info NAME", "a neuron's eps, init, equation, readers; a param's uses"),
    ("graph", Cmd::Graph, ":graph [PATH]", "the current circuit as Graphviz DOT"),
    ("check", Cmd::Check, ":check", "every diagnostic of the session's circuits"),
    ("show", Cmd::Show, ":show [NAME]", "the source of the current (or the named) circuit"),
    ("save", Cmd::Save, ":save PATH", "write the session's circuits to a file"),
    ("del", Cmd::Del, ":del NAME...", "remove a declaration and its equation"),
    (
        "two_way",
        Cmd::TwoWay,
        ":two_way [on|off]",
        "allow products within a loop in the current circuit (`@two_way`, e.g. a Van der Pol oscillator)",
    ),
    ("undo", Cmd::Undo, ":undo", "take back the last change to the circuits"),
    ("help", Cmd::Help, ":help", "this list"),
    ("quit", Cmd::Quit, ":quit", "leave the REPL (Ctrl-D does too)"),
];

/// Other names of commands.
const ALIASES: &[(&str, Cmd)] = &[("q", Cmd::Quit), ("exit", Cmd::Quit), ("h", Cmd::Help), ("?", Cmd::Help)];

/// Splits `:name rest` into the name and the trimmed rest.
pub fn split(line: &str) -> (&str, &str) {
    let body = line.trim().trim_start_matches(':');
    match body.find(char::is_whitespace) {
        Some(i) => (&body[..i], body[i..].trim()),
        None => (body, ""),
    }
}

/// The command called `name`, an alias, or the only one `name` abbreviates; else a close name.
pub fn lookup(name: &str) -> Result<Cmd, Option<String>> {
    if let Some(&(_, c, _, _)) = COMMANDS.iter().find(|c| c.0 == name) {
        return Ok(c);
    }
    if let Some(&(_, c)) = ALIASES.iter().find(|a| a.0 == name) {
        return Ok(c);
    }
    let starts: Vec<_> = COMMANDS.iter().filter(|c| !name.is_empty() && c.0.starts_with(name)).collect();
    match starts.as_slice() {
        [one] => Ok(one.1),
        [] => Err(crate::sema::suggest(name, COMMANDS.iter().map(|c| c.0))),
        more => Err(Some(more.iter().map(|c| c.0).collect::<Vec<_>>().join("`, `:"))),
    }
}

/// The usage line of a command.
pub fn usage(cmd: Cmd) -> &'static str {
    COMMANDS.iter().find(|c| c.1 == cmd).map_or("", |c| c.2)
}

/// The command names, for completion.
pub fn names() -> impl Iterator<Item = &'static str> {
    COMMANDS.iter().map(|c| c.0)
}

/// The `:help` text.
pub fn help() -> String {
    let mut s = String::from(
        "Type declarations and equations (`var y1(0.1) = 0.0;`, `y1 := 1.0 * y1 + 1.0 * y2;`) to add\n\
         them to the current circuit; typing one again replaces it. A `circuit NAME { ... }` block\n\
         (over several lines) replaces that whole circuit. Commands:\n",
    );
    let w = COMMANDS.iter().map(|c| c.2.len()).max().unwrap_or(0);
    for (_, _, u, what) in COMMANDS {
        s.push_str(&format!("  {u:<w$}  {what}\n"));
    }
    s.push_str("Commands can be shortened (`:r` is ambiguous, `:ru` is `:run`). Ctrl-C stops a run; Ctrl-D leaves.\n");
    s
}

fn number(s: &str, what: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("{what} must be a finite number, got `{s}`")),
    }
}

/// The method names of [`crate::solve::METHODS`], for messages.
fn method_list() -> String {
    let names = crate::solve::METHODS.map(|(n, _)| n);
    format!("{} or {}", names[..names.len() - 1].join(", "), names[names.len() - 1])
}

/// `T [DT] [SAMPLE] [METHOD]`; also `dt=DT`, `sample=S`, `method=M`, `rtol=R`, `atol=A` for the
/// adaptive methods, and `backend=interp` for the reference interpreter.
pub fn parse_run(rest: &str) -> Result<RunSpec, String> {
    let mut spec =
        RunSpec { duration: f64::NAN, dt: 1e-3, sample: None, method: Method::Rk4, backend: BackendKind::Jit };
    let mut numbers = 0;
    let (mut rtol, mut atol) = (1e-6, 1e-9);
    for word in rest.split_whitespace() {
        let (key, value) = match word.split_once('=') {
            Some((k, v)) => (Some(k), v),
            None => (None, word),
        };
        let method = Method::from_name(value, 1e-6, 1e-9);
        match (key, method) {
            (None | Some("method"), Some(m)) => spec.method = m,
            (Some("method"), None) => return Err(format!("unknown method `{value}` ({})", method_list())),
            (Some("t" | "duration"), _) => spec.duration = number(value, "T")?,
            (Some("dt"), _) => spec.dt = number(value, "dt")?,
            (Some("sample"), _) => spec.sample = Some(number(value, "the sample interval")?),
            (Some("rtol"), _) => rtol = number(value, "rtol")?,
            (Some("atol"), _) => atol = number(value, "atol")?,
            (Some("backend"), _) => {
                spec.backend = BackendKind::from_name(value)
                    .ok_or_else(|| format!("unknown back-end `{value}` (jit or interp)"))?
            }
            (Some(k), _) => {
                return Err(format!("unknown option `{k}=` (dt=, sample=, method=, rtol=, atol=, backend=)"));
            }
            (None, None) => {
                match numbers {
                    0 => spec.duration = number(value, "T")?,
                    1 => spec.dt = number(value, "dt")?,
                    2 => spec.sample = Some(number(value, "the sample interval")?),
                    _ => return Err(format!("too many numbers: `{value}`")),
                }
                numbers += 1;
            }
        }
    }
    if spec.duration.is_nan() {
        return Err("`:run` needs the end time T".into());
    }
    if spec.duration < 0.0 {
        return Err(format!("T must be 0 or more, got {}", spec.duration));
    }
    if spec.dt <= 0.0 {
        return Err(format!("dt must be greater than 0, got {}", spec.dt));
    }
    if let Some(s) = spec.sample
        && s <= 0.0
    {
        return Err(format!("the sample interval must be greater than 0, got {s}"));
    }
    if rtol <= 0.0 || atol <= 0.0 {
        return Err("rtol and atol must be greater than 0".into());
    }
    spec.method = Method::from_name(spec.method.name(), rtol, atol).unwrap_or(spec.method);
    Ok(spec)
}

/// `NAME=VALUE ...` (spaces around `=` and commas between pairs are allowed).
pub fn parse_sets(rest: &str) -> Result<Vec<(String, f64)>, String> {
    let text = rest.replace(',', " ");
    let words: Vec<&str> = text.split_whitespace().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < words.len() {
        // Glue `a = 1`, `a= 1` and `a =1` into `a=1`.
        let mut pair = words[i].to_string();
        i += 1;
        while i < words.len() && (pair.ends_with('=') || words[i].starts_with('=')) {
            pair.push_str(words[i]);
            i += 1;
        }
        let Some((name, value)) = pair.split_once('=') else {
            return Err(format!("expected NAME=VALUE, got `{pair}`"));
        };
        if name.is_empty() {
            return Err(format!("expected NAME=VALUE, got `{pair}`"));
        }
        out.push((name.to_string(), number(value, name)?));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lookup_by_name_alias_and_prefix() {
        assert_eq!(lookup("run"), Ok(Cmd::Run));
        assert_eq!(lookup("q"), Ok(Cmd::Quit));
        assert_eq!(lookup("ru"), Ok(Cmd::Run));
        assert_eq!(lookup("pl"), Ok(Cmd::Plot));
        assert!(matches!(lookup("r"), Err(Some(s)) if s.contains("run") && s.contains("reload")));
        assert_eq!(lookup("polt"), Err(Some("plot".into())));
    }

    #[test]
    fn run_arguments() {
        let s = parse_run("1").expect("valid");
        assert_eq!((s.duration, s.dt, s.sample, s.method), (1.0, 1e-3, None, Method::Rk4));
        let s = parse_run("2 0.01 0.1 euler").expect("valid");
        assert_eq!((s.duration, s.dt, s.sample, s.method), (2.0, 0.01, Some(0.1), Method::Euler));
        let s = parse_run("dopri5 5 sample=0.5 rtol=1e-8").expect("valid");
        assert_eq!((s.duration, s.sample), (5.0, Some(0.5)));
        assert_eq!(s.method, Method::Dopri5 { rtol: 1e-8, atol: 1e-9 });
        assert!(parse_run("").is_err());
        assert!(parse_run("1 0").is_err());
        assert!(parse_run("1 x").is_err());
        assert!(parse_run("-1").is_err());
        assert!(parse_run("1 method=rk5").is_err());
        // Every method of the solver's table is offered here too.
        for (name, _) in crate::solve::METHODS {
            assert_eq!(parse_run(&format!("1 method={name}")).expect("valid").method.name(), name);
        }
        let s = parse_run("20 method=rodas4 rtol=1e-8").expect("valid");
        assert_eq!(s.method, Method::Rodas4 { rtol: 1e-8, atol: 1e-9 });
    }

    #[test]
    fn set_arguments() {
        assert_eq!(
            parse_sets("a=1 b = 2, c =3").expect("valid"),
            [("a".into(), 1.0), ("b".into(), 2.0), ("c".into(), 3.0)]
        );
        assert!(parse_sets("a").is_err());
        assert!(parse_sets("a=x").is_err());
        assert!(parse_sets("=1").is_err());
        assert!(parse_sets("").expect("valid").is_empty());
    }

    #[test]
    fn split_line() {
        assert_eq!(split(":run  1 0.01 "), ("run", "1 0.01"));
        assert_eq!(split(":quit"), ("quit", ""));
    }
}
