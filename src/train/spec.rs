//! The training spec: a TOML file naming the circuit, the trained params and their starting
//! values, the data and how its columns map to neurons, the method and its settings. docs/learn.md
//! ("rnnc train") documents every key. Errors point into the spec file, as `rnnc np`'s do.

use crate::diag::Diag;
use crate::learn::optim::Schedule;
use crate::source::{FileId, SourceMap, Span};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::ops::Range;
use toml::Spanned;

/// The diagnostic code of every spec error.
pub const CODE: &str = "rnnc::train_spec";

/// How a trained value starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Init {
    /// This value.
    Value(f64),
    /// Uniform in `[-a, a)`, drawn from the spec's seed.
    Uniform(f64),
    /// Normal with mean 0 and this standard deviation, drawn from the spec's seed.
    Normal(f64),
    /// A param array of 2 or more dimensions, as a matrix (the last index its columns) with
    /// orthonormal rows or columns times this gain: Keras's `Orthogonal`.
    Orthogonal(f64),
}

/// One entry of `[trainable.init]`: a name or pattern and how the values it matches start.
#[derive(Clone, Debug, PartialEq)]
pub struct InitRule {
    /// The name or pattern.
    pub pattern: String,
    /// The starting value or initialiser.
    pub init: Init,
    /// Where the entry is.
    pub span: Span,
}

/// The training method and its settings.
#[derive(Clone, Debug, PartialEq)]
pub enum Method {
    /// Adam over BPTT gradients (Keras's defaults unless set).
    Adam {
        /// Learning rate.
        lr: f64,
        /// First-moment decay.
        beta_1: f64,
        /// Second-moment decay.
        beta_2: f64,
        /// Keras's epsilon.
        epsilon: f64,
    },
    /// SGD with momentum over BPTT gradients.
    Sgd {
        /// Learning rate.
        lr: f64,
        /// Momentum.
        momentum: f64,
    },
    /// The global extended Kalman filter over forward sensitivities, one update per scored row.
    Ekf(crate::learn::optim::EkfSettings),
    /// The node-decoupled extended Kalman filter.
    Dekf(crate::learn::optim::EkfSettings),
}

impl Method {
    /// The method's name in the spec.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Adam { .. } => "adam",
            Method::Sgd { .. } => "sgd",
            Method::Ekf(_) => "ekf",
            Method::Dekf(_) => "dekf",
        }
    }

    /// Whether it updates from gradients (and so uses `batch`, `l2`, `truncate`).
    pub fn is_gradient(&self) -> bool {
        matches!(self, Method::Adam { .. } | Method::Sgd { .. })
    }
}

/// Where the data come from.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// CSV series (`t,NAME,...`), one sequence per file; paths as given (relative to the spec).
    Csv {
        /// The training files (split when `test` is empty).
        train: Vec<(String, Span)>,
        /// The test files.
        test: Vec<(String, Span)>,
        /// Without test files: the fraction of each training file's last rows held out as test.
        test_fraction: f64,
    },
    /// Seed 000's split of gaitutils' normal gait data, fetched at run time.
    Seed000,
}

