//! `rnnc train SPEC [--resume]`: the training driver's front door.

use super::{Exit, Report, load_file};
use crate::diag::Diag;
use crate::train::{Driver, Ended, TrainError, spec, spec_dir, table};
use std::io::{IsTerminal, Write};
use std::path::Path;

/// Runs (or resumes) the training a spec describes.
pub fn train(spec_path: &Path, resume: bool, stop_after: Option<u64>, report: &mut Report) -> Exit {
    let Some(file) = load_file(report, spec_path) else { return Exit::Failed };
    let spec = match spec::parse(&report.map, file) {
        Ok(s) => s,
        Err(d) => {
            report.diags.extend(d);
            return Exit::Failed;
        }
    };
    let dir = spec_dir(spec_path);
    let circuit_path = dir.join(&spec.circuit);
    if !circuit_path.exists() {
        report.diags.push(
            Diag::error(spec::CODE, format!("the circuit `{}` does not exist", circuit_path.display()))
                .label(spec.spans["circuit"], "named here")
                .help("paths in a spec are relative to the spec's own directory"),
        );
        return Exit::Failed;
    }
    let Some(cfile) = load_file(report, &circuit_path) else { return Exit::Failed };
    let circuit = match crate::sema::compile(&mut report.map, cfile, spec.name.as_deref()) {
        Ok(c) => c,
        Err(d) => {
            report.diags.extend(d);
            return Exit::Failed;
        }
    };
    let spec_name = spec_path.display().to_string();
    let mut driver = match Driver::new(spec, &circuit, &mut report.map, cfile, dir) {
        Ok(d) => d,
        Err(d) => {
            report.diags.extend(d);
            return Exit::Failed;
        }
    };
    driver.set_stop_after(stop_after);
    if resume && !driver.checkpoint_path().exists() {
        report.diags.push(super::words::no_checkpoint("rnnc::train", &driver.checkpoint_path(), "training"));
    }
    match driver.run(resume, std::io::stderr().is_terminal()) {
        Ok(Ended::Finished(summary)) => {
            let _ = std::io::stdout().lock().write_all(table(&summary).as_bytes());
            Exit::Ok
        }
        Ok(Ended::Interrupted { checkpoint, epoch }) => {
            report.diags.push(
                Diag::warning(
                    "rnnc::interrupted",
                    format!("interrupted in epoch {}; the training is saved in `{}`", epoch + 1, checkpoint.display()),
                )
                .help(format!(
                    "`rnnc train {spec_name} --resume` goes on from there, with the same result as an uninterrupted run"
                )),
            );
            Exit::Interrupted
        }
        Err(TrainError::Learn(e)) => {
            report.diags.push(super::words::learn_error(&e, &circuit));
            Exit::Failed
        }
        Err(TrainError::Files(d)) => {
            report.diags.push(d);
            Exit::Failed
        }
    }
}
