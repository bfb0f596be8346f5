//! The command-line grammar (clap derive).

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// rnnc: compile and run RNN circuits (Nagashima's CPG language).
#[derive(Debug, Parser)]
#[command(name = "rnnc", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Check circuit files; exit 0 when all are valid, else print diagnostics and exit 1.
    Check {
        /// The `.rnn` files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Also print each file's parameter count (of its last circuit): the total, and each
        /// param array with its shape.
        #[arg(long)]
        info: bool,
    },
    /// Simulate a circuit and print its neurons as CSV.
    #[command(allow_negative_numbers = true)]
    Run(Box<RunArgs>),
    /// Explore circuits interactively (reads commands from stdin when it is not a terminal).
    Repl {
        /// A `.rnn` file to load first.
        file: Option<PathBuf>,
    },
    /// Grow a CPG order by order with the NP search (a TOML spec; see docs/np.md).
    Np {
        /// The search spec.
        spec: PathBuf,
        /// Continue from the spec's checkpoint (same result as an uninterrupted run).
        #[arg(long)]
        resume: bool,
    },
    /// Train a circuit's params on data (a TOML spec; see docs/learn.md, "rnnc train").
    ///
    /// The spec (paths relative to the spec's own folder; * marks a required key):
    ///
    ///   circuit = "net.rnn"        * the circuit file (name = "..." picks one; default: the last)
    ///   out = "out"                  the output folder
    ///   weights = "w.npz"            start values from a weights file (.npz, .npy,
    ///                                .safetensors); `init` rules apply after it
    ///   seed = 0                     seeds the initialisers and the window order
    ///   integrator = "euler"         "euler" or "rk4": gradients of the fixed-step trajectory
    ///   dt = 1                     * the step: one data row per step
    ///   backend = "jit"              "jit" or "interp" for the derived programs
    ///   method = "adam"            * "adam" or "sgd" (over BPTT), "ekf" or "dekf" (over RTRL)
    ///   epochs = 100               * passes over the training windows
    ///   batch = 1                    windows per update (0: all); adam and sgd only
    ///   shuffle = true               a new seeded window order every epoch
    ///   l2 = 0                       L2 penalty lambda * sum(theta^2); adam and sgd only
    ///   truncate = 20                truncated BPTT over this many steps; adam and sgd only
    ///   plot = ["y"]                 the target columns drawn in fit.svg (default: all)
    ///   [adam]   lr = 1e-3, beta_1 = 0.9, beta_2 = 0.999, epsilon = 1e-7 (Keras's defaults)
    ///   [sgd]    lr = 0.01, momentum = 0
    ///   [ekf]    p0 = 1000, q = 1e-5, r = 100, eta = 1 (each a number or { start, end,
    ///            updates, kind = "geometric" or "linear" }), lambda = 1 (forgetting);
    ///            for ekf and dekf (node-decoupled), one update per scored row
    ///   [trainable]
    ///   params = ["w", "c_*"]      * names or patterns (* any run, ? one character) of the
    ///                                circuit's own params, or of param arrays, instances' too
    ///                                (`lstm.kernel`, "lstm.*": every element)
    ///   init = { w = 0.5, "c_*" = { uniform = 0.1 }, "d_*" = { normal = 0.05 } }
    ///                                starting values (default: the file's); drawn from `seed`
    ///   [data]
    ///   csv = ["a.csv", "b.csv"]     CSV series `t,NAME,...`, one sequence per file, rows dt apart;
    ///                                a `*` in a file name takes every match (`train/*.csv`)
    ///   test_csv = "test.csv"        the test sequences (or test_fraction = 0.25 of each file's
    ///                                last rows)
    ///   gait = "seed000"             instead of csv: seed 000's gait split (8 + 1 tests,
    ///                                gaitutils' normal data fetched from PyPI)
    ///   inputs = { u = "u" }       * column -> input port (every port gets one)
    ///   targets = { y = "out" }    * column -> the neuron it is the desired value of
    ///   window = 50                  rows per window (default: each sequence whole); every
    ///                                window starts from the circuit's initial state
    ///   warmup = 2                   rows at the start of each window that are not scored
    ///   shift = 1                    step k reads row k's inputs, is scored on row k + shift's
    ///                                targets (1: next-step prediction; default 0)
    ///
    /// The loss is seed 000's E = mean over the scored rows of 1/2 |S_d - S|^2. Written to `out`
    /// (atomically, after every epoch): trained.rnn (the circuit file with the learned values),
    /// trained.npz when the circuit has param arrays (every one, Keras naming `lstm/kernel`),
    /// train.jsonl (one line per epoch: train and test E), checkpoint.json; at the end loss.svg
    /// and fit.svg. Ctrl-C stops between two updates and saves the checkpoint; --resume goes on.
    #[command(verbatim_doc_comment)]
    Train {
        /// The training spec.
        spec: PathBuf,
        /// Continue from the checkpoint in the spec's `out` folder (same result as an
        /// uninterrupted run; the spec may raise `epochs`).
        #[arg(long)]
        resume: bool,
        /// Stop after this many updates, as Ctrl-C would (a test hook).
        #[arg(long, hide = true, value_name = "UPDATES")]
        stop_after: Option<u64>,
    },
    /// Train the neuronal network model to balance the Bioloid's walk (seed 002; docs/nnm.md).
    Nnm(Box<NnmArgs>),
    /// Seed 001's analytic walk generator: drive biped12 with it (--robot), or write the seed's
    /// data set of 864 sequences (--data DIR). See docs/walk.md.
    #[command(allow_negative_numbers = true)]
    Walk(Box<WalkArgs>),
    /// Describe a simulated robot: its model, and with --ports every motor and sensor port.
    Robot {
        /// A built-in robot (hoap1, bioloid, biped12) or the path of a URDF file.
        robot: String,
        /// List every joint and sensor name with its unit and range.
        #[arg(long)]
        ports: bool,
    },
    /// Print a circuit as a Graphviz DOT graph (neurons, wires, cables).
    Graph {
        /// The `.rnn` file.
        file: PathBuf,
        /// The circuit to draw (default: the file's last).
        #[arg(long)]
        circuit: Option<String>,
    },
}

