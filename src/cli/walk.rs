//! `rnnc walk`: seed 001's analytic walk generator driving a simulated biped12 (`--robot`), or
//! writing the seed's data set (`--data DIR`). docs/walk.md.

use super::args::WalkArgs;
use super::{Exit, Report};
use crate::diag::Diag;
use crate::exec::SimError;
use crate::ir::format_number;
use crate::robot::model::RobotModel;
use crate::robot::run::{LoopError, Outcome};
use crate::robot::settings::LoopSettings;
use crate::robot::world::{DEFAULT_SOLVER_ITERATIONS, PhysicsOptions};
use crate::robot::{plot, replay};
use crate::walk::dataset::{self, SEQUENCES, TEST, TRAIN};
use crate::walk::drive::{self, SetupError, Walker};
use crate::walk::ik::Leg;
use crate::walk::params::{self, Params};
use std::io::Write;
use std::path::Path;

/// Runs `rnnc walk`.
pub fn walk(args: &WalkArgs, report: &mut Report) -> Exit {
    match (&args.robot, &args.data, &args.goals) {
        (_, Some(dir), _) => data(dir, args.seed, report),
        (Some(robot), None, _) => on_robot(robot, args, report),
        (None, None, Some(path)) => goals_only(path, args, report),
        // clap requires one of the three.
        (None, None, None) => Exit::Usage,
    }
}

/// `rnnc walk --goals OUT.csv` without `--robot`: the timeline on biped12's legs, no physics.
fn goals_only(path: &Path, args: &WalkArgs, report: &mut Report) -> Exit {
    let Some(p) = parameters(args, report) else { return Exit::Failed };
    let Some(model) = super::robot::load_model(report, "biped12") else { return Exit::Failed };
    let Some(walker) = walker_for(&model, p, report) else { return Exit::Failed };
    if write_goals(path, &walker, args.duration, report) { Exit::Ok } else { Exit::Failed }
}

/// The timeline's goals into `path` (atomically).
fn write_goals(path: &Path, walker: &Walker, duration: f64, report: &mut Report) -> bool {
    match super::robot::write_atomic(path, walker.timeline.goals_csv(duration).as_bytes()) {
        Ok(()) => true,
        Err(d) => {
            report.diags.push(d);
            false
        }
    }
}

/// The walker for `model`, or a diagnostic why it cannot walk.
fn walker_for(model: &RobotModel, p: Params, report: &mut Report) -> Option<Walker> {
    match Walker::new(model, p) {
        Ok(w) => Some(w),
        Err(SetupError::Robot(problems)) => {
            let list = problems.join("; ");
            report.diags.push(
                Diag::error("rnnc::walk_robot", format!("the walk generator cannot drive {}: {list}", model.name))
                    .help("the generator is made for biped12's legs (hip yaw, roll, pitch, knee, ankle pitch, roll per leg): use --robot biped12"),
            );
            None
        }
        Err(SetupError::Reach(e)) => {
            report.diags.push(
                Diag::error("rnnc::walk_reach", format!("the walk leaves the legs' reach: {e}"))
                    .help("a shorter stride or a smaller sit keeps the feet within reach"),
            );
            None
        }
    }
}

/// The walk parameters: the robot default with every `--set` applied; bad names and values are
/// diagnostics.
fn parameters(args: &WalkArgs, report: &mut Report) -> Option<Params> {
    let mut p = Params::ROBOT;
    let before = report.diags.len();
    for (name, value) in &args.sets {
        let key = params::canonical(name);
        if let Err(e) = p.set(&key, *value) {
            let d = Diag::error("rnnc::walk_param", format!("--set {name}={}: {e}", format_number(*value)));
            report.diags.push(d.help(params::help_for(&key)));
        }
    }
    if report.diags.len() > before {
        return None;
    }
    let problems = p.problems();
    if !problems.is_empty() {
        for m in problems {
            report.diags.push(Diag::error("rnnc::walk_param", m).help("docs/walk.md §2 lists Table I's values"));
        }
        return None;
    }
    Some(p)
}

