//! The `morphmix` command: parse the command line, run the library, report.
//!
//! Exit codes: 0 success, 1 failure (the message names the file, the place and a fix),
//! 2 usage error (from the argument parser, or a request that cannot be carried out as
//! given, such as an output that is the input).

mod cli;

use std::process::ExitCode;

use clap::Parser as _;

fn main() -> ExitCode {
    let args = cli::Args::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("{} {err}", cli::paint(cli::stderr_has_color(), "31", "error:"));
            ExitCode::from(cli::exit_code(&err))
        }
    }
}
