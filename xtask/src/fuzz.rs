//! `cargo xtask fuzz [--seconds N] [TARGET...]`: every cargo-fuzz (libFuzzer) target in
//! `fuzz/` for a bounded time each, then a summary (executions, crashes) written to
//! `target/fuzz/summary.tsv` for `cargo xtask robustness`.
//!
//! cargo-fuzz needs a nightly rustc (`-Z` sanitizer-coverage flags). With rustup's
//! nightly as the default toolchain it is used as is; otherwise Debian's rustc
//! (`/usr/bin/rustc`) with `RUSTC_BOOTSTRAP=1`. cargo-fuzz itself is installed from
//! crates.io when missing. Targets are built without a sanitizer (`-s none`): the code
//! under test is safe Rust, so a panic (abort) is what a finding is.
//!
//! Not part of `cargo xtask test`: long runs are for people and nightly jobs.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The fuzz targets (`fuzz/fuzz_targets/<name>.rs`).
pub const TARGETS: [&str; 5] = [
    "frame_decoder",
    "message_decoder",
    "controller_commands",
    "model_validation",
    "urdf_import",
];

/// One target's run.
pub struct Outcome {
    /// The target.
    pub target: String,
    /// Inputs executed.
    pub runs: u64,
    /// Seconds run.
    pub seconds: u64,
    /// Crash artifacts left in `fuzz/artifacts/<target>/` by this run.
    pub crashes: Vec<PathBuf>,
}

fn cargo(root: &Path) -> Command {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(root);
    c
}

/// The environment that gives cargo-fuzz a nightly rustc.
fn nightly_env(root: &Path) -> Result<Vec<(&'static str, String)>, String> {
    let default = Command::new("rustc")
        .current_dir(root)
        .arg("-V")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default();
    if default.contains("nightly") {
        return Ok(Vec::new());
    }
    let debian = Path::new("/usr/bin/rustc");
    if debian.exists() {
        return Ok(vec![
            ("RUSTC", debian.display().to_string()),
            ("RUSTC_BOOTSTRAP", "1".into()),
        ]);
    }
    Err(format!(
        "cargo-fuzz needs a nightly rustc: the default is `{}` and there is no \
         /usr/bin/rustc (Debian: apt-get install rustc-web) to run with RUSTC_BOOTSTRAP=1; \
         or `rustup toolchain install nightly`",
        default.trim()
    ))
}

fn ensure_cargo_fuzz(root: &Path) -> Result<(), String> {
    let ok = cargo(root)
        .args(["fuzz", "--version"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if ok {
        return Ok(());
    }
    let mut c = cargo(root);
    c.args(["install", "cargo-fuzz", "--locked"]);
    crate::tasks::run(c, "cargo install cargo-fuzz (crates.io)")
}

fn artifacts(root: &Path, target: &str) -> Vec<PathBuf> {
    let dir = root.join("fuzz").join("artifacts").join(target);
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(Result::ok).map(|e| e.path()).collect())
        .unwrap_or_default();
    v.retain(|p| {
        p.file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.starts_with("crash-") || n.starts_with("oom-"))
    });
    v.sort();
    v
}

/// Seeds: the URDF files of the host tests for the importer (the other targets start
/// from nothing; libFuzzer's comparison tracing finds the CRC and the varints).
fn seed(root: &Path, target: &str) -> Result<PathBuf, String> {
    let corpus = root.join("fuzz").join("corpus").join(target);
    std::fs::create_dir_all(&corpus).map_err(|e| format!("{}: {e}", corpus.display()))?;
    if target == "urdf_import" {
        let data = root.join("host").join("tests").join("data");
        for e in std::fs::read_dir(&data)
            .map_err(|e| format!("{}: {e}", data.display()))?
            .filter_map(Result::ok)
        {
            let to = corpus.join(e.file_name());
            if !to.exists() {
                std::fs::copy(e.path(), &to).map_err(|e| format!("{}: {e}", to.display()))?;
            }
        }
    }
    Ok(corpus)
}

