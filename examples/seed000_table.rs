//! Trains every row of seed 000's Table 1 on the gait split (the specs `circuits/seed000/*.toml`,
//! through the same driver as `rnnc train`), prints the comparison with the persistence and
//! linear-extrapolation baselines, writes it into docs/learn.md between the markers
//! `<!-- seed000-table:begin -->` and `<!-- seed000-table:end -->`, and draws the right knee on
//! the test set, desired against the τ = 1 circuit trained by BPTT (Adam) and by the EKF, as the
//! seed's Fig. 2 does (`target/seed000/fig2.svg`: not committed, since it draws the GPL-3.0
//! gait data). Each run's own files go to `target/seed000/ROW/`.
//!
//!     cargo run --release --example seed000_table [-- --no-docs] [-- ROW ...]
//!
//! `--no-docs` only prints; naming rows (`rnn3 rnn_ekf`) trains just those (and writes no docs).

use rnnc::learn::data::seed000::TABLE1;
use rnnc::learn::data::{baseline, gait};
use rnnc::source::SourceMap;
use rnnc::train::{Driver, Ended, Summary, TrainError, plot, spec};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

const BEGIN: &str = "<!-- seed000-table:begin -->";
const END: &str = "<!-- seed000-table:end -->";

/// One row's result.
struct Row {
    name: &'static str,
    label: &'static str,
    seed_error: f64,
    method: &'static str,
    epochs: usize,
    params: usize,
    summary: Summary,
    seconds: f64,
    /// The right knee on the test set: desired and predicted, per row of the test window.
    knee: Vec<(f64, Option<f64>)>,
    knee_desired: Vec<(f64, f64)>,
}

fn print_diags(diags: &[rnnc::diag::Diag], map: &SourceMap) {
    for d in diags {
        eprintln!("{}", rnnc::diag::render(d, map, false));
    }
}

/// Trains one row from its spec.
fn train(root: &Path, name: &'static str) -> Result<Row, String> {
    let arch = TABLE1.iter().find(|a| a.name == name).ok_or(format!("no row `{name}` in Table 1"))?;
    let dir = root.join("circuits/seed000");
    let spec_path = dir.join(format!("{name}.toml"));
    let mut map = SourceMap::new();
    let text = std::fs::read_to_string(&spec_path).map_err(|e| format!("{}: {e}", spec_path.display()))?;
    let file = map.add(spec_path.display().to_string(), text);
    let spec = spec::parse(&map, file).map_err(|d| {
        print_diags(&d, &map);
        format!("{} is not a valid spec", spec_path.display())
    })?;
    let circuit_path = dir.join(&spec.circuit);
    let ctext = std::fs::read_to_string(&circuit_path).map_err(|e| format!("{}: {e}", circuit_path.display()))?;
    let cfile = map.add(circuit_path.display().to_string(), ctext);
    let circuit = rnnc::sema::compile(&mut map, cfile, spec.name.as_deref()).map_err(|d| {
        print_diags(&d, &map);
        format!("{} does not compile", circuit_path.display())
    })?;
    let (method, epochs) = (spec.method.name(), spec.epochs);
    let driver = Driver::new(spec, &circuit, &mut map, cfile, &dir).map_err(|d| {
        print_diags(&d, &map);
        format!("{} does not fit its circuit or data", spec_path.display())
    })?;
    let params = driver.trained_names().len();
    eprintln!("training {name} ({}, {params} params, {epochs} epochs of {method}) ...", arch.label);
    let start = Instant::now();
    let words = |e: TrainError| match e {
        TrainError::Learn(e) => e.to_diag(&circuit).message.clone(),
        TrainError::Files(d) => d.message,
    };
    let summary = match driver.run(false, std::io::IsTerminal::is_terminal(&std::io::stderr())).map_err(words)? {
        Ended::Finished(s) => s,
        Ended::Interrupted { .. } => return Err("interrupted".into()),
    };
    let seconds = start.elapsed().as_secs_f64();
    // The right knee on the test window.
    let col = driver.target_names().iter().position(|t| t == "r_knee_flex").ok_or("no r_knee_flex target")?;
    let predicted = driver.predict(&summary.theta, true).map_err(words)?;
    let (_, test) = driver.windows();
    let (w, p) = test.first().zip(predicted.first()).ok_or("no test window")?;
    let knee_desired = w.desired.iter().enumerate().map(|(k, d)| (k as f64, d[col].to_degrees())).collect();
    let knee = p.iter().enumerate().map(|(k, v)| (k as f64, (k >= w.warmup).then(|| v[col].to_degrees()))).collect();
    Ok(Row {
        name,
        label: arch.label,
        seed_error: arch.seed_error,
        method,
        epochs,
        params,
        summary,
        seconds,
        knee,
        knee_desired,
    })
}

