//! `rnnc robot NAME --ports` and `rnnc run FILE --robot NAME`: the robot front door.

use super::args::RunArgs;
use super::{Exit, Report, words};
use crate::diag::Diag;
use crate::exec::{EngineOptions, SimError, sample_times};
use crate::ir::{Bound, Circuit, format_number};
use crate::robot::model::RobotModel;
use crate::robot::ports::Ports;
use crate::robot::record::Recording;
use crate::robot::rollout::Rollout;
use crate::robot::run::{LoopError, Outcome};
use crate::robot::settings::LoopSettings;
use crate::robot::world::{DEFAULT_SOLVER_ITERATIONS, PhysicsOptions};
use crate::robot::{mcap_file, plot, probe, replay, urdf};
use std::io::Write;
use std::path::Path;

/// Loads a built-in robot by name, or a URDF file by path.
pub fn load_model(report: &mut Report, spec: &str) -> Option<RobotModel> {
    let file = match urdf::builtin(spec) {
        Some((name, text)) => report.map.add(name, text),
        None => {
            let path = Path::new(spec);
            if !path.exists() {
                report.diags.push(
                    Diag::error("rnnc::unknown_robot", format!("there is no robot `{spec}`"))
                        .help(format!("use one of {}, or the path of a URDF file", urdf::BUILTIN.join(", "))),
                );
                return None;
            }
            super::load_file(report, path)?
        }
    };
    match urdf::parse(&report.map, file) {
        Ok(m) => Some(m),
        Err(diags) => {
            report.diags.extend(diags);
            None
        }
    }
}

/// The URDF text of a robot [`load_model`] loaded: a built-in's, or the file's.
fn urdf_text(spec: &str) -> String {
    match urdf::builtin(spec) {
        Some((_, text)) => text.to_string(),
        // The file was read once already; should it have gone since, the MCAP lacks only the text.
        None => std::fs::read_to_string(spec).unwrap_or_default(),
    }
}

/// The diagnostic for a `--probe` that names no neuron.
fn no_probe(e: &probe::NoMatch, circuit: &str) -> Diag {
    let mut help = match &e.suggestion {
        Some(s) => format!("did you mean `{s}`? "),
        None => String::new(),
    };
    let more = if e.neurons > e.examples.len() { ", ..." } else { "" };
    help.push_str(&format!(
        "the circuit has {} neurons ({}{more}); instance members are dotted (`reflex.cop`), `*` matches any \
         characters and `?` one, and `--probe-all` takes them all",
        e.neurons,
        e.examples.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
    ));
    Diag::error("rnnc::probe", format!("--probe `{}` matches no neuron of circuit `{circuit}`", e.pattern)).help(help)
}

/// `rnnc robot NAME [--ports]`.
pub fn describe(spec: &str, ports: bool, report: &mut Report) -> bool {
    let Some(model) = load_model(report, spec) else { return false };
    let p = Ports::of(&model);
    let mut out = std::io::stdout().lock();
    let mut text = format!(
        "robot `{}`: {} links, {} motors, {} sensors, {:.3} kg\n",
        model.name,
        model.links.len(),
        p.motors.len(),
        p.sensors.len(),
        model.mass()
    );
    if !model.provenance.text.is_empty() {
        text.push_str(&format!(
            "provenance: {}\n",
            model.provenance.text.split_whitespace().collect::<Vec<_>>().join(" ")
        ));
    }
    if ports {
        text.push_str(&p.table());
    } else {
        text.push_str("(`--ports` lists every motor and sensor)\n");
    }
    let _ = out.write_all(text.as_bytes());
    true
}

fn io_diag(path: &Path, e: std::io::Error) -> Diag {
    Diag::error("rnnc::io", format!("cannot write `{}`: {e}", path.display()))
        .help("check that the directory exists and is writable")
}

/// Writes `text` to `path` atomically.
pub(crate) fn write_atomic(path: &Path, text: &[u8]) -> Result<(), Diag> {
    crate::atomic::write(path, text).map_err(|e| io_diag(path, e))
}

