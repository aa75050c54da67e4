//! `stewart`: check, evaluate and simulate scenes (see `stewart --help`).

fn main() -> std::process::ExitCode {
    stewart::cli::main()
}
