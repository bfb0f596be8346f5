//! The training spec: a TOML file naming the walk's circuit file, the trial budget, the seed,
//! the controller mode and the walk's numbers. docs/nnm.md documents every key; errors point into
//! the spec file like the language's diagnostics.

use super::walk::{Mode, Settings};
use crate::diag::Diag;
use crate::job::Checker;
use crate::source::{FileId, SourceMap, Span};
use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

/// A whole spec.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    /// The circuit file with circuits `crouch` and `preset` (relative to the spec's directory).
    pub circuit: String,
    /// Robot name or URDF path.
    pub robot: String,
    /// Output prefix (relative to the spec's directory).
    pub out: String,
    /// Trials allowed.
    pub trials: u64,
    /// Seed of the random increments and the sensor noise.
    pub seed: u64,
    /// Networks file to start from (relative to the spec's directory).
    pub networks: Option<String>,
    /// Stop at the first trial that reaches `walk.steps`.
    pub stop_at_success: bool,
    /// Sensor noise scale.
    pub noise: f64,
    /// Longest trial (s of simulated time).
    pub trial_time: f64,
    /// Values for the preset circuit's params.
    pub preset: BTreeMap<String, f64>,
    /// The walk's numbers; `lift` and `crouch` are filled from the preset circuit later.
    pub settings: Settings,
    /// Initial shift limit of the support controllers' angle boundaries (counts).
    pub shift_limit: i32,
    /// The angle boundaries never narrow inside this (counts).
    pub min_reach: i32,
    /// Spans of `circuit`, `robot`, `networks` and of each `[preset]` key.
    pub spans: BTreeMap<String, Span>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    circuit: Spanned<String>,
    #[serde(default = "bioloid")]
    robot: Spanned<String>,
    out: Spanned<String>,
    #[serde(default = "three_hundred")]
    trials: Spanned<i64>,
    #[serde(default = "zero_i")]
    seed: Spanned<i64>,
    #[serde(default = "nnm")]
    mode: Spanned<String>,
    #[serde(default = "yes")]
    learn: bool,
    networks: Option<Spanned<String>>,
    #[serde(default = "yes")]
    stop_at_success: bool,
    #[serde(default = "zero_f")]
    noise: Spanned<f64>,
    #[serde(default = "trial_time")]
    trial_time: Spanned<f64>,
    #[serde(default)]
    preset: BTreeMap<String, Spanned<f64>>,
    #[serde(default)]
    walk: BTreeMap<String, Spanned<f64>>,
}

fn bioloid() -> Spanned<String> {
    Spanned::new(0..0, "bioloid".into())
}
fn three_hundred() -> Spanned<i64> {
    Spanned::new(0..0, 300)
}
fn nnm() -> Spanned<String> {
    Spanned::new(0..0, "nnm".into())
}
fn zero_i() -> Spanned<i64> {
    Spanned::new(0..0, 0)
}
fn zero_f() -> Spanned<f64> {
    Spanned::new(0..0, 0.0)
}
fn yes() -> bool {
    true
}
fn trial_time() -> Spanned<f64> {
    Spanned::new(0..0, 150.0)
}

/// The default walk settings (docs/nnm.md §3 gives the reasons).
pub fn default_settings() -> Settings {
    Settings {
        mode: Mode::Nnm,
        learn: true,
        history: 3,
        threshold: 0,
        backoff: true,
        random_gain: 30.0,
        cop_step: 0.5,
        flexion_step: 4.0,
        tolerance: 0.5,
        full_extension: 8.0,
        move_time: 0.15,
        settle_time: 0.25,
        settle_cop: 0.2,
        preset_time: 0.8,
        timeout: 3.0,
        settle_start: 0.3,
        fall_tilt_deg: 30.0,
        steps: 20,
        lift: 0.0,
        crouch: 0.0,
    }
}

/// A `[walk]` key: its name, its range, whether it must be a whole number, and what it sets.
struct Key {
    name: &'static str,
    lo: f64,
    hi: f64,
    whole: bool,
    set: fn(&mut Spec, f64),
}

