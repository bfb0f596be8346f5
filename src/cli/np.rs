//! `rnnc np SPEC [--resume]`: the NP search driver's front door.

use super::{Report, load_file};
use crate::diag::Diag;
use crate::np::{Driver, spec, table};
use crate::robot::terrain::Terrain;
use std::io::{IsTerminal, Write};
use std::path::Path;

/// Runs (or resumes) the search a spec describes; true on success.
pub fn np(spec_path: &Path, resume: bool, report: &mut Report) -> bool {
    let Some(file) = load_file(report, spec_path) else { return false };
    let spec = match spec::parse(&report.map, file) {
        Ok(s) => s,
        Err(d) => {
            report.diags.extend(d);
            return false;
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
        return false;
    }
    let terrain = match Terrain::parse(&spec.terrain) {
        Ok(t) => t,
        Err(e) => {
            report
                .diags
                .push(Diag::error("rnnc::np_spec", format!("bad terrain: {e}")).label(spec.spans["terrain"], "here"));
            return false;
        }
    };
    let Some(base) = load_file(report, &base_path) else { return false };
    let base_text = report.map.get(base).text.to_string();
    let circuit = match crate::sema::compile(&mut report.map, base, spec.circuit.as_deref()) {
        Ok(c) => c,
        Err(d) => {
            report.diags.extend(d);
            return false;
        }
    };
    let robot_spec = if Path::new(&spec.robot).extension().is_some() {
        dir.join(&spec.robot).display().to_string()
    } else {
        spec.robot.clone()
    };
    let Some(model) = super::robot::load_model(report, &robot_spec) else { return false };
    let out_prefix = dir.join(&spec.out);
    let driver = match Driver::new(spec, &circuit, model, terrain, base_text, out_prefix) {
        Ok(d) => d,
        Err(d) => {
            report.diags.extend(d);
            return false;
        }
    };
    if resume && !driver.checkpoint_path().exists() {
        report.diags.push(
            Diag::warning(
                "rnnc::np",
                format!("no checkpoint `{}`: starting afresh", driver.checkpoint_path().display()),
            )
            .help("--resume continues a search that was stopped; this one had not started"),
        );
    }
    match driver.run(resume, std::io::stderr().is_terminal()) {
        Ok(results) => {
            let _ = std::io::stdout().lock().write_all(table(&results).as_bytes());
            true
        }
        Err(d) => {
            report.diags.extend(d);
            false
        }
    }
}