/// `--method`: the names and lines of [`crate::solve::METHODS`], the one table of methods.
fn method_parser() -> impl TypedValueParser<Value = String> {
    PossibleValuesParser::new(crate::solve::METHODS.map(|(name, what)| PossibleValue::new(name).help(what)))
}

/// `--backend`: the names of [`crate::exec::BackendKind::ALL`].
fn backend_parser() -> impl TypedValueParser<Value = crate::exec::BackendKind> {
    let help = |b| match b {
        crate::exec::BackendKind::Jit => {
            "native code compiled with cranelift (falls back to the interpreter if it cannot)"
        }
        crate::exec::BackendKind::Interp => "the reference interpreter",
    };
    PossibleValuesParser::new(crate::exec::BackendKind::ALL.map(|(name, b)| PossibleValue::new(name).help(help(b))))
        .try_map(|name| crate::exec::BackendKind::from_name(&name).ok_or("unknown back-end"))
}

/// Options of `rnnc run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The `.rnn` file.
    pub file: PathBuf,
    /// The circuit to run (default: the file's last).
    #[arg(long)]
    pub circuit: Option<String>,
    /// End time T in seconds.
    #[arg(long, default_value_t = 10.0, value_parser = non_negative)]
    pub duration: f64,
    /// Step size H in seconds [default: 0.001]; for dopri5 and rodas4 the first trial step,
    /// chosen automatically when not given.
    #[arg(long = "dt", value_name = "DT", value_parser = positive)]
    pub dt_arg: Option<f64>,
    /// Integration method.
    #[arg(long, default_value = "rk4", value_parser = method_parser())]
    pub method: String,
    /// How the circuit is evaluated.
    #[arg(long, default_value = "jit", value_parser = backend_parser())]
    pub backend: crate::exec::BackendKind,
    /// Relative tolerance of dopri5 and rodas4.
    #[arg(long, default_value_t = 1e-6, value_parser = positive)]
    pub rtol: f64,
    /// Absolute tolerance of dopri5 and rodas4.
    #[arg(long, default_value_t = 1e-9, value_parser = positive)]
    pub atol: f64,
    /// Sample interval S: one CSV row at 0, S, 2S, ... (default: H).
    #[arg(long, value_parser = positive)]
    pub sample: Option<f64>,
    /// Set params from a weights file: .npz (numpy.savez), .npy or .safetensors; an array
    /// `lstm/kernel` sets the param array `lstm.kernel` (its shape exactly the declared one), a
    /// scalar one a scalar param. --set values apply after it.
    #[arg(long, value_name = "W.npz")]
    pub weights: Option<PathBuf>,
    /// Set a param, or a neuron's initial value: NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = name_value)]
    pub sets: Vec<(String, f64)>,
    /// Hold an input port at a constant: NAME=VALUE (repeatable).
    #[arg(long = "input", value_name = "NAME=VALUE", value_parser = name_value)]
    pub inputs: Vec<(String, f64)>,
    /// Read input ports from a CSV time series (header `t,NAME,...`; linear between rows).
    #[arg(long = "inputs", value_name = "CSV")]
    pub inputs_csv: Option<PathBuf>,
    /// Run one copy of the circuit per value of a param or initial value, N values from A to B
    /// evenly, all advanced together: NAME=A:B:N. Repeated, every combination runs. The CSV
    /// has one row per sample time and copy, the swept values after `t` (docs/language.md).
    #[arg(long = "sweep", value_name = "NAME=A:B:N", value_parser = sweep, conflicts_with = "robot")]
    pub sweeps: Vec<Sweep>,
    /// Write the CSV here instead of stdout (atomically: a temporary file, then a rename). With
    /// --robot: the whole trajectory (base pose, joint angles and targets, sensors).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run the circuit in closed loop with a simulated robot: hoap1, bioloid, biped12, or a URDF file.
    #[arg(long, value_name = "NAME|URDF")]
    pub robot: Option<String>,
    /// The ground: flat, stairs:RISE:TREAD (m) or slope:DEG.
    #[arg(long, requires = "robot", value_parser = terrain, default_value = "flat")]
    pub terrain: crate::robot::terrain::Terrain,
    /// Control rate (Hz): sensors are read and motor targets set this often.
    #[arg(long, requires = "robot", default_value_t = 200.0, value_parser = positive)]
    pub control_rate: f64,
    /// Physics rate (Hz); a whole multiple of the control rate.
    #[arg(long, requires = "robot", default_value_t = 1000.0, value_parser = positive)]
    pub physics_rate: f64,
    /// Physics solver iterations per step (more: stiffer joints and contacts, slower); default: the
    /// robot file's `<rnnc:physics>`, else 4.
    #[arg(long, requires = "robot", value_parser = clap::value_parser!(u32).range(1..=64))]
    pub solver_iterations: Option<u32>,
    /// How the servos make their torque: motor (rapier's joint motor, softer than kp at few
    /// solver iterations) or pd (explicit PD torques, as stiff as kp at any); default: the robot
    /// file's `<rnnc:physics servo>`, else motor (docs/robots.md §4).
    #[arg(long, requires = "robot", value_parser = servo_model)]
    pub servo: Option<crate::robot::model::ServoModel>,
    /// Give every servo this armature (kg·m², docs/robots.md §4 and §9) instead of the robot
    /// file's: a change to the robot model (biped12 needs 0.001 to carry a walk, docs/walk.md §6).
    #[arg(long, requires = "robot", value_name = "KG_M2", value_parser = non_negative)]
    pub armature: Option<f64>,
    /// Foot–ground friction coefficient.
    #[arg(long, requires = "robot", default_value_t = 0.9, value_parser = non_negative)]
    pub friction: f64,
    /// Move each servo goal linearly from one control tick's value to the next over the physics
    /// steps between them, as a servo given a trajectory does, instead of holding it for the
    /// tick (for a slow control rate, such as one gait sample per tick).
    #[arg(long, requires = "robot")]
    pub interpolate_goals: bool,
    /// Sensor noise, as a multiple of the documented standard deviations (0: exact readings).
    #[arg(long, requires = "robot", default_value_t = 0.0, value_parser = non_negative)]
    pub noise: f64,
    /// Seed of the sensor noise (runs with the same seed are identical).
    #[arg(long, requires = "robot", default_value_t = 0)]
    pub seed: u64,
    /// Write the gait metrics as JSON here.
    #[arg(long, requires = "robot", value_name = "PATH")]
    pub metrics: Option<PathBuf>,
    /// Write a self-contained HTML page that replays the run in 3D.
    #[arg(long, requires = "robot", value_name = "PATH.html", value_parser = extension(&["html", "htm"]))]
    pub replay: Option<PathBuf>,
    /// Frames per second of run time kept in the --replay page (1 to 60): fewer make the page of a
    /// long run smaller.
    #[arg(long, requires = "replay", value_name = "FPS", default_value_t = 60, value_parser = clap::value_parser!(u32).range(1..=60))]
    pub replay_fps: u32,
    /// Plot the run as SVG: joints by limb (goal and measured), the feet's contact phases and
    /// forces, the CoP in the stance foot with its sole, base height and speed, torso roll and
    /// pitch, and the probed neurons.
    #[arg(long, requires = "robot", value_name = "PATH.svg", value_parser = extension(&["svg"]))]
    pub plot: Option<PathBuf>,
    /// Write the run as an MCAP file for Foxglove and ROS 2 tools: joint states, IMU, foot forces,
    /// CoP, base pose, /tf, the probed neurons and the robot's URDF (docs/robots.md §8).
    #[arg(long, requires = "robot", value_name = "PATH.mcap", value_parser = extension(&["mcap"]))]
    pub mcap: Option<PathBuf>,
    /// Record this neuron at every control tick, in --out, --plot, --replay and --mcap
    /// (repeatable). A glob: `*` any characters, `?` one (`--probe 'reflex.*'` takes an
    /// instance's members); brackets are literal (`x[3]`).
    #[arg(long = "probe", value_name = "NAME", requires = "robot")]
    pub probes: Vec<String>,
    /// Record every neuron of the circuit (as --probe '*').
    #[arg(long, requires = "robot")]
    pub probe_all: bool,
}

