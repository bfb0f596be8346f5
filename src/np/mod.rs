//! The NP search driver (seed 003 §3–§6): grow a CPG order by order on a simulated robot.
//!
//! A motion is `y = d0*y0 + d1*y1 + ...`: each order's coefficients are params of the base
//! circuit (0 until their order comes). Order by order, the driver determines only that order's
//! params, lower orders fixed, minimising the sum of squared weighted advice over rollouts on the
//! robot; then it writes the grown circuit with every coefficient so far written in.
//!
//! Files (prefix `out` from the spec): `<out>_<order>.rnn` after each order, `<out>.jsonl` with
//! one line per rollout, `<out>.checkpoint.json` after every iteration (written atomically).
//! `--resume` reads the checkpoint, cuts the log back to it and goes on; since a rollout is a pure
//! function of its params and its trial number, the result is the one an uninterrupted run gives.

pub mod advice;
pub mod search;
pub mod spec;

use crate::diag::Diag;
use crate::exec::{EngineOptions, Note};
use crate::ir::{Bound, Circuit, Override};
use crate::job::{io_diag, write_atomic};
use crate::robot::model::RobotModel;
use crate::robot::rollout::Rollout;
use crate::robot::run::LoopOptions;
use crate::robot::settings::LoopSettings;
use crate::robot::world::PhysicsOptions;
use advice::Context;
use rayon::prelude::*;
use search::{Search, SearchState};
use serde::{Deserialize, Serialize};
use spec::Spec;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::sync::Mutex;

/// The summary of one finished order, for the final table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrderResult {
    /// Order name.
    pub name: String,
    /// The params searched and their final values.
    pub params: Vec<(String, f64)>,
    /// Rollouts used.
    pub rollouts: usize,
    /// Wall time (s) spent on it (summed over resumed runs).
    pub wall_s: f64,
    /// Final cost.
    pub cost: f64,
    /// Metrics of the final point: distance (m), fell, torso roll and pitch RMS (deg).
    pub distance_m: f64,
    /// Whether the final point falls.
    pub fell: bool,
    /// Torso RMS (roll and pitch combined, deg).
    pub torso_rms_deg: f64,
    /// Where the grown circuit was written.
    pub file: String,
}

/// The checkpoint: everything needed to go on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Index of the order in progress.
    pub order: usize,
    /// Values of every param decided so far (and the current order's current point).
    pub values: BTreeMap<String, f64>,
    /// The current order's search.
    pub state: Option<SearchState>,
    /// Rollouts done over all orders (numbers the trials; seeds their noise).
    pub trials: u64,
    /// Lines of the log that belong to this checkpoint.
    pub log_lines: u64,
    /// Wall time spent on the current order so far (s).
    pub wall_s: f64,
    /// Finished orders.
    pub done: Vec<OrderResult>,
}

/// The physics rate of every rollout (Hz): the control rate must divide it.
pub const PHYSICS_RATE: f64 = 1000.0;

/// How a search run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Ended {
    /// Every order is done.
    Finished(Vec<OrderResult>),
    /// Ctrl-C stopped it; the checkpoint holds every finished iteration, so `--resume` goes on.
    Interrupted {
        /// The checkpoint file.
        checkpoint: PathBuf,
        /// Trials done and saved.
        trials: u64,
    },
}

/// Compiled rollouts, one per worker that has asked for one: a circuit is compiled once per
/// worker and rebound for every trial, never recompiled.
struct Pool<'c> {
    circuit: &'c Circuit,
    defaults: Bound,
    model: RobotModel,
    opts: EngineOptions,
    free: Mutex<Vec<Rollout<'c>>>,
}

