//! Running commands: the leaf every task builds on (it imports no other module of the
//! xtask, so the task modules depend on it and never on each other for these).

use std::path::Path;
use std::process::Command;

/// Runs a command, echoing it; fails with its exit status.
pub fn run(mut cmd: Command, what: &str) -> Result<(), String> {
    eprintln!("xtask: {what}");
    let st = cmd
        .status()
        .map_err(|e| format!("{what}: cannot start: {e}"))?;
    if st.success() {
        Ok(())
    } else {
        Err(format!("{what}: failed ({st})"))
    }
}

/// `cargo` (the one running the xtask) in the workspace root.
pub fn cargo(root: &Path) -> Command {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(root);
    c
}

/// `cargo build --release -p chasles-host --bin chasles`; callers may add packages.
pub fn build_chasles_release(root: &Path) -> Command {
    let mut c = cargo(root);
    c.args([
        "build",
        "--release",
        "-p",
        "chasles-host",
        "--bin",
        "chasles",
    ]);
    c
}
