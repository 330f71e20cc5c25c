//! `roadseg-dse`: parses the command line, runs the library, turns errors into one line
//! on stderr and exit code 2.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = roadseg_dse::cli::Cli::parse();
    match roadseg_dse::cli::run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
