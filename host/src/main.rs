//! `chasles`: the command-line tool of the chasles controller stack.
//!
//! A thin binary over the `chasles_host` library (ripgrep's shape): `main` runs the
//! command, prints an error once as one line `error: <what>; <what to do>` on stderr and
//! maps it to the exit code — 2 for a usage error (bad arguments or input files),
//! 1 for a runtime failure, 0 for success. A closed stdout (`chasles fk ... | head`)
//! ends the program quietly with 0 rather than a panic.

mod cli;

use std::io::Write;
use std::process::ExitCode;

fn main() -> ExitCode {
    match cli::run(std::env::args_os()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) if cli::is_broken_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            // Nothing more can be done if stderr is gone too.
            let _ = writeln!(std::io::stderr(), "error: {}", cli::one_line(&err));
            ExitCode::from(cli::exit_code(&err))
        }
    }
}