impl<'c> Pool<'c> {
    /// Runs `f` on a rollout of the pool (made when all are busy); `None` if one cannot be made.
    fn with<R>(&self, f: impl FnOnce(&mut Rollout<'c>) -> R) -> Option<R> {
        let spare = self.free.lock().unwrap_or_else(|e| e.into_inner()).pop();
        let mut r = match spare {
            Some(r) => r,
            None => Rollout::new(self.circuit, &self.defaults, self.model.clone(), &self.opts).ok()?,
        };
        let out = f(&mut r);
        self.free.lock().unwrap_or_else(|e| e.into_inner()).push(r);
        Some(out)
    }
}

/// One rollout's result.
struct Trial {
    cost: f64,
    advice: Vec<f64>,
    distance: f64,
    fell: bool,
    torso_rms: f64,
}

/// Everything fixed during a search.
pub struct Driver<'c> {
    spec: Spec,
    /// The neurons the pictures record.
    probes: crate::robot::probe::Probes,
    circuit: &'c Circuit,
    pool: Pool<'c>,
    note: Option<Note>,
    physics: PhysicsOptions,
    opts: LoopOptions,
    ctx: Context,
    /// Source text of the base file and where each top-level param's declaration sits in it.
    base_text: String,
    param_decls: BTreeMap<String, (usize, usize)>,
    out_prefix: PathBuf,
    threads: rayon::ThreadPool,
    /// Each order's physics (its own terrain, when it names one).
    order_physics: Vec<PhysicsOptions>,
    /// The weights file's values (`weights` in the spec), applied before the searched ones.
    weights: Vec<Override>,
}

/// The whole `param NAME = VALUE;` statement around the param name at `start..end` of `text`:
/// back over blanks to the `param` keyword, forward to the `;` (a constant expression holds none).
fn declaration(text: &str, start: usize, end: usize) -> Option<(usize, usize)> {
    let before = text.get(..start)?.trim_end();
    let kw = before.strip_suffix("param")?;
    let from = kw.len();
    let to = end + text.get(end..)?.find(';')? + 1;
    Some((from, to))
}