/// The step of fixed-step methods when `--dt` is not given.
pub const DEFAULT_DT: f64 = 1e-3;

impl RunArgs {
    /// The step `--dt`, or [`DEFAULT_DT`].
    pub fn dt(&self) -> f64 {
        self.dt_arg.unwrap_or(DEFAULT_DT)
    }

    /// The integration method asked for (`--method`, `--rtol`, `--atol`).
    pub fn method(&self) -> crate::solve::Method {
        // clap accepted only names of the table; rk4 stands in should the two ever disagree.
        crate::solve::Method::from_name(&self.method, self.rtol, self.atol).unwrap_or(crate::solve::Method::Rk4)
    }
}

/// A path whose extension, if it has one, is one of `exts`: `--replay x.svg` would otherwise
/// write HTML under an SVG's name.
fn extension(exts: &'static [&'static str]) -> impl Fn(&str) -> Result<PathBuf, String> + Clone {
    move |s: &str| {
        let path = PathBuf::from(s);
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if !exts.iter().any(|x| x.eq_ignore_ascii_case(e)) => Err(format!(
                "this writes {} but the name ends in `.{e}`; give the file a `.{}` name",
                exts[0].to_uppercase(),
                exts[0]
            )),
            _ => Ok(path),
        }
    }
}

fn terrain(s: &str) -> Result<crate::robot::terrain::Terrain, String> {
    crate::robot::terrain::Terrain::parse(s)
}

