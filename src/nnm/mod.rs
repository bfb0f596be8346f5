//! The neuronal network model of seed 002: NeuraBASE-style networks of sensor events, motor
//! events and the controller neurons linking them, learned online from rewards, keeping the
//! simulated Bioloid balanced while a preset motion walks it forward.
//!
//! [`network`] is one network of neuron records; [`controller`] one NNM controller (its networks,
//! the prediction by longest match, the reinforcement, the angle boundary); [`walk`] the walking
//! task (the sub-steps, their targets and controllers) as a hook beside the robot's circuit;
//! [`preset`] the preset motion's circuit; [`spec`] the training spec; [`file`] the networks file;
//! [`plot`] the pictures. [`Trainer`] runs trials: a trial is a pure function of the spec, the
//! seed, the trial number and the networks it starts from, so `--resume` from the checkpoint
//! after every trial gives the result an uninterrupted run gives.
//!
//! Files (prefix `out`): `<out>.jsonl` (one line per trial), `<out>.checkpoint.json`,
//! `<out>.networks.json` (the learned networks), `<out>_steps.svg`, `<out>_neurons.svg`, and
//! `<out>_walk.html` and `<out>_walk.svg`, the replay and the plot (as `rnnc run --robot
//! --replay --plot` draws them) of the first trial that reached the step goal. All are written
//! atomically.

pub mod controller;
pub mod file;
pub mod network;
pub mod plot;
pub mod preset;
pub mod spec;
pub mod walk;

use crate::diag::Diag;
use crate::exec::SimError;
use crate::exec::{EngineOptions, Note};
use crate::ir::{Bound, Circuit, Override};
use crate::job::{cut_log, io_diag, write_atomic};
use crate::robot::model::RobotModel;
use crate::robot::rollout::Rollout;
use crate::robot::run::LoopError;
use crate::robot::run::LoopOptions;
use crate::robot::settings::LoopSettings;
use crate::robot::world::PhysicsOptions;
use crate::source::Span;
use file::Networks;
use serde::{Deserialize, Serialize};
use spec::Spec;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use walk::{CONTROLLERS, Settings, Walk};

/// The control tick: 200 Hz, the seed's ~5 ms sensor polling.
pub const CONTROL_DT: f64 = 0.005;
/// The physics rate (Hz).
pub const PHYSICS_RATE: f64 = 1000.0;

/// The robot loop's settings of a trial `trial_time` long ([`LoopSettings::check`]d by the spec).
pub fn loop_settings(trial_time: f64, noise: f64, seed: u64) -> LoopSettings {
    LoopSettings {
        duration: trial_time,
        control_rate: 1.0 / CONTROL_DT,
        physics_rate: PHYSICS_RATE,
        circuit_dt: Some(1e-3),
        noise,
        seed,
        ..LoopSettings::default()
    }
}

/// One trial, as logged (one JSONL line) and kept for the pictures.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// Trial number, from 0.
    pub trial: u64,
    /// Steps completed.
    pub steps: u32,
    /// Whether it ended in a fall.
    pub fell: bool,
    /// Why it ended: `fall`, `steps`, `time`, or what went wrong.
    pub end: String,
    /// The sub-step it ended in.
    pub substep: String,
    /// Simulated time (s).
    pub sim_time_s: f64,
    /// Distance walked along the start heading (m).
    pub distance_m: f64,
    /// Increments taken from the networks.
    pub predictions: u32,
    /// Random increments.
    pub random: u32,
    /// Moments rewarded on target, within tolerance, and penalised for a fall.
    pub rewards: [u32; 3],
    /// Sub-steps that ran out of time.
    pub timeouts: u32,
    /// Neurons of each controller after the trial.
    pub neurons: BTreeMap<String, usize>,
    /// The support controllers' angle boundaries after the trial (counts).
    pub boundaries: BTreeMap<String, [i32; 2]>,
    /// Wall time of the trial (s).
    pub wall_s: f64,
}