/// The trajectory as CSV: time, base pose, every joint's angle and target, every sensor, the world
/// CoP, and every probed neuron (`probe:NAME`).
pub fn trajectory_csv(rec: &Recording, root: usize, sample: Option<f64>) -> String {
    let mut s = String::from("t,base_x,base_y,base_z,base_qw,base_qx,base_qy,base_qz,torso_roll,torso_pitch,torso_yaw");
    for j in &rec.joints {
        s.push_str(&format!(",{j},{j}_target"));
    }
    for name in &rec.sensors {
        s.push(',');
        s.push_str(name);
    }
    s.push_str(",cop_world_x,cop_world_y");
    // Probes are prefixed: an output named after a joint, or an input after a sensor, would
    // otherwise repeat a column's name.
    for name in &rec.probes {
        s.push_str(",probe:");
        s.push_str(name);
    }
    s.push('\n');
    // A frame is written at each sample time it reaches (the frames are the control ticks).
    let end = rec.frames.last().map_or(0.0, |f| f.t);
    let mut times = sample.map(|step| sample_times(end, step).peekable());
    for f in &rec.frames {
        if let Some(times) = &mut times {
            if times.peek().is_none_or(|&at| f.t + 1e-9 < at) {
                continue;
            }
            while times.next_if(|&at| at <= f.t + 1e-9).is_some() {}
        }
        s.push_str(&format_number(f.t));
        let base = f.links.get(root).copied().unwrap_or([0.0; 7]);
        for v in base.iter().chain(f.torso_rpy.iter()) {
            s.push(',');
            s.push_str(&format_number(*v));
        }
        for (a, t) in f.angles.iter().zip(&f.targets) {
            s.push(',');
            s.push_str(&format_number(*a));
            s.push(',');
            s.push_str(&format_number(*t));
        }
        for v in &f.sensors {
            s.push(',');
            s.push_str(&format_number(*v));
        }
        match f.cop {
            Some([x, y]) => s.push_str(&format!(",{},{}", format_number(x), format_number(y))),
            None => s.push_str(",,"),
        }
        for k in 0..rec.probes.len() {
            s.push(',');
            // A tick without the value (it cannot happen in a run) is an empty cell, not a shift.
            if let Some(v) = f.probes.get(k) {
                s.push_str(&format_number(*v));
            }
        }
        s.push('\n');
    }
    s
}

/// `rnnc run FILE --robot ...`: the circuit is compiled and bound; this runs it on the robot.
pub fn run(args: &RunArgs, circuit: &Circuit, bound: &Bound, report: &mut Report) -> Exit {
    let Some(spec) = args.robot.as_deref() else { return Exit::Failed };
    let Some(mut model) = load_model(report, spec) else { return Exit::Failed };
    if let Some(a) = args.armature {
        for j in &mut model.joints {
            j.servo.armature = a;
        }
    }
    let settings = LoopSettings {
        duration: args.duration,
        control_rate: args.control_rate,
        physics_rate: args.physics_rate,
        circuit_dt: args.dt_arg,
        method: args.method(),
        noise: args.noise,
        seed: args.seed,
        interpolate_goals: args.interpolate_goals,
    };
    let (opts, physics_dt) = match settings.check() {
        Ok(o) => o,
        Err(e) => {
            report.diags.push(words::settings_error(&e));
            return Exit::Usage;
        }
    };
    let Some(given) = super::inputs::build(circuit, bound, &args.inputs, args.inputs_csv.as_deref(), report) else {
        return Exit::Failed;
    };
    // An input the robot drives cannot also take a value from the command line.
    let ports = Ports::of(&model);
    let driven: Vec<&str> = given
        .named
        .iter()
        .map(|&n| circuit.neurons[n].name.as_str())
        .filter(|name| ports.sensors.iter().any(|p| p.name == *name))
        .collect();
    if !driven.is_empty() {
        let list = driven.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ");
        report.diags.push(
            Diag::error("rnnc::driven_input", format!("{list}: {} drives these inputs with its sensors", model.name))
                .help("--input and --inputs set only the inputs that are not sensors of the robot; drop these"),
        );
        return Exit::Usage;
    }
    let probes = match probe::select(circuit, &args.probes, args.probe_all) {
        Ok(p) => p,
        Err(e) => {
            report.diags.push(no_probe(&e, &circuit.name));
            return Exit::Failed;
        }
    };
    let engine = EngineOptions::new(args.backend, opts.method);
    let mut rollout = match Rollout::with_inputs(circuit, bound, model, &engine, given.source, &given.named) {
        Ok(r) => r,
        Err(d) => {
            report.diags.extend(d);
            return Exit::Failed;
        }
    };
    report.diags.extend(rollout.note().map(words::note));
    rollout.set_probes(probes);
    if rollout.binding().outputs.is_empty() {
        report.diags.push(
            Diag::warning("rnnc::no_motors", format!("circuit `{}` drives none of {}'s motors", circuit.name, rollout.model().name))
                .help(format!(
                    "the robot holds its initial pose; name an output after a joint to drive it, e.g. `output {}(0.01);` (`rnnc robot {spec} --ports` lists them)",
                    rollout.ports().motors.first().map_or("JOINT", |p| p.name.as_str())
                )),
        );
    }
    let physics = PhysicsOptions {
        dt: physics_dt,
        solver_iterations: args
            .solver_iterations
            .map(|n| n as usize)
            .or(rollout.model().solver_iterations)
            .unwrap_or(DEFAULT_SOLVER_ITERATIONS as usize),
        friction: args.friction,
        terrain: args.terrain,
        drop_height: 0.0,
        servo: args.servo.or(rollout.model().servo).unwrap_or_default(),
    };
    let root = rollout.model().root;
    let outcome = rollout.run(bound, physics, &opts);
    let urdf = urdf_text(spec);
    let mut exit =
        if write_outputs(args, &outcome, root, (rollout.model(), &urdf), report) { Exit::Ok } else { Exit::Failed };
    let table = outcome.metrics.table();
    let _ = std::io::stdout().lock().write_all(table.as_bytes());
    let last = outcome.recording.frames.last().map_or(0.0, |f| f.t);
    let written = written_list(args);
    match &outcome.error {
        None => {}
        Some(LoopError::Circuit(SimError::Interrupted { .. })) => {
            report.diags.push(Diag::warning(
                "rnnc::interrupted",
                format!("interrupted at t = {} s; {written}", format_number(last)),
            ));
            exit = Exit::Interrupted;
        }
        Some(e) => {
            report.diags.push(
                Diag::error("rnnc::robot", format!("the run stopped early: {e}"))
                    .help(format!("{written}; for a blow-up try a smaller step (--physics-rate 2000) or more --solver-iterations, and check the circuit's targets")),
            );
            exit = Exit::Failed;
        }
    }
    exit
}

