//! `rnnc nnm SPEC [--resume] [...]`: the NNM training's front door (docs/nnm.md).

use super::args::NnmArgs;
use super::{Exit, Report, load_file};
use crate::diag::Diag;
use crate::nnm::file::Networks;
use crate::nnm::{Trainer, dir_of, report as summary, spec};
use std::io::{IsTerminal, Write};
use std::path::Path;

fn compile(report: &mut Report, file: crate::source::FileId, name: &str) -> Option<crate::ir::Circuit> {
    match crate::sema::compile(&mut report.map, file, Some(name)) {
        Ok(c) => Some(c),
        Err(d) => {
            report.diags.extend(d);
            None
        }
    }
}

/// Runs (or resumes) the training a spec describes.
pub fn nnm(args: &NnmArgs, report: &mut Report) -> Exit {
    let Some(file) = load_file(report, &args.spec) else { return Exit::Failed };
    let mut spec = match spec::parse(&report.map, file) {
        Ok(s) => s,
        Err(d) => {
            report.diags.extend(d);
            return Exit::Failed;
        }
    };
    let dir = dir_of(&args.spec).to_path_buf();
    if let Some(s) = args.seed {
        spec.seed = s;
    }
    if let Some(m) = args.mode {
        spec.settings.mode = m;
    }
    if args.no_learn {
        spec.settings.learn = false;
    }
    if let Some(t) = args.trials {
        spec.trials = t;
    }
    if args.keep_going {
        spec.stop_at_success = false;
    }
    let circuit_path = dir.join(&spec.circuit);
    if !circuit_path.exists() {
        let mut d =
            Diag::error("rnnc::nnm_spec", format!("the circuit file `{}` does not exist", circuit_path.display()))
                .help("paths in a spec are relative to the spec's own directory");
        if let Some(s) = spec.spans.get("circuit") {
            d = d.label(*s, "named here");
        }
        report.diags.push(d);
        return Exit::Failed;
    }
    let Some(cfile) = load_file(report, &circuit_path) else { return Exit::Failed };
    let (Some(crouch), Some(preset)) = (compile(report, cfile, "crouch"), compile(report, cfile, "preset")) else {
        return Exit::Failed;
    };
    let robot = if Path::new(&spec.robot).extension().is_some() {
        dir.join(&spec.robot).display().to_string()
    } else {
        spec.robot.clone()
    };
    let Some(model) = super::robot::load_model(report, &robot) else { return Exit::Failed };
    let out = match &args.out {
        Some(o) => o.clone(),
        None => dir.join(&spec.out),
    };
    // The outputs' folder is made if it is missing (`out = "runs/walk"`).
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty())
        && let Err(e) = std::fs::create_dir_all(parent)
    {
        let mut d = Diag::error("rnnc::io", format!("cannot make the output folder `{}`: {e}", parent.display()))
            .help("choose an `out` prefix in a folder you can write to");
        if let (None, Some(s)) = (&args.out, spec.spans.get("out")) {
            d = d.label(*s, "the outputs go here");
        }
        report.diags.push(d);
        return Exit::Failed;
    }
    // The start networks: --networks, else the spec's `networks`; checked against the units later.
    let start_path = args.networks.clone().or_else(|| spec.networks.as_ref().map(|n| dir.join(n)));
    let spec_name = args.spec.display().to_string();
    let trainer = match Trainer::new(spec, &crouch, &preset, model, out) {
        Ok(t) => t,
        Err(d) => {
            report.diags.extend(d);
            return Exit::Failed;
        }
    };
    let mut trainer = match start_path {
        None => trainer,
        Some(p) => match Networks::load(&p, trainer.settings()) {
            Ok(n) => trainer.starting_from(n),
            Err(d) => {
                report.diags.push(d);
                return Exit::Failed;
            }
        },
    };
    if args.resume && !trainer.checkpoint_path().exists() {
        report.diags.push(super::words::no_checkpoint("rnnc::nnm", &trainer.checkpoint_path(), "training"));
    }
    report.diags.extend(trainer.take_note().as_ref().map(super::words::note));
    match trainer.run(args.resume, std::io::stderr().is_terminal()) {
        Ok(s) => {
            report.diags.extend(s.warnings.iter().cloned());
            let _ = std::io::stdout().lock().write_all(summary(&s, trainer.settings().steps).as_bytes());
            if s.interrupted {
                report.diags.push(
                    Diag::warning(
                        "rnnc::interrupted",
                        format!(
                            "interrupted after {} trials; the training is saved in `{}`",
                            s.records.len(),
                            trainer.checkpoint_path().display()
                        ),
                    )
                    .help(format!(
                        "`rnnc nnm {spec_name} --resume` goes on from there, with the same result as an uninterrupted run"
                    )),
                );
                return Exit::Interrupted;
            }
            Exit::Ok
        }
        Err(d) => {
            report.diags.extend(d);
            Exit::Failed
        }
    }
}