fn table(rows: &[Row], persistence: baseline::Scores, linear: baseline::Scores) -> String {
    let mut t = String::new();
    t.push_str("| row | circuit | trained by | params | test E | train E | seed's E | time (s) |\n");
    t.push_str("|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let (_, test) = r.summary.test.unwrap_or((f64::NAN, f64::NAN));
        t.push_str(&format!(
            "| {} | `{}.rnn` | {} × {} | {} | {:.3e} | {:.3e} | {:.3e} | {:.1} |\n",
            r.label, r.name, r.epochs, r.method, r.params, test, r.summary.train.1, r.seed_error, r.seconds
        ));
    }
    t.push_str(&format!(
        "| persistence, S(t+1) = S(t) | — | — | 0 | {:.3e} | {:.3e} | — | — |\n",
        persistence.test, persistence.train
    ));
    t.push_str(&format!(
        "| linear extrapolation, 2 S(t) − S(t−1) | — | — | 0 | {:.3e} | {:.3e} | — | — |\n",
        linear.test, linear.train
    ));
    t
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let no_docs = args.iter().any(|a| a == "--no-docs");
    let chosen: Vec<&str> = args.iter().filter(|a| !a.starts_with("--")).map(String::as_str).collect();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let names: Vec<&'static str> =
        TABLE1.iter().map(|a| a.name).filter(|n| chosen.is_empty() || chosen.contains(n)).collect();
    if names.len() != chosen.len() && !chosen.is_empty() {
        eprintln!("unknown row; the rows are: {}", TABLE1.iter().map(|a| a.name).collect::<Vec<_>>().join(", "));
        return ExitCode::from(2);
    }
    let mut map = SourceMap::new();
    let split = match gait::load(&mut map) {
        Ok(s) => s,
        Err(d) => {
            print_diags(&d, &map);
            return ExitCode::FAILURE;
        }
    };
    let persistence = baseline::score(&split, baseline::persistence);
    let linear = baseline::score(&split, baseline::linear);
    let mut rows = Vec::new();
    for name in names {
        match train(&root, name) {
            Ok(r) => {
                eprintln!(
                    "  {name}: test E {:.3e}, train E {:.3e}, {:.1} s",
                    r.summary.test.map_or(f64::NAN, |t| t.1),
                    r.summary.train.1,
                    r.seconds
                );
                rows.push(r);
            }
            Err(e) => {
                eprintln!("{name}: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    let t = table(&rows, persistence, linear);
    print!("{t}");
    if no_docs || !chosen.is_empty() {
        return ExitCode::SUCCESS;
    }
    // The table into docs/learn.md.
    let doc_path = root.join("docs/learn.md");
    let doc = match std::fs::read_to_string(&doc_path) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("{}: {e}", doc_path.display());
            return ExitCode::FAILURE;
        }
    };
    let (Some(a), Some(b)) = (doc.find(BEGIN), doc.find(END)) else {
        eprintln!("{} has no {BEGIN} ... {END} markers", doc_path.display());
        return ExitCode::FAILURE;
    };
    let new = format!("{}{BEGIN}\n{t}{}", &doc[..a], &doc[b..]);
    if let Err(e) = rnnc::atomic::write(&doc_path, new.as_bytes()) {
        eprintln!("{}: {e}", doc_path.display());
        return ExitCode::FAILURE;
    }
    eprintln!("wrote the table into {}", doc_path.display());
    // Fig. 2: the right knee, desired against RNN3 (BPTT) and the EKF row.
    let pick = |n: &str| rows.iter().find(|r| r.name == n);
    if let (Some(bptt), Some(ekf)) = (pick("rnn3"), pick("rnn_ekf")) {
        let series = vec![
            (format!("RNN3, {} × adam (BPTT)", bptt.epochs), bptt.knee.clone()),
            (format!("RNN with e-kalman, {} × ekf", ekf.epochs), ekf.knee.clone()),
        ];
        let title = "Seed 000, Fig. 2: right knee flexion on the test set, desired and predicted";
        let svg = match plot::compare_svg(title, "right knee flexion (degrees)", &bptt.knee_desired, &series) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("{e}");
                return ExitCode::FAILURE;
            }
        };
        let path = root.join("target/seed000/fig2.svg");
        if let Err(e) = std::fs::create_dir_all(root.join("target/seed000"))
            .and_then(|()| rnnc::atomic::write(&path, svg.as_bytes()))
        {
            eprintln!("{}: {e}", path.display());
            return ExitCode::FAILURE;
        }
        eprintln!("wrote {}", path.display());
    }
    ExitCode::SUCCESS
}
