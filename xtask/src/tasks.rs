//! The tasks themselves: each a sequence of commands that stops at the first failure.

use std::path::Path;

use crate::cross::Cross;
use crate::exec::{cargo, run};

/// `cargo xtask nostd`: chasles-core and chasles-wire built for the Cortex-M target. A
/// `std` or `alloc` dependency sneaking into either makes this fail.
pub fn nostd(root: &Path) -> Result<(), String> {
    let cross = Cross::detect(root)?;
    let mut c = cross.cargo("build");
    c.args(["--release", "-p", "chasles-core", "-p", "chasles-wire"]);
    run(
        c,
        &format!(
            "no_std build of chasles-core and chasles-wire ({})",
            cross.describe()
        ),
    )
}

/// `cargo xtask test`.
pub fn test(root: &Path, _args: &[String]) -> Result<(), String> {
    let mut fmt = cargo(root);
    fmt.args(["fmt", "--all", "--check"]);
    run(fmt, "cargo fmt --check")?;
    // The no-panic argument rests on the crates' clippy denials
    // (`indexing_slicing`, `unwrap_used`, `expect_used`, `panic`): a warning fails the
    // run, and so does a broken doc link. The bench crate builds C++ peers with cmake
    // and has its own `cargo bench`.
    let mut clippy = cargo(root);
    clippy.args([
        "clippy",
        "--workspace",
        "--exclude",
        "chasles-bench",
        "--all-targets",
        "--",
        "-D",
        "warnings",
    ]);
    run(clippy, "cargo clippy -D warnings")?;
    let mut doc = cargo(root);
    doc.args([
        "doc",
        "--workspace",
        "--exclude",
        "chasles-bench",
        "--no-deps",
    ])
    .env("RUSTDOCFLAGS", "-D warnings");
    run(doc, "cargo doc (RUSTDOCFLAGS=-D warnings)")?;
    nostd(root)?;
    // The Cortex-M firmware image (its no_std build), its flash/RAM budget, and the
    // on-target bench/self-test; the QEMU end-to-end tests get the image's path.
    let images = crate::firmware::build(root)?;
    crate::firmware::report_sizes(&images.elf)?;
    crate::firmware::run_bench(&images.bench)?;
    // The real board's image (no hardware needed): built and held to its budget so it
    // can never rot.
    crate::firmware::nucleo(root)?;
    // The boards' own code (QEMU, Nucleo with steppers and with Feetech servos) exists
    // only in the thumb build: clippy there too, warnings denied.
    crate::firmware::clippy(root)?;
    let mut t = cargo(root);
    t.args(["test", "--workspace", "--exclude", "chasles-bench"]);
    t.env("CHASLES_QEMU_ELF", &images.elf);
    // The dashboard's browser tests (tests/tests/dashboard_browser.rs): without a
    // browser they skip, except under CI=true, where they fail.
    match crate::setup::ensure_browser() {
        Ok((chromium, driver)) => {
            eprintln!(
                "xtask: browser tests use {} and {}",
                chromium.display(),
                driver.display()
            );
            t.env("CHASLES_CHROMIUM", chromium);
            t.env("CHASLES_CHROMEDRIVER", driver);
        }
        Err(e) => eprintln!("xtask: no browser for the dashboard tests: {e}"),
    }
    run(t, "host tests (cargo test --workspace)")?;
    // `import chasles`: built into target/py-venv, tested against the CLI and the
    // host simulator.
    crate::python::pytest(root)?;
    eprintln!("xtask: all tests passed");
    Ok(())
}
