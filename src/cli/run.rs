//! `rnnc run FILE ...`: compile, bind, simulate through the engine, write CSV.

use super::args::{MAX_SWEEP_COPIES, RunArgs};
use super::output::Output;
use super::{Exit, Report, inputs, load_file, words};
use crate::diag::Diag;
use crate::exec::{Batch, Engine, EngineOptions, LaneError, SimError, SimOptions, check_steps};
use crate::ir::{Bound, Circuit, Override, format_number};
use std::io::Write;

/// The circuit of `args.file`, compiled, and its overrides from `--weights`, then `--set`;
/// `None` with diagnostics.
fn prepare(args: &RunArgs, report: &mut Report) -> Option<(Circuit, Vec<Override>)> {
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
    Some((circuit, overrides))
}

/// `circuit` bound with `overrides`; `None` with a diagnostic.
fn bind(circuit: &Circuit, overrides: &[Override], report: &mut Report) -> Option<Bound> {
    match circuit.bind(overrides) {
        Ok(b) => Some(b),
        Err(e) => {
            report.diags.push(e.to_diag(circuit));
            None
        }
    }
}

/// An adaptive run given neither --dt nor --sample prints about this many rows at most.
const DEFAULT_ROWS: f64 = 1e4;

/// Runs a circuit, alone or on a robot.
pub fn run(args: &RunArgs, report: &mut Report) -> Exit {
    let Some((circuit, overrides)) = prepare(args, report) else { return Exit::Failed };
    if !args.sweeps.is_empty() {
        return run_sweep(args, &circuit, &overrides, report);
    }
    let Some(bound) = bind(&circuit, &overrides, report) else { return Exit::Failed };
    if args.robot.is_some() {
        return super::robot::run(args, &circuit, &bound, report);
    }
    let Some(plan) = plan(args, report) else { return Exit::Usage };
    let Some(given) = inputs::build(&circuit, &bound, &args.inputs, args.inputs_csv.as_deref(), report) else {
        return Exit::Failed;
    };
    let mut engine = Engine::new(&circuit, &bound, given.source, &EngineOptions::new(args.backend, plan.method));
    report.diags.extend(engine.note().map(words::note));
    report.diags.extend(words::stiffness(&circuit, plan.method, plan.dt, engine.stiffness(plan.dt)));
    let Some(mut out) = open(args, report) else { return Exit::Failed };
    let mut rows = 0u64;
    let result = write_header(&mut out, &circuit, &[]).map_err(SimError::Sink).and_then(|_| {
        engine.simulate(&plan.opts, |t, values| {
            rows += 1;
            out.write_all(row(t, &[], values).as_bytes())
        })
    });
    finish(args, out, rows, result.map(|_| ()), None, report)
}

/// How a run steps and samples.
struct RunPlan {
    method: crate::solve::Method,
    dt: f64,
    opts: SimOptions,
}

/// The run's method, step and samples; `None` (with a diagnostic) for a run too long to take.
fn plan(args: &RunArgs, report: &mut Report) -> Option<RunPlan> {
    let method = args.method();
    let adaptive = method.is_adaptive();
    let dt = args.dt();
    // An adaptive run given neither --dt nor --sample prints about DEFAULT_ROWS rows (a
    // fixed-step run, one a step).
    let sample =
        args.sample.or(args.dt_arg).unwrap_or(if adaptive { dt.max(args.duration / DEFAULT_ROWS) } else { dt });
    if let Err(e) = check_steps(method, args.duration, dt, sample) {
        report.diags.push(words::run_error(&e));
        return None;
    }
    // An adaptive method not given --dt chooses its first step itself.
    let opts =
        SimOptions { duration: args.duration, dt: if adaptive { args.dt_arg } else { Some(dt) }, sample, method };
    Some(RunPlan { method, dt, opts })
}

/// The CSV output `--out` names (stdout without it); `None` with a diagnostic.
fn open(args: &RunArgs, report: &mut Report) -> Option<Output> {
    match Output::open(args.out.as_deref()) {
        Ok(o) => Some(o),
        Err(e) => {
            report.diags.push(
                Diag::error(
                    "rnnc::io",
                    format!("cannot write `{}`: {e}", args.out.as_deref().unwrap_or("-".as_ref()).display()),
                )
                .help("check that the directory exists and is writable"),
            );
            None
        }
    }
}

/// One CSV row: `t`, the `lead` numbers (a sweep's values), every neuron's value.
fn row(t: f64, lead: &[f64], values: &[f64]) -> String {
    let mut line = String::with_capacity(16 * (lead.len() + values.len() + 1));
    line.push_str(&format_number(t));
    for v in lead.iter().chain(values) {
        line.push(',');
        line.push_str(&format_number(*v));
    }
    line.push('\n');
    line
}

