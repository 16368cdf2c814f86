//! Starting an emulated controller as a child process — the firmware image under QEMU
//! (`mps2-an386`, UART0 on a pseudo-terminal) or the host simulator `chasles-sim` —
//! and finding the port it serves. The host never links firmware code; it only runs it.
//!
//! ```no_run
//! use chasles_host::emulator::{Emulator, EmulatorOptions};
//!
//! let emu = Emulator::start(&EmulatorOptions::default())?;
//! println!("{} on {}", emu.kind(), emu.port());
//! emu.stop();
//! # Ok::<(), chasles_host::emulator::EmulatorError>(())
//! ```

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Which emulator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EmulatorKind {
    /// The Cortex-M firmware image under `qemu-system-arm`.
    Qemu,
    /// The host simulator binary `chasles-sim`.
    Host,
}

impl std::fmt::Display for EmulatorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Qemu => "QEMU mps2-an386 firmware image",
            Self::Host => "host simulator (chasles-sim)",
        })
    }
}

/// How to start an emulator.
#[derive(Clone, Debug, Default)]
#[non_exhaustive]
pub struct EmulatorOptions {
    /// `None`: QEMU when the image is built and `qemu-system-arm` is installed, else
    /// the host simulator.
    pub kind: Option<EmulatorKind>,
    /// The `chasles-sim` binary (default: `$CHASLES_SIM`, beside this program, or on
    /// `PATH`).
    pub sim_bin: Option<PathBuf>,
    /// The firmware ELF for QEMU (default: `$CHASLES_QEMU_ELF`, or the cross build's
    /// `target/cross/thumbv7em-none-eabihf/release/chasles-qemu`).
    pub qemu_elf: Option<PathBuf>,
    /// Also make this path a symbolic link to the port, so that a restarted emulator
    /// is found at the same place (clients reconnect to it).
    pub link: Option<PathBuf>,
    /// How long to wait for the emulator to announce its port.
    pub start_timeout: Option<Duration>,
}

/// Why an emulator could not be started.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EmulatorError {
    /// The host simulator binary is not there.
    #[error("the host simulator `chasles-sim` was not found (looked in $CHASLES_SIM, beside {exe}, and on PATH); build it with `cargo build -p chasles-firmware --features sim --bin chasles-sim`")]
    NoSim {
        /// This program's directory.
        exe: String,
    },
    /// QEMU was asked for but cannot run.
    #[error("cannot run the QEMU image: {why}")]
    NoQemu {
        /// What is missing.
        why: String,
    },
    /// The process did not start.
    #[error("cannot start {program}: {source}")]
    Spawn {
        /// The program.
        program: String,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// The process ran but never said which port it serves.
    #[error("{kind} did not announce its port within {secs:.1} s{}", output_note(.output))]
    NoPort {
        /// Which emulator.
        kind: EmulatorKind,
        /// The time allowed.
        secs: f64,
        /// What it printed.
        output: String,
    },
    /// Something else than an emulator's link is at the `link` path; it is left as it is.
    #[error("will not replace {link} by a link to the port: it is {what}, not a link to a pseudo-terminal an emulator made; remove it or choose another path")]
    SymlinkTaken {
        /// The path.
        link: String,
        /// What is there: "a regular file", "a directory", "a symbolic link to ...".
        what: String,
    },
    /// The `link` path could not be made.
    #[error("cannot link {link} to the port: {source}")]
    Symlink {
        /// The path.
        link: String,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
}

fn output_note(out: &str) -> String {
    let t = out.trim();
    if t.is_empty() {
        String::new()
    } else {
        format!(
            "; it printed: {}",
            t.lines().take(5).collect::<Vec<_>>().join(" | ")
        )
    }
}

/// A running emulator; stopped (and its link removed) when dropped.
#[derive(Debug)]
pub struct Emulator {
    child: Child,
    /// QEMU: the pty's slave side held open (never read), so QEMU never sees the line
    /// hang up between clients; otherwise it drops what is sent for about a second
    /// after each open.
    _hold: Option<std::fs::File>,
    stdin: Option<ChildStdin>,
    port: String,
    kind: EmulatorKind,
    link: Option<PathBuf>,
}

fn on_path(bin: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join(bin))
            .find(|p| p.is_file())
    })
}

