//! `cargo xtask fuzz [--seconds N] [TARGET...]`: every cargo-fuzz (libFuzzer) target in
//! `fuzz/` for a bounded time each, one after the other (one job each), starting from
//! the committed seeds (`fuzz/seeds/<target>/`) and the local corpus
//! (`fuzz/corpus/<target>/`, not committed). The figures of the run itself — executions,
//! coverage, corpus size, crashes, read from libFuzzer's own final statistics — are
//! written into the fuzzing section of `docs/robustness.md` (with the date, the commit
//! and the seconds per target), which `cargo xtask robustness` keeps.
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

use crate::exec::cargo;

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
    /// Coverage (edges) and features at the end, from libFuzzer's `DONE` line.
    pub cov: u64,
    /// Features.
    pub ft: u64,
    /// Inputs in the corpus at the end (libFuzzer's count) and their total bytes.
    pub corpus: (u64, u64),
    /// Executions per second (libFuzzer's figure).
    pub exec_per_sec: u64,
}

/// libFuzzer's final status line `#N DONE cov: C ft: F corp: K/Sb ... exec/s: E`
/// (or the last status line when the run ended on a crash): (cov, ft, corp count,
/// corp bytes, exec/s).
fn status_figures(log: &str) -> (u64, u64, u64, u64, u64) {
    let line = log
        .lines()
        .rev()
        .find(|l| l.starts_with('#') && l.contains(" cov: "))
        .unwrap_or("");
    let field = |key: &str| -> Option<&str> {
        let mut it = line.split_whitespace();
        while let Some(w) = it.next() {
            if w == key {
                return it.next();
            }
        }
        None
    };
    let num = |s: Option<&str>| s.and_then(|x| x.parse::<u64>().ok()).unwrap_or(0);
    let (k, b) = field("corp:")
        .and_then(|c| c.split_once('/'))
        .map(|(k, b)| (k.parse().unwrap_or(0), size_of(b)))
        .unwrap_or((0, 0));
    (
        num(field("cov:")),
        num(field("ft:")),
        k,
        b,
        num(field("exec/s:")),
    )
}

