//! The search spec: a TOML file naming the base circuit, the robot, and per order the
//! coefficients to determine, the perturbation, the budget and the advice. docs/np.md documents
//! every key. Errors point into the spec file like the language's diagnostics.

use super::advice::{Advice, AdviceKind};
use crate::diag::Diag;
use crate::job::Checker;
use crate::robot::settings::{LoopSettings, SettingsError};
use crate::robot::terrain::Terrain;
use crate::source::{FileId, SourceMap, Span};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::ops::Range;
use toml::Spanned;

/// Search methods.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SearchMethod {
    /// Numerical perturbation (seed 003 and its patent): ±delta per coefficient, a step down the
    /// estimated slope, delta and step halved when no step helps.
    Np,
    /// Nelder–Mead simplex: derivative-free, one rollout per move.
    NelderMead,
    /// A real-coded genetic algorithm over all of an order's params at once (CPG/GA, seed 003
    /// §6.1): elitism, tournament selection, blend crossover, Gaussian mutation.
    Ga,
}

/// One order of the search.
#[derive(Clone, Debug, PartialEq)]
pub struct Order {
    /// Name, used in output file names (`<out>_<name>.rnn`).
    pub name: String,
    /// The params (coefficients) searched at this order.
    pub params: Vec<String>,
    /// Starting values of those params (default: the circuit's).
    pub initial: BTreeMap<String, f64>,
    /// Initial perturbation per param.
    pub delta: BTreeMap<String, f64>,
    /// Initial step per param (how far one move goes along the normalised slope).
    pub step: BTreeMap<String, f64>,
    /// Perturbation sign per param: +1 or -1 tries that side first and alone (a one-sided
    /// difference, half the rollouts); 0 perturbs both ways.
    pub direction: BTreeMap<String, i8>,
    /// Rollouts allowed at this order.
    pub budget: usize,
    /// Stop when every delta has shrunk below this fraction of its initial value.
    pub min_delta_ratio: f64,
    /// The advice, weighted.
    pub advice: Vec<Advice>,
    /// This order's terrain, if it differs from the spec's (e.g. stairs for the last order).
    pub terrain: Option<Terrain>,
    /// This order's rollout length (s), if it differs from the spec's.
    pub duration: Option<f64>,
    /// This order's sensor noise scale, if it differs from the spec's.
    pub noise: Option<f64>,
    /// Rollouts per trial, each with its own noise seed; a trial's cost, advice and metrics are
    /// their means (1: one rollout per trial).
    pub repeats: usize,
}

/// A whole spec.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    /// The base circuit file, as given (relative to the spec's directory).
    pub base: String,
    /// The circuit to run (default: the file's last).
    pub circuit: Option<String>,
    /// A weights file (relative to the spec's directory) giving params their values, with the
    /// span of its name; the orders' own start values apply after it.
    pub weights: Option<(String, Span)>,
    /// Robot name or URDF path.
    pub robot: String,
    /// The ground (`flat`, `stairs:..`, `slope:..` in the spec).
    pub terrain: Terrain,
    /// Rollout length (s).
    pub duration: f64,
    /// Control rate (Hz).
    pub control_rate: f64,
    /// Sensor noise scale.
    pub noise: f64,
    /// Seed of the rollouts' noise.
    pub seed: u64,
    /// Parallel rollouts (0: one per core).
    pub workers: usize,
    /// Output prefix (relative to the spec's directory).
    pub out: String,
    /// Search method.
    pub method: SearchMethod,
    /// Individuals per generation of the genetic algorithm (`method = "ga"`).
    pub population: usize,
    /// How the circuit is integrated in every rollout (`integrator`, default rk4).
    pub integrator: crate::solve::Method,
    /// Which back-end evaluates it (`backend`, default jit).
    pub backend: crate::exec::BackendKind,
    /// The orders, in search order.
    pub orders: Vec<Order>,
    /// Write the pictures of each order's final point (`<out>_<order>.svg` and `.html`: a
    /// rollout recorded as `rnnc run --robot --plot --replay` would).
    pub pictures: bool,
    /// Neurons (names or globs, as `--probe`) recorded in those pictures.
    pub probes: Vec<String>,
    /// Span of each order's `params` array, for later checks against the circuit.
    pub param_spans: Vec<Vec<Span>>,
    /// Span of each `neuron` advice's name, parallel to the orders' advice.
    pub neuron_spans: Vec<Vec<Option<Span>>>,
    /// Span of `base`, `robot`, `terrain`, `control_rate`, `out` (and `probes` when given).
    pub spans: BTreeMap<&'static str, Span>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    base: Spanned<String>,
    circuit: Option<String>,
    weights: Option<Spanned<String>>,
    robot: Spanned<String>,
    #[serde(default = "flat")]
    terrain: Spanned<String>,
    duration: Spanned<f64>,
    #[serde(default = "two_hundred")]
    control_rate: Spanned<f64>,
    #[serde(default = "zero_f")]
    noise: Spanned<f64>,
    #[serde(default)]
    seed: u64,
    #[serde(default = "zero_i")]
    workers: Spanned<i64>,
    out: Spanned<String>,
    #[serde(default = "np")]
    method: Spanned<String>,
    #[serde(default = "twelve")]
    population: Spanned<i64>,
    integrator: Option<Spanned<String>>,
    backend: Option<Spanned<String>>,
    #[serde(default)]
    pictures: bool,
    probes: Option<Spanned<Vec<String>>>,
    order: Vec<RawOrder>,
}

