//! The `luxcheck` binary: parse the command line, run it, map the outcome to an exit code.
//! Everything else lives in the library.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = luxcheck::cli::Cli::parse();
    // A panic is a bug in luxcheck (decoder panics are contained where they happen):
    // report it in one line and exit with a distinct code rather than abort mid-output.
    std::panic::set_hook(Box::new(|info| {
        eprintln!("error: internal error in luxcheck (please report): {info}");
    }));
    match std::panic::catch_unwind(|| luxcheck::cli::run(cli)) {
        Ok(code) => ExitCode::from(code),
        Err(_) => ExitCode::from(luxcheck::cli::EXIT_INTERNAL),
    }
}
