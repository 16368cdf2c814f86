//! A real browser for the dashboard tests: Debian's headless Chromium driven through
//! chromedriver (WebDriver) with `fantoccini`. `cargo xtask test` installs both and sets
//! `CHASLES_CHROMIUM` / `CHASLES_CHROMEDRIVER`; otherwise they are looked up on `PATH`.
//! Missing, the tests print `SKIPPED` — except in CI (`CI=true`), where that fails.

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

/// Chromium and chromedriver, found.
#[derive(Clone, Debug)]
pub struct BrowserBins {
    /// The browser.
    pub chromium: PathBuf,
    /// Its WebDriver server.
    pub chromedriver: PathBuf,
}

fn on_path(names: &[&str]) -> Option<PathBuf> {
    let paths = std::env::var_os("PATH")?;
    std::env::split_paths(&paths)
        .flat_map(|d| names.iter().map(move |n| d.join(n)))
        .find(|p| p.is_file())
}

fn from_env(var: &str) -> Option<PathBuf> {
    std::env::var_os(var)
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
}

/// The browser, or `None` (the test is skipped) when it is not installed.
///
/// # Panics
/// In CI (`CI=true`) when either program is missing: a browser test that cannot run
/// must not pass there.
#[must_use]
pub fn browser_bins() -> Option<BrowserBins> {
    let chromium =
        from_env("CHASLES_CHROMIUM").or_else(|| on_path(&["chromium", "chromium-browser"]));
    let chromedriver = from_env("CHASLES_CHROMEDRIVER").or_else(|| on_path(&["chromedriver"]));
    let ci = std::env::var("CI").is_ok_and(|v| v == "true" || v == "1");
    match (chromium, chromedriver) {
        (Some(chromium), Some(chromedriver)) if chromium.is_file() && chromedriver.is_file() => {
            Some(BrowserBins {
                chromium,
                chromedriver,
            })
        }
        (c, d) => {
            let what = format!("chromium {c:?}, chromedriver {d:?}");
            assert!(
                !ci,
                "CI=true but the browser is missing ({what}): `cargo xtask test` installs Debian's chromium and chromium-driver"
            );
            eprintln!(
                "SKIPPED: no browser ({what}); `cargo xtask test` installs chromium and chromium-driver"
            );
            None
        }
    }
}

/// A free TCP port on loopback.
///
/// # Panics
/// When none can be had.
#[must_use]
pub fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free loopback port")
}

/// chromedriver running on a loopback port; killed when dropped.
pub struct Driver {
    child: Child,
    /// `http://127.0.0.1:PORT`.
    pub url: String,
    profile: PathBuf,
    bins: BrowserBins,
}

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        // A test that failed never closed its session: chromedriver's browser outlives
        // it. Its processes are the ones that name this test's fresh profile.
        kill_processes_naming(&self.profile);
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

/// Kills the processes whose command line contains `path` (this test's own browser:
/// the profile directory is new for each test).
fn kill_processes_naming(path: &Path) {
    let needle = path.as_os_str().as_encoded_bytes();
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return;
    };
    for entry in dir.flatten() {
        let Some(pid) = entry
            .file_name()
            .to_str()
            .and_then(|n| n.parse::<libc::pid_t>().ok())
        else {
            continue;
        };
        let Ok(cmd) = std::fs::read(entry.path().join("cmdline")) else {
            continue;
        };
        if cmd.windows(needle.len()).any(|w| w == needle) {
            // SAFETY: kill(2) with a pid read from /proc; no memory is involved.
            unsafe {
                libc::kill(pid, libc::SIGKILL);
            }
        }
    }
}

impl Driver {
    /// Starts chromedriver and waits until it accepts connections.
    ///
    /// # Panics
    /// When it does not start within 10 s.
    #[must_use]
    pub fn start(bins: &BrowserBins, scratch: &Path) -> Self {
        let port = free_port();
        let child = Command::new(&bins.chromedriver)
            .arg(format!("--port={port}"))
            .arg("--allowed-ips=127.0.0.1")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", bins.chromedriver.display()));
        let profile = scratch.join("chromium-profile");
        let _ = std::fs::remove_dir_all(&profile);
        let d = Self {
            child,
            url: format!("http://127.0.0.1:{port}"),
            profile,
            bins: bins.clone(),
        };
        let t = Instant::now();
        while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(
                t.elapsed() < Duration::from_secs(10),
                "chromedriver did not start"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        d
    }

    /// The capabilities of a fresh headless Chromium: no network of its own (the
    /// closed network makes the background services fail), a new profile, software
    /// WebGL (SwiftShader) for the 3D view.
    #[must_use]
    pub fn capabilities(&self) -> serde_json::Map<String, Value> {
        let args = [
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-dev-shm-usage",
            "--use-gl=angle",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--window-size=1400,900",
            "--hide-scrollbars",
        ]
        .iter()
        .map(|s| (*s).to_owned())
        .chain([format!("--user-data-dir={}", self.profile.display())])
        .collect::<Vec<_>>();
        let caps = json!({
            "browserName": "chrome",
            "goog:chromeOptions": {
                "binary": self.bins.chromium,
                "args": args,
            }
        });
        match caps {
            Value::Object(m) => m,
            _ => serde_json::Map::new(),
        }
    }
}

/// Number of pixels that differ between two PNG images of the same size (`None`
/// when the sizes differ).
///
/// # Panics
/// When either is not a PNG.
#[must_use]
pub fn pixels_differing(a: &[u8], b: &[u8]) -> Option<usize> {
    let decode = |bytes: &[u8]| {
        let mut dec = png::Decoder::new(std::io::Cursor::new(bytes));
        dec.set_transformations(png::Transformations::normalize_to_color8());
        let mut r = dec.read_info().expect("a PNG");
        let mut buf = vec![0; r.output_buffer_size()];
        let info = r.next_frame(&mut buf).expect("a PNG frame");
        buf.truncate(info.buffer_size());
        (info.width, info.height, info.color_type.samples(), buf)
    };
    let (wa, ha, ca, pa) = decode(a);
    let (wb, hb, cb, pb) = decode(b);
    if (wa, ha, ca) != (wb, hb, cb) {
        return None;
    }
    Some(
        pa.chunks(ca)
            .zip(pb.chunks(cb))
            .filter(|(x, y)| x != y)
            .count(),
    )
}

/// How many distinct colours an image has (a blank canvas has one).
///
/// # Panics
/// When it is not a PNG.
#[must_use]
pub fn distinct_colours(png_bytes: &[u8]) -> usize {
    let mut dec = png::Decoder::new(std::io::Cursor::new(png_bytes));
    dec.set_transformations(png::Transformations::normalize_to_color8());
    let mut r = dec.read_info().expect("a PNG");
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).expect("a PNG frame");
    buf.truncate(info.buffer_size());
    let mut set: Vec<&[u8]> = buf.chunks(info.color_type.samples()).collect();
    set.sort_unstable();
    set.dedup();
    set.len()
}