fn exe_dirs() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Ok(exe) = std::env::current_exe() {
        let mut d = exe.parent().map(Path::to_path_buf);
        // Test and example binaries live one level down (target/debug/deps, /examples).
        for _ in 0..2 {
            if let Some(dir) = d {
                d = dir.parent().map(Path::to_path_buf);
                dirs.push(dir);
            }
        }
    }
    dirs
}

/// Where `chasles-sim` is, if anywhere.
#[must_use]
pub fn find_sim() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHASLES_SIM").map(PathBuf::from) {
        return p.is_file().then_some(p);
    }
    exe_dirs()
        .into_iter()
        .map(|d| d.join("chasles-sim"))
        .find(|p| p.is_file())
        .or_else(|| on_path("chasles-sim"))
}

/// Where the QEMU firmware image is, if built.
#[must_use]
pub fn find_qemu_elf() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHASLES_QEMU_ELF").filter(|s| !s.is_empty()) {
        return Some(PathBuf::from(p)).filter(|p| p.is_file());
    }
    // <root>/target/{debug,release}/chasles → <root>/target/cross/...
    exe_dirs()
        .into_iter()
        .filter_map(|d| d.parent().map(Path::to_path_buf))
        .map(|t| t.join("cross/thumbv7em-none-eabihf/release/chasles-qemu"))
        .find(|p| p.is_file())
}

/// True when `qemu-system-arm` is installed.
#[must_use]
pub fn qemu_installed() -> bool {
    on_path("qemu-system-arm").is_some()
}

/// Collects a child's output lines on a channel (both streams).
fn forward_lines(r: impl Read + Send + 'static, tx: mpsc::Sender<String>) {
    std::thread::spawn(move || {
        for line in BufReader::new(r).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
}

/// The pty path in an emulator's announcement line.
fn port_in(line: &str) -> Option<String> {
    let at = line.find("/dev/")?;
    let rest = &line[at..];
    let end = rest
        .find(|c: char| c.is_whitespace() || c == ')' || c == ',')
        .unwrap_or(rest.len());
    Some(rest[..end].to_owned())
}

/// Opens the slave side of `port` in raw mode and keeps a plain descriptor of it that
/// is never read (so it takes no bytes from the clients) and holds no lock (so clients
/// can still open the port exclusively).
fn hold_open(port: &str) -> std::io::Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    /// Linux `O_NOCTTY`: do not become our controlling terminal.
    const O_NOCTTY: i32 = 0o400;
    let mut raw = serialport::new(port, crate::client::DEFAULT_BAUD)
        .open_native()
        .map_err(std::io::Error::from)?;
    let _ = serialport::SerialPort::clear(&raw, serialport::ClearBuffer::All);
    let file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(O_NOCTTY)
        .open(port)?;
    let _ = raw.set_exclusive(false);
    drop(raw);
    Ok(file)
}

/// True for a pseudo-terminal's path, which is what an emulator's link points to:
/// `/dev/pts/N` (Linux) or `/dev/ttysN` (macOS).
fn is_pty_path(p: &Path) -> bool {
    let Some(s) = p.to_str() else { return false };
    ["/dev/pts/", "/dev/ttys"].iter().any(|pre| {
        s.strip_prefix(pre)
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
    })
}

/// Checks that `link` may be made the emulator's link: nothing is there, or a symbolic
/// link to a pseudo-terminal — an earlier emulator's (left behind if it was killed;
/// the pseudo-terminal it names may be gone). Anything else is the user's and is not
/// touched.
fn check_link_path(link: &Path) -> Result<(), EmulatorError> {
    let meta = match std::fs::symlink_metadata(link) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(source) => {
            return Err(EmulatorError::Symlink {
                link: link.display().to_string(),
                source,
            })
        }
    };
    let t = meta.file_type();
    let what = if t.is_symlink() {
        match std::fs::read_link(link) {
            Ok(target) if is_pty_path(&target) => return Ok(()),
            Ok(target) => format!("a symbolic link to {}", target.display()),
            Err(_) => "a symbolic link".to_owned(),
        }
    } else if t.is_dir() {
        "a directory".to_owned()
    } else if t.is_file() {
        "a regular file".to_owned()
    } else {
        "a special file".to_owned()
    };
    Err(EmulatorError::SymlinkTaken {
        link: link.display().to_string(),
        what,
    })
}