/// What a run that stopped early has written, for the message.
fn written_list(args: &RunArgs) -> String {
    let names: Vec<String> = [&args.out, &args.metrics, &args.replay, &args.plot, &args.mcap]
        .into_iter()
        .flatten()
        .map(|p| format!("`{}`", p.display()))
        .collect();
    if names.is_empty() {
        "the metrics above cover the run up to then".to_string()
    } else {
        format!("what was recorded up to then is in {}", names.join(", "))
    }
}

fn write_outputs(
    args: &RunArgs,
    outcome: &Outcome,
    root: usize,
    (model, urdf): (&RobotModel, &str),
    report: &mut Report,
) -> bool {
    let mut ok = true;
    let mut put = |path: &Path, text: Result<String, String>, report: &mut Report| match text {
        Ok(t) => {
            if let Err(d) = write_atomic(path, t.as_bytes()) {
                report.diags.push(d);
                ok = false;
            }
        }
        Err(e) => {
            report.diags.push(Diag::error("rnnc::plot", format!("cannot draw `{}`: {e}", path.display())));
            ok = false;
        }
    };
    if let Some(p) = &args.out {
        put(p, Ok(trajectory_csv(&outcome.recording, root, args.sample)), report);
    }
    if let Some(p) = &args.metrics {
        put(p, Ok(outcome.metrics.to_json()), report);
    }
    let title = format!("{} on {}", args.file.display(), outcome.recording.robot);
    if let Some(p) = &args.replay {
        put(p, Ok(replay::to_html_at(&outcome.recording, &title, f64::from(args.replay_fps))), report);
    }
    if let Some(p) = &args.plot {
        let opts = plot::Options { title: title.clone(), fall: outcome.metrics.time_to_fall_s };
        put(p, plot::to_svg_with(&outcome.recording, &opts), report);
    }
    if let Some(p) = &args.mcap {
        let src = mcap_file::Source { model, urdf, title: &title };
        match mcap_file::to_mcap(&outcome.recording, &src) {
            Ok(bytes) => {
                if let Err(d) = write_atomic(p, &bytes) {
                    report.diags.push(d);
                    ok = false;
                }
            }
            Err(e) => {
                report.diags.push(Diag::error("rnnc::mcap", format!("cannot write `{}`: {e}", p.display())));
                ok = false;
            }
        }
    }
    ok
}
