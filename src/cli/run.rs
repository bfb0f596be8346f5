//! `rnnc run FILE ...`: compile, bind, simulate, write CSV.

use super::args::{BackendArg, RunArgs};
use super::output::Output;
use super::{Report, inputs, load_file};
use crate::diag::Diag;
use crate::exec::jit::Jit;
use crate::exec::{Backend, Interp, WithJacobian};
use crate::ir::{Bound, Circuit, format_number};
use crate::sim::{SimError, SimOptions, simulate};
use crate::solve::Method;
use crate::solve::stability::{self, Stiffness};
use std::io::Write;

/// More integration steps (or CSV rows) than this is surely a typo in --duration, --dt or
/// --sample, not a wish.
const MAX_STEPS: f64 = 1e11;
/// An adaptive run given neither --dt nor --sample prints about this many rows at most (and
/// otherwise one every millisecond, as a fixed-step run does).
const DEFAULT_ROWS: f64 = 1e4;

/// Runs a circuit; true on success.
pub fn run(args: &RunArgs, report: &mut Report) -> bool {
    let Some(file) = load_file(report, &args.file) else { return false };
    let circuit = match crate::sema::compile(&mut report.map, file, args.circuit.as_deref()) {
        Ok(c) => c,
        Err(diags) => {
            report.diags.extend(diags);
            return false;
        }
    };
    let overrides = match crate::sema::overrides(&circuit, &args.sets) {
        Ok(o) => o,
        Err(diags) => {
            report.diags.extend(diags);
            return false;
        }
    };
    let bound = match circuit.bind(&overrides) {
        Ok(b) => b,
        Err(e) => {
            report.diags.push(e.to_diag(&circuit));
            return false;
        }
    };
    if args.robot.is_some() {
        return super::robot::run(args, &circuit, &bound, report);
    }
    let method = args.method.method(args.rtol, args.atol);
    let adaptive = method.is_adaptive();
    let dt = args.step();
    let sample = args.sample.or(args.dt).unwrap_or(if adaptive { dt.max(args.duration / DEFAULT_ROWS) } else { dt });
    // Adaptive methods take no fixed steps, so only the rows count against them.
    if !adaptive && args.duration / dt.min(sample) > MAX_STEPS {
        report.diags.push(
            Diag::error(
                "rnnc::too_long",
                format!("--duration {} with --dt {} asks for more than 1e11 steps", args.duration, dt),
            )
            .help("shorten --duration or enlarge --dt"),
        );
        return false;
    }
    if args.duration / sample > MAX_STEPS {
        report.diags.push(
            Diag::error(
                "rnnc::too_long",
                format!("--duration {} with --sample {} asks for more than 1e11 rows", args.duration, sample),
            )
            .help("shorten --duration or enlarge --sample"),
        );
        return false;
    }
    let Some(source) = inputs::build(&circuit, &bound, &args.inputs, args.inputs_csv.as_deref(), report) else {
        return false;
    };
    let mut backend: Box<dyn Backend + '_> = match args.backend {
        BackendArg::Interp => Box::new(Interp::new(&circuit, &bound, source)),
        BackendArg::Jit => match Jit::new(&circuit, &bound, source) {
            Ok(jit) => Box::new(jit),
            Err(e) => {
                report.diags.push(
                    Diag::warning("rnnc::jit_fallback", format!("the JIT could not compile this circuit: {e}")).help(
                        "running it with the interpreter instead (same results, slower); please report this circuit",
                    ),
                );
                // The failed attempt consumed the input source: build it again (it was valid once).
                let Some(source) = inputs::build(&circuit, &bound, &args.inputs, args.inputs_csv.as_deref(), report)
                else {
                    return false;
                };
                Box::new(Interp::new(&circuit, &bound, source))
            }
        },
    };
    report.diags.extend(stiffness_warning(&circuit, &bound, method, dt));
    // The implicit method needs a Jacobian: a back-end without its own (the JIT) gets the
    // symbolic one, evaluated from the values it observes.
    let mut with_jacobian;
    let backend: &mut dyn Backend = if matches!(method, Method::Rodas4 { .. }) && backend.jacobian_pattern().is_none() {
        with_jacobian = WithJacobian::new(backend.as_mut(), &circuit, &bound.params);
        &mut with_jacobian
    } else {
        backend.as_mut()
    };
    let opts = SimOptions { duration: args.duration, dt: if adaptive { args.dt } else { Some(dt) }, sample, method };
    let mut out = match Output::open(args.out.as_deref()) {
        Ok(o) => o,
        Err(e) => {
            report.diags.push(
                Diag::error(
                    "rnnc::io",
                    format!("cannot write `{}`: {e}", args.out.as_deref().unwrap_or("-".as_ref()).display()),
                )
                .help("check that the directory exists and is writable"),
            );
            return false;
        }
    };
    let result = write_header(&mut out, &circuit).map_err(SimError::Sink).and_then(|_| {
        simulate(&circuit, backend, &opts, |t, values| {
            let mut line = String::with_capacity(16 * (values.len() + 1));
            line.push_str(&format_number(t));
            for v in values {
                line.push(',');
                line.push_str(&format_number(*v));
            }
            line.push('\n');
            out.write_all(line.as_bytes())
        })
    });
    let result = match result {
        Ok(_) => out.finish().map_err(SimError::Sink),
        Err(e) => {
            out.abandon();
            Err(e)
        }
    };
    match result {
        Ok(()) => true,
        // A closed pipe (`rnnc run ... | head`) is the reader's choice, not a failure.
        Err(SimError::Sink(e)) if e.kind() == std::io::ErrorKind::BrokenPipe => true,
        Err(e) => {
            report.diags.push(e.to_diag());
            false
        }
    }
}

/// A warning when an explicit method's step is past its stability bound on the circuit's fastest
/// neuron (or, for dopri5, when the delays are spread so far that the circuit is stiff).
fn stiffness_warning(circuit: &Circuit, bound: &Bound, method: Method, dt: f64) -> Option<Diag> {
    let states = circuit.states();
    let eps: Vec<f64> = states.iter().map(|&n| bound.eps[n]).collect();
    let (name, limit) = match method {
        Method::Euler => ("euler", stability::EULER_LIMIT),
        Method::Rk4 => ("rk4", stability::RK4_LIMIT),
        Method::Dopri5 { .. } => ("dopri5", stability::DOPRI5_LIMIT),
        Method::Rodas4 { .. } => return None,
    };
    let diag = match stability::check(method, dt, &eps)? {
        Stiffness::Unstable { index, eps, max_dt } => {
            let n = &circuit.neurons[states[index]];
            Diag::warning(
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
            ))
        }
        Stiffness::Stiff { index, eps_min, eps_max } => {
            let n = &circuit.neurons[states[index]];
            Diag::warning(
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
            .help("use --method rodas4 (implicit: its step follows the accuracy asked for, not the smallest eps)")
        }
    };
    Some(diag)
}

fn write_header(out: &mut Output, circuit: &crate::ir::Circuit) -> std::io::Result<()> {
    let mut header = String::from("t");
    for n in &circuit.neurons {
        header.push(',');
        header.push_str(&n.name);
    }
    header.push('\n');
    out.write_all(header.as_bytes())
}
