//! Test harness for the `chasles` binary (after ripgrep's `tests/util.rs`): build a
//! command, run the real executable, and assert on exit code, stdout and stderr.

#![allow(dead_code)] // Not every test binary uses every helper.

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

/// The bundled UR5-class URDF.
pub fn ur5() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/ur5.urdf")
}

/// A test URDF from `tests/data/`.
pub fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// Comma-separated numbers in full precision (`{:?}` prints shortest round-trip).
pub fn csv(xs: &[f64]) -> String {
    xs.iter()
        .map(|x| format!("{x:?}"))
        .collect::<Vec<_>>()
        .join(",")
}

/// UR5 configurations: home, generic, wrist singular (q5 = 0), elbow stretched
/// (q3 = 0), near the ±2π limits.
pub const UR5_QS: [[f64; 6]; 6] = [
    [0.0; 6],
    [0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
    [-1.2, -0.7, 1.9, -2.4, 0.8, 3.0],
    [0.5, -1.0, 1.0, 0.3, 0.0, -0.4],
    [2.0, -1.5, 0.0, 1.1, -2.2, 0.9],
    [6.0, -6.0, 3.1, -3.1, 5.5, -5.9],
];

/// `chasles fk --json` on the bundled UR5 (`base_link` to `tool0`) at `q`.
pub fn ur5_fk(q: &[f64]) -> Value {
    TestCommand::fk(&ur5(), "base_link", "tool0", q, &["--json"]).json()
}

/// One `chasles` invocation.
#[derive(Debug)]
pub struct TestCommand {
    cmd: Command,
    shown: String,
    limit: Option<Duration>,
}

impl TestCommand {
    /// `chasles <args>`.
    pub fn new<S: AsRef<std::ffi::OsStr>>(args: impl IntoIterator<Item = S>) -> Self {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_chasles"));
        let mut shown = String::from("chasles");
        for a in args {
            shown.push(' ');
            shown.push_str(&a.as_ref().to_string_lossy());
            cmd.arg(a);
        }
        cmd.stdin(Stdio::null());
        Self {
            cmd,
            shown,
            limit: None,
        }
    }

    /// Fails the test if the run takes longer than `limit` (the process is killed).
    pub fn within(mut self, limit: Duration) -> Self {
        self.limit = Some(limit);
        self
    }

    /// Runs under `ulimit -v` of `mib` MiB of address space (through `sh`): a run that
    /// would read without bound fails instead of filling the machine's memory.
    pub fn memory_capped(mut self, mib: u64) -> Self {
        let mut sh = Command::new("sh");
        sh.arg("-c")
            .arg(format!("ulimit -v {} && exec \"$0\" \"$@\"", mib * 1024))
            .arg(self.cmd.get_program())
            .args(self.cmd.get_args());
        for (k, v) in self.cmd.get_envs() {
            match v {
                Some(v) => sh.env(k, v),
                None => sh.env_remove(k),
            };
        }
        sh.stdin(Stdio::null());
        self.cmd = sh;
        self
    }

    /// Runs without the environment variable `name` (e.g. `CHASLES_PORT`).
    pub fn without_env(mut self, name: &str) -> Self {
        self.cmd.env_remove(name);
        self
    }

    /// `chasles <command> --urdf FILE --base BASE --tip TIP <args>`: an offline command
    /// (words separated by spaces, e.g. `plan joints`) on one chain of a URDF.
    pub fn offline<S: AsRef<str>>(
        command: &str,
        urdf: &std::path::Path,
        base: &str,
        tip: &str,
        args: impl IntoIterator<Item = S>,
    ) -> Self {
        let mut v: Vec<String> = command.split_whitespace().map(String::from).collect();
        v.extend([
            "--urdf".into(),
            urdf.display().to_string(),
            "--base".into(),
            base.into(),
            "--tip".into(),
            tip.into(),
        ]);
        v.extend(args.into_iter().map(|s| s.as_ref().to_owned()));
        Self::new(v)
    }

    /// `chasles fk --urdf FILE --base BASE --tip TIP --q Q... <extra>`.
    pub fn fk(urdf: &std::path::Path, base: &str, tip: &str, q: &[f64], extra: &[&str]) -> Self {
        let q = format!("--q={}", csv(q));
        Self::offline("fk", urdf, base, tip, [q.as_str()].iter().chain(extra))
    }

    /// `chasles ik --urdf FILE --base BASE --tip TIP --pose P <extra>`, the pose as
    /// written (16 row-major numbers, or anything to test the parser).
    pub fn ik(urdf: &std::path::Path, base: &str, tip: &str, pose: &str, extra: &[&str]) -> Self {
        let pose = format!("--pose={pose}");
        Self::offline("ik", urdf, base, tip, [pose.as_str()].iter().chain(extra))
    }

    /// Runs the command to completion (within the time limit, if one is set).
    pub fn output(&mut self) -> Output {
        let Some(limit) = self.limit else {
            return self
                .cmd
                .output()
                .unwrap_or_else(|e| panic!("cannot run {}: {e}", self.shown));
        };
        let mut child = self
            .cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot run {}: {e}", self.shown));
        let t = Instant::now();
        while child.try_wait().ok().flatten().is_none() {
            if t.elapsed() > limit {
                let _ = child.kill();
                let _ = child.wait();
                panic!("{} did not finish within {limit:?}", self.shown);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        child
            .wait_with_output()
            .unwrap_or_else(|e| panic!("{}: {e}", self.shown))
    }

    /// Runs and asserts the exit code; returns the output.
    pub fn assert_exit_code(&mut self, code: i32) -> Output {
        let out = self.output();
        assert_eq!(
            out.status.code(),
            Some(code),
            "{}\nstdout: {}\nstderr: {}",
            self.shown,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        out
    }

    /// Runs, asserts success and an empty stderr, and returns stdout.
    pub fn stdout(&mut self) -> String {
        let out = self.assert_exit_code(0);
        assert!(
            out.stderr.is_empty(),
            "{}: stderr {}",
            self.shown,
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).expect("stdout is UTF-8")
    }

    /// Runs, asserts success, and parses stdout as one JSON document.
    pub fn json(&mut self) -> Value {
        let s = self.stdout();
        serde_json::from_str(&s).unwrap_or_else(|e| panic!("{}: bad JSON ({e}): {s}", self.shown))
    }

    /// Runs and asserts a usage error: exit code 2, nothing on stdout, and exactly one
    /// line `error: <what>; <what to do>` on stderr containing every `needle`. Returns it.
    pub fn assert_usage_error(&mut self, needles: &[&str]) -> String {
        let out = self.assert_exit_code(2);
        let shown = &self.shown;
        assert!(out.stdout.is_empty(), "{shown}: stdout not empty");
        let err = String::from_utf8(out.stderr).expect("stderr is UTF-8");
        let line = err
            .strip_suffix('\n')
            .unwrap_or_else(|| panic!("{shown}: stderr must end in a newline: {err:?}"));
        assert!(!line.contains('\n'), "{shown}: more than one line: {err:?}");
        assert!(line.starts_with("error: "), "{shown}: {line}");
        assert!(line.contains("; "), "{shown}: no hint after `; `: {line}");
        assert!(!line.contains("panicked"), "{shown}: {line}");
        for n in needles {
            assert!(line.contains(n), "{shown}: `{n}` not in: {line}");
        }
        line.to_owned()
    }
}

/// A JSON array of numbers as `Vec<f64>`.
pub fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap_or_else(|| panic!("not a number: {x}")))
        .collect()
}

/// A JSON array of rows as `Vec<Vec<f64>>`, checking the shape `rows × cols`.
pub fn matrix(v: &Value, rows: usize, cols: usize) -> Vec<Vec<f64>> {
    let m: Vec<Vec<f64>> = v
        .as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(numbers)
        .collect();
    assert_eq!(m.len(), rows, "rows of {v}");
    for r in &m {
        assert_eq!(r.len(), cols, "columns of {v}");
    }
    m
}

/// Largest absolute entry difference of two matrices given as rows.
pub fn max_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| {
            assert_eq!(x.len(), y.len());
            x.iter().zip(y).map(|(p, q)| (p - q).abs())
        })
        .fold(0.0, f64::max)
}