fn servo_model(s: &str) -> Result<crate::robot::model::ServoModel, String> {
    s.parse()
}

fn number(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a number"))?;
    if v.is_finite() { Ok(v) } else { Err(format!("`{s}` is not a finite number")) }
}

fn positive(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v > 0.0 { Ok(v) } else { Err(format!("must be greater than 0, got {s}")) }
}

fn non_negative(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v >= 0.0 { Ok(v) } else { Err(format!("must be 0 or more, got {s}")) }
}

/// One `--sweep NAME=A:B:N`: `n` values from `from` to `to`, evenly spaced.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// The param or neuron swept.
    pub name: String,
    /// The first value.
    pub from: f64,
    /// The last value.
    pub to: f64,
    /// How many values (at least 1).
    pub n: usize,
}

impl Sweep {
    /// Value `k` of `0..n`: the ends exactly `from` and `to`, as numpy's `linspace` gives them.
    pub fn value(&self, k: usize) -> f64 {
        if self.n <= 1 || k == 0 {
            self.from
        } else if k + 1 == self.n {
            self.to
        } else {
            self.from + (self.to - self.from) * (k as f64 / (self.n - 1) as f64)
        }
    }
}

/// Copies a sweep may run, at most: each is a bind and a state in memory (100,000 copies of a
/// 100-neuron circuit take about 1 GB).
pub const MAX_SWEEP_COPIES: usize = 100_000;

