//! `rnnc np SPEC [--resume]`: the NP search driver's front door.

use super::{Exit, Report, load_file};
use crate::diag::Diag;
use crate::np::{Driver, Ended, spec, table};
use std::io::{IsTerminal, Write};
use std::path::Path;

/// Runs (or resumes) the search a spec describes.
pub fn np(spec_path: &Path, resume: bool, report: &mut Report) -> Exit {
    let Some(file) = load_file(report, spec_path) else { return Exit::Failed };
    let spec = match spec::parse(&report.map, file) {
        Ok(s) => s,
        Err(d) => {
            report.diags.extend(d);
            return Exit::Failed;
        }
    };
    let dir = spec_path.parent().unwrap_or(Path::new("."));
    let base_path = dir.join(&spec.base);
    if !base_path.exists() {
        report.diags.push(
            Diag::error("rnnc::np_spec", format!("the base circuit `{}` does not exist", base_path.display()))
                .label(spec.spans["base"], "named here")
                .help("paths in a spec are relative to the spec's own directory"),
        );
        return Exit::Failed;
    }
    let Some(base) = load_file(report, &base_path) else { return Exit::Failed };
    let base_text = report.map.get(base).text.to_string();
    let circuit = match crate::sema::compile(&mut report.map, base, spec.circuit.as_deref()) {
        Ok(c) => c,
        Err(d) => {
            report.diags.extend(d);
            return Exit::Failed;
        }
    };
    let robot_spec = if Path::new(&spec.robot).extension().is_some() {
        dir.join(&spec.robot).display().to_string()
    } else {
        spec.robot.clone()
    };
    let Some(model) = super::robot::load_model(report, &robot_spec) else { return Exit::Failed };
    let out_prefix = dir.join(&spec.out);
    // The outputs' folder is made if it is missing (`out = "runs/walk"`).
    if let Some(parent) = out_prefix.parent().filter(|p| !p.as_os_str().is_empty())
        && let Err(e) = std::fs::create_dir_all(parent)
    {
        report.diags.push(
            Diag::error("rnnc::io", format!("cannot make the output folder `{}`: {e}", parent.display()))
                .label(spec.spans["out"], "the outputs go here")
                .help("choose an `out` prefix in a folder you can write to"),
        );
        return Exit::Failed;
    }
    let weights = match &spec.weights {
        Some((w, span)) => match crate::weights::load(&circuit, &dir.join(w)) {
            Ok(o) => o,
            Err(d) => {
                report.diags.extend(d.into_iter().map(|d| d.label(*span, "the weights file, named here")));
                return Exit::Failed;
            }
        },
        None => Vec::new(),
    };
    let spec_name = spec_path.display().to_string();
    let driver = match Driver::new(spec, &circuit, model, base_text, out_prefix, weights) {
        Ok(d) => d,
        Err(d) => {
            report.diags.extend(d);
            return Exit::Failed;
        }
    };
    report.diags.extend(driver.note().map(super::words::note));
    if resume && !driver.checkpoint_path().exists() {
        report.diags.push(super::words::no_checkpoint("rnnc::np", &driver.checkpoint_path(), "search"));
    }
    match driver.run(resume, std::io::stderr().is_terminal()) {
        Ok(Ended::Finished(results)) => {
            let _ = std::io::stdout().lock().write_all(table(&results).as_bytes());
            Exit::Ok
        }
        Ok(Ended::Interrupted { checkpoint, trials }) => {
            report.diags.push(
                Diag::warning(
                    "rnnc::interrupted",
                    format!("interrupted after {trials} trials; the search is saved in `{}`", checkpoint.display()),
                )
                .help(format!(
                    "`rnnc np {spec_name} --resume` goes on from there, with the same result as an uninterrupted run"
                )),
            );
            Exit::Interrupted
        }
        Err(d) => {
            report.diags.extend(d);
            Exit::Failed
        }
    }
}
