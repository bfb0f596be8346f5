//! Prints a generated sparse benchmark circuit (see `rnnc::bench_family`).
//!
//! ```console
//! $ cargo run --release --example family -- 100000 > /tmp/f100k.rnn
//! $ cargo run --release --example family -- 1000 7   # n = 1000, seed 7
//! $ cargo run --release --example family -- 10000 1 --dense > /tmp/dense10k.rnn
//! ```
//!
//! Arguments: the number of neurons N (at least 2) and an optional seed (default 1, the seed the
//! benchmarks use); `--dense` adds a neuron whose one equation sums all N
//! (`rnnc::bench_family::dense_layer`).

use std::io::Write;

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let dense = args.iter().any(|a| a == "--dense");
    args.retain(|a| a != "--dense");
    let parse = |s: &str, what: &str| -> u64 {
        s.parse().unwrap_or_else(|_| {
            eprintln!("family: {what} must be a whole number, got `{s}`");
            std::process::exit(2)
        })
    };
    let (n, seed) = match &args[..] {
        [n] => (parse(n, "N"), 1),
        [n, seed] => (parse(n, "N"), parse(seed, "the seed")),
        _ => {
            eprintln!(
                "usage: family N [SEED] [--dense]   (prints the .rnn source of a sparse circuit of N >= 2 neurons)"
            );
            std::process::exit(2)
        }
    };
    if n < 2 {
        eprintln!("family: N must be at least 2, got {n}");
        std::process::exit(2);
    }
    let src = if dense {
        rnnc::bench_family::dense_layer(n as usize, seed)
    } else {
        rnnc::bench_family::sparse_family(n as usize, seed)
    };
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(src.as_bytes()).and_then(|_| out.flush())
        && e.kind() != std::io::ErrorKind::BrokenPipe
    {
        eprintln!("family: {e}");
        std::process::exit(1);
    }
}