fn sweep(s: &str) -> Result<Sweep, String> {
    let usage = || format!("expected NAME=A:B:N (N values from A to B), got `{s}`");
    let (name, range) = s.split_once('=').ok_or_else(usage)?;
    let name = name.trim();
    let parts: Vec<&str> = range.split(':').collect();
    let [a, b, n] = parts[..] else { return Err(usage()) };
    if name.is_empty() {
        return Err(usage());
    }
    let n: usize = n
        .trim()
        .parse()
        .ok()
        .filter(|&n| (1..=MAX_SWEEP_COPIES).contains(&n))
        .ok_or_else(|| format!("N must be a whole number from 1 to {MAX_SWEEP_COPIES}, got `{n}`"))?;
    Ok(Sweep { name: name.to_string(), from: number(a)?, to: number(b)?, n })
}

fn name_value(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s.split_once('=').ok_or_else(|| format!("expected NAME=VALUE, got `{s}`"))?;
    let name = name.trim();
    if name.is_empty() {
        return Err(format!("expected NAME=VALUE, got `{s}`"));
    }
    Ok((name.to_string(), number(value)?))
}

/// Options of `rnnc nnm`; each overrides the spec's key of the same name.
#[derive(Debug, clap::Args)]
pub struct NnmArgs {
    /// The training spec (TOML; docs/nnm.md).
    pub spec: PathBuf,
    /// Continue from the checkpoint (same result as an uninterrupted run).
    #[arg(long)]
    pub resume: bool,
    /// Seed of the random increments and the sensor noise.
    #[arg(long)]
    pub seed: Option<u64>,
    /// How increments are chosen: nnm, biased_random, random or none.
    #[arg(long, value_parser = nnm_mode)]
    pub mode: Option<crate::nnm::walk::Mode>,
    /// Start from these networks (a `.networks.json` written by an earlier run).
    #[arg(long, value_name = "FILE")]
    pub networks: Option<PathBuf>,
    /// Run the networks without changing them.
    #[arg(long)]
    pub no_learn: bool,
    /// Trials allowed.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub trials: Option<u64>,
    /// Go on after the first trial that reaches the step goal, to the end of the budget.
    #[arg(long)]
    pub keep_going: bool,
    /// Output prefix (relative to the current directory).
    #[arg(long, value_name = "PREFIX")]
    pub out: Option<PathBuf>,
}