/// Makes `link` a symbolic link to `port`, replacing an earlier emulator's link in one
/// step (a client reconnecting through it never finds the path missing): the new link
/// is made beside it and renamed over it.
fn make_symlink(link: &Path, port: &str) -> Result<(), EmulatorError> {
    let err = |source| EmulatorError::Symlink {
        link: link.display().to_string(),
        source,
    };
    let name = link.file_name().ok_or_else(|| {
        err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a file name",
        ))
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = link.with_file_name(tmp_name);
    let _ = std::fs::remove_file(&tmp);
    std::os::unix::fs::symlink(port, &tmp).map_err(err)?;
    // Checked again just before: the path may have changed while the emulator started.
    if let Err(e) = check_link_path(link) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, link).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(e)
    })
}

impl Emulator {
    /// Starts the emulator `opts` asks for and waits until it announces its port.
    ///
    /// With [`EmulatorOptions::link`], the path must be free or hold an earlier
    /// emulator's link (a symbolic link to a pseudo-terminal): anything else there is
    /// left alone, and [`EmulatorError::SymlinkTaken`] returned before the emulator starts.
    ///
    /// # Errors
    /// [`EmulatorError`] saying what is missing or what went wrong.
    pub fn start(opts: &EmulatorOptions) -> Result<Self, EmulatorError> {
        if let Some(link) = &opts.link {
            check_link_path(link)?;
        }
        let elf = opts.qemu_elf.clone().or_else(find_qemu_elf);
        let kind = match opts.kind {
            Some(k) => k,
            None if elf.is_some() && qemu_installed() => EmulatorKind::Qemu,
            None => EmulatorKind::Host,
        };
        let (mut cmd, program) = match kind {
            EmulatorKind::Qemu => {
                let elf = elf.ok_or_else(|| EmulatorError::NoQemu {
                    why: "the firmware image is not built (run `cargo xtask firmware`, or set CHASLES_QEMU_ELF)".into(),
                })?;
                if !qemu_installed() {
                    return Err(EmulatorError::NoQemu {
                        why: "qemu-system-arm is not installed (apt-get install qemu-system-arm)"
                            .into(),
                    });
                }
                let mut c = Command::new("qemu-system-arm");
                c.args(["-cpu", "cortex-m4", "-machine", "mps2-an386"])
                    .args(["-display", "none", "-monitor", "none", "-serial", "pty"])
                    .args(["-semihosting-config", "enable=on,target=native"])
                    .arg("-kernel")
                    .arg(&elf);
                (c, "qemu-system-arm".to_owned())
            }
            EmulatorKind::Host => {
                let sim =
                    opts.sim_bin
                        .clone()
                        .or_else(find_sim)
                        .ok_or_else(|| EmulatorError::NoSim {
                            exe: exe_dirs()
                                .first()
                                .map(|d| d.display().to_string())
                                .unwrap_or_default(),
                        })?;
                let mut c = Command::new(&sim);
                c.arg("--exit-on-eof");
                (c, sim.display().to_string())
            }
        };
        cmd.stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        // A process group of its own: Ctrl-C in a terminal reaches only us, and we stop
        // the arm and then the emulator in that order (the simulator also exits when
        // our end of its stdin closes, however we end).
        std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
        let mut child = cmd.spawn().map_err(|source| EmulatorError::Spawn {
            program: program.clone(),
            source,
        })?;
        let (tx, rx) = mpsc::channel();
        if let Some(out) = child.stdout.take() {
            forward_lines(out, tx.clone());
        }
        if let Some(err) = child.stderr.take() {
            forward_lines(err, tx);
        }
        let stdin = child.stdin.take();
        let timeout = opts.start_timeout.unwrap_or(Duration::from_secs(10));
        let start = Instant::now();
        let mut said = String::new();
        let port = loop {
            let left = timeout.saturating_sub(start.elapsed());
            match rx.recv_timeout(left.min(Duration::from_millis(100))) {
                Ok(line) => {
                    if let Some(p) = port_in(&line) {
                        break p;
                    }
                    said.push_str(&line);
                    said.push('\n');
                }
                Err(mpsc::RecvTimeoutError::Timeout) if !left.is_zero() => {
                    if let Ok(Some(st)) = child.try_wait() {
                        said.push_str(&format!("(exited: {st})"));
                        return Err(EmulatorError::NoPort {
                            kind,
                            secs: start.elapsed().as_secs_f64(),
                            output: said,
                        });
                    }
                }
                Err(_) => {
                    let _ = child.kill();
                    let _ = child.wait();
                    return Err(EmulatorError::NoPort {
                        kind,
                        secs: timeout.as_secs_f64(),
                        output: said,
                    });
                }
            }
        };
        // Keep draining the child's output so it never blocks on a full pipe.
        std::thread::spawn(move || while rx.recv().is_ok() {});
        let hold = match kind {
            EmulatorKind::Qemu => hold_open(&port).ok(),
            EmulatorKind::Host => None, // chasles-sim holds its own slave open
        };
        let mut emu = Self {
            child,
            _hold: hold,
            stdin,
            port,
            kind,
            link: None,
        };
        if let Some(link) = &opts.link {
            make_symlink(link, &emu.port)?;
            emu.link = Some(link.clone());
        }
        Ok(emu)
    }