/// Builds and runs each of `targets` for `seconds`.
pub fn run_targets(root: &Path, targets: &[String], seconds: u64) -> Result<Vec<Outcome>, String> {
    let env = nightly_env(root)?;
    ensure_cargo_fuzz(root)?;
    let mut build = cargo(root);
    build.args(["fuzz", "build", "-s", "none"]);
    build.envs(env.iter().map(|(k, v)| (*k, v)));
    crate::tasks::run(build, "cargo fuzz build (all targets)")?;
    let mut out = Vec::new();
    for t in targets {
        let corpus = seed(root, t)?;
        let before = artifacts(root, t);
        eprintln!("xtask: fuzzing {t} for {seconds} s");
        let mut c = cargo(root);
        c.args(["fuzz", "run", "-s", "none", t])
            .arg(&corpus)
            .args([
                "--",
                &format!("-max_total_time={seconds}"),
                "-print_final_stats=1",
                "-rss_limit_mb=2048",
                "-max_len=8192",
                "-timeout=10",
            ])
            .envs(env.iter().map(|(k, v)| (*k, v)))
            .stdout(Stdio::inherit())
            .stderr(Stdio::piped());
        let o = c
            .output()
            .map_err(|e| format!("cargo fuzz run {t}: cannot start: {e}"))?;
        let log = String::from_utf8_lossy(&o.stderr);
        let runs = log
            .lines()
            .filter_map(|l| l.strip_prefix("stat::number_of_executed_units:"))
            .filter_map(|n| n.trim().parse::<u64>().ok())
            .next_back()
            .unwrap_or(0);
        let crashes: Vec<PathBuf> = artifacts(root, t)
            .into_iter()
            .filter(|p| !before.contains(p))
            .collect();
        if !o.status.success() && crashes.is_empty() {
            eprintln!("{log}");
            return Err(format!(
                "cargo fuzz run {t} failed ({}) without a crash artifact",
                o.status
            ));
        }
        if !crashes.is_empty() {
            // The panic message and the input are in the log's tail.
            let tail: Vec<&str> = log.lines().rev().take(40).collect();
            for l in tail.iter().rev() {
                eprintln!("  {l}");
            }
        }
        out.push(Outcome {
            target: t.clone(),
            runs,
            seconds,
            crashes,
        });
    }
    Ok(out)
}

/// Where the summary goes.
pub fn summary_path(root: &Path) -> PathBuf {
    root.join("target").join("fuzz").join("summary.tsv")
}

/// `cargo xtask fuzz [--seconds N] [TARGET...]`.
pub fn fuzz(root: &Path, args: &[String]) -> Result<(), String> {
    let mut seconds = 60u64;
    let mut targets = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--seconds" => {
                seconds = it
                    .next()
                    .and_then(|s| s.parse().ok())
                    .ok_or("--seconds needs a number")?;
            }
            t if TARGETS.contains(&t) => targets.push(t.to_string()),
            other => {
                return Err(format!(
                    "unknown argument `{other}` (targets: {})",
                    TARGETS.join(", ")
                ))
            }
        }
    }
    if targets.is_empty() {
        targets = TARGETS.iter().map(|s| (*s).to_string()).collect();
    }
    let outcomes = run_targets(root, &targets, seconds)?;
    let mut tsv = String::from("target\tseconds\truns\tcrashes\n");
    eprintln!("\nxtask: fuzz summary");
    for o in &outcomes {
        eprintln!(
            "  {:<20} {:>4} s {:>12} runs {:>3} crashes",
            o.target,
            o.seconds,
            o.runs,
            o.crashes.len()
        );
        for c in &o.crashes {
            eprintln!("      {}", c.display());
        }
        tsv.push_str(&format!(
            "{}\t{}\t{}\t{}\n",
            o.target,
            o.seconds,
            o.runs,
            o.crashes.len()
        ));
    }
    let p = summary_path(root);
    if let Some(d) = p.parent() {
        std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
    }
    std::fs::write(&p, tsv).map_err(|e| format!("{}: {e}", p.display()))?;
    let crashed: usize = outcomes.iter().map(|o| o.crashes.len()).sum();
    if crashed > 0 {
        return Err(format!(
            "{crashed} crash(es); reproduce with `cargo fuzz run <target> <artifact>`"
        ));
    }
    Ok(())
}
