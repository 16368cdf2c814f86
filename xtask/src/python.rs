//! The Python package (`python/`, `import chasles`): its virtual environment under the
//! target directory, the wheel, the pytest step of `cargo xtask test`, the Pinocchio
//! cross-check of its numbers and its benchmark against Pinocchio's Python API.
//!
//! Nothing is installed system-wide: every package goes into `target/py-venv` (PyPI by
//! package name, through pip).

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::exec::{cargo, run};

/// The target directory cargo builds into.
fn target_dir(root: &Path) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from)
}

/// The virtual environment's Python, creating the environment if needed.
fn venv(root: &Path) -> Result<PathBuf, String> {
    let dir = target_dir(root).join("py-venv");
    let python = dir.join("bin/python");
    if !python.is_file() {
        let mut c = Command::new("python3");
        c.args(["-m", "venv"]).arg(&dir);
        run(
            c,
            &format!("creating the virtual environment {}", dir.display()),
        )?;
    }
    Ok(python)
}

/// `pip install --quiet PACKAGES` into the environment of `python`.
fn pip(root: &Path, python: &Path, packages: &[&str], what: &str) -> Result<(), String> {
    let mut c = Command::new(python);
    c.current_dir(root)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
        ])
        .args(packages);
    run(c, what)
}

/// The virtual environment with the package built from `python/` (through maturin, in
/// the `python` profile) and `extra` packages installed.
fn with_package(root: &Path, extra: &[&str]) -> Result<PathBuf, String> {
    let python = venv(root)?;
    let mut packages = vec!["./python", "numpy"];
    packages.extend_from_slice(extra);
    pip(
        root,
        &python,
        &packages,
        &format!("pip install {} (target/py-venv)", packages.join(" ")),
    )?;
    Ok(python)
}

/// `cargo xtask wheel`: the wheel of `python/`, in `target/wheels/`.
pub fn wheel(root: &Path) -> Result<(), String> {
    let python = venv(root)?;
    pip(root, &python, &["maturin>=1.9,<2"], "pip install maturin")?;
    let out = target_dir(root).join("wheels");
    let mut c = Command::new(python.with_file_name("maturin"));
    c.current_dir(root)
        .args(["build", "--manifest-path", "python/Cargo.toml", "--out"])
        .arg(&out);
    run(c, "maturin build (profile python)")?;
    eprintln!("xtask: wheel written to {}", out.display());
    Ok(())
}

/// The pytest step of `cargo xtask test` (and `cargo xtask pytest` alone): the CLI and
/// the host simulator the tests compare with and drive, built as `cargo test --workspace`
/// builds them (the `test` profile, the workspace's features: nothing new to compile
/// after it), the package built into the environment (the one compile of this step),
/// then `python/tests`.
pub fn pytest(root: &Path) -> Result<(), String> {
    let mut tools = cargo(root);
    tools.args([
        "build",
        "--profile",
        "test",
        "--workspace",
        "--exclude",
        "chasles-bench",
        // The running xtask is a dev build; rebuilding it here would only churn it.
        "--exclude",
        "xtask",
        "--bins",
    ]);
    run(
        tools,
        "building chasles and chasles-sim for the Python tests",
    )?;
    let python = with_package(root, &["pytest"])?;
    let mut t = Command::new(&python);
    t.current_dir(root)
        .args(["-m", "pytest", "-q", "python/tests"])
        .env("CHASLES_BIN_DIR", target_dir(root).join("debug"));
    run(t, "Python tests (pytest python/tests)")
}

/// Where example-robot-data's URDFs are in the environment of `python`.
fn robots_dir(python: &Path) -> Result<PathBuf, String> {
    let out = Command::new(python)
        .args([
            "-c",
            "import sys, sysconfig; print(sys.prefix); print(sysconfig.get_paths()['purelib'])",
        ])
        .output()
        .map_err(|e| format!("{}: {e}", python.display()))?;
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let mut lines = text.lines();
    let prefix = PathBuf::from(lines.next().unwrap_or_default());
    let purelib = PathBuf::from(lines.next().unwrap_or_default());
    [
        prefix.join("share/example-robot-data/robots"),
        purelib.join("cmeel.prefix/share/example-robot-data/robots"),
    ]
    .into_iter()
    .find(|p| p.is_dir())
    .ok_or_else(|| "example-robot-data's robots/ folder not found in target/py-venv".to_string())
}

/// `cargo xtask crosscheck`'s Python part: `import chasles` against Pinocchio's Python
/// API on the bundled UR5 and the example-robot-data arms.
pub fn crosscheck(root: &Path) -> Result<(), String> {
    let python = with_package(root, &["pin", "example-robot-data"])?;
    let mut c = Command::new(&python);
    c.current_dir(root)
        .arg("python/tests/crosscheck_pinocchio.py")
        .arg(robots_dir(&python)?);
    run(c, "pinocchio cross-check of the Python package")
}

/// `cargo xtask bench-python`: batched and single-call kinematics against Pinocchio's
/// Python API, in the same run.
pub fn bench(root: &Path) -> Result<(), String> {
    let python = with_package(root, &["pin"])?;
    let mut c = Command::new(&python);
    c.current_dir(root).arg("python/bench/bench_pinocchio.py");
    run(c, "Python benchmark against Pinocchio")
}

/// The Python benchmark against Pinocchio, as `cargo xtask performance` runs it: its
/// printed summary and its `--json` result.
pub fn bench_figures(root: &Path) -> Result<(String, String), String> {
    let python = with_package(root, &["pin"])?;
    let json = root.join("target").join("python-bench.json");
    let out = Command::new(&python)
        .current_dir(root)
        .arg("python/bench/bench_pinocchio.py")
        .arg("--json")
        .arg(&json)
        .output()
        .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
    if !out.status.success() {
        return Err(format!(
            "Python benchmark against Pinocchio failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let figures = std::fs::read_to_string(&json).map_err(|e| format!("{}: {e}", json.display()))?;
    Ok((String::from_utf8_lossy(&out.stdout).into_owned(), figures))
}
