//! The host simulator board (feature `sim`, `std`): the same controller as on the MCU,
//! the built-in UR5-class model and a simulated plant, ticked at 1 kHz in real time
//! by a drift-free ticker, served over a pseudo-terminal.
//!
//! The pty's slave side is what a host program opens (its path is printed on stdout as
//! `chasles-sim: listening on /dev/pts/N`); the simulator keeps the slave open itself,
//! so a host may close and reopen it at will — the controller's watchdog sees the
//! silence, exactly as it would on a real serial line.

use std::format;
use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::os::fd::{AsRawFd, FromRawFd};
use std::os::unix::fs::OpenOptionsExt;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use std::writeln;

use crate::board;
use crate::hardware::{ByteChannel, TickSource};
use crate::model::DOF;
use crate::plant::Plant;
use crate::run::{self, Platform};
use crate::wire::CostUnit;
use crate::Identity;

/// The board's name in `Info`.
pub const BOARD: &str = "sim";

/// The master side of a pseudo-terminal, non-blocking.
#[derive(Debug)]
pub struct Pty {
    master: File,
    /// Held open so the master never sees a hang-up when the host closes its side.
    _slave: File,
    path: PathBuf,
}

fn cvt(r: libc::c_int) -> io::Result<libc::c_int> {
    if r < 0 {
        Err(io::Error::last_os_error())
    } else {
        Ok(r)
    }
}

impl Pty {
    /// Opens a new pseudo-terminal pair with the slave in raw mode.
    ///
    /// # Errors
    /// Any OS error from `posix_openpt`, `grantpt`, `unlockpt`, `ptsname_r`, opening
    /// the slave or setting its mode.
    pub fn open() -> io::Result<Self> {
        // SAFETY: plain libc calls on a descriptor this function owns; the buffer
        // passed to ptsname_r is valid for its stated length.
        let (master, path) = unsafe {
            let fd = cvt(libc::posix_openpt(
                libc::O_RDWR | libc::O_NOCTTY | libc::O_NONBLOCK | libc::O_CLOEXEC,
            ))?;
            let master = File::from_raw_fd(fd);
            cvt(libc::grantpt(fd))?;
            cvt(libc::unlockpt(fd))?;
            let mut name = [0 as libc::c_char; 128];
            let r = libc::ptsname_r(fd, name.as_mut_ptr(), name.len());
            if r != 0 {
                return Err(io::Error::from_raw_os_error(r));
            }
            let path = std::ffi::CStr::from_ptr(name.as_ptr())
                .to_string_lossy()
                .into_owned();
            (master, PathBuf::from(path))
        };
        let slave = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(libc::O_NOCTTY | libc::O_CLOEXEC)
            .open(&path)?;
        // SAFETY: termios is plain old data; tcgetattr fills it before use.
        unsafe {
            let mut t: libc::termios = std::mem::zeroed();
            cvt(libc::tcgetattr(slave.as_raw_fd(), &mut t))?;
            libc::cfmakeraw(&mut t);
            cvt(libc::tcsetattr(slave.as_raw_fd(), libc::TCSANOW, &t))?;
        }
        Ok(Self {
            master,
            _slave: slave,
            path,
        })
    }

    /// The slave device a host program opens.
    #[must_use]
    pub fn path(&self) -> &std::path::Path {
        &self.path
    }
}

impl ByteChannel for Pty {
    fn read(&mut self, buf: &mut [u8]) -> usize {
        // SAFETY: `buf` is valid for `buf.len()` bytes.
        let n = unsafe { libc::read(self.master.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) };
        // EAGAIN (nothing waiting) and EIO (no one on the other side) both mean "none".
        usize::try_from(n).unwrap_or(0)
    }

    fn write(&mut self, bytes: &[u8]) -> usize {
        // SAFETY: `bytes` is valid for `bytes.len()` bytes.
        let n = unsafe { libc::write(self.master.as_raw_fd(), bytes.as_ptr().cast(), bytes.len()) };
        usize::try_from(n).unwrap_or(0)
    }
}

/// Ticks of a fixed period since a start instant; the cost counter is the
/// nanoseconds since the current tick's scheduled start.
#[derive(Clone, Copy, Debug)]
pub struct WallClock {
    start: Instant,
    period: Duration,
}

impl WallClock {
    /// A clock with `hz` ticks per second, starting now.
    #[must_use]
    pub fn new(hz: u16) -> Self {
        Self {
            start: Instant::now(),
            period: Duration::from_secs(1) / u32::from(hz.max(1)),
        }
    }