/// A whole spec.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    /// The circuit file, as given (relative to the spec's directory).
    pub circuit: String,
    /// The circuit in the file to train (default: the file's last).
    pub name: Option<String>,
    /// The output folder (relative to the spec's directory).
    pub out: String,
    /// A weights file (relative to the spec's directory) giving params their values before the
    /// `init` rules apply, with the span of its name.
    pub weights: Option<(String, Span)>,
    /// The seed of the initialiser and of the order of the windows.
    pub seed: u64,
    /// Euler or RK4.
    pub integrator: crate::solve::Method,
    /// The fixed step.
    pub dt: f64,
    /// Who runs the derived programs.
    pub backend: crate::exec::ProgramBackend,
    /// Passes over the training windows.
    pub epochs: usize,
    /// Windows per update (gradient methods; 0: all of them).
    pub batch: usize,
    /// Whether the windows are taken in a new seeded order every epoch.
    pub shuffle: bool,
    /// L2 penalty on the trained values (gradient methods).
    pub l2: f64,
    /// The trained params the L2 penalty covers: names or patterns, with their spans (`None`:
    /// every trained value).
    pub l2_params: Option<Vec<(String, Span)>>,
    /// Truncated BPTT window (gradient methods; `None`: full BPTT).
    pub truncate: Option<usize>,
    /// The method.
    pub method: Method,
    /// Trained params: names or patterns, with their spans.
    pub trainable: Vec<(String, Span)>,
    /// Starting values.
    pub init: Vec<InitRule>,
    /// The data.
    pub source: Source,
    /// Column → input port.
    pub inputs: Vec<(String, String, Span)>,
    /// Column → target neuron.
    pub targets: Vec<(String, String, Span)>,
    /// Rows per window (`None`: each sequence whole).
    pub window: Option<usize>,
    /// Rows at the start of each window that are not scored.
    pub warmup: usize,
    /// Rows between an input and its target: step k is fed row k's inputs and scored on row
    /// k + shift's targets (1 for next-step prediction; 0, the default, for the same row).
    pub shift: usize,
    /// Target columns drawn in the fit plot (default: all).
    pub plot: Vec<String>,
    /// Spans of keys for later checks: `circuit`, `out`, `inputs`, `targets`, `data`, `epochs`,
    /// `trainable`.
    pub spans: BTreeMap<&'static str, Span>,
    /// The spec's text with the `epochs` value blanked: what a checkpoint must match (a resumed
    /// run may train for more epochs).
    pub fingerprint_text: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    circuit: Spanned<String>,
    name: Option<String>,
    #[serde(default = "out")]
    out: Spanned<String>,
    weights: Option<Spanned<String>>,
    #[serde(default)]
    seed: u64,
    integrator: Option<Spanned<String>>,
    dt: Spanned<f64>,
    backend: Option<Spanned<String>>,
    method: Spanned<String>,
    epochs: Spanned<i64>,
    batch: Option<Spanned<i64>>,
    shuffle: Option<bool>,
    l2: Option<Spanned<f64>>,
    l2_params: Option<Spanned<Vec<Spanned<String>>>>,
    truncate: Option<Spanned<i64>>,
    trainable: Spanned<RawTrainable>,
    data: Spanned<RawData>,
    adam: Option<Spanned<RawAdam>>,
    sgd: Option<Spanned<RawSgd>>,
    ekf: Option<Spanned<RawEkf>>,
    plot: Option<Spanned<Vec<Spanned<String>>>>,
}

