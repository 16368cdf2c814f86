//! `cargo xtask robustness [--fuzz-seconds N]`: writes `docs/robustness.md` from a run
//! of the robustness tests on this tree.
//!
//! 1. Builds the QEMU images (or fails) and runs the tests with `CHASLES_QEMU_ELF` set
//!    and `CI=true`, so no QEMU test can skip: the fault-injection scenarios on the
//!    simulator and on QEMU, the `-icount` flood and the receive-ring overrun, the
//!    stream proptest, the singularity stress, the controller's hazards and random
//!    command streams, the broker under a flood, its socket's trust, the dashboard's
//!    token, and the input files.
//! 2. Collects each test's outcome from libtest (passed / skipped / failed — a skipped
//!    test is listed as skipped, never as passed) and the `figure:` lines each test
//!    printed after its assertions (`--show-output`), under the test that printed them.
//! 3. With `--fuzz-seconds N`, runs `cargo xtask fuzz --seconds N` first, which writes
//!    the fuzzing section from that run; otherwise the section of the last fuzz run
//!    (with its date and commit) is kept as it is.
//!
//! Fails when a test fails, or when a QEMU test is skipped.

use std::path::Path;
use std::process::Command;

/// A test's outcome as libtest reported it.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Outcome {
    Passed,
    Skipped(String),
    Failed,
}

/// One test: its name, outcome and the figures it printed.
struct TestRun {
    name: String,
    outcome: Outcome,
    figures: Vec<String>,
}

/// Runs `cargo test <selection> -- --show-output --test-threads=1` with the QEMU image
/// set; the tests it ran.
fn run_tests(
    root: &Path,
    selection: &[&str],
    what: &str,
    elf: &Path,
) -> Result<Vec<TestRun>, String> {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(root)
        .arg("test")
        .args(selection)
        .arg("--no-fail-fast")
        .args(["--", "--show-output", "--test-threads=1"])
        .env("CHASLES_QEMU_ELF", elf)
        .env("CI", "true");
    eprintln!("xtask: {what}");
    let o = c
        .output()
        .map_err(|e| format!("cargo test: cannot start: {e}"))?;
    let out = String::from_utf8_lossy(&o.stdout);
    let mut runs: Vec<TestRun> = Vec::new();
    let mut current: Option<usize> = None;
    for l in out.lines() {
        if let Some(rest) = l.strip_prefix("test ") {
            if let Some((name, status)) = rest.split_once(" ... ") {
                let outcome = if status == "ok" {
                    Outcome::Passed
                } else if let Some(why) = status.strip_prefix("ignored") {
                    Outcome::Skipped(why.trim_start_matches(", ").to_owned())
                } else {
                    Outcome::Failed
                };
                runs.push(TestRun {
                    name: name.to_owned(),
                    outcome,
                    figures: Vec::new(),
                });
                continue;
            }
        }
        if let Some(name) = l
            .strip_prefix("---- ")
            .and_then(|r| r.strip_suffix(" stdout ----"))
        {
            current = runs.iter().position(|r| r.name == name);
            continue;
        }
        if let (Some(i), Some((_, f))) = (current, l.split_once("figure: ")) {
            runs[i].figures.push(f.to_owned());
        }
    }
    if !o.status.success() || runs.iter().any(|r| r.outcome == Outcome::Failed) {
        eprintln!("{out}{}", String::from_utf8_lossy(&o.stderr));
        return Err(format!("the robustness tests failed ({})", o.status));
    }
    if runs.is_empty() {
        return Err(format!("{what}: no tests ran"));
    }
    Ok(runs)
}

