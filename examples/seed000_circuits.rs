//! Writes seed 000's Table 1 circuits into `circuits/seed000/` (one `.rnn` per row).
//!
//!     cargo run --example seed000_circuits
//!
//! tests/seed000.rs checks that the committed files are exactly this output.

use std::path::Path;

fn main() -> std::io::Result<()> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("circuits").join("seed000");
    std::fs::create_dir_all(&dir)?;
    for (name, text) in rnnc::learn::data::seed000::generate() {
        rnnc::atomic::write(&dir.join(&name), text.as_bytes())?;
        println!("wrote {}", dir.join(name).display());
    }
    Ok(())
}