    /// The port it serves (the pty path, not the link).
    #[must_use]
    pub fn port(&self) -> &str {
        &self.port
    }

    /// Which emulator this is.
    #[must_use]
    pub fn kind(&self) -> EmulatorKind {
        self.kind
    }

    /// The child's process id.
    #[must_use]
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Whether the process is still running (else its exit status).
    pub fn exited(&mut self) -> Option<std::process::ExitStatus> {
        self.child.try_wait().ok().flatten()
    }

    /// Stops the emulator: closes its standard input (the simulator exits on that),
    /// then kills it if it is still there after a moment.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        drop(self.stdin.take());
        let t = Instant::now();
        while t.elapsed() < Duration::from_millis(500) {
            if let Ok(Some(_)) = self.child.try_wait() {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
        if let Some(link) = self.link.take() {
            // Only our own link: a newer emulator may have taken the path over.
            if std::fs::read_link(&link).is_ok_and(|p| p == Path::new(&self.port)) {
                let _ = std::fs::remove_file(link);
            }
        }
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.shutdown();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_an_emulators_link_is_replaced() {
        let d = std::env::temp_dir().join(format!("chasles-emu-link-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let link = d.join("port");
        check_link_path(&link).unwrap();
        make_symlink(&link, "/dev/pts/4242").unwrap();
        assert_eq!(
            std::fs::read_link(&link).unwrap(),
            Path::new("/dev/pts/4242")
        );
        // An earlier (here: dangling) link to a pty is replaced in place.
        make_symlink(&link, "/dev/pts/7").unwrap();
        assert_eq!(std::fs::read_link(&link).unwrap(), Path::new("/dev/pts/7"));
        let file = d.join("notes.txt");
        std::fs::write(&file, "keep me").unwrap();
        let other = d.join("other");
        std::os::unix::fs::symlink(&file, &other).unwrap();
        for (p, what) in [
            (file.clone(), "a regular file".to_owned()),
            (d.clone(), "a directory".to_owned()),
            (
                other.clone(),
                format!("a symbolic link to {}", file.display()),
            ),
        ] {
            match make_symlink(&p, "/dev/pts/7") {
                Err(EmulatorError::SymlinkTaken { what: w, .. }) => assert_eq!(w, what),
                r => panic!("{}: {r:?}", p.display()),
            }
        }
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
        assert_eq!(std::fs::read_link(&other).unwrap(), file);
        // No temporary link is left behind.
        let names: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 3, "{names:?}");
        assert!(is_pty_path(Path::new("/dev/pts/12")));
        assert!(is_pty_path(Path::new("/dev/ttys003")));
        assert!(!is_pty_path(Path::new("/dev/pts/")));
        assert!(!is_pty_path(Path::new("/dev/pts/1/../../sda")));
        assert!(!is_pty_path(Path::new("/home/me/port")));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn finds_the_port_in_announcements() {
        assert_eq!(
            port_in("chasles-sim: listening on /dev/pts/7").as_deref(),
            Some("/dev/pts/7")
        );
        assert_eq!(
            port_in("char device redirected to /dev/pts/12 (label serial0)").as_deref(),
            Some("/dev/pts/12")
        );
        assert_eq!(port_in("booting"), None);
    }
}