fn out() -> Spanned<String> {
    Spanned::new(0..0, "out".to_string())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTrainable {
    params: Spanned<Vec<Spanned<String>>>,
    #[serde(default)]
    init: BTreeMap<String, Spanned<RawInit>>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawInit {
    Value(f64),
    Drawn(RawDrawn),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDrawn {
    uniform: Option<f64>,
    normal: Option<f64>,
    orthogonal: Option<f64>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum OneOrMany {
    One(String),
    Many(Vec<String>),
}

impl OneOrMany {
    fn list(&self) -> Vec<&String> {
        match self {
            OneOrMany::One(s) => vec![s],
            OneOrMany::Many(v) => v.iter().collect(),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawData {
    csv: Option<Spanned<OneOrMany>>,
    test_csv: Option<Spanned<OneOrMany>>,
    test_fraction: Option<Spanned<f64>>,
    gait: Option<Spanned<String>>,
    inputs: Spanned<BTreeMap<String, Spanned<String>>>,
    targets: Spanned<BTreeMap<String, Spanned<String>>>,
    window: Option<Spanned<i64>>,
    warmup: Option<Spanned<i64>>,
    shift: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAdam {
    lr: Option<Spanned<f64>>,
    beta_1: Option<Spanned<f64>>,
    beta_2: Option<Spanned<f64>>,
    epsilon: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSgd {
    lr: Option<Spanned<f64>>,
    momentum: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEkf {
    p0: Option<Spanned<f64>>,
    q: Option<Spanned<RawSchedule>>,
    r: Option<Spanned<RawSchedule>>,
    eta: Option<Spanned<RawSchedule>>,
    lambda: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawSchedule {
    Constant(f64),
    Annealed(RawAnneal),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAnneal {
    start: f64,
    end: f64,
    updates: i64,
    #[serde(default = "geometric")]
    kind: String,
}

fn geometric() -> String {
    "geometric".into()
}

struct Checker {
    file: FileId,
    diags: Vec<Diag>,
}

impl Checker {
    fn span(&self, r: Range<usize>) -> Span {
        Span::new(self.file, r.start, r.end)
    }

    fn err(&mut self, r: Range<usize>, msg: impl Into<String>, help: impl Into<String>) {
        let d = Diag::error(CODE, msg).label(self.span(r), "here").help(help);
        self.diags.push(d);
    }

    /// A number in `(lo, hi]` (or `[lo, hi]` when `closed`), else an error at it.
    fn range(&mut self, v: &Spanned<f64>, what: &str, lo: f64, hi: f64, closed: bool, help: &str) -> f64 {
        let x = *v.get_ref();
        let ok = x.is_finite() && x <= hi && (x > lo || closed && x == lo);
        if !ok {
            let open = if closed { "[" } else { "(" };
            self.err(v.span(), format!("{what} must lie in {open}{lo}, {hi}], not {x}"), help);
        }
        x
    }

    fn count(&mut self, v: &Spanned<i64>, what: &str, lo: i64, hi: i64, help: &str) -> usize {
        let x = *v.get_ref();
        if !(lo..=hi).contains(&x) {
            self.err(v.span(), format!("{what} must be {lo} to {hi}, not {x}"), help);
        }
        x.clamp(lo.max(0), hi) as usize
    }

    fn schedule(&mut self, v: &Spanned<RawSchedule>, what: &str) -> Schedule {
        let s = match v.get_ref() {
            RawSchedule::Constant(x) => Schedule::Constant(*x),
            RawSchedule::Annealed(a) => {
                let steps = a.updates.max(0) as usize;
                if a.updates < 1 {
                    self.err(
                        v.span(),
                        format!("{what}: `updates` must be at least 1"),
                        "the updates over which it anneals",
                    );
                }
                match a.kind.as_str() {
                    "geometric" => Schedule::Geometric { start: a.start, end: a.end, steps },
                    "linear" => Schedule::Linear { start: a.start, end: a.end, steps },
                    other => {
                        self.err(
                            v.span(),
                            format!("{what}: unknown kind of annealing `{other}`"),
                            "use kind = \"geometric\" (the default) or \"linear\"",
                        );
                        Schedule::Constant(a.start)
                    }
                }
            }
        };
        let positive = match s {
            Schedule::Constant(x) => x.is_finite() && x >= 0.0,
            Schedule::Geometric { start, end, .. } | Schedule::Linear { start, end, .. } => {
                start.is_finite() && end.is_finite() && start >= 0.0 && end >= 0.0
            }
        };
        if !positive || !s.is_valid() {
            self.err(
                v.span(),
                format!("{what} must be a number of 0 or more, or {{ start, end, updates }} with such ends (geometric: above 0)"),
                format!("e.g. {what} = 100, or {what} = {{ start = 100, end = 5, updates = 2000 }}"),
            );
        }
        s
    }
}

pub use crate::glob::{is_pattern, matches};

/// Parses and checks a spec (the circuit- and data-dependent checks come later).
pub fn parse(map: &SourceMap, file: FileId) -> Result<Spec, Vec<Diag>> {
    let text = &map.get(file).text;
    let raw: RawSpec = match toml::from_str(text) {
        Ok(r) => r,
        Err(e) => {
            let r = e.span().unwrap_or(0..0);
            let msg = e.message().to_string();
            let d = Diag::error(CODE, format!("the training spec is not valid: {msg}"))
                .label(Span::new(file, r.start, r.end.max(r.start)), "here")
                .help("see docs/learn.md (\"rnnc train\") for the keys of a training spec");
            return Err(vec![d]);
        }
    };
    let mut c = Checker { file, diags: Vec::new() };
    let integrator = match &raw.integrator {
        None => crate::solve::Method::Euler,
        Some(m) => match m.get_ref().as_str() {
            "euler" => crate::solve::Method::Euler,
            "rk4" => crate::solve::Method::Rk4,
            other => {
                c.err(
                    m.span(),
                    format!("integrator `{other}` cannot be trained through"),
                    "gradients are those of a fixed-step method: use \"euler\" or \"rk4\"",
                );
                crate::solve::Method::Euler
            }
        },
    };
    let dt = c.range(&raw.dt, "dt", 0.0, f64::MAX, false, "the fixed step, e.g. dt = 1 for a discrete-time circuit");
    let backend = match &raw.backend {
        None => crate::exec::ProgramBackend::Jit,
        Some(b) => match b.get_ref().as_str() {
            "jit" => crate::exec::ProgramBackend::Jit,
            "interp" => crate::exec::ProgramBackend::Interp,
            other => {
                c.err(b.span(), format!("unknown back-end `{other}`"), "use `jit` or `interp`");
                crate::exec::ProgramBackend::Jit
            }
        },
    };
    let epochs = c.count(&raw.epochs, "epochs", 1, 1_000_000, "the passes over the training windows, e.g. 100");
    let batch = raw.batch.as_ref().map_or(1, |b| {
        c.count(b, "batch", 0, 1_000_000, "windows per update: 1 (the default), more, or 0 for all of them")
    });
    let l2 = raw.l2.as_ref().map_or(0.0, |v| {
        c.range(v, "l2", 0.0, f64::MAX, true, "the weight λ of the penalty λ Σ θ², e.g. 0.01 (0: none)")
    });
    let l2_params: Option<Vec<(String, Span)>> =
        raw.l2_params.as_ref().map(|l| l.get_ref().iter().map(|p| (p.get_ref().clone(), c.span(p.span()))).collect());
    if let Some(l) = &raw.l2_params
        && l.get_ref().is_empty()
    {
        c.err(l.span(), "`l2_params` lists no param", "name the params the penalty covers, e.g. l2_params = [\"lstm.kernel\"], or remove it to cover every trained value");
    }
    let truncate = raw.truncate.as_ref().map(|v| {
        c.count(v, "truncate", 0, 1_000_000, "the steps a loss term's gradient is carried back (truncated BPTT)")
    });
    let section = |c: &mut Checker, name: &str, span: Range<usize>, method: &str| {
        c.err(
            span,
            format!("the spec sets [{name}] but the method is `{method}`"),
            format!("remove [{name}], or set method = \"{name}\""),
        );
    };
    let m = raw.method.get_ref().as_str();
    let method = match m {
        "adam" => {
            let a = raw.adam.as_ref().map(|a| a.get_ref());
            let get = |c: &mut Checker, v: Option<&Spanned<f64>>, what: &str, d: f64, lo: f64, hi: f64| {
                v.map_or(d, |v| c.range(v, what, lo, hi, false, "see Keras's Adam for the settings"))
            };
            Method::Adam {
                lr: get(&mut c, a.and_then(|a| a.lr.as_ref()), "lr", 1e-3, 0.0, f64::MAX),
                beta_1: a
                    .and_then(|a| a.beta_1.as_ref())
                    .map_or(0.9, |v| c.range(v, "beta_1", 0.0, 1.0, true, "a decay in [0, 1), e.g. 0.9")),
                beta_2: a
                    .and_then(|a| a.beta_2.as_ref())
                    .map_or(0.999, |v| c.range(v, "beta_2", 0.0, 1.0, true, "a decay in [0, 1), e.g. 0.999")),
                epsilon: get(&mut c, a.and_then(|a| a.epsilon.as_ref()), "epsilon", 1e-7, 0.0, f64::MAX),
            }
        }
        "sgd" => {
            let s = raw.sgd.as_ref().map(|a| a.get_ref());
            Method::Sgd {
                lr: s
                    .and_then(|s| s.lr.as_ref())
                    .map_or(0.01, |v| c.range(v, "lr", 0.0, f64::MAX, false, "the learning rate, e.g. 0.01")),
                momentum: s.and_then(|s| s.momentum.as_ref()).map_or(0.0, |v| {
                    c.range(v, "momentum", 0.0, 1.0, true, "a momentum in [0, 1), e.g. 0.9 (0: none)")
                }),
            }
        }
        "ekf" | "dekf" => {
            let mut s = crate::learn::optim::EkfSettings::default();
            if let Some(e) = raw.ekf.as_ref().map(|e| e.get_ref()) {
                if let Some(v) = &e.p0 {
                    s.p0 = c.range(v, "p0", 0.0, f64::MAX, false, "the initial covariance P0 = p0 I, e.g. 1000");
                }
                if let Some(v) = &e.q {
                    s.q = c.schedule(v, "q");
                }
                if let Some(v) = &e.r {
                    s.r = c.schedule(v, "r");
                }
                if let Some(v) = &e.eta {
                    s.eta = c.schedule(v, "eta");
                }
                if let Some(v) = &e.lambda {
                    s.lambda = c.range(v, "lambda", 0.0, 1.0, false, "the forgetting factor in (0, 1]; 1: none");
                }
            }
            if m == "ekf" { Method::Ekf(s) } else { Method::Dekf(s) }
        }
        other => {
            c.err(
                raw.method.span(),
                format!("unknown training method `{other}`"),
                "use `adam`, `sgd`, `ekf` or `dekf`",
            );
            Method::Adam { lr: 1e-3, beta_1: 0.9, beta_2: 0.999, epsilon: 1e-7 }
        }
    };
    if let Some(a) = &raw.adam
        && m != "adam"
    {
        section(&mut c, "adam", a.span(), m);
    }
    if let Some(a) = &raw.sgd
        && m != "sgd"
    {
        section(&mut c, "sgd", a.span(), m);
    }
    if let Some(a) = &raw.ekf
        && m != "ekf"
        && m != "dekf"
    {
        section(&mut c, "ekf", a.span(), m);
    }
    if !method.is_gradient() {
        for (v, what) in [
            (raw.batch.as_ref().map(|b| b.span()), "batch"),
            (raw.truncate.as_ref().map(|b| b.span()), "truncate"),
            (raw.l2.as_ref().map(|b| b.span()), "l2"),
            (raw.l2_params.as_ref().map(|b| b.span()), "l2_params"),
        ] {
            if let Some(span) = v {
                c.err(
                    span,
                    format!("`{what}` applies to the gradient methods, not `{}`", method.name()),
                    "the Kalman filters update once per scored row: remove it",
                );
            }
        }
    }

    // Trainable params and their starting values.
    let t = raw.trainable.get_ref();
    let trainable: Vec<(String, Span)> =
        t.params.get_ref().iter().map(|p| (p.get_ref().clone(), c.span(p.span()))).collect();
    if trainable.is_empty() {
        c.err(t.params.span(), "no params are trained", "list them, e.g. params = [\"w\", \"c_*\"]");
    }
    let mut init = Vec::new();
    for (k, v) in &t.init {
        let value = match v.get_ref() {
            RawInit::Value(x) => Some(Init::Value(*x)),
            RawInit::Drawn(RawDrawn { uniform: Some(a), normal: None, orthogonal: None }) => Some(Init::Uniform(*a)),
            RawInit::Drawn(RawDrawn { uniform: None, normal: Some(s), orthogonal: None }) => Some(Init::Normal(*s)),
            RawInit::Drawn(RawDrawn { uniform: None, normal: None, orthogonal: Some(g) }) => Some(Init::Orthogonal(*g)),
            RawInit::Drawn(_) => None,
        };
        let ok = match value {
            Some(Init::Value(x)) => x.is_finite(),
            Some(Init::Uniform(a) | Init::Normal(a) | Init::Orthogonal(a)) => a.is_finite() && a >= 0.0,
            None => false,
        };
        if !ok {
            c.err(
                v.span(),
                format!("the starting value of `{k}` is not usable"),
                "give a finite number, { uniform = A } (uniform in ±A), { normal = SD } (mean 0) or { orthogonal = GAIN } (a param array), with A, SD, GAIN ≥ 0",
            );
        }
        if let Some(init_value) = value {
            init.push(InitRule { pattern: k.clone(), init: init_value, span: c.span(v.span()) });
        }
    }

    // Data.
    let d = raw.data.get_ref();
    let lists = |o: &Option<Spanned<OneOrMany>>| -> Vec<(String, Span)> {
        o.as_ref().map_or(Vec::new(), |o| {
            // Untagged enums cannot hold spanned values: every file points at the whole key.
            let span = Span::new(file, o.span().start, o.span().end);
            o.get_ref().list().into_iter().map(|s| (s.clone(), span)).collect()
        })
    };
    let source = match (&d.gait, &d.csv) {
        (Some(g), None) => {
            if g.get_ref() != "seed000" {
                c.err(
                    g.span(),
                    format!("unknown gait data `{}`", g.get_ref()),
                    "the gait data are `seed000` (gaitutils' normal curves, split as seed 000)",
                );
            }
            for (v, what) in [
                (d.test_csv.as_ref().map(|x| x.span()), "test_csv"),
                (d.test_fraction.as_ref().map(|x| x.span()), "test_fraction"),
            ] {
                if let Some(span) = v {
                    c.err(
                        span,
                        format!("`{what}` does not apply to the gait data"),
                        "seed 000's split has its own test set (test 9)",
                    );
                }
            }
            Source::Seed000
        }
        (None, Some(_)) => {
            let train = lists(&d.csv);
            let test = lists(&d.test_csv);
            if train.is_empty() {
                c.err(raw.data.span(), "no CSV files are given", "csv = \"series.csv\" or a list of files");
            }
            let test_fraction = match (&d.test_fraction, test.is_empty()) {
                (Some(f), true) => c.range(
                    f,
                    "test_fraction",
                    0.0,
                    1.0,
                    true,
                    "the share of each file's last rows held out, e.g. 0.25",
                ),
                (Some(f), false) => {
                    c.err(
                        f.span(),
                        "`test_fraction` and `test_csv` are both given",
                        "hold out rows, or name test files, not both",
                    );
                    0.0
                }
                (None, true) => 0.25,
                (None, false) => 0.0,
            };
            Source::Csv { train, test, test_fraction }
        }
        (Some(g), Some(_)) => {
            c.err(
                g.span(),
                "the data are both `gait` and `csv`",
                "train on one source: csv = [...] or gait = \"seed000\"",
            );
            Source::Seed000
        }
        (None, None) => {
            c.err(
                raw.data.span(),
                "the spec names no data",
                "add csv = \"series.csv\" or gait = \"seed000\" to [data]",
            );
            Source::Seed000
        }
    };
    let pairs = |m: &Spanned<BTreeMap<String, Spanned<String>>>| -> Vec<(String, String, Span)> {
        m.get_ref()
            .iter()
            .map(|(k, v)| (k.clone(), v.get_ref().clone(), Span::new(file, v.span().start, v.span().end)))
            .collect()
    };
    let inputs = pairs(&d.inputs);
    let targets = pairs(&d.targets);
    if targets.is_empty() {
        c.err(
            d.targets.span(),
            "no targets are given",
            "map data columns to the neurons they are the desired values of, e.g. targets = { y = \"y\" }",
        );
    }
    let window = d.window.as_ref().map(|w| c.count(w, "window", 2, 100_000_000, "the rows per window, e.g. 50"));
    let shift =
        d.shift.as_ref().map_or(0, |w| c.count(w, "shift", 0, 1_000_000, "rows from an input to its target, e.g. 1"));
    let warmup = d
        .warmup
        .as_ref()
        .map_or(0, |w| c.count(w, "warmup", 0, 100_000_000, "the rows of each window not scored, e.g. 2"));
    if let (Some(w), Some(ws)) = (window, &d.window)
        && warmup >= w
    {
        c.err(
            ws.span(),
            format!("a window of {w} rows with a warm-up of {warmup} scores nothing"),
            "make the window longer than the warm-up",
        );
    }
    let plot = raw.plot.as_ref().map_or(Vec::new(), |p| {
        p.get_ref()
            .iter()
            .map(|s| {
                if !d.targets.get_ref().contains_key(s.get_ref()) {
                    c.err(
                        s.span(),
                        format!("`{}` is not a target column", s.get_ref()),
                        "plot names target columns (the keys of [data] targets)",
                    );
                }
                s.get_ref().clone()
            })
            .collect()
    });
    if !c.diags.is_empty() {
        return Err(c.diags);
    }
    let mut spans = BTreeMap::new();
    spans.insert("circuit", c.span(raw.circuit.span()));
    spans.insert("out", c.span(raw.out.span()));
    spans.insert("inputs", c.span(d.inputs.span()));
    spans.insert("targets", c.span(d.targets.span()));
    spans.insert("data", c.span(raw.data.span()));
    spans.insert("epochs", c.span(raw.epochs.span()));
    spans.insert("trainable", c.span(t.params.span()));
    let e = raw.epochs.span();
    let fingerprint_text = format!("{}{}", &text[..e.start], &text[e.end..]);
    Ok(Spec {
        circuit: raw.circuit.into_inner(),
        name: raw.name,
        out: raw.out.into_inner(),
        weights: raw.weights.map(|w| {
            let span = c.span(w.span());
            (w.into_inner(), span)
        }),
        seed: raw.seed,
        integrator,
        dt,
        backend,
        epochs,
        batch,
        shuffle: raw.shuffle.unwrap_or(true),
        l2,
        l2_params,
        truncate,
        method,
        trainable,
        init,
        source,
        inputs,
        targets,
        window,
        warmup,
        shift,
        plot,
        spans,
        fingerprint_text,
    })
}
