//! Generates the parser from grammar/rnn.lalrpop into OUT_DIR.
fn main() {
    println!("cargo:rerun-if-changed=grammar/rnn.lalrpop");
    let out = std::env::var("OUT_DIR").unwrap_or_else(|e| panic!("cargo sets OUT_DIR: {e}"));
    lalrpop::Configuration::new()
        .set_in_dir("grammar")
        .set_out_dir(out)
        .process()
        .unwrap_or_else(|e| panic!("lalrpop failed on grammar/: {e}"));
}