const KEYS: &[Key] = &[
    Key { name: "history", lo: 1.0, hi: 10.0, whole: true, set: |s, v| s.settings.history = v as usize },
    Key { name: "threshold", lo: -10.0, hi: 9.0, whole: true, set: |s, v| s.settings.threshold = v as i32 },
    Key { name: "backoff", lo: 0.0, hi: 1.0, whole: true, set: |s, v| s.settings.backoff = v == 1.0 },
    Key { name: "random_gain", lo: 0.0, hi: 1000.0, whole: false, set: |s, v| s.settings.random_gain = v },
    Key { name: "cop_step", lo: 0.05, hi: 5.0, whole: false, set: |s, v| s.settings.cop_step = v },
    Key { name: "flexion_step", lo: 1.0, hi: 50.0, whole: false, set: |s, v| s.settings.flexion_step = v },
    Key { name: "tolerance", lo: 0.0, hi: 5.0, whole: false, set: |s, v| s.settings.tolerance = v },
    Key { name: "full_extension", lo: 0.0, hi: 50.0, whole: false, set: |s, v| s.settings.full_extension = v },
    Key { name: "move_time", lo: 0.005, hi: 2.0, whole: false, set: |s, v| s.settings.move_time = v },
    Key { name: "settle_time", lo: 0.0, hi: 5.0, whole: false, set: |s, v| s.settings.settle_time = v },
    Key { name: "settle_cop", lo: 0.0, hi: 10.0, whole: false, set: |s, v| s.settings.settle_cop = v },
    Key { name: "preset_time", lo: 0.05, hi: 10.0, whole: false, set: |s, v| s.settings.preset_time = v },
    Key { name: "timeout", lo: 0.1, hi: 60.0, whole: false, set: |s, v| s.settings.timeout = v },
    Key { name: "settle_start", lo: 0.0, hi: 10.0, whole: false, set: |s, v| s.settings.settle_start = v },
    Key { name: "fall_tilt_deg", lo: 1.0, hi: 90.0, whole: false, set: |s, v| s.settings.fall_tilt_deg = v },
    Key { name: "steps", lo: 1.0, hi: 1000.0, whole: true, set: |s, v| s.settings.steps = v as u32 },
    Key { name: "shift_limit", lo: 1.0, hi: 150.0, whole: true, set: |s, v| s.shift_limit = v as i32 },
    Key { name: "min_reach", lo: 0.0, hi: 150.0, whole: true, set: |s, v| s.min_reach = v as i32 },
];

/// The names of the `[walk]` keys, for messages and docs.
pub fn walk_keys() -> Vec<&'static str> {
    KEYS.iter().map(|k| k.name).collect()
}

/// Parses a mode name.
pub fn parse_mode(text: &str) -> Option<Mode> {
    [Mode::Nnm, Mode::BiasedRandom, Mode::Random, Mode::None].into_iter().find(|m| m.name() == text)
}