/// Everything needed to go on after an interruption.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Trials done.
    pub trials: u64,
    /// The first trial that reached the step goal.
    pub first_success: Option<u64>,
    /// Wall time so far (s).
    pub wall_s: f64,
    /// Every trial so far.
    pub records: Vec<TrialRecord>,
    /// The networks after the last trial.
    pub networks: Networks,
}

/// The outcome of a training run.
pub struct Summary {
    /// Every trial.
    pub records: Vec<TrialRecord>,
    /// The first trial (from 0) that reached the goal.
    pub first_success: Option<u64>,
    /// Wall time (s), summed over resumed runs.
    pub wall_s: f64,
    /// The final networks.
    pub networks: Networks,
    /// Warnings met on the way (a replay that did not reproduce, say).
    pub warnings: Vec<Diag>,
    /// Whether Ctrl-C ended it (the checkpoint holds every whole trial; `--resume` goes on).
    pub interrupted: bool,
}

/// A seed for trial `trial` of a run seeded `seed` (splitmix64 of both).
pub fn trial_seed(seed: u64, trial: u64) -> u64 {
    let mut z = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(trial).wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Everything fixed during a training run.
pub struct Trainer<'c> {
    spec: Spec,
    crouch_bound: Bound,
    preset: &'c Circuit,
    preset_bound: Bound,
    preset_span: Span,
    rollout: Rollout<'c>,
    physics: PhysicsOptions,
    opts: LoopOptions,
    settings: Settings,
    out_prefix: PathBuf,
    start: Option<Networks>,
}

