//! `chasles-sim`: the controller on the host behind a pseudo-terminal.
//!
//! ```text
//! chasles-sim [--exit-on-eof] [--run-for SECONDS]
//! ```
//! Prints `chasles-sim: listening on /dev/pts/N`, then runs the 1 kHz loop.

use std::process::ExitCode;
use std::time::Duration;

use chasles_firmware::board::sim;

const USAGE: &str = "usage: chasles-sim [--exit-on-eof] [--run-for SECONDS]

Runs the chasles arm controller (built-in UR5-class model, simulated joints) at 1 kHz
and serves its wire protocol on a new pseudo-terminal, whose path it prints.

  --exit-on-eof       exit when standard input is closed (for a supervising process)
  --run-for SECONDS   exit after this long
";

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("chasles-sim: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<ExitCode, String> {
    let mut opts = sim::Options::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--exit-on-eof" => opts.exit_on_stdin_eof = true,
            "--run-for" => {
                let s = args.next().ok_or("--run-for needs SECONDS")?;
                let secs: f64 = s.parse().map_err(|e| format!("--run-for {s}: {e}"))?;
                if !(secs.is_finite() && secs >= 0.0) {
                    return Err(format!("--run-for {s}: not a duration"));
                }
                opts.run_for = Some(Duration::from_secs_f64(secs));
            }
            "-h" | "--help" => {
                print!("{USAGE}");
                return Ok(ExitCode::SUCCESS);
            }
            other => return Err(format!("unknown argument `{other}`\n\n{USAGE}")),
        }
    }
    sim::run(&opts).map_err(|e| e.to_string())?;
    Ok(ExitCode::SUCCESS)
}
