//! The `rnnc` binary: only dispatches to [`rnnc::cli`].
fn main() -> std::process::ExitCode {
    rnnc::cli::main()
}