/// Ends a run: the output kept or dropped by how the run ended, and its diagnostic. `copy`
/// names the sweep copy an error happened in.
fn finish(
    args: &RunArgs,
    out: Output,
    rows: u64,
    result: Result<(), SimError>,
    copy: Option<String>,
    report: &mut Report,
) -> Exit {
    match result {
        Ok(()) => match out.finish() {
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
            let mut d = words::sim_error(&e);
            if let Some(copy) = copy {
                d.message = format!("{} (in the sweep's copy {copy})", d.message);
            }
            report.diags.push(d);
            Exit::Failed
        }
    }
}

/// `rnnc run --sweep`: one copy per combination of the swept values, all advanced together
/// ([`Batch`]), one row per sample time and copy.
fn run_sweep(args: &RunArgs, circuit: &Circuit, base: &[Override], report: &mut Report) -> Exit {
    let copies = args.sweeps.iter().try_fold(1usize, |acc, s| acc.checked_mul(s.n)).filter(|&c| c <= MAX_SWEEP_COPIES);
    let Some(copies) = copies else {
        report.diags.push(
            Diag::error("rnnc::sweep", format!("the sweeps make more than {MAX_SWEEP_COPIES} copies of the circuit"))
                .help("sweep fewer values (the N of NAME=A:B:N), or fewer names at once"),
        );
        return Exit::Usage;
    };
    // Copy k's values: the first sweep varies slowest.
    let values = |k: usize| -> Vec<(String, f64)> {
        let mut rest = k;
        let mut out: Vec<(String, f64)> = Vec::with_capacity(args.sweeps.len());
        for s in args.sweeps.iter().rev() {
            out.push((s.name.clone(), s.value(rest % s.n)));
            rest /= s.n;
        }
        out.reverse();
        out
    };
    let mut bounds = Vec::with_capacity(copies);
    for k in 0..copies {
        let mut overrides = base.to_vec();
        match crate::sema::overrides(circuit, &values(k)) {
            Ok(o) => overrides.extend(o),
            Err(diags) => {
                report.diags.extend(diags);
                return Exit::Failed;
            }
        }
        let Some(b) = bind(circuit, &overrides, report) else {
            if let Some(d) = report.diags.last_mut() {
                d.message = format!("{} (in the sweep's copy {})", d.message, copy_name(k, &values(k)));
            }
            return Exit::Failed;
        };
        bounds.push(b);
    }
    let Some(plan) = plan(args, report) else { return Exit::Usage };
    let Some(given) = inputs::build(circuit, &bounds[0], &args.inputs, args.inputs_csv.as_deref(), report) else {
        return Exit::Failed;
    };
    let mut batch = Batch::new(circuit, &bounds, &given.source, &EngineOptions::new(args.backend, plan.method));
    report.diags.extend(batch.note().map(words::note));
    if let Some((_, n, s)) = batch.stiffness(plan.dt) {
        report.diags.extend(words::stiffness(circuit, plan.method, plan.dt, Some((n, s))));
    }
    // A swept initial value is a neuron's column too: its sweep column is `NAME(0)`.
    let names: Vec<String> = args
        .sweeps
        .iter()
        .map(|s| if circuit.param(&s.name).is_some() { s.name.clone() } else { format!("{}(0)", s.name) })
        .collect();
    let lead: Vec<Vec<f64>> = (0..copies).map(|k| values(k).into_iter().map(|(_, v)| v).collect()).collect();
    let Some(mut out) = open(args, report) else { return Exit::Failed };
    let mut rows = 0u64;
    let result = write_header(&mut out, circuit, &names).map_err(|e| LaneError { lane: 0, error: SimError::Sink(e) });
    let result = result.and_then(|_| {
        batch.simulate(&plan.opts, |t, lane, v| {
            rows += 1;
            out.write_all(row(t, &lead[lane], v).as_bytes())
        })
    });
    let copy = result.as_ref().err().map(|e| copy_name(e.lane, &values(e.lane)));
    finish(args, out, rows, result.map_err(|e| e.error), copy, report)
}

/// How diagnostics name a sweep's copy: its index and values (`2, s = 3.0`).
fn copy_name(k: usize, values: &[(String, f64)]) -> String {
    let v: Vec<String> = values.iter().map(|(n, v)| format!("{n} = {}", format_number(*v))).collect();
    format!("{k}, {}", v.join(", "))
}

fn write_header(out: &mut Output, circuit: &Circuit, lead: &[String]) -> std::io::Result<()> {
    let mut header = String::from("t");
    for name in lead.iter().map(String::as_str).chain(circuit.neurons.iter().map(|n| n.name.as_str())) {
        header.push(',');
        header.push_str(name);
    }
    header.push('\n');
    out.write_all(header.as_bytes())
}