fn on_robot(spec: &str, args: &WalkArgs, report: &mut Report) -> Exit {
    let Some(p) = parameters(args, report) else { return Exit::Failed };
    let Some(mut model) = super::robot::load_model(report, spec) else { return Exit::Failed };
    if let Some(a) = args.armature {
        for j in &mut model.joints {
            j.servo.armature = a;
        }
    }
    let Some(walker) = walker_for(&model, p, report) else { return Exit::Failed };
    if let Some(path) = &args.goals
        && !write_goals(path, &walker, args.duration, report)
    {
        return Exit::Failed;
    }
    let settings = LoopSettings { duration: args.duration, ..LoopSettings::default() };
    let (opts, physics_dt) = match settings.check() {
        Ok(o) => o,
        Err(e) => {
            report.diags.push(super::words::settings_error(&e));
            return Exit::Usage;
        }
    };
    let physics = PhysicsOptions {
        dt: physics_dt,
        solver_iterations: args
            .solver_iterations
            .map(|n| n as usize)
            .or(model.solver_iterations)
            .unwrap_or(DEFAULT_SOLVER_ITERATIONS as usize),
        friction: args.friction,
        terrain: args.terrain,
        drop_height: 0.0,
        servo: args.servo.or(model.servo).unwrap_or_default(),
    };
    let circuit = match drive::circuit(&mut report.map) {
        Ok(c) => c,
        Err(d) => {
            report.diags.extend(d);
            return Exit::Failed;
        }
    };
    let root = model.root;
    let outcome = match drive::run(&circuit, model, &walker, physics, &opts) {
        Ok(o) => o,
        Err(d) => {
            report.diags.extend(d);
            return Exit::Failed;
        }
    };
    let mut exit = if write_outputs(args, &outcome, root, report) { Exit::Ok } else { Exit::Failed };
    let mut text = outcome.metrics.table();
    text.push_str(&summary(&p, &outcome));
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
    match &outcome.error {
        None => {}
        Some(LoopError::Circuit(SimError::Interrupted { t })) => {
            report
                .diags
                .push(Diag::warning("rnnc::interrupted", format!("interrupted at t = {} s", format_number(*t))));
            exit = Exit::Interrupted;
        }
        Some(e) => {
            report.diags.push(
                Diag::error("rnnc::robot", format!("the walk stopped early: {e}"))
                    .help("the metrics above cover the run up to then; try more --solver-iterations"),
            );
            exit = Exit::Failed;
        }
    }
    exit
}

/// The lines after the metrics table: speed, heading, and the parameters walked with.
fn summary(p: &Params, o: &Outcome) -> String {
    let m = &o.metrics;
    let speed = if m.duration_s > 0.0 { m.distance_m / m.duration_s } else { 0.0 };
    let yaw = o.recording.frames.last().map_or(0.0, |f| f.torso_rpy[2].to_degrees());
    let period = p.step_points() as f64 * p.time_step;
    let pairs: Vec<String> = p.pairs().iter().map(|(n, v)| format!("{n}={}", format_number(*v))).collect();
    format!(
        "speed              {speed:.4} m/s\nfinal heading      {yaw:.1} deg\nstep period        {period:.3} s (generator)\nparameters         {}\n",
        pairs.join(" ")
    )
}

fn write_outputs(args: &WalkArgs, outcome: &Outcome, root: usize, report: &mut Report) -> bool {
    let mut ok = true;
    let mut put = |path: &Path, text: Result<String, String>, report: &mut Report| match text {
        Ok(t) => {
            if let Err(d) = super::robot::write_atomic(path, t.as_bytes()) {
                report.diags.push(d);
                ok = false;
            }
        }
        Err(e) => {
            report.diags.push(Diag::error("rnnc::plot", format!("cannot draw `{}`: {e}", path.display())));
            ok = false;
        }
    };
    if let Some(p) = &args.csv {
        put(p, Ok(super::robot::trajectory_csv(&outcome.recording, root, None)), report);
    }
    if let Some(p) = &args.metrics {
        put(p, Ok(outcome.metrics.to_json()), report);
    }
    if let Some(p) = &args.replay {
        let title = format!("rnnc walk on {}", outcome.recording.robot);
        put(p, Ok(replay::to_html_at(&outcome.recording, &title, 30.0)), report);
    }
    if let Some(p) = &args.plot {
        let opts = plot::Options {
            title: format!("rnnc walk on {}", outcome.recording.robot),
            fall: outcome.metrics.time_to_fall_s,
        };
        put(p, plot::to_svg_with(&outcome.recording, &opts), report);
    }
    ok
}

/// `rnnc walk --data DIR`: the grid on biped12's legs, written atomically file by file.
fn data(dir: &Path, seed: u64, report: &mut Report) -> Exit {
    let Some(model) = super::robot::load_model(report, "biped12") else { return Exit::Failed };
    let leg = match Leg::of(&model, "r") {
        Ok(l) => l,
        Err(p) => {
            report.diags.push(Diag::error("rnnc::walk_robot", p.join("; ")));
            return Exit::Failed;
        }
    };
    let seqs = match dataset::build(&leg, seed) {
        Ok(s) => s,
        Err(b) => {
            let (p, e) = *b;
            report
                .diags
                .push(Diag::error("rnnc::walk_reach", format!("a grid point leaves the legs' reach: {e} ({p:?})")));
            return Exit::Failed;
        }
    };
    if let Err(d) = dataset::write(dir, &seqs) {
        report.diags.push(d);
        return Exit::Failed;
    }
    let _ = writeln!(
        std::io::stdout().lock(),
        "{SEQUENCES} sequences of {} × 12 in `{}`: {TRAIN} in train/, {TEST} in test/ (seed {seed}); index.csv lists their parameters",
        dataset::ROWS,
        dir.display()
    );
    Exit::Ok
}