impl<'c> Driver<'c> {
    /// Sets a search up. `base_text` is the base circuit file's text, `circuit` compiled from it;
    /// `model` the robot; `out_prefix` where outputs go.
    pub fn new(
        spec: Spec,
        circuit: &'c Circuit,
        model: RobotModel,
        base_text: String,
        out_prefix: PathBuf,
        weights: Vec<Override>,
    ) -> Result<Driver<'c>, Vec<Diag>> {
        let mut diags = Vec::new();
        for (o, order) in spec.orders.iter().enumerate() {
            for (p, name) in order.params.iter().enumerate() {
                if circuit.param(name).is_none() || name.contains('.') {
                    let mut names: Vec<&str> =
                        circuit.params.iter().map(|p| p.name.as_str()).filter(|n| !n.contains('.')).collect();
                    names.sort_unstable();
                    diags.push(
                        Diag::error("rnnc::np_spec", format!("the circuit has no param `{name}` to search"))
                            .label(spec.param_spans[o][p], "not a param of the base circuit")
                            .help(format!("the circuit's own params are: {}", names.join(", "))),
                    );
                }
            }
            for (a, adv) in order.advice.iter().enumerate() {
                if let advice::AdviceKind::Neuron { name } = &adv.kind
                    && !circuit.neurons.iter().any(|n| &n.name == name)
                {
                    let mut d = Diag::error("rnnc::np_spec", format!("the circuit has no neuron `{name}` to read as advice"))
                        .help("write the advice as a neuron of the circuit, e.g. `var cost(1) = 0; cost := cost + chest_pitch * chest_pitch;`");
                    if let Some(Some(span)) = spec.neuron_spans[o].get(a) {
                        d = d.label(*span, "no such neuron");
                    }
                    diags.push(d);
                }
            }
        }
        let probes = match crate::robot::probe::select(circuit, &spec.probes, false) {
            Ok(p) => p,
            Err(e) => {
                let mut d = Diag::error("rnnc::np_spec", format!("probe `{}` matches no neuron of the circuit", e.pattern))
                    .help(match &e.suggestion {
                        Some(s) => format!("did you mean `{s}`? (`*` matches any characters, `?` one)"),
                        None => "give neuron names as the CSV of `rnnc run` does (`reflex.cop`), or globs: `*` matches any characters, `?` one".into(),
                    });
                if let Some(span) = spec.spans.get("probes") {
                    d = d.label(*span, "in this list");
                }
                diags.push(d);
                crate::robot::probe::Probes::default()
            }
        };
        let defaults = match circuit.bind(&weights) {
            Ok(b) => b,
            Err(e) => {
                diags.push(e.to_diag(circuit));
                return Err(diags);
            }
        };
        // The loop's settings were checked with the spec; its numbers come from the same place.
        let settings = LoopSettings {
            duration: spec.duration,
            control_rate: spec.control_rate,
            physics_rate: PHYSICS_RATE,
            noise: spec.noise,
            seed: spec.seed,
            method: spec.integrator,
            ..LoopSettings::default()
        };
        let (base_opts, physics_dt) = settings.check().map_err(|e| {
            let mut all = diags.clone();
            all.push(Diag::error("rnnc::np_spec", e.to_string()).label(spec.spans["control_rate"], "here"));
            all
        })?;
        let engine = EngineOptions::new(spec.backend, spec.integrator);
        let mut first = Rollout::new(circuit, &defaults, model.clone(), &engine).map_err(|d| {
            let mut all = diags.clone();
            all.extend(d);
            all
        })?;
        if !diags.is_empty() {
            return Err(diags);
        }
        let note = first.take_note();
        let ports = first.ports().clone();
        let m = first.model();
        let physics = PhysicsOptions {
            dt: physics_dt,
            solver_iterations: m.solver_iterations.unwrap_or(crate::robot::world::DEFAULT_SOLVER_ITERATIONS as usize),
            terrain: spec.terrain,
            servo: m.servo.unwrap_or_default(),
            ..PhysicsOptions::default()
        };
        let sensor = |name: &str| ports.sensors.iter().position(|p| p.name == name);
        let feet = m
            .feet()
            .iter()
            .filter_map(|f| Some((m.pads.iter().find(|p| &p.foot == f)?.link, sensor(&format!("{f}_force"))?)))
            .collect();
        let ctx = Context { mass: m.mass(), feet };
        // A fallen robot teaches nothing more: stop the rollout half a second after.
        let opts = LoopOptions { stop_after_fall: Some(0.5), ..base_opts };
        let mut param_decls = BTreeMap::new();
        for p in &circuit.params {
            if !p.name.contains('.')
                && let Some(range) = declaration(&base_text, p.span.start, p.span.end)
            {
                param_decls.insert(p.name.clone(), range);
            }
        }
        let workers = if spec.workers == 0 { rayon::current_num_threads() } else { spec.workers };
        let threads = rayon::ThreadPoolBuilder::new().num_threads(workers).build().map_err(|e| {
            vec![
                Diag::error("rnnc::np", format!("cannot start {workers} worker threads: {e}"))
                    .help("lower `workers` in the spec"),
            ]
        })?;
        let order_physics = spec
            .orders
            .iter()
            .map(|o| PhysicsOptions { terrain: o.terrain.unwrap_or(spec.terrain), ..physics })
            .collect();
        let pool = Pool { circuit, defaults, model, opts: engine, free: Mutex::new(vec![first]) };
        Ok(Driver {
            spec,
            circuit,
            pool,
            note,
            physics,
            opts,
            ctx,
            base_text,
            param_decls,
            out_prefix,
            threads,
            order_physics,
            weights,
            probes,
        })
    }

    /// What the user should know about how the circuit runs (a JIT fallback), if anything.
    pub fn note(&self) -> Option<&Note> {
        self.note.as_ref()
    }

    fn path(&self, suffix: &str) -> PathBuf {
        let mut s = self.out_prefix.clone().into_os_string();
        s.push(suffix);
        PathBuf::from(s)
    }

    /// The checkpoint file.
    pub fn checkpoint_path(&self) -> PathBuf {
        self.path(".checkpoint.json")
    }

    /// The trial log.
    pub fn log_path(&self) -> PathBuf {
        self.path(".jsonl")
    }

    /// The values bound; `None` when they cannot be (a param making an eps negative, say). Every
    /// name is a param: the spec's were checked, and a checkpoint's are checked on resume.
    fn bound(&self, values: &BTreeMap<String, f64>) -> Option<Bound> {
        let overrides: Option<Vec<Override>> = self
            .weights
            .iter()
            .copied()
            .map(Some)
            .chain(values.iter().map(|(n, v)| self.circuit.param(n).map(|p| Override::Param(p, *v))))
            .collect();
        self.circuit.bind(&overrides?).ok()
    }

    /// Runs one trial: the order's `repeats` rollouts, averaged (see [`Order::repeats`]).
    fn trial(&self, values: &BTreeMap<String, f64>, order: usize, trial: u64) -> Trial {
        let repeats = self.spec.orders[order].repeats.max(1);
        if repeats == 1 {
            return self.rollout_once(values, order, trial, 0);
        }
        let runs: Vec<Trial> = (0..repeats as u64).map(|j| self.rollout_once(values, order, trial, j)).collect();
        let n = runs.len() as f64;
        let mean = |f: &dyn Fn(&Trial) -> f64| runs.iter().map(f).sum::<f64>() / n;
        let advice = (0..runs[0].advice.len()).map(|i| mean(&|t: &Trial| t.advice[i])).collect();
        Trial {
            cost: mean(&|t: &Trial| t.cost),
            advice,
            distance: mean(&|t: &Trial| t.distance),
            // Any fall counts: the log should not hide that one of the repeats fell.
            fell: runs.iter().any(|t| t.fell),
            torso_rms: mean(&|t: &Trial| t.torso_rms),
        }
    }

    /// Runs one rollout, repeat `repeat` of trial `trial`; a point the circuit cannot run at (e.g.
    /// a param making an eps negative) costs as much as the worst fall.
    fn rollout_once(&self, values: &BTreeMap<String, f64>, order: usize, trial: u64, repeat: u64) -> Trial {
        let o = &self.spec.orders[order];
        let advice = &o.advice;
        let duration = o.duration.unwrap_or(self.spec.duration);
        let physics = self.order_physics.get(order).copied().unwrap_or(self.physics);
        let worst =
            Trial { cost: 1e12, advice: vec![f64::NAN; advice.len()], distance: 0.0, fell: true, torso_rms: 0.0 };
        let Some(bound) = self.bound(values) else { return worst };
        // Trial k's first rollout keeps the seed `seed + k`; its repeats draw from seeds 2^32 apart.
        let seed = self.spec.seed.wrapping_add(trial).wrapping_add(repeat << 32);
        let noise = o.noise.unwrap_or(self.spec.noise);
        let opts = LoopOptions { seed, duration, noise, ..self.opts };
        let Some(out) = self.pool.with(|r| r.run(&bound, physics, &opts)) else { return worst };
        let vals: Vec<f64> = advice.iter().map(|a| advice::value(a, &out, self.circuit, &self.ctx, duration)).collect();
        let mut cost: f64 = advice.iter().zip(&vals).map(|(a, v)| (a.weight * v).powi(2)).sum();
        if out.error.is_some() || !cost.is_finite() {
            cost = cost.max(1e12);
        }
        let m = &out.metrics;
        Trial {
            cost,
            advice: vals,
            distance: m.distance_m,
            fell: m.fell,
            torso_rms: (m.torso_roll_rms_deg.powi(2) + m.torso_pitch_rms_deg.powi(2)).sqrt(),
        }
    }

    /// The grown circuit: the base file with every decided param's default written in.
    pub fn grown_source(&self, values: &BTreeMap<String, f64>, header: &str) -> String {
        let mut edits: Vec<(usize, usize, String)> = values
            .iter()
            .filter_map(|(n, v)| {
                let &(a, b) = self.param_decls.get(n)?;
                Some((a, b, format!("param {n} = {};", crate::ir::format_number(*v))))
            })
            .collect();
        edits.sort_by_key(|e| std::cmp::Reverse(e.0));
        let mut text = self.base_text.clone();
        for (a, b, new) in edits {
            text.replace_range(a..b, &new);
        }
        format!("{header}{text}")
    }

    /// Runs (or resumes) the whole search; `progress` shows bars on a terminal. Ctrl-C stops it
    /// after the iteration in progress is abandoned (it is not saved, so `--resume` runs it again).
    pub fn run(&self, resume: bool, progress: bool) -> Result<Ended, Vec<Diag>> {
        let ckpt_path = self.checkpoint_path();
        let log_path = self.log_path();
        let mut ck = if resume && ckpt_path.exists() {
            let text = std::fs::read_to_string(&ckpt_path).map_err(|e| vec![io_diag(&ckpt_path, e)])?;
            let ck: Checkpoint = serde_json::from_str(&text).map_err(|e| {
                vec![
                    Diag::error("rnnc::np", format!("the checkpoint `{}` is damaged: {e}", ckpt_path.display()))
                        .help("delete it (and the log) to start the search afresh"),
                ]
            })?;
            if let Some(name) = ck.values.keys().find(|n| self.circuit.param(n).is_none()) {
                return Err(vec![
                    Diag::error(
                        "rnnc::np",
                        format!(
                            "the checkpoint `{}` sets `{name}`, which the circuit has no param for",
                            ckpt_path.display()
                        ),
                    )
                    .help("the base circuit changed since the search started: delete the checkpoint to start afresh"),
                ]);
            }
            // The log may hold trials after the checkpoint: they will be run again.
            crate::job::cut_log(&log_path, ck.log_lines).map_err(|d| vec![d])?;
            ck
        } else {
            write_atomic(&log_path, b"").map_err(|d| vec![d])?;
            let defaults = self.circuit.bind(&self.weights).ok();
            let values =
                self.circuit.params.iter().filter(|p| !p.name.contains('.')).filter_map(|p| {
                    Some((p.name.clone(), *defaults.as_ref()?.params.get(self.circuit.param(&p.name)?)?))
                });
            Checkpoint {
                order: 0,
                values: values.collect(),
                state: None,
                trials: 0,
                log_lines: 0,
                wall_s: 0.0,
                done: Vec::new(),
            }
        };
        let mut log =
            std::fs::OpenOptions::new().append(true).open(&log_path).map_err(|e| vec![io_diag(&log_path, e)])?;
        while ck.order < self.spec.orders.len() {
            let o = ck.order;
            let order = &self.spec.orders[o];
            let started = std::time::Instant::now();
            let wall_before = ck.wall_s;
            let search = Search {
                method: self.spec.method,
                direction: order.params.iter().map(|p| order.direction.get(p).copied().unwrap_or(0)).collect(),
                delta0: order.params.iter().map(|p| order.delta[p]).collect(),
                min_delta_ratio: order.min_delta_ratio,
                budget: order.budget,
                population: self.spec.population,
                seed: self.spec.seed,
            };
            let mut state = match ck.state.take() {
                Some(s) => s,
                None => {
                    let x = order
                        .params
                        .iter()
                        .map(|p| order.initial.get(p).or(ck.values.get(p)).copied().unwrap_or(0.0))
                        .collect();
                    search.start(x, order.params.iter().map(|p| order.step[p]).collect())
                }
            };
            let bar = progress.then(|| {
                let b = indicatif::ProgressBar::new(order.budget as u64);
                b.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{prefix} [{bar:30}] {pos}/{len} trials, {msg}, {eta} left",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                b.set_prefix(format!("order {}", order.name));
                b.set_position(state.trials as u64);
                b
            });
            while !state.done {
                let mut eval = |points: &[Vec<f64>]| -> Vec<f64> {
                    if crate::interrupt::requested() {
                        return vec![f64::NAN; points.len()];
                    }
                    let first = ck.trials;
                    let trials: Vec<(BTreeMap<String, f64>, Trial)> = self.threads.install(|| {
                        points
                            .par_iter()
                            .enumerate()
                            .map(|(k, p)| {
                                let mut values = ck.values.clone();
                                for (name, v) in order.params.iter().zip(p) {
                                    values.insert(name.clone(), *v);
                                }
                                let t = self.trial(&values, o, first + k as u64);
                                (values, t)
                            })
                            .collect()
                    });
                    // Rollouts cut short by Ctrl-C are not results: nothing of this batch is kept.
                    if crate::interrupt::requested() {
                        return vec![f64::NAN; points.len()];
                    }
                    let mut costs = Vec::with_capacity(trials.len());
                    for (k, (values, t)) in trials.into_iter().enumerate() {
                        let line = serde_json::json!({
                            "trial": first + k as u64,
                            "order": order.name,
                            "params": order.params.iter().map(|p| (p.clone(), values[p])).collect::<BTreeMap<_, _>>(),
                            "advice": order.advice.iter().zip(&t.advice).map(|(a, v)| (a.label(), if v.is_finite() { serde_json::json!(v) } else { serde_json::Value::Null })).collect::<serde_json::Map<_, _>>(),
                            "cost": t.cost,
                            "distance_m": t.distance,
                            "fell": t.fell,
                            "torso_rms_deg": t.torso_rms,
                        });
                        let _ = writeln!(log, "{line}");
                        costs.push(t.cost);
                    }
                    ck.trials += costs.len() as u64;
                    ck.log_lines += costs.len() as u64;
                    costs
                };
                search.step(&mut state, &mut eval);
                if crate::interrupt::requested() {
                    let _ = log.flush();
                    if let Some(b) = &bar {
                        b.abandon();
                    }
                    return Ok(Ended::Interrupted { checkpoint: ckpt_path, trials: ck.trials });
                }
                let _ = log.flush();
                let _ = log.sync_data();
                for (name, v) in order.params.iter().zip(&state.x) {
                    ck.values.insert(name.clone(), *v);
                }
                ck.wall_s = wall_before + started.elapsed().as_secs_f64();
                ck.state = Some(state.clone());
                self.save(&ck).map_err(|d| vec![d])?;
                if let Some(b) = &bar {
                    b.set_position(state.trials as u64);
                    b.set_message(format!("best cost {:.4}", state.cost.unwrap_or(f64::NAN)));
                }
            }
            if let Some(b) = &bar {
                b.finish_and_clear();
            }
            // The final point, measured once more for the table (a pure function: same numbers).
            let final_trial = self.trial(&ck.values, o, u64::MAX);
            if crate::interrupt::requested() {
                return Ok(Ended::Interrupted { checkpoint: ckpt_path, trials: ck.trials });
            }
            let file = self.path(&format!("_{}.rnn", order.name));
            let used = match order.repeats {
                0 | 1 => format!("{} rollouts", state.trials),
                r => format!("{} trials of {r} rollouts", state.trials),
            };
            let header = format!(
                "// Grown by `rnnc np` from {} — order `{}`: {} searched over {used}, cost {}.\n",
                self.spec.base,
                order.name,
                order.params.join(", "),
                crate::ir::format_number(state.cost.unwrap_or(f64::NAN))
            );
            write_atomic(&file, self.grown_source(&ck.values, &header).as_bytes()).map_err(|d| vec![d])?;
            if self.spec.pictures {
                self.pictures(&ck.values, o).map_err(|d| vec![d])?;
            }
            ck.done.push(OrderResult {
                name: order.name.clone(),
                params: order.params.iter().map(|p| (p.clone(), ck.values[p])).collect(),
                rollouts: state.trials * order.repeats.max(1),
                wall_s: ck.wall_s,
                cost: state.cost.unwrap_or(f64::NAN),
                distance_m: final_trial.distance,
                fell: final_trial.fell,
                torso_rms_deg: final_trial.torso_rms,
                file: file.display().to_string(),
            });
            ck.order += 1;
            ck.state = None;
            ck.wall_s = 0.0;
            self.save(&ck).map_err(|d| vec![d])?;
        }
        Ok(Ended::Finished(ck.done))
    }

    /// The pictures of an order's final point: its first rollout (the seed of the table's final
    /// trial) recorded with the spec's probes, as `<out>_<order>.svg` and `<out>_<order>.html`.
    fn pictures(&self, values: &BTreeMap<String, f64>, order: usize) -> Result<(), Diag> {
        let o = &self.spec.orders[order];
        let Some(bound) = self.bound(values) else { return Ok(()) };
        let physics = self.order_physics.get(order).copied().unwrap_or(self.physics);
        let opts = LoopOptions {
            seed: self.spec.seed.wrapping_add(u64::MAX),
            duration: o.duration.unwrap_or(self.spec.duration),
            noise: o.noise.unwrap_or(self.spec.noise),
            record: true,
            // The whole rollout, the fall and what follows it included, as the search judged it.
            ..self.opts
        };
        let out = self.pool.with(|r| {
            r.set_probes(self.probes.clone());
            let out = r.run(&bound, physics, &opts);
            r.set_probes(crate::robot::probe::Probes::default());
            out
        });
        let Some(out) = out else { return Ok(()) };
        let title = format!("rnnc np: {}, order `{}`", self.spec.base, o.name);
        let plot_opts = crate::robot::plot::Options { title: title.clone(), fall: out.metrics.time_to_fall_s };
        if let Ok(svg) = crate::robot::plot::to_svg_with(&out.recording, &plot_opts) {
            write_atomic(&self.path(&format!("_{}.svg", o.name)), svg.as_bytes())?;
        }
        let html = crate::robot::replay::to_html_at(&out.recording, &title, 30.0);
        write_atomic(&self.path(&format!("_{}.html", o.name)), html.as_bytes())
    }

    fn save(&self, ck: &Checkpoint) -> Result<(), Diag> {
        let path = self.checkpoint_path();
        let text = serde_json::to_string_pretty(ck).map_err(|e| io_diag(&path, e))?;
        write_atomic(&path, text.as_bytes())
    }
}

/// The size of the search space the seed compares (§3): choosing m coefficients from n
/// candidate values each, all at once, is `n^m` combinations; in j orders of m/j coefficients
/// each, determined one order after another, it is `j·n^(m/j)`.
pub fn search_space(n: f64, m: f64, j: f64) -> (f64, f64) {
    (n.powf(m), j * n.powf(m / j))
}

/// The final table, one row per order.
pub fn table(results: &[OrderResult]) -> String {
    let mut s = format!(
        "{:<10} {:>8} {:>9} {:>10} {:>10} {:>6} {:>10}  {}\n",
        "order", "rollouts", "wall s", "cost", "distance", "fell", "torso RMS", "coefficients"
    );
    for r in results {
        let coeffs: Vec<String> =
            r.params.iter().map(|(n, v)| format!("{n}={}", crate::ir::format_number(*v))).collect();
        s.push_str(&format!(
            "{:<10} {:>8} {:>9.1} {:>10.4} {:>8.3} m {:>6} {:>6.2} deg  {}\n",
            r.name,
            r.rollouts,
            r.wall_s,
            r.cost,
            r.distance_m,
            if r.fell { "yes" } else { "no" },
            r.torso_rms_deg,
            coeffs.join(" ")
        ));
    }
    s
}
