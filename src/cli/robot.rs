//! `rnnc robot NAME --ports` and `rnnc run FILE --robot NAME`: the robot front door.

use super::Report;
use super::args::{BackendArg, MethodArg, RunArgs};
use crate::diag::Diag;
use crate::ir::{Bound, Circuit, format_number};
use crate::robot::model::RobotModel;
use crate::robot::ports::Ports;
use crate::robot::record::Recording;
use crate::robot::rollout::{Evaluator, Rollout};
use crate::robot::run::{LoopOptions, Outcome};
use crate::robot::world::{DEFAULT_SOLVER_ITERATIONS, PhysicsOptions};
use crate::robot::{plot, replay, urdf};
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
fn write_atomic(path: &Path, text: &[u8]) -> Result<(), Diag> {
    crate::atomic::write(path, text).map_err(|e| io_diag(path, e))
}

/// The trajectory as CSV: time, base pose, every joint's angle and target, every sensor.
pub fn trajectory_csv(rec: &Recording, root: usize, sample: Option<f64>) -> String {
    let mut s = String::from("t,base_x,base_y,base_z,base_qw,base_qx,base_qy,base_qz,torso_roll,torso_pitch,torso_yaw");
    for j in &rec.joints {
        s.push_str(&format!(",{j},{j}_target"));
    }
    for name in &rec.sensors {
        s.push(',');
        s.push_str(name);
    }
    s.push_str(",cop_world_x,cop_world_y\n");
    let mut next = 0.0;
    for f in &rec.frames {
        if let Some(step) = sample {
            if f.t + 1e-9 < next {
                continue;
            }
            next += step;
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
            Some([x, y]) => s.push_str(&format!(",{},{}\n", format_number(x), format_number(y))),
            None => s.push_str(",,\n"),
        }
    }
    s
}

/// `rnnc run FILE --robot ...`: the circuit is compiled and bound; this runs it on the robot.
pub fn run(args: &RunArgs, circuit: &Circuit, bound: &Bound, report: &mut Report) -> bool {
    let Some(spec) = args.robot.as_deref() else { return false };
    let Some(model) = load_model(report, spec) else { return false };
    let rollout = match Rollout::new(circuit, model) {
        Ok(r) => r,
        Err(d) => {
            report.diags.extend(d);
            return false;
        }
    };
    let per_tick = args.physics_rate / args.control_rate;
    if (per_tick - per_tick.round()).abs() > 1e-9 || per_tick.round() < 1.0 {
        report.diags.push(
            Diag::error(
                "rnnc::rates",
                format!(
                    "--physics-rate {} is not a whole multiple of --control-rate {}",
                    args.physics_rate, args.control_rate
                ),
            )
            .help("choose rates such as 1000 and 200 (five physics steps per control tick)"),
        );
        return false;
    }
    let steps = args.duration * args.physics_rate;
    if steps > 1e9 {
        report.diags.push(
            Diag::error("rnnc::too_long", format!("--duration {} asks for {steps:.1e} physics steps", args.duration))
                .help("shorten --duration or lower --physics-rate"),
        );
        return false;
    }
    let control_dt = 1.0 / args.control_rate;
    if args.step() > control_dt * (1.0 + 1e-9) {
        report.diags.push(
            Diag::error(
                "rnnc::rates",
                format!("--dt {} is longer than a control tick ({} s)", args.step(), format_number(control_dt)),
            )
            .help("the circuit advances tick by tick: use --dt no larger than 1/--control-rate"),
        );
        return false;
    }
    let method = match args.method {
        MethodArg::Rodas4 => {
            report.diags.push(
                Diag::error("rnnc::method", "rodas4 is not offered in closed loop with a robot yet")
                    .help("use --method rk4 (the default), euler or dopri5"),
            );
            return false;
        }
        other => other.method(args.rtol, args.atol),
    };
    let physics = PhysicsOptions {
        dt: 1.0 / args.physics_rate,
        solver_iterations: args
            .solver_iterations
            .map(|n| n as usize)
            .or(rollout.model().solver_iterations)
            .unwrap_or(DEFAULT_SOLVER_ITERATIONS as usize),
        friction: args.friction,
        terrain: args.terrain,
        drop_height: 0.0,
    };
    let root = rollout.model().root;
    let opts = LoopOptions {
        duration: args.duration,
        control_dt,
        circuit_dt: args.step(),
        method,
        noise: args.noise,
        seed: args.seed,
        stop_after_fall: None,
        record: true,
    };
    let outcome = match args.backend {
        BackendArg::Interp => rollout.run(bound, physics, &opts, Evaluator::Interp),
        BackendArg::Jit => rollout.run(bound, physics, &opts, Evaluator::Jit).or_else(|e| {
            report.diags.push(
                Diag::warning("rnnc::jit_fallback", format!("the JIT could not compile this circuit: {e}"))
                    .help("running it with the interpreter instead (same results, slower)"),
            );
            rollout.run(bound, physics, &opts, Evaluator::Interp)
        }),
    };
    let outcome = match outcome {
        Ok(o) => o,
        Err(e) => {
            report.diags.push(Diag::error("rnnc::jit", format!("the circuit could not be evaluated: {e}")));
            return false;
        }
    };
    let mut ok = write_outputs(args, &outcome, root, report);
    let table = outcome.metrics.table();
    let _ = std::io::stdout().lock().write_all(table.as_bytes());
    if let Some(e) = &outcome.error {
        let last = outcome.recording.frames.last().map_or(0.0, |f| f.t);
        report.diags.push(
            Diag::error("rnnc::robot", format!("the run stopped early: {e}"))
                .help(format!("what was recorded up to t = {} s has been written; for a blow-up try a smaller step (--physics-rate 2000) or more --solver-iterations, and check the circuit's targets", format_number(last))),
        );
        ok = false;
    }
    ok
}

fn write_outputs(args: &RunArgs, outcome: &Outcome, root: usize, report: &mut Report) -> bool {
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
    if let Some(p) = &args.replay {
        let title = format!("{} on {}", args.file.display(), outcome.recording.robot);
        put(p, Ok(replay::to_html_at(&outcome.recording, &title, f64::from(args.replay_fps))), report);
    }
    if let Some(p) = &args.plot {
        put(p, plot::to_svg(&outcome.recording), report);
    }
    ok
}
