//! `autotuner`: see `autotuner --help`. Exit codes: 0 success, 1 failure, 2 bad usage, 130
//! stopped by Ctrl-C.

use autotuner::cli::{self, Cli, Failure, Terminal};
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = Cli::parse();
    match cli::run(args, &Terminal) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            match &f {
                Failure::Usage(m) | Failure::Run(m) | Failure::Fmu(m) => eprintln!("error: {m}"),
                Failure::Stopped(m) => eprintln!("stopped: {m}"),
            }
            ExitCode::from(f.exit_code())
        }
    }
}