    fn ticks(&self) -> u64 {
        let p = self.period.as_nanos().max(1);
        u64::try_from(self.start.elapsed().as_nanos() / p).unwrap_or(u64::MAX)
    }

    /// The instant tick `k` is due.
    #[must_use]
    pub fn due(&self, k: u64) -> Instant {
        self.start + self.period * u32::try_from(k).unwrap_or(u32::MAX)
    }
}

impl TickSource for WallClock {
    fn now(&self) -> u32 {
        #[allow(clippy::cast_possible_truncation)] // wrapping tick count by design
        let t = self.ticks() as u32;
        t
    }

    fn step_cost(&self) -> u32 {
        let due = self.due(self.ticks());
        u32::try_from(Instant::now().saturating_duration_since(due).as_nanos()).unwrap_or(u32::MAX)
    }
}

/// Options of [`run()`].
#[derive(Clone, Debug, Default)]
#[non_exhaustive]
pub struct Options {
    /// Exit when standard input reaches end of file (for a parent that wants the
    /// simulator gone when it goes, e.g. a test harness).
    pub exit_on_stdin_eof: bool,
    /// Stop after this long (None: run until killed).
    pub run_for: Option<Duration>,
}

/// Runs the simulator: opens the pty, prints its path, ticks forever (or as long as
/// `opts` says).
///
/// # Errors
/// The pty could not be opened, or the built-in controller did not start.
pub fn run(opts: &Options) -> io::Result<()> {
    let (mut ctl, mut plant) = board::simulated_arm(Identity::new(BOARD, CostUnit::Nanoseconds))
        .map_err(|e| io::Error::other(format!("controller did not start: {e:?}")))?;
    let mut pty = Pty::open()?;
    {
        let mut out = io::stdout().lock();
        writeln!(out, "chasles-sim: listening on {}", pty.path().display())?;
        out.flush()?;
    }
    if opts.exit_on_stdin_eof {
        std::thread::spawn(|| {
            let _ = io::copy(&mut io::stdin().lock(), &mut io::sink());
            std::process::exit(0);
        });
    }
    let mut clock = WallClock::new(ctl.config().tick_hz);
    let mut host = Host {
        channel_fd: pty.master.as_raw_fd(),
        clock,
        started: Instant::now(),
        run_for: opts.run_for,
    };
    run::run(&mut ctl, &mut plant, &mut pty, &mut clock, &mut host);
    Ok(())
}

/// The loop's platform hooks on the host: sleep to the next tick (drift-free: tick k
/// is due at start + k·period, whatever the previous ticks cost; a late tick is
/// counted by the controller and the plant catches up), the simulated plant, the
/// optional run time.
struct Host {
    /// The pty's master: the wait for the next tick also ends when bytes arrive.
    channel_fd: std::os::fd::RawFd,
    clock: WallClock,
    started: Instant,
    run_for: Option<Duration>,
}

impl Platform<Plant<DOF>> for Host {
    /// Sleeps until the next tick is due or a byte arrives from the host (the "receive
    /// interrupt" of the pty), whichever is first.
    fn wait_for_interrupt(&mut self, idle: &dyn Fn() -> bool) {
        if idle() {
            let due = self.clock.due(self.clock.ticks().saturating_add(1));
            let now = Instant::now();
            if due > now {
                let left = due - now;
                let ts = libc::timespec {
                    tv_sec: 0,
                    tv_nsec: libc::c_long::try_from(left.as_nanos().min(999_999_999))
                        .unwrap_or(999_999_999),
                };
                let mut pfd = libc::pollfd {
                    fd: self.channel_fd,
                    events: libc::POLLIN,
                    revents: 0,
                };
                // SAFETY: one valid pollfd for the call's duration, a valid timespec,
                // no signal mask.
                let r = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
                if r < 0 {
                    // Interrupted or failed: fall back to sleeping to the tick.
                    std::thread::sleep(left);
                }
            }
        }
    }

    fn feed_watchdog(&mut self) {}

    fn before_step(&mut self, plant: &mut Plant<DOF>, elapsed: u32) {
        for _ in 0..elapsed.clamp(1, 1000) {
            plant.advance();
        }
    }

    fn keep_running(&mut self) -> bool {
        self.run_for.is_none_or(|d| self.started.elapsed() < d)
    }

    fn lockstep(&self) -> bool {
        true
    }
}
