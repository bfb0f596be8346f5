//! Fetches seed 000's gait data (gaitutils' normal curves, from PyPI, cached under
//! `target/rnnc-data/`), builds the split and prints the baselines' errors; with `--csv DIR` it
//! also writes the nine tests as `t,JOINT,...` CSVs for `rnnc run --inputs`.
//!
//!     cargo run --release --example seed000_data [-- --csv DIR]

use rnnc::learn::data::{baseline, gait};
use rnnc::source::SourceMap;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let csv_dir = match args.as_slice() {
        [] => None,
        [flag, dir] if flag == "--csv" => Some(std::path::PathBuf::from(dir)),
        _ => {
            eprintln!("usage: seed000_data [--csv DIR]");
            return ExitCode::from(2);
        }
    };
    let mut map = SourceMap::new();
    let split = match gait::load(&mut map) {
        Ok(s) => s,
        Err(diags) => {
            for d in &diags {
                eprintln!("{}", rnnc::diag::render(d, &map, false));
            }
            return ExitCode::FAILURE;
        }
    };
    println!(
        "step: {:.3} ms (a gait cycle at the mean cadence is {} steps)",
        split.step_seconds * 1e3,
        gait::STEPS_PER_CYCLE
    );
    println!("predictor | train E | test E");
    for (name, s) in [
        ("persistence", baseline::score(&split, baseline::persistence)),
        ("linear extrapolation", baseline::score(&split, baseline::linear)),
    ] {
        println!("{name} | {:.3e} | {:.3e}", s.train, s.test);
    }
    if let Some(dir) = csv_dir {
        let tests = split.train.iter().enumerate().map(|(i, s)| (format!("train{}.csv", i + 1), s));
        for (name, seq) in tests.chain([("test.csv".to_string(), &split.test)]) {
            let path = dir.join(name);
            if let Err(e) = std::fs::create_dir_all(&dir)
                .and_then(|()| rnnc::atomic::write(&path, seq.to_series().to_csv().as_bytes()))
            {
                eprintln!("cannot write {}: {e}", path.display());
                return ExitCode::FAILURE;
            }
            println!("wrote {}", path.display());
        }
    }
    ExitCode::SUCCESS
}
