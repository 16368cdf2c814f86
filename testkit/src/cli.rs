//! The harness for the `chasles` command line (after ripgrep's `tests/util.rs`): one
//! [`Invocation`] builds a run of the real binary — offline commands with their URDF
//! chain, device commands on a port — and asserts on its exit code, its output and
//! its one-line errors; [`Run`] is what a finished run printed, [`Background`] one
//! still running. The binaries are built once per test process ([`chasles_bin`],
//! [`sim_bin`]).

use std::ffi::OsStr;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::fixtures::root;

/// Where the binaries are: `$CHASLES_BIN` / `$CHASLES_SIM` when set, else built here
/// once (`cargo build --profile test`, the profile this test is built with, so the
/// dependencies are shared) into the target directory this test runs from.
fn bins() -> &'static (PathBuf, PathBuf) {
    static BINS: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    BINS.get_or_init(|| {
        if let (Some(b), Some(s)) = (
            std::env::var_os("CHASLES_BIN"),
            std::env::var_os("CHASLES_SIM"),
        ) {
            return (PathBuf::from(b), PathBuf::from(s));
        }
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let st = Command::new(cargo)
            .current_dir(root())
            .args(["build", "--quiet", "--profile", "test"])
            .args(["-p", "chasles-host", "--bin", "chasles"])
            .args([
                "-p",
                "chasles-firmware",
                "--features",
                "chasles-firmware/sim",
            ])
            .args(["--bin", "chasles-sim"])
            .status()
            .expect("cargo runs");
        assert!(st.success(), "building chasles and chasles-sim failed");
        // target/<dir>/deps/cli_x-hash -> target/<dir>
        let exe = std::env::current_exe().expect("test executable path");
        let dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("target directory")
            .to_path_buf();
        (dir.join("chasles"), dir.join("chasles-sim"))
    })
}

/// The `chasles` binary.
pub fn chasles_bin() -> &'static Path {
    &bins().0
}

/// The `chasles-sim` binary.
pub fn sim_bin() -> &'static Path {
    &bins().1
}

/// A fresh scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = root()
        .join("target/cli-tests")
        .join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch directory");
    d
}

/// What a finished `chasles` run printed.
#[derive(Debug)]
pub struct Run {
    /// The command line, for messages.
    pub shown: String,
    /// Exit code.
    pub code: Option<i32>,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
    /// Wall-clock time.
    pub elapsed: Duration,
}

impl Run {
    fn from(shown: String, out: Output, elapsed: Duration) -> Self {
        Self {
            shown,
            code: out.status.code(),
            stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
            stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
            elapsed,
        }
    }

    /// Asserts the exit code, and that nothing panicked.
    pub fn code(self, code: i32) -> Self {
        assert_eq!(
            self.code,
            Some(code),
            "{}\nstdout: {}\nstderr: {}",
            self.shown,
            self.stdout,
            self.stderr
        );
        assert!(
            !self.stderr.contains("panicked"),
            "{}: {}",
            self.shown,
            self.stderr
        );
        self
    }

    /// Asserts success; returns stdout.
    pub fn ok(self) -> String {
        self.code(0).stdout
    }

    /// Asserts success and parses stdout as one JSON document.
    pub fn json(self) -> Value {
        let shown = self.shown.clone();
        let out = self.ok();
        serde_json::from_str(&out).unwrap_or_else(|e| panic!("{shown}: bad JSON ({e}): {out}"))
    }

    /// Asserts exit code `code` and a one-line `error: ...` on stderr containing every
    /// needle; returns that line.
    pub fn fails(self, code: i32, needles: &[&str]) -> String {
        let r = self.code(code);
        let line = r
            .stderr
            .lines()
            .rev()
            .find(|l| l.starts_with("error: "))
            .unwrap_or_else(|| panic!("{}: no `error:` line in {:?}", r.shown, r.stderr))
            .to_owned();
        for n in needles {
            assert!(line.contains(n), "{}: `{n}` not in: {line}", r.shown);
        }
        line
    }
}

/// One `chasles` invocation.
#[derive(Debug)]
pub struct Invocation {
    cmd: Command,
    shown: String,
    limit: Option<Duration>,
}

impl Invocation {
    /// `chasles <args>`, with `CHASLES_PORT` cleared (tests say which port) and the
    /// simulator it starts being this tree's.
    pub fn new<S: AsRef<OsStr>>(args: impl IntoIterator<Item = S>) -> Self {
        let mut cmd = Command::new(chasles_bin());
        let mut shown = String::from("chasles");
        for a in args {
            shown.push(' ');
            shown.push_str(&a.as_ref().to_string_lossy());
            cmd.arg(a);
        }
        cmd.env_remove("CHASLES_PORT")
            .env("CHASLES_SIM", sim_bin())
            .stdin(Stdio::null());
        Self {
            cmd,
            shown,
            limit: None,
        }
    }