/// `cargo xtask robustness`.
pub fn robustness(root: &Path, args: &[String]) -> Result<(), String> {
    let mut fuzz_seconds = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--fuzz-seconds" => {
                fuzz_seconds = Some(
                    it.next()
                        .and_then(|s| s.parse::<u64>().ok())
                        .ok_or("--fuzz-seconds needs a number")?,
                );
            }
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    // The QEMU images first: without them the QEMU half of the report cannot exist.
    let images = crate::firmware::build(root)?;
    crate::setup::ensure_qemu()?;
    if let Some(s) = fuzz_seconds {
        crate::fuzz::fuzz(root, &["--seconds".to_string(), s.to_string()])?;
    }
    let mut runs = run_tests(
        root,
        &[
            "-p",
            "chasles-tests",
            "--test",
            "fault_injection",
            "--test",
            "qemu_overrun",
            "--test",
            "firmware_qemu",
            "--test",
            "stream_proptest",
            "--test",
            "fuzz_seeds",
        ],
        "fault injection (sim and QEMU), QEMU overruns, stream proptest, fuzz seeds",
        &images.elf,
    )?;
    runs.extend(run_tests(
        root,
        &[
            "-p",
            "chasles-firmware",
            "--test",
            "singularity_stress",
            "--test",
            "hazards",
            "--test",
            "motion_proptest",
        ],
        "singularity and limit stress, the controller's hazards, random command streams",
        &images.elf,
    )?);
    runs.extend(run_tests(
        root,
        &[
            "-p",
            "chasles-tests",
            "--test",
            "broker",
            "--test",
            "broker_socket",
            "--test",
            "dashboard_access",
        ],
        "the broker under a flood, its socket's trust, the dashboard's token",
        &images.elf,
    )?);
    runs.extend(run_tests(
        root,
        &["-p", "chasles-host", "--test", "cli_inputs"],
        "input files and URDF numbers",
        &images.elf,
    )?);
    let mut md = String::from(
        "# Robustness: measured figures\n\n\
         Generated by `cargo xtask robustness` (do not edit by hand) from one run of the\n\
         tests below on this tree, with the QEMU images built and `CHASLES_QEMU_ELF` set\n\
         (`CI=true`: a QEMU test cannot skip). The fault-injection scenarios\n\
         (`tests/src/fault_scenarios.rs`, listed in `tests/tests/fault_injection.rs`) run\n\
         the same code against the host simulator and the Cortex-M image under QEMU over\n\
         their real pseudo-terminals; `tests/tests/qemu_overrun.rs` floods the image under\n\
         `-icount` and overflows its receive ring; the stream proptest checks the device's\n\
         counters against a reference decoder written from the frame format; the\n\
         singularity stress (`firmware/tests/singularity_stress.rs`), the hazards\n\
         (`firmware/tests/hazards.rs`) and the random command streams\n\
         (`firmware/tests/motion_proptest.rs`) drive the real controller and plant on the\n\
         host; `tests/tests/broker.rs`, `broker_socket.rs` and `dashboard_access.rs` run\n\
         the broker and the dashboard against the simulator, and `host/tests/cli_inputs.rs`\n\
         feeds the command tool devices, FIFOs and overflowing numbers. Every figure is\n\
         printed by its test after the assertions that hold it, and is listed under that\n\
         test.\n\n\
         ## Tests and their figures (measured)\n\n",
    );
    let passed = runs.iter().filter(|r| r.outcome == Outcome::Passed).count();
    let skipped: Vec<&TestRun> = runs
        .iter()
        .filter(|r| matches!(r.outcome, Outcome::Skipped(_)))
        .collect();
    for r in runs.iter().filter(|r| r.outcome == Outcome::Passed) {
        md.push_str(&format!("- `{}`: passed\n", r.name));
        for f in &r.figures {
            md.push_str(&format!("  - {f}\n"));
        }
    }
    md.push_str(&format!(
        "\n{passed} passed, {} skipped, 0 failed.\n",
        skipped.len()
    ));
    if !skipped.is_empty() {
        md.push_str("\nSkipped (not run, so not claimed):\n\n");
        for r in &skipped {
            if let Outcome::Skipped(why) = &r.outcome {
                md.push_str(&format!("- `{}`: skipped ({why})\n", r.name));
            }
        }
    }
    md.push_str("\n## Fuzzing (cargo-fuzz / libFuzzer, no sanitizer)\n\n");
    match crate::fuzz::current_section(root) {
        Some(s) => md.push_str(&s),
        None => md.push_str(&format!(
            "{}\n\nNot run on this tree yet: `cargo xtask fuzz --seconds 600` writes this \
             section from its run.\n{}\n",
            crate::fuzz::BEGIN,
            crate::fuzz::END
        )),
    }
    let p = root.join("docs").join("robustness.md");
    std::fs::create_dir_all(root.join("docs")).map_err(|e| e.to_string())?;
    std::fs::write(&p, md).map_err(|e| format!("{}: {e}", p.display()))?;
    eprintln!("xtask: wrote {}", p.display());
    // With the image built and CI=true no QEMU test may skip; a test ignored for a
    // documented reason (a known defect) is listed as skipped above.
    let qemu_skipped = skipped
        .iter()
        .filter(|r| matches!(&r.outcome, Outcome::Skipped(why) if why.contains("QEMU")))
        .count();
    if qemu_skipped > 0 {
        return Err(format!(
            "{qemu_skipped} QEMU test(s) skipped although the image was built"
        ));
    }
    Ok(())
}
