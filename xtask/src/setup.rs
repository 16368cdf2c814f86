//! Self set-up: the xtask installs what it needs from Debian's packages when it runs as
//! root on Debian (and says so), and otherwise stops with the exact command to run.

use std::path::Path;
use std::process::Command;

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false)
}

fn is_debian() -> bool {
    Path::new("/etc/debian_version").exists() && Path::new("/usr/bin/apt-get").exists()
}

fn on_path(bin: &str) -> bool {
    which(bin).is_some()
}

/// Where `bin` is on `PATH`.
pub fn which(bin: &str) -> Option<std::path::PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join(bin))
            .find(|p| p.is_file())
    })
}

/// Ensures each `(binary, debian package)` pair: installs the missing packages.
pub fn ensure(pairs: &[(&str, &str)]) -> Result<(), String> {
    let missing: Vec<&str> = pairs
        .iter()
        .filter(|(b, _)| !on_path(b))
        .map(|(_, p)| *p)
        .collect();
    if missing.is_empty() {
        return Ok(());
    }
    let bins: Vec<&str> = pairs.iter().map(|(b, _)| *b).collect();
    ensure_packages(&missing, || bins.iter().all(|b| on_path(b)))
}

/// How long apt waits for another process's lock (dpkg's and the package lists'),
/// in seconds, before giving up.
const APT_LOCK_WAIT: &str = "DPkg::Lock::Timeout=600";

/// Installs `packages` unless `present()` already holds.
pub fn ensure_packages(packages: &[&str], present: impl Fn() -> bool) -> Result<(), String> {
    if present() {
        return Ok(());
    }
    let cmd = format!(
        "apt-get install -y --no-install-recommends {}",
        packages.join(" ")
    );
    if !(is_root() && is_debian()) {
        return Err(format!(
            "missing packages; run: sudo apt-get update && sudo {cmd}"
        ));
    }
    eprintln!("xtask: installing {} (apt-get)", packages.join(" "));
    // Another install holding the package manager's lock (an unattended upgrade, a
    // second xtask) is waited for, up to ten minutes, instead of failing the run.
    let update = Command::new("apt-get")
        .args(["-o", APT_LOCK_WAIT, "update", "-qq"])
        .env("DEBIAN_FRONTEND", "noninteractive")
        .status()
        .map_err(|e| format!("apt-get update: {e}"))?;
    if !update.success() {
        return Err("apt-get update failed".into());
    }
    let st = Command::new("apt-get")
        .args([
            "-o",
            APT_LOCK_WAIT,
            "install",
            "-y",
            "-qq",
            "--no-install-recommends",
        ])
        .args(packages)
        .env("DEBIAN_FRONTEND", "noninteractive")
        .status()
        .map_err(|e| format!("apt-get install: {e}"))?;
    if !st.success() || !present() {
        return Err(format!("installing failed; run: {cmd}"));
    }
    Ok(())
}

/// QEMU for the Cortex-M image.
#[allow(dead_code)] // used by the firmware tasks
pub fn ensure_qemu() -> Result<(), String> {
    ensure(&[("qemu-system-arm", "qemu-system-arm")])
}

/// Headless Chromium and its WebDriver server for the dashboard's browser tests:
/// `(chromium, chromedriver)`.
pub fn ensure_browser() -> Result<(std::path::PathBuf, std::path::PathBuf), String> {
    ensure(&[
        ("chromium", "chromium"),
        ("chromedriver", "chromium-driver"),
    ])?;
    match (which("chromium"), which("chromedriver")) {
        (Some(c), Some(d)) => Ok((c, d)),
        _ => Err("chromium or chromedriver is still missing after installing".into()),
    }
}