fn nnm_mode(s: &str) -> Result<crate::nnm::walk::Mode, String> {
    crate::nnm::spec::parse_mode(s)
        .ok_or_else(|| format!("`{s}` is not a mode: use nnm, biased_random, random or none"))
}

/// Options of `rnnc walk`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("what").required(true).multiple(true).args(["robot", "data", "goals"])))]
pub struct WalkArgs {
    /// Drive this robot with the generator as its servo goals: biped12 (or a URDF with
    /// biped12's leg joints); prints the gait metrics.
    #[arg(long, value_name = "NAME|URDF")]
    pub robot: Option<String>,
    /// Write the Walk1–3 grid (864 sequences of 64 × 12) into DIR/train/, DIR/test/ and
    /// DIR/index.csv.
    #[arg(long, value_name = "DIR", conflicts_with = "robot")]
    pub data: Option<PathBuf>,
    /// Write the generator's servo goals, one row per gait sample from t = 0 (the settle and the
    /// ramp-up included) to --duration, as CSV `t,walker[0],…,walker[11]`: the `--inputs` of a
    /// circuit that takes over from the walker (docs/seed001.md §5). Needs no physics.
    #[arg(long, value_name = "OUT.csv", conflicts_with = "data")]
    pub goals: Option<PathBuf>,
    /// Seed of the data set's train/test shuffle.
    #[arg(long, requires = "data", default_value_t = 0)]
    pub seed: u64,
    /// Set a walk parameter (Table I, e.g. stride=90, lift_push=0.4): NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = name_value, conflicts_with = "data")]
    pub sets: Vec<(String, f64)>,
    /// Simulated time (s).
    #[arg(long, conflicts_with = "data", default_value_t = 20.0, value_parser = non_negative)]
    pub duration: f64,
    /// The ground: flat, stairs:RISE:TREAD (m) or slope:DEG.
    #[arg(long, requires = "robot", value_parser = terrain, default_value = "flat")]
    pub terrain: crate::robot::terrain::Terrain,
    /// Foot–ground friction coefficient.
    #[arg(long, requires = "robot", default_value_t = 0.9, value_parser = non_negative)]
    pub friction: f64,
    /// Physics solver iterations per step; default: the robot file's, else 4.
    #[arg(long, requires = "robot", value_parser = clap::value_parser!(u32).range(1..=64))]
    pub solver_iterations: Option<u32>,
    /// How the servos make their torque: motor or pd; default: the robot file's, else motor
    /// (docs/robots.md §4).
    #[arg(long, requires = "robot", value_parser = servo_model)]
    pub servo: Option<crate::robot::model::ServoModel>,
    /// Give every servo this armature (kg·m², docs/robots.md §4 and §9) instead of the robot
    /// file's: a change to the robot model, not a walk parameter (docs/walk.md §6).
    #[arg(long, requires = "robot", value_name = "KG_M2", value_parser = non_negative)]
    pub armature: Option<f64>,
    /// Write the trajectory as CSV (base pose, every joint's angle and goal, every sensor).
    #[arg(long, requires = "robot", value_name = "OUT.csv")]
    pub csv: Option<PathBuf>,
    /// Write the gait metrics as JSON here.
    #[arg(long, requires = "robot", value_name = "PATH")]
    pub metrics: Option<PathBuf>,
    /// Plot joint angles, CoP and torso tilt as SVG.
    #[arg(long, requires = "robot", value_name = "OUT.svg", value_parser = extension(&["svg"]))]
    pub plot: Option<PathBuf>,
    /// Write a self-contained HTML page that replays the walk in 3D.
    #[arg(long, requires = "robot", value_name = "OUT.html", value_parser = extension(&["html", "htm"]))]
    pub replay: Option<PathBuf>,
}