/// Parses and checks a spec (the circuit-dependent checks come later).
pub fn parse(map: &SourceMap, file: FileId) -> Result<Spec, Vec<Diag>> {
    let text = &map.get(file).text;
    let raw: RawSpec = match toml::from_str(text) {
        Ok(r) => r,
        Err(e) => {
            let r = e.span().unwrap_or(0..0);
            let d = Diag::error("rnnc::nnm_spec", format!("the training spec is not valid: {}", e.message()))
                .label(Span::new(file, r.start, r.end.max(r.start)), "here")
                .help("see docs/nnm.md for the keys of a training spec");
            return Err(vec![d]);
        }
    };
    let mut c = Checker::new(file, "rnnc::nnm_spec");
    let trials = *raw.trials.get_ref();
    if !(1..=1_000_000).contains(&trials) {
        c.err(
            raw.trials.span(),
            format!("trials must be 1 to 1000000, not {trials}"),
            "here",
            "the trial budget, e.g. 300",
        );
    }
    let seed = *raw.seed.get_ref();
    if seed < 0 {
        c.err(raw.seed.span(), format!("seed must be 0 or more, not {seed}"), "here", "any whole number from 0 up");
    }
    let mode = parse_mode(raw.mode.get_ref()).unwrap_or_else(|| {
        c.err(
            raw.mode.span(),
            format!("unknown mode `{}`", raw.mode.get_ref()),
            "here",
            "use `nnm`, `biased_random`, `random` or `none`",
        );
        Mode::Nnm
    });
    let noise = *raw.noise.get_ref();
    if !(noise.is_finite() && noise >= 0.0) {
        c.err(raw.noise.span(), format!("noise must be 0 or more, not {noise}"), "here", "0 means exact readings");
    }
    let trial_time = c.positive(&raw.trial_time, "trial_time");
    if trial_time > 0.0
        && let Err(e) = super::loop_settings(trial_time, noise.max(0.0), 0).check()
    {
        c.err(raw.trial_time.span(), e.to_string(), "here", "a trial of a few minutes of simulated time is plenty");
    }
    let mut spans = BTreeMap::new();
    spans.insert("trial_time".to_string(), c.span(raw.trial_time.span()));
    spans.insert("circuit".to_string(), c.span(raw.circuit.span()));
    spans.insert("robot".to_string(), c.span(raw.robot.span()));
    spans.insert("out".to_string(), c.span(raw.out.span()));
    if let Some(n) = &raw.networks {
        spans.insert("networks".to_string(), c.span(n.span()));
    }
    let mut preset = BTreeMap::new();
    for (k, v) in &raw.preset {
        if !v.get_ref().is_finite() {
            c.err(v.span(), format!("`{k}` must be a finite number"), "here", "give the param a number");
        }
        preset.insert(k.clone(), *v.get_ref());
        spans.insert(format!("preset.{k}"), c.span(v.span()));
    }
    let mut spec = Spec {
        circuit: raw.circuit.get_ref().clone(),
        robot: raw.robot.get_ref().clone(),
        out: raw.out.get_ref().clone(),
        trials: trials.max(1) as u64,
        seed: seed.max(0) as u64,
        networks: raw.networks.as_ref().map(|n| n.get_ref().clone()),
        stop_at_success: raw.stop_at_success,
        noise,
        trial_time,
        preset,
        settings: Settings { mode, learn: raw.learn, ..default_settings() },
        shift_limit: 90,
        min_reach: 30,
        spans,
    };
    for (name, v) in &raw.walk {
        let x = *v.get_ref();
        match KEYS.iter().find(|k| k.name == name) {
            None => c.err(
                v.span(),
                format!("unknown [walk] key `{name}`"),
                "here",
                format!("the [walk] keys are: {}", walk_keys().join(", ")),
            ),
            Some(k) if !(x.is_finite() && x >= k.lo && x <= k.hi && (!k.whole || x.fract() == 0.0)) => c.err(
                v.span(),
                format!(
                    "{name} must be {} from {} to {}, not {x}",
                    if k.whole { "a whole number" } else { "a number" },
                    k.lo,
                    k.hi
                ),
                "here",
                "docs/nnm.md gives each key's meaning and default",
            ),
            Some(k) => (k.set)(&mut spec, x),
        }
    }
    if spec.min_reach > spec.shift_limit {
        c.err(
            raw.walk.get("min_reach").map_or(0..0, |v| v.span()),
            format!("min_reach ({}) is beyond shift_limit ({})", spec.min_reach, spec.shift_limit),
            "here",
            "the boundary starts at ±shift_limit and never narrows inside ±min_reach",
        );
    }
    if !c.diags.is_empty() {
        return Err(c.diags);
    }
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_text(text: &str) -> Result<Spec, Vec<Diag>> {
        let mut map = SourceMap::new();
        let file = map.add("t.toml", text);
        parse(&map, file)
    }

    #[test]
    fn the_committed_spec_parses() {
        let s = parse_text(include_str!("../../circuits/bioloid/walk.toml")).expect("parses");
        assert_eq!(s.settings.mode, Mode::Nnm);
        assert_eq!(s.settings.steps, 20);
    }

    #[test]
    fn defaults_and_walk_keys() {
        let s = parse_text("circuit = \"w.rnn\"\nout = \"o\"\n[walk]\nhistory = 4\ntolerance = 0.25\n").unwrap();
        assert_eq!(s.trials, 300);
        assert_eq!(s.robot, "bioloid");
        assert_eq!(s.settings.history, 4);
        assert_eq!(s.settings.tolerance, 0.25);
        assert_eq!(s.settings.threshold, 0);
    }

    #[test]
    fn bad_values_point_at_themselves() {
        let text = "circuit = \"w.rnn\"\nout = \"o\"\nmode = \"magic\"\ntrials = 0\n[walk]\nhistory = 2.5\nspeed = 3\n";
        let mut map = SourceMap::new();
        let file = map.add("t.toml", text);
        let diags = parse(&map, file).unwrap_err();
        assert_eq!(diags.len(), 4, "{diags:?}");
        let shown: Vec<String> = diags.iter().map(|d| crate::diag::render(d, &map, false)).collect();
        assert!(shown.iter().any(|s| s.contains("unknown mode `magic`")));
        assert!(shown.iter().any(|s| s.contains("trials must be")));
        assert!(shown.iter().any(|s| s.contains("history must be a whole number")));
        assert!(shown.iter().any(|s| s.contains("unknown [walk] key `speed`") && s.contains("history")));
        crate::fuzz::assert_spans_inside(&map, &diags);
    }

    #[test]
    fn unknown_top_level_keys_and_bad_toml_are_diagnostics() {
        for text in
            ["circuit = \"w\"\nout = \"o\"\ncolour = 1\n", "circuit = ", "[walk\n", "out = 3\ncircuit = \"c\"\n"]
        {
            let mut map = SourceMap::new();
            let file = map.add("t.toml", text);
            let diags = parse(&map, file).unwrap_err();
            assert_eq!(diags.len(), 1, "{text}: {diags:?}");
            crate::fuzz::assert_spans_inside(&map, &diags);
        }
    }
}