    /// `chasles <args> --port PORT`.
    pub fn on(port: &str, args: &[&str]) -> Self {
        let mut v: Vec<&str> = args.to_vec();
        v.extend(["--port", port]);
        Self::new(v)
    }

    /// `chasles <command> --urdf FILE --base BASE --tip TIP <args>`: an offline command
    /// (words separated by spaces, e.g. `plan joints`) on one chain of a URDF.
    pub fn offline<S: AsRef<str>>(
        command: &str,
        urdf: &Path,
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
    pub fn fk(urdf: &Path, base: &str, tip: &str, q: &[f64], extra: &[&str]) -> Self {
        let q = format!("--q={}", csv(q));
        Self::offline("fk", urdf, base, tip, [q.as_str()].iter().chain(extra))
    }

    /// `chasles ik --urdf FILE --base BASE --tip TIP --pose P <extra>`, the pose as
    /// written (16 row-major numbers, or anything to test the parser).
    pub fn ik(urdf: &Path, base: &str, tip: &str, pose: &str, extra: &[&str]) -> Self {
        let pose = format!("--pose={pose}");
        Self::offline("ik", urdf, base, tip, [pose.as_str()].iter().chain(extra))
    }

    /// Sets an environment variable.
    #[must_use]
    pub fn env(mut self, k: &str, v: impl AsRef<OsStr>) -> Self {
        self.cmd.env(k, v);
        self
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

    /// Runs to completion.
    pub fn run(mut self) -> Run {
        let t = Instant::now();
        let out = self.output();
        Run::from(self.shown, out, t.elapsed())
    }

    /// Starts it in the background with a pipe to its standard input (a live source,
    /// as a program writing to `chasles stream` is).
    pub fn spawn_piped(mut self) -> (Background, std::process::ChildStdin) {
        self.cmd.stdin(Stdio::piped());
        let mut bg = self.spawn();
        let stdin = bg
            .child
            .as_mut()
            .and_then(|c| c.stdin.take())
            .expect("a pipe to its standard input");
        (bg, stdin)
    }

    /// Starts it in the background.
    pub fn spawn(mut self) -> Background {
        let child = self
            .cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot run {}: {e}", self.shown));
        Background {
            child: Some(child),
            shown: self.shown,
        }
    }
}

/// A `chasles` process running in the background; killed when dropped.
#[derive(Debug)]
pub struct Background {
    child: Option<Child>,
    shown: String,
}

impl Background {
    /// Its process id.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, Child::id)
    }

    /// Reads the first line of its stdout (e.g. the port `chasles sim` prints).
    pub fn first_line(&mut self) -> String {
        let out = self
            .child
            .as_mut()
            .and_then(|c| c.stdout.as_mut())
            .expect("stdout piped");
        let mut line = Vec::new();
        let mut b = [0u8; 1];
        while out.read(&mut b).map(|n| n == 1).unwrap_or(false) && b[0] != b'\n' {
            line.push(b[0]);
        }
        String::from_utf8_lossy(&line).into_owned()
    }

    /// Sends a signal (`INT` is Ctrl-C) and waits for the result.
    pub fn signal(mut self, sig: &str) -> Run {
        let pid = self.pid();
        let st = Command::new("kill")
            .args([&format!("-{sig}"), &pid.to_string()])
            .status()
            .expect("kill runs");
        assert!(st.success());
        self.wait()
    }

    /// Sends SIGTERM (what Ctrl-C's handler also handles) and waits for the result.
    pub fn terminate(self) -> Run {
        self.signal("TERM")
    }

    /// Waits for it to end (at most 60 s).
    pub fn wait(&mut self) -> Run {
        self.wait_within(Duration::from_secs(60))
    }

    /// Waits for it to end, at most `max`: then it is killed (and its [`Run::code`]
    /// is `None`).
    pub fn wait_within(&mut self, max: Duration) -> Run {
        let mut child = self.child.take().expect("running");
        let t = Instant::now();
        loop {
            if child.try_wait().ok().flatten().is_some() {
                break;
            }
            if t.elapsed() > max {
                let _ = child.kill();
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let out = child.wait_with_output().expect("output");
        Run::from(self.shown.clone(), out, t.elapsed())
    }
}

impl Drop for Background {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Comma-separated numbers in full precision (`{:?}` prints shortest round-trip).
#[must_use]
pub fn csv(xs: &[f64]) -> String {
    xs.iter()
        .map(|x| format!("{x:?}"))
        .collect::<Vec<_>>()
        .join(",")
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