/// libFuzzer's sizes: `123b`, `4Kb`, `2Mb`.
fn size_of(s: &str) -> u64 {
    let s = s.trim_end_matches('b');
    let (n, mul) = match s.chars().last() {
        Some('K') => (&s[..s.len() - 1], 1024),
        Some('M') => (&s[..s.len() - 1], 1024 * 1024),
        _ => (s, 1),
    };
    n.parse::<u64>().map_or(0, |x| x * mul)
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
    eprintln!("xtask: cargo-fuzz is not installed: installing it from crates.io");
    let mut c = cargo(root);
    c.args(["install", "cargo-fuzz", "--locked"]);
    crate::exec::run(c, "cargo install cargo-fuzz --locked")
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

/// The local corpus (written by libFuzzer, not committed) and the committed seeds
/// (`fuzz/seeds/<target>/`, generated and checked by `tests/tests/fuzz_seeds.rs`).
fn corpus_dirs(root: &Path, target: &str) -> Result<(PathBuf, PathBuf), String> {
    let corpus = root.join("fuzz").join("corpus").join(target);
    std::fs::create_dir_all(&corpus).map_err(|e| format!("{}: {e}", corpus.display()))?;
    let seeds = root.join("fuzz").join("seeds").join(target);
    let n = std::fs::read_dir(&seeds).map(|d| d.count()).unwrap_or(0);
    if n == 0 {
        return Err(format!(
            "{}: no seeds (CHASLES_WRITE_SEEDS=1 cargo test -p chasles-tests --test \
             fuzz_seeds writes them)",
            seeds.display()
        ));
    }
    Ok((corpus, seeds))
}

/// Builds and runs each of `targets` for `seconds`.
pub fn run_targets(root: &Path, targets: &[String], seconds: u64) -> Result<Vec<Outcome>, String> {
    let env = nightly_env(root)?;
    ensure_cargo_fuzz(root)?;
    let mut build = cargo(root);
    build.args(["fuzz", "build", "-s", "none"]);
    build.envs(env.iter().map(|(k, v)| (*k, v)));
    crate::exec::run(build, "cargo fuzz build (all targets)")?;
    let mut out = Vec::new();
    for t in targets {
        let (corpus, seeds) = corpus_dirs(root, t)?;
        let before = artifacts(root, t);
        eprintln!("xtask: fuzzing {t} for {seconds} s (one job)");
        let mut c = cargo(root);
        c.args(["fuzz", "run", "-s", "none", t])
            .arg(&corpus)
            .arg(&seeds)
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
        let (cov, ft, k, b, eps) = status_figures(&log);
        out.push(Outcome {
            target: t.clone(),
            runs,
            seconds,
            crashes,
            cov,
            ft,
            corpus: (k, b),
            exec_per_sec: eps,
        });
    }
    Ok(out)
}

/// The markers around the fuzzing section of `docs/robustness.md`.
pub const BEGIN: &str = "<!-- fuzz figures: written by cargo xtask fuzz -->";
/// End marker.
pub const END: &str = "<!-- end of fuzz figures -->";

fn commit(root: &Path) -> String {
    Command::new("git")
        .current_dir(root)
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
        .unwrap_or_else(|| "unknown".into())
}

fn dirty(root: &Path) -> bool {
    Command::new("git")
        .current_dir(root)
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output()
        .is_ok_and(|o| !o.stdout.is_empty())
}

fn utc_now() -> String {
    Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
        .unwrap_or_default()
}

/// The fuzzing section (markers included) for `outcomes`.
pub fn section(root: &Path, outcomes: &[Outcome]) -> String {
    let mut md = format!(
        "{BEGIN}\n\nRun {} on commit `{}`{}, one libFuzzer job per target, one target \
         after the other, from the committed seeds (`fuzz/seeds/`); figures from \
         libFuzzer's final statistics of that run.\n\n\
         | target | seconds | executions | exec/s | coverage (edges) | features | corpus \
         (inputs / bytes) | crashes |\n|---|---:|---:|---:|---:|---:|---:|---:|\n",
        utc_now(),
        commit(root),
        if dirty(root) {
            " + uncommitted changes"
        } else {
            ""
        },
    );
    for o in outcomes {
        md.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} | {} / {} | {} |\n",
            o.target,
            o.seconds,
            o.runs,
            o.exec_per_sec,
            o.cov,
            o.ft,
            o.corpus.0,
            o.corpus.1,
            o.crashes.len()
        ));
    }
    for o in outcomes {
        for c in &o.crashes {
            let rel = c.strip_prefix(root).unwrap_or(c);
            md.push_str(&format!(
                "\n- `{}`: crash input `{}`",
                o.target,
                rel.display()
            ));
        }
    }
    md.push_str(&format!("\n{END}\n"));
    md
}

/// Replaces (or appends) the fuzzing section of `docs/robustness.md`.
pub fn write_section(root: &Path, section: &str) -> Result<(), String> {
    let p = root.join("docs").join("robustness.md");
    let old = std::fs::read_to_string(&p).unwrap_or_default();
    let new = match (old.find(BEGIN), old.find(END)) {
        (Some(a), Some(b)) if b > a => {
            format!(
                "{}{}{}",
                &old[..a],
                section.trim_end(),
                &old[b + END.len()..]
            )
        }
        _ => format!("{old}\n## Fuzzing (cargo-fuzz / libFuzzer, no sanitizer)\n\n{section}"),
    };
    std::fs::write(&p, new).map_err(|e| format!("{}: {e}", p.display()))?;
    eprintln!("xtask: fuzz figures written into {}", p.display());
    Ok(())
}

/// The fuzzing section of the current `docs/robustness.md`, if it has one.
pub fn current_section(root: &Path) -> Option<String> {
    let old = std::fs::read_to_string(root.join("docs").join("robustness.md")).ok()?;
    let a = old.find(BEGIN)?;
    let b = old.find(END)?;
    (b > a).then(|| format!("{}\n", &old[a..b + END.len()]))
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
    eprintln!("\nxtask: fuzz summary");
    for o in &outcomes {
        eprintln!(
            "  {:<20} {:>4} s {:>12} runs {:>6} cov {:>6} corpus {:>3} crashes",
            o.target,
            o.seconds,
            o.runs,
            o.cov,
            o.corpus.0,
            o.crashes.len()
        );
        for c in &o.crashes {
            eprintln!("      {}", c.display());
        }
    }
    write_section(root, &section(root, &outcomes))?;
    let crashed: usize = outcomes.iter().map(|o| o.crashes.len()).sum();
    if crashed > 0 {
        return Err(format!(
            "{crashed} crash(es); reproduce with `cargo fuzz run <target> <artifact>`"
        ));
    }
    Ok(())
}
