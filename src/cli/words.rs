//! The command line's words for the library's typed errors and notes: the library says what
//! happened with numbers and names; only here are `--flags` named.

use crate::diag::Diag;
use crate::exec::{Note, RunError, SimError};
use crate::ir::{Circuit, NeuronId, format_number};
use crate::robot::settings::SettingsError;
use crate::solve::Method;
use crate::solve::stability::{self, Stiffness};

/// The warning for an engine's note.
pub fn note(n: &Note) -> Diag {
    match n {
        Note::JitFallback(e) => {
            Diag::warning("rnnc::jit_fallback", format!("the JIT could not compile this circuit: {e}"))
                .help("running it with the interpreter instead (same results, slower); please report this circuit")
        }
    }
}

/// A simulation that stopped early.
pub fn sim_error(e: &SimError) -> Diag {
    let d = Diag::error("rnnc::run", e.to_string());
    match e {
        SimError::Diverged { .. } => d.help(
            "check the circuit's weights for runaway feedback, or use a smaller --dt (an explicit method is unstable when dt is large against the smallest eps)",
        ),
        SimError::StepTooSmall { .. } => d.help("loosen --rtol/--atol, or try --method rodas4 for a stiff circuit"),
        SimError::TooManySteps { .. } => d.help(
            "the circuit may be stiff (try --method rodas4), the tolerances too tight, or the samples too far apart (--sample)",
        ),
        SimError::Sink(_) => d.help("check the output path and free disk space"),
        SimError::Interrupted { .. } => d.help("the rows up to then were written"),
    }
}

/// A run refused for its size.
pub fn run_error(e: &RunError) -> Diag {
    let help = match e {
        RunError::TooManySteps { .. } => "shorten --duration or enlarge --dt",
        RunError::TooManySamples { .. } => "shorten --duration or enlarge --sample",
    };
    Diag::error("rnnc::too_long", e.to_string()).help(help)
}

/// Robot loop settings that do not fit together.
pub fn settings_error(e: &SettingsError) -> Diag {
    let help = match e {
        SettingsError::NotAMultiple { .. } => {
            "choose rates such as --physics-rate 1000 and --control-rate 200 (five physics steps per control tick)"
        }
        SettingsError::StepLongerThanTick { .. } => {
            "the circuit advances tick by tick: use --dt no larger than 1/--control-rate"
        }
        SettingsError::TooLong { .. } => "shorten --duration or lower --physics-rate",
        SettingsError::NotPositive { .. } => "give it a value above 0",
    };
    Diag::error("rnnc::rates", e.to_string()).help(help)
}

/// A warning when an explicit method's step is past its stability bound on the circuit's fastest
/// neuron (or, for dopri5, when the delays are spread so far that the circuit is stiff).
pub fn stiffness(circuit: &Circuit, method: Method, dt: f64, found: Option<(NeuronId, Stiffness)>) -> Option<Diag> {
    let (id, s) = found?;
    let n = &circuit.neurons[id];
    let (name, limit) = match method {
        Method::Euler => ("euler", stability::EULER_LIMIT),
        Method::Rk4 => ("rk4", stability::RK4_LIMIT),
        Method::Dopri5 { .. } => ("dopri5", stability::DOPRI5_LIMIT),
        Method::Rodas4 { .. } => return None,
    };
    let diag = match s {
        Stiffness::Unstable { eps, max_dt, .. } => Diag::warning(
            "rnnc::stiff",
            format!(
                "{name} with --dt {} is unstable on neuron `{}` (eps = {}): an explicit step must not exceed {limit}*eps",
                format_number(dt),
                n.name,
                format_number(eps)
            ),
        )
        .label(n.span, "the fastest neuron")
        .help(format!(
            "use --method rodas4 or --dt <= {}; the run goes on, but expect it to diverge",
            format_number(stability::round_down(max_dt))
        )),
        Stiffness::Stiff { eps_min, eps_max, .. } => Diag::warning(
            "rnnc::stiff",
            format!(
                "the circuit is stiff: delays range from {} (`{}`) to {}, so {name}'s step stays near {limit}*{} for the whole run",
                format_number(eps_min),
                n.name,
                format_number(eps_max),
                format_number(eps_min)
            ),
        )
        .label(n.span, "the fastest neuron")
        .help("use --method rodas4 (implicit: its step follows the accuracy asked for, not the smallest eps)"),
    };
    Some(diag)
}

/// A training failure, in the words of a training spec (the library's help names no keys).
pub fn learn_error(e: &crate::learn::LearnError, circuit: &Circuit) -> Diag {
    use crate::learn::LearnError;
    let d = e.to_diag(circuit);
    let help = match e {
        LearnError::NonFinite { .. } => {
            "lower the learning rate (`lr`) or `dt`, or start from smaller weights ([trainable.init])"
        }
        LearnError::UnitDelay { .. } => {
            "do not train this param (it sets a delay that dt = eps makes an exact unit delay), or change `dt`"
        }
        LearnError::Jit(_) => "set backend = \"interp\" in the spec to run the derived programs with the interpreter",
        LearnError::Optimiser(_) => "check the method's settings in the spec ([adam], [sgd] or [ekf])",
        _ => return d,
    };
    d.help(help)
}

/// The warning for `--resume` when a long job (`np`, `train`, `nnm`) has no checkpoint yet:
/// `job` names what was to be continued ("search", "training").
pub fn no_checkpoint(code: &'static str, path: &std::path::Path, job: &str) -> Diag {
    Diag::warning(code, format!("no checkpoint `{}`: starting afresh", path.display()))
        .help(format!("--resume continues a {job} that was stopped; this one had not started"))
}