fn zero_f() -> Spanned<f64> {
    Spanned::new(0..0, 0.0)
}
fn zero_i() -> Spanned<i64> {
    Spanned::new(0..0, 0)
}
fn flat() -> Spanned<String> {
    Spanned::new(0..0, "flat".to_string())
}
fn two_hundred() -> Spanned<f64> {
    Spanned::new(0..0, 200.0)
}
fn np() -> Spanned<String> {
    Spanned::new(0..0, "np".to_string())
}
fn twelve() -> Spanned<i64> {
    Spanned::new(0..0, 12)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOrder {
    name: Spanned<String>,
    params: Spanned<Vec<Spanned<String>>>,
    #[serde(default)]
    initial: BTreeMap<String, Spanned<f64>>,
    delta: Spanned<NumberOrTable>,
    step: Spanned<NumberOrTable>,
    #[serde(default)]
    direction: BTreeMap<String, Spanned<i64>>,
    budget: Spanned<i64>,
    #[serde(default = "min_delta_ratio")]
    min_delta_ratio: Spanned<f64>,
    advice: Spanned<Vec<RawAdvice>>,
    terrain: Option<Spanned<String>>,
    duration: Option<Spanned<f64>>,
    noise: Option<Spanned<f64>>,
    repeats: Option<Spanned<i64>>,
}

fn min_delta_ratio() -> Spanned<f64> {
    Spanned::new(0..0, 1.0 / 64.0)
}

#[derive(Deserialize, Clone)]
#[serde(untagged)]
enum NumberOrTable {
    Number(f64),
    Table(BTreeMap<String, f64>),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAdvice {
    kind: Spanned<String>,
    #[serde(default = "one")]
    weight: Spanned<f64>,
    /// For `neuron`: the neuron whose final value is the advice.
    name: Option<Spanned<String>>,
    /// For `progress`: the target speed (m/s).
    target_speed: Option<Spanned<f64>>,
    /// For `cop_margin`: the margin wanted (m).
    margin: Option<Spanned<f64>>,
    /// For `step_period`: the period wanted (s).
    period: Option<Spanned<f64>>,
}

fn one() -> Spanned<f64> {
    Spanned::new(0..0, 1.0)
}

/// The np spec's own checks, beside the shared ones of [`Checker`].
trait NpChecks {
    fn terrain(&mut self, t: &Spanned<String>) -> Terrain;
    fn settings(&mut self, duration: &Spanned<f64>, control_rate: &Spanned<f64>);
}

impl NpChecks for Checker {
    /// Parses a terrain, or says what is wrong with it at its place in the spec.
    fn terrain(&mut self, t: &Spanned<String>) -> Terrain {
        Terrain::parse(t.get_ref()).unwrap_or_else(|e| {
            self.err(
                t.span(),
                format!("bad terrain: {e}"),
                "here",
                "the terrains are flat, stairs:RISE:TREAD and slope:DEG",
            );
            Terrain::Flat
        })
    }

    /// The robot loop's own checks ([`LoopSettings::check`]) of a rollout `duration` long, the
    /// error put on the key it is about.
    fn settings(&mut self, duration: &Spanned<f64>, control_rate: &Spanned<f64>) {
        let s = LoopSettings {
            duration: *duration.get_ref(),
            control_rate: *control_rate.get_ref(),
            physics_rate: super::PHYSICS_RATE,
            ..LoopSettings::default()
        };
        let Err(e) = s.check() else { return };
        let (span, help) = match e {
            SettingsError::NotAMultiple { .. } => (
                control_rate.span(),
                format!(
                    "the physics runs at {} Hz: use a control rate that divides it, such as 200, 250 or 500",
                    super::PHYSICS_RATE
                ),
            ),
            SettingsError::NotPositive { what: "control rate", .. } => {
                (control_rate.span(), "give control_rate a value above 0".to_string())
            }
            _ => (duration.span(), "give each rollout a positive duration of at most a few days".to_string()),
        };
        self.err(span, e.to_string(), "here", help);
    }
}

/// Parses and checks a spec (the circuit-dependent checks come later, see [`super::check_against`]).
pub fn parse(map: &SourceMap, file: FileId) -> Result<Spec, Vec<Diag>> {
    let text = &map.get(file).text;
    let raw: RawSpec = match toml::from_str(text) {
        Ok(r) => r,
        Err(e) => {
            let r = e.span().unwrap_or(0..0);
            let msg = e.message().to_string();
            let d = Diag::error("rnnc::np_spec", format!("the search spec is not valid: {msg}"))
                .label(Span::new(file, r.start, r.end.max(r.start)), "here")
                .help("see docs/np.md for the keys of a search spec");
            return Err(vec![d]);
        }
    };
    let mut c = Checker::new(file, "rnnc::np_spec");
    let duration = c.positive(&raw.duration, "duration");
    let control_rate = c.positive(&raw.control_rate, "control_rate");
    if duration > 0.0 && control_rate > 0.0 {
        c.settings(&raw.duration, &raw.control_rate);
    }
    let terrain = c.terrain(&raw.terrain);
    let noise = *raw.noise.get_ref();
    if !(noise.is_finite() && noise >= 0.0) {
        c.err(raw.noise.span(), format!("noise must be 0 or more, not {noise}"), "here", "0 means exact readings");
    }
    let workers = *raw.workers.get_ref();
    if !(0..=1024).contains(&workers) {
        c.err(
            raw.workers.span(),
            format!("workers must be 0 (one per core) to 1024, not {workers}"),
            "here",
            "use 0, or the number of parallel rollouts wanted",
        );
    }
    let method = match raw.method.get_ref().as_str() {
        "np" => SearchMethod::Np,
        "nelder-mead" => SearchMethod::NelderMead,
        "ga" => SearchMethod::Ga,
        other => {
            c.err(
                raw.method.span(),
                format!("unknown search method `{other}`"),
                "here",
                "use `np`, `nelder-mead` or `ga`",
            );
            SearchMethod::Np
        }
    };
    let integrator = match &raw.integrator {
        None => crate::solve::Method::Rk4,
        Some(m) => crate::solve::Method::from_name(m.get_ref(), 1e-6, 1e-9).unwrap_or_else(|| {
            let names = crate::solve::METHODS.map(|(n, _)| n).join(", ");
            c.err(m.span(), format!("unknown integrator `{}`", m.get_ref()), "here", format!("use one of {names}"));
            crate::solve::Method::Rk4
        }),
    };
    let backend = match &raw.backend {
        None => crate::exec::BackendKind::Jit,
        Some(b) => crate::exec::BackendKind::from_name(b.get_ref()).unwrap_or_else(|| {
            c.err(b.span(), format!("unknown back-end `{}`", b.get_ref()), "here", "use `jit` or `interp`");
            crate::exec::BackendKind::Jit
        }),
    };
    let population = *raw.population.get_ref();
    if !(4..=1000).contains(&population) {
        c.err(
            raw.population.span(),
            format!("population must be 4 to 1000, not {population}"),
            "here",
            "the individuals per generation of `method = \"ga\"`, e.g. 12",
        );
    }
    if raw.order.is_empty() {
        c.err(
            0..0,
            "the spec has no [[order]]",
            "here",
            "add at least one [[order]] table with params, delta, step, budget and advice",
        );
    }
    let mut orders = Vec::new();
    let mut param_spans = Vec::new();
    let mut neuron_spans = Vec::new();
    let mut seen_names: BTreeMap<String, Range<usize>> = BTreeMap::new();
    for o in &raw.order {
        let name = o.name.get_ref().clone();
        if name.is_empty() || !name.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-') {
            c.err(
                o.name.span(),
                format!("order name `{name}` is not usable in a file name"),
                "here",
                "use letters, digits, `_` and `-`",
            );
        }
        if let Some(first) = seen_names.insert(name.clone(), o.name.span()) {
            let d = Diag::error("rnnc::np_spec", format!("two orders are called `{name}`"))
                .label(c.span(o.name.span()), "again here")
                .label(c.span(first), "first here")
                .help("give every order its own name");
            c.diags.push(d);
        }
        let params: Vec<String> = o.params.get_ref().iter().map(|p| p.get_ref().clone()).collect();
        if params.is_empty() {
            c.err(
                o.params.span(),
                "an order must search at least one param",
                "empty",
                "list the coefficients of this order, e.g. params = [\"d2\"]",
            );
        }
        let spans: Vec<Span> = o.params.get_ref().iter().map(|p| c.span(p.span())).collect();
        let table = |c: &mut Checker, v: &Spanned<NumberOrTable>, what: &str| -> BTreeMap<String, f64> {
            let mut out = BTreeMap::new();
            match v.get_ref().clone() {
                NumberOrTable::Number(x) => {
                    for p in &params {
                        out.insert(p.clone(), x);
                    }
                }
                NumberOrTable::Table(t) => {
                    for (k, x) in t {
                        if !params.contains(&k) {
                            c.err(
                                v.span(),
                                format!("{what} names `{k}`, which this order does not search"),
                                "here",
                                format!("the order searches: {}", params.join(", ")),
                            );
                        }
                        out.insert(k, x);
                    }
                    for p in &params {
                        if !out.contains_key(p) {
                            c.err(
                                v.span(),
                                format!("{what} gives no value for `{p}`"),
                                "here",
                                format!("add {p} = ... or give one number for every param"),
                            );
                        }
                    }
                }
            }
            for (k, x) in &out {
                if !(x.is_finite() && *x > 0.0) {
                    c.err(
                        v.span(),
                        format!("{what} of `{k}` must be positive, not {x}"),
                        "here",
                        format!("{what} is a size: give a value above 0"),
                    );
                }
            }
            out
        };
        let delta = table(&mut c, &o.delta, "delta");
        let step = table(&mut c, &o.step, "step");
        let mut direction = BTreeMap::new();
        for (k, v) in &o.direction {
            let d = *v.get_ref();
            if !params.contains(k) || !(-1..=1).contains(&d) {
                c.err(
                    v.span(),
                    format!("direction of `{k}` must be -1, 0 or +1 for a searched param"),
                    "here",
                    "use +1 or -1 to perturb one way only, 0 for both",
                );
            }
            direction.insert(k.clone(), d.clamp(-1, 1) as i8);
        }
        let mut initial = BTreeMap::new();
        for (k, v) in &o.initial {
            if !params.contains(k) || !v.get_ref().is_finite() {
                c.err(
                    v.span(),
                    format!("initial value for `{k}` must be a finite number for a searched param"),
                    "here",
                    format!("the order searches: {}", params.join(", ")),
                );
            }
            initial.insert(k.clone(), *v.get_ref());
        }
        let budget = *o.budget.get_ref();
        if budget < 1 {
            c.err(
                o.budget.span(),
                format!("budget must be at least 1 rollout, not {budget}"),
                "here",
                "give the number of rollouts this order may use",
            );
        }
        let ratio = *o.min_delta_ratio.get_ref();
        if !(ratio.is_finite() && ratio > 0.0 && ratio < 1.0) {
            c.err(
                o.min_delta_ratio.span(),
                format!("min_delta_ratio must lie in (0, 1), not {ratio}"),
                "here",
                "e.g. 0.015625 stops after six halvings",
            );
        }
        let mut advice = Vec::new();
        let mut nspans = Vec::new();
        if o.advice.get_ref().is_empty() {
            c.err(
                o.advice.span(),
                "an order needs at least one advice",
                "empty",
                "e.g. advice = [{ kind = \"fall\", weight = 10 }, { kind = \"progress\", target_speed = 0.05 }]",
            );
        }
        for a in o.advice.get_ref() {
            let weight = *a.weight.get_ref();
            if !(weight.is_finite() && weight >= 0.0) {
                c.err(
                    a.weight.span(),
                    format!("advice weight must be 0 or more, not {weight}"),
                    "here",
                    "weights scale each advice before it is squared",
                );
            }
            let kind = match a.kind.get_ref().as_str() {
                "fall" => Some(AdviceKind::Fall),
                "progress" => {
                    Some(AdviceKind::Progress { target_speed: a.target_speed.as_ref().map_or(0.05, |v| *v.get_ref()) })
                }
                "stability" => Some(AdviceKind::Stability),
                "angular_rate" => Some(AdviceKind::AngularRate),
                "energy" => Some(AdviceKind::Energy),
                "cop_margin" => {
                    Some(AdviceKind::CopMargin { margin: a.margin.as_ref().map_or(0.01, |v| *v.get_ref()) })
                }
                "slip" => Some(AdviceKind::Slip),
                "drift" => Some(AdviceKind::Drift),
                "step_period" => {
                    Some(AdviceKind::StepPeriod { period: a.period.as_ref().map_or(1.0, |v| *v.get_ref()) })
                }
                "neuron" => match &a.name {
                    Some(n) => Some(AdviceKind::Neuron { name: n.get_ref().clone() }),
                    None => {
                        c.err(
                            a.kind.span(),
                            "a `neuron` advice needs the neuron's name",
                            "here",
                            "add name = \"NEURON\": its final value is the advice",
                        );
                        None
                    }
                },
                other => {
                    c.err(
                        a.kind.span(),
                        format!("unknown advice `{other}`"),
                        "here",
                        "the advice are fall, progress, stability, angular_rate, energy, cop_margin, slip, drift, step_period and neuron",
                    );
                    None
                }
            };
            for (v, what) in [(&a.target_speed, "target_speed"), (&a.margin, "margin"), (&a.period, "period")] {
                if let Some(v) = v {
                    let x = *v.get_ref();
                    if !(x.is_finite() && x > 0.0) {
                        c.err(
                            v.span(),
                            format!("{what} must be positive, not {x}"),
                            "here",
                            format!("give {what} a value above 0"),
                        );
                    }
                }
            }
            if let Some(kind) = kind {
                nspans.push(a.name.as_ref().map(|n| c.span(n.span())));
                advice.push(Advice { kind, weight });
            }
        }
        let terrain = o.terrain.as_ref().map(|t| c.terrain(t));
        let duration = o.duration.as_ref().map(|d| {
            let x = c.positive(d, "duration");
            if x > 0.0 && control_rate > 0.0 {
                c.settings(d, &raw.control_rate);
            }
            x
        });
        let order_noise = o.noise.as_ref().map(|n| {
            let x = *n.get_ref();
            if !(x.is_finite() && x >= 0.0) {
                c.err(n.span(), format!("noise must be 0 or more, not {x}"), "here", "0 means exact readings");
            }
            x
        });
        let repeats = o.repeats.as_ref().map_or(1, |r| {
            let k = *r.get_ref();
            if !(1..=100).contains(&k) {
                c.err(
                    r.span(),
                    format!("repeats must be 1 to 100, not {k}"),
                    "here",
                    "the rollouts per trial, each with its own noise: 1 unless the order has noise",
                );
            }
            k.clamp(1, 100) as usize
        });
        orders.push(Order {
            terrain,
            duration,
            noise: order_noise,
            repeats,
            name,
            params,
            initial,
            delta,
            step,
            direction,
            budget: budget.max(0) as usize,
            min_delta_ratio: ratio,
            advice,
        });
        param_spans.push(spans);
        neuron_spans.push(nspans);
    }
    if !c.diags.is_empty() {
        return Err(c.diags);
    }
    let mut spans = BTreeMap::new();
    spans.insert("base", c.span(raw.base.span()));
    spans.insert("robot", c.span(raw.robot.span()));
    spans.insert("terrain", c.span(raw.terrain.span()));
    spans.insert("control_rate", c.span(raw.control_rate.span()));
    spans.insert("out", c.span(raw.out.span()));
    if let Some(p) = &raw.probes {
        spans.insert("probes", c.span(p.span()));
    }
    Ok(Spec {
        base: raw.base.into_inner(),
        circuit: raw.circuit,
        weights: raw.weights.map(|w| {
            let span = c.span(w.span());
            (w.into_inner(), span)
        }),
        robot: raw.robot.into_inner(),
        terrain,
        duration,
        control_rate,
        noise,
        seed: raw.seed,
        workers: workers.max(0) as usize,
        out: raw.out.into_inner(),
        method,
        population: population.clamp(4, 1000) as usize,
        integrator,
        backend,
        orders,
        pictures: raw.pictures,
        probes: raw.probes.map(|p| p.into_inner()).unwrap_or_default(),
        param_spans,
        neuron_spans,
        spans,
    })
}

#[cfg(test)]
mod fuzz {
    //! Bad specs never panic: arbitrary text and damaged copies of the committed specs either
    //! parse or give diagnostics whose labels lie inside the spec and which render.
    use super::parse;
    use crate::source::SourceMap;
    use proptest::prelude::*;

    const SPECS: [&str; 2] =
        [include_str!("../../circuits/hoap1/walk.toml"), include_str!("../../circuits/hoap1/walk_ga.toml")];

    fn check_any(text: &str) {
        let mut map = SourceMap::new();
        let file = map.add("fuzz.toml", text);
        if let Err(diags) = parse(&map, file) {
            assert!(!diags.is_empty(), "an error without a diagnostic: {text:?}");
            crate::fuzz::assert_spans_inside(&map, &diags);
            for d in &diags {
                assert!(!d.message.is_empty(), "{d:?}");
                let shown = crate::diag::render(d, &map, false);
                assert!(shown.contains("rnnc::"), "{shown}");
            }
        }
    }

    #[test]
    fn weights_names_a_file_with_its_span() {
        let text = format!("weights = \"w.npz\"\n{}", SPECS[0]);
        let mut map = SourceMap::new();
        let file = map.add("walk.toml", text.as_str());
        let spec = parse(&map, file).expect("valid");
        let (name, span) = spec.weights.expect("weights");
        assert_eq!((name.as_str(), &text[span.start..span.end]), ("w.npz", "\"w.npz\""));
        let plain = map.add("walk.toml", SPECS[0]);
        let spec = parse(&map, plain).expect("valid");
        assert_eq!(spec.weights, None);
    }

    #[test]
    fn the_committed_specs_parse() {
        for text in SPECS {
            let mut map = SourceMap::new();
            let file = map.add("walk.toml", text);
            assert!(parse(&map, file).is_ok(), "{text}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

        #[test]
        fn random_text_never_panics(text in "\\PC{0,300}") {
            check_any(&text);
        }

        #[test]
        fn random_toml_never_panics(text in "[\\[\\]{}=,.\"' a-z0-9_\\-+\n]{0,300}") {
            check_any(&text);
        }

        #[test]
        fn damaged_specs_never_panic(
            which in 0usize..2,
            edits in proptest::collection::vec(
                (any::<prop::sample::Index>(), 0usize..30, 0u8..3, "[\\[\\]{}=,.\"' a-z0-9_\\-é]{0,8}"),
                1..5,
            ),
        ) {
            let mut t = SPECS[which].to_string();
            for (at, len, kind, insert) in edits {
                crate::fuzz::damage(&mut t, at, len, kind, &insert);
            }
            check_any(&t);
        }
    }
}
