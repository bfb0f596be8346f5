//! `rnnc run FILE ...`: compile, bind, simulate through the engine, write CSV.

use super::args::RunArgs;
use super::output::Output;
use super::{Exit, Report, inputs, load_file, words};
use crate::diag::Diag;
use crate::exec::{Engine, EngineOptions, SimError, SimOptions, check_steps};
use crate::ir::{Bound, Circuit, format_number};
use std::io::Write;

/// The circuit of `args.file`, compiled and bound with `--weights`, then `--set`; `None` with
/// diagnostics.
fn prepare(args: &RunArgs, report: &mut Report) -> Option<(Circuit, Bound)> {
    let file = load_file(report, &args.file)?;
    let circuit = match crate::sema::compile(&mut report.map, file, args.circuit.as_deref()) {
        Ok(c) => c,
        Err(diags) => {
            report.diags.extend(diags);
            return None;
        }
    };
    let mut overrides = match &args.weights {
        Some(path) => match crate::weights::load(&circuit, path) {
            Ok(o) => o,
            Err(diags) => {
                report.diags.extend(diags);
                return None;
            }
        },
        None => Vec::new(),
    };
    // The last override of a param wins: --set goes after the file.
    match crate::sema::overrides(&circuit, &args.sets) {
        Ok(o) => overrides.extend(o),
        Err(diags) => {
            report.diags.extend(diags);
            return None;
        }
    };
    match circuit.bind(&overrides) {
        Ok(b) => Some((circuit, b)),
        Err(e) => {
            report.diags.push(e.to_diag(&circuit));
            None
        }
    }
}

/// An adaptive run given neither --dt nor --sample prints about this many rows at most.
const DEFAULT_ROWS: f64 = 1e4;

/// Runs a circuit, alone or on a robot.
pub fn run(args: &RunArgs, report: &mut Report) -> Exit {
    let Some((circuit, bound)) = prepare(args, report) else { return Exit::Failed };
    if args.robot.is_some() {
        return super::robot::run(args, &circuit, &bound, report);
    }
    let method = args.method();
    let adaptive = method.is_adaptive();
    let dt = args.dt();
    // An adaptive run given neither --dt nor --sample prints about DEFAULT_ROWS rows (a
    // fixed-step run, one a step).
    let sample =
        args.sample.or(args.dt_arg).unwrap_or(if adaptive { dt.max(args.duration / DEFAULT_ROWS) } else { dt });
    if let Err(e) = check_steps(method, args.duration, dt, sample) {
        report.diags.push(words::run_error(&e));
        return Exit::Usage;
    }
    let Some(given) = inputs::build(&circuit, &bound, &args.inputs, args.inputs_csv.as_deref(), report) else {
        return Exit::Failed;
    };
    let mut engine = Engine::new(&circuit, &bound, given.source, &EngineOptions::new(args.backend, method));
    report.diags.extend(engine.note().map(words::note));
    report.diags.extend(words::stiffness(&circuit, method, dt, engine.stiffness(dt)));
    // An adaptive method not given --dt chooses its first step itself.
    let opts =
        SimOptions { duration: args.duration, dt: if adaptive { args.dt_arg } else { Some(dt) }, sample, method };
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
            return Exit::Failed;
        }
    };
    let mut rows = 0u64;
    let result = write_header(&mut out, &circuit).map_err(SimError::Sink).and_then(|_| {
        engine.simulate(&opts, |t, values| {
            let mut line = String::with_capacity(16 * (values.len() + 1));
            line.push_str(&format_number(t));
            for v in values {
                line.push(',');
                line.push_str(&format_number(*v));
            }
            line.push('\n');
            rows += 1;
            out.write_all(line.as_bytes())
        })
    });
    match result {
        Ok(_) => match out.finish() {
            Ok(()) => Exit::Ok,
            Err(e) => {
                report.diags.push(words::sim_error(&SimError::Sink(e)));
                Exit::Failed
            }
        },
        // A closed pipe (`rnnc run ... | head`) is the reader's choice, not a failure.
        Err(SimError::Sink(e)) if e.kind() == std::io::ErrorKind::BrokenPipe => {
            out.abandon();
            Exit::Ok
        }
        Err(SimError::Interrupted { t }) => {
            let wrote = out.finish();
            let to = args.out.as_ref().map_or("stdout".to_string(), |p| format!("`{}`", p.display()));
            report.diags.push(match wrote {
                Ok(()) => Diag::warning(
                    "rnnc::interrupted",
                    format!("interrupted at t = {}: the {rows} rows up to then are in {to}", format_number(t)),
                ),
                Err(e) => words::sim_error(&SimError::Sink(e)),
            });
            Exit::Interrupted
        }
        Err(e) => {
            out.abandon();
            report.diags.push(words::sim_error(&e));
            Exit::Failed
        }
    }
}

fn write_header(out: &mut Output, circuit: &Circuit) -> std::io::Result<()> {
    let mut header = String::from("t");
    for n in &circuit.neurons {
        header.push(',');
        header.push_str(&n.name);
    }
    header.push('\n');
    out.write_all(header.as_bytes())
}
