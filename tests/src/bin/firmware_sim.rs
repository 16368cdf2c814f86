//! The host simulator as a binary of this package, so the firmware end-to-end tests
//! always have a fresh one (`CARGO_BIN_EXE_firmware-sim`); same as `chasles-sim`.

fn main() -> std::process::ExitCode {
    let mut opts = chasles_firmware::board::sim::Options::default();
    opts.exit_on_stdin_eof = std::env::args().any(|a| a == "--exit-on-eof");
    match chasles_firmware::board::sim::run(&opts) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("firmware-sim: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