impl<'c> Trainer<'c> {
    /// Sets a run up: `crouch` is bound to `model`, `preset` checked against its ports, the
    /// spec's `[preset]` values bound. It starts from fresh networks unless
    /// [`Trainer::starting_from`] gives some.
    pub fn new(
        spec: Spec,
        crouch: &'c Circuit,
        preset: &'c Circuit,
        model: RobotModel,
        out_prefix: PathBuf,
    ) -> Result<Trainer<'c>, Vec<Diag>> {
        let span = spec.spans.get("circuit").copied().unwrap_or_default();
        let mut diags = Vec::new();
        let mut overrides = Vec::new();
        for (name, v) in &spec.preset {
            match preset.param(name).filter(|_| !name.contains('.')) {
                Some(p) => overrides.push(Override::Param(p, *v)),
                None => {
                    let mut names: Vec<&str> =
                        preset.params.iter().map(|p| p.name.as_str()).filter(|n| !n.contains('.')).collect();
                    names.sort_unstable();
                    diags.push(
                        Diag::error("rnnc::nnm_spec", format!("the preset circuit has no param `{name}`"))
                            .label(
                                spec.spans.get(&format!("preset.{name}")).copied().unwrap_or(span),
                                "not a param of `preset`",
                            )
                            .help(format!("its params are: {}", names.join(", "))),
                    );
                }
            }
        }
        let crouch_bound = crouch.bind(&[]).map_err(|e| vec![e.to_diag(crouch)])?;
        let rollout = Rollout::new(crouch, &crouch_bound, model, &EngineOptions::default()).map_err(|mut d| {
            d.extend(diags.clone());
            d
        })?;
        if !diags.is_empty() {
            return Err(diags);
        }
        // The spec checked these settings; a failure here is the spec's trial_time after all.
        let (opts, physics_dt) = loop_settings(spec.trial_time, spec.noise, spec.seed).check().map_err(|e| {
            vec![
                Diag::error("rnnc::nnm_spec", e.to_string())
                    .label(spec.spans.get("trial_time").copied().unwrap_or(span), "here"),
            ]
        })?;
        let preset_bound = preset.bind(&overrides).map_err(|e| vec![e.to_diag(preset)])?;
        let param = |name: &str| preset.param(name).and_then(|p| preset_bound.params.get(p).copied());
        let (Some(lift), Some(crouch_a)) = (param("lift"), param("a")) else {
            return Err(vec![
                Diag::error("rnnc::nnm_preset", "the preset circuit has no params `lift` and `a`")
                    .label(span, "the circuit file")
                    .help("the walk reads the lift (rad) and the crouch `a` (rad) of the preset circuit"),
            ]);
        };
        // The preset's outputs and commands are checked once here, not at every trial.
        preset::Preset::new(preset, &preset_bound, rollout.ports(), 1e-3, span)?;
        let m = rollout.model();
        let physics = PhysicsOptions {
            dt: physics_dt,
            solver_iterations: m.solver_iterations.unwrap_or(crate::robot::world::DEFAULT_SOLVER_ITERATIONS as usize),
            servo: m.servo.unwrap_or_default(),
            ..PhysicsOptions::default()
        };
        let settings = Settings { lift, crouch: crouch_a, ..spec.settings.clone() };
        Ok(Trainer {
            spec,
            crouch_bound,
            preset,
            preset_bound,
            preset_span: span,
            rollout,
            physics,
            opts: LoopOptions { stop_after_fall: Some(0.0), record: false, ..opts },
            settings,
            out_prefix,
            start: None,
        })
    }

    /// Starts from these networks (checked against the units by [`Networks::load`]).
    pub fn starting_from(mut self, networks: Networks) -> Self {
        self.start = Some(networks);
        self
    }

    /// What the user should know about how the robot's circuit runs (a JIT fallback), once.
    pub fn take_note(&mut self) -> Option<Note> {
        self.rollout.take_note()
    }

    /// The walk's settings, with the preset's lift and crouch.
    pub fn settings(&self) -> &Settings {
        &self.settings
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
    /// The learned networks.
    pub fn networks_path(&self) -> PathBuf {
        self.path(".networks.json")
    }
    /// Steps against trials.
    pub fn steps_path(&self) -> PathBuf {
        self.path("_steps.svg")
    }
    /// Neurons against trials.
    pub fn neurons_path(&self) -> PathBuf {
        self.path("_neurons.svg")
    }
    /// The replay of the first walk that reached the goal.
    pub fn replay_path(&self) -> PathBuf {
        self.path("_walk.html")
    }
    /// The plot of that walk.
    pub fn walk_plot_path(&self) -> PathBuf {
        self.path("_walk.svg")
    }

    /// Fresh networks for this spec.
    pub fn fresh_networks(&self) -> Networks {
        Networks::fresh(&self.settings, self.spec.shift_limit, self.spec.min_reach)
    }

    /// Runs trial `trial` on `networks` (which learn from it, if the spec says so). With
    /// `record`, the recording of the run comes back too; `on_step` hears of every step.
    pub fn trial(
        &mut self,
        networks: &mut Networks,
        trial: u64,
        record: bool,
        on_step: Option<&mut dyn FnMut(u32)>,
    ) -> Result<(TrialRecord, Option<crate::robot::record::Recording>), Diag> {
        let started = std::time::Instant::now();
        let seed = trial_seed(self.spec.seed, trial);
        let preset = preset::Preset::new(self.preset, &self.preset_bound, self.rollout.ports(), 1e-3, self.preset_span)
            .map_err(|d| d.into_iter().next().unwrap_or_else(|| Diag::error("rnnc::nnm_preset", "bad preset")))?;
        let mut walk =
            Walk::new(&self.settings, &mut networks.controllers, preset, self.rollout.ports(), CONTROL_DT, seed)
                .map_err(|e| {
                    Diag::error("rnnc::nnm", e).help("the walk needs the Bioloid's legs, feet pads and torso IMU")
                })?;
        walk.on_step = on_step;
        let opts = LoopOptions { seed, record, ..self.opts };
        let out = self.rollout.run_with(&self.crouch_bound, self.physics, &opts, Some(&mut walk));
        let mut end = walk.end.to_string();
        match &out.error {
            Some(LoopError::Circuit(SimError::Interrupted { .. })) => end = "interrupted".to_string(),
            Some(e) => end = format!("physics: {e}"),
            None => {}
        }
        let stats = walk.stats.clone();
        drop(walk);
        networks.trials += 1;
        let rec = TrialRecord {
            trial,
            steps: stats.steps,
            fell: stats.fell,
            end,
            substep: stats.last_substep,
            sim_time_s: stats.sim_time,
            distance_m: out.metrics.distance_m,
            predictions: stats.predictions,
            random: stats.random,
            rewards: stats.rewards,
            timeouts: stats.timeouts,
            neurons: networks.counts().into_iter().collect(),
            boundaries: networks
                .controllers
                .iter()
                .filter(|c| c.name.contains("support"))
                .map(|c| (c.name.clone(), [c.boundary.lower, c.boundary.upper]))
                .collect(),
            wall_s: started.elapsed().as_secs_f64(),
        };
        Ok((rec, record.then_some(out.recording)))
    }

    fn save(&self, ck: &Checkpoint) -> Result<(), Diag> {
        let path = self.checkpoint_path();
        let text = serde_json::to_string(ck).map_err(|e| io_diag(&path, e))?;
        write_atomic(&path, text.as_bytes())?;
        write_atomic(&self.networks_path(), ck.networks.to_json().as_bytes())?;
        let title = format!("Completed steps per trial ({}, seed {})", self.settings.mode.name(), self.spec.seed);
        if let Ok(svg) = plot::steps_svg(&ck.records, self.settings.steps, &title) {
            write_atomic(&self.steps_path(), svg.as_bytes())?;
        }
        if let Ok(svg) = plot::neurons_svg(&ck.records, &CONTROLLERS, "Neurons per controller") {
            write_atomic(&self.neurons_path(), svg.as_bytes())?;
        }
        Ok(())
    }

    /// Runs (or resumes) the training; `progress` shows a bar on a terminal.
    pub fn run(&mut self, resume: bool, progress: bool) -> Result<Summary, Vec<Diag>> {
        let ckpt_path = self.checkpoint_path();
        let log_path = self.log_path();
        let mut warnings = Vec::new();
        let mut ck = if resume && ckpt_path.exists() {
            let text = std::fs::read_to_string(&ckpt_path).map_err(|e| vec![io_diag(&ckpt_path, e)])?;
            let ck: Checkpoint = serde_json::from_str(&text).map_err(|e| {
                vec![
                    Diag::error("rnnc::nnm", format!("the checkpoint `{}` is damaged: {e}", ckpt_path.display()))
                        .help("delete it (and the log) to start the training afresh"),
                ]
            })?;
            if ck.networks.units != file::Units::of(&self.settings) {
                return Err(vec![
                    Diag::error(
                        "rnnc::nnm",
                        format!("the checkpoint `{}` was made with other units", ckpt_path.display()),
                    )
                    .help("resume with the spec it was made with, or delete it to start afresh"),
                ]);
            }
            cut_log(&log_path, ck.records.len() as u64).map_err(|d| vec![d])?;
            ck
        } else {
            write_atomic(&log_path, b"").map_err(|d| vec![d])?;
            let networks = self.start.clone().unwrap_or_else(|| self.fresh_networks());
            Checkpoint { trials: 0, first_success: None, wall_s: 0.0, records: Vec::new(), networks }
        };
        let mut log =
            std::fs::OpenOptions::new().append(true).open(&log_path).map_err(|e| vec![io_diag(&log_path, e)])?;
        let goal = self.settings.steps;
        let (budget, stop_at_success) = (self.spec.trials, self.spec.stop_at_success);
        let done = |ck: &Checkpoint| ck.trials >= budget || (stop_at_success && ck.first_success.is_some());
        let bar = progress.then(|| {
            let b = indicatif::ProgressBar::new(self.spec.trials);
            b.set_style(
                indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} trials, {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.set_prefix(format!("nnm {}", self.settings.mode.name()));
            b.set_position(ck.trials);
            b
        });
        let mut interrupted = false;
        while !done(&ck) {
            if crate::interrupt::requested() {
                interrupted = true;
                break;
            }
            let trial = ck.trials;
            let before = ck.networks.clone();
            let best = ck.records.iter().map(|r| r.steps).max().unwrap_or(0);
            let neurons: usize = ck.networks.counts().iter().map(|c| c.1).sum();
            let mut on_step = |s: u32| {
                if let Some(b) = &bar {
                    b.set_message(format!("trial {}: step {s}/{goal}, best {best}, {neurons} neurons", trial + 1));
                }
            };
            if let Some(b) = &bar {
                b.set_message(format!("trial {}: step 0/{goal}, best {best}, {neurons} neurons", trial + 1));
            }
            let (rec, _) = self.trial(&mut ck.networks, trial, false, Some(&mut on_step)).map_err(|d| vec![d])?;
            if crate::interrupt::requested() {
                // Half a trial teaches nothing a resumed run would repeat: it is dropped.
                ck.networks = before;
                interrupted = true;
                break;
            }
            let line = serde_json::to_string(&rec).map_err(|e| vec![io_diag(&log_path, e)])?;
            writeln!(log, "{line}").map_err(|e| vec![io_diag(&log_path, e)])?;
            let _ = log.sync_data();
            ck.wall_s += rec.wall_s;
            if rec.steps >= goal && ck.first_success.is_none() {
                ck.first_success = Some(trial);
                // The same trial again, from the same networks, recorded: a trial is a pure
                // function of them, so this is the walk that just happened.
                let mut again = before;
                let (rerun, recording) = self.trial(&mut again, trial, true, None).map_err(|d| vec![d])?;
                if rerun.steps != rec.steps || again != ck.networks {
                    warnings.push(
                        Diag::warning(
                            "rnnc::nnm",
                            format!(
                                "the recorded re-run of trial {} took {} steps, not {}",
                                trial + 1,
                                rerun.steps,
                                rec.steps
                            ),
                        )
                        .help("the replay shows the re-run; please report this, a trial should be deterministic"),
                    );
                }
                if let Some(r) = recording {
                    let title = format!("rnnc nnm: trial {}, {} steps", trial + 1, rerun.steps);
                    let html = crate::robot::replay::to_html_at(&r, &title, 30.0);
                    write_atomic(&self.replay_path(), html.as_bytes()).map_err(|d| vec![d])?;
                    // A trial's record counts steps and keeps no gait metrics: no fall to mark.
                    let opts = crate::robot::plot::Options { title, fall: None };
                    if let Ok(svg) = crate::robot::plot::to_svg_with(&r, &opts) {
                        write_atomic(&self.walk_plot_path(), svg.as_bytes()).map_err(|d| vec![d])?;
                    }
                }
            }
            ck.records.push(rec);
            ck.trials += 1;
            self.save(&ck).map_err(|d| vec![d])?;
            if let Some(b) = &bar {
                b.set_position(ck.trials);
            }
        }
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        Ok(Summary {
            records: ck.records,
            first_success: ck.first_success,
            wall_s: ck.wall_s,
            networks: ck.networks,
            warnings,
            interrupted,
        })
    }
}

/// The final report: trials, the first walk to the goal, steps, neurons per controller.
pub fn report(s: &Summary, goal: u32) -> String {
    let n = s.records.len();
    let steps: Vec<u32> = s.records.iter().map(|r| r.steps).collect();
    let mean = if n == 0 { 0.0 } else { steps.iter().sum::<u32>() as f64 / n as f64 };
    let mut out = format!("trials              {n}\n");
    out.push_str(&match s.first_success {
        Some(k) => format!("first {goal}-step walk trial {}\n", k + 1),
        None => format!("first {goal}-step walk none\n"),
    });
    out.push_str(&format!("steps per trial     mean {mean:.2}, best {}\n", steps.iter().max().copied().unwrap_or(0)));
    out.push_str(&format!("wall time           {:.1} s\n", s.wall_s));
    out.push_str("neurons per controller\n");
    let mut total = 0;
    for (name, count) in s.networks.counts() {
        total += count;
        out.push_str(&format!("  {name:<22} {count}\n"));
    }
    out.push_str(&format!("  {:<22} {total}\n", "all"));
    out
}

/// The directory part of a path, for resolving spec-relative names.
pub fn dir_of(path: &Path) -> &Path {
    path.parent().unwrap_or(Path::new("."))
}
