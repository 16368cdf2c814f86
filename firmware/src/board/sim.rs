//! The host simulator board (feature `sim`, `std`): the same controller as on the MCU,
//! the built-in UR5-class model — or any arm of 1 to 8 joints given as a device
//! configuration ([`Options::arm`]) — and a simulated plant behind simulated drives
//! ([`SimDrives`]: ideal joints, or absolute encoders and steppers whose zeros and
//! directions the firmware does not know), served over a pseudo-terminal. The plant is
//! the ideal integrator ([`PlantKind::Ideal`]) or the rigid-body arm on torque drives
//! ([`PlantKind::Torque`], see [`physics`](crate::board::physics)), on STS3215 servos
//! behind the firmware's Feetech driver ([`PlantKind::Servo`]), or on geared steppers
//! behind its step generator and stepper driver ([`PlantKind::Stepper`]).
//!
//! Time is simulated and in lockstep: every control tick runs, its control step then
//! its plant step, and the tick counter the controller, its telemetry and its watchdog
//! see is the simulation's ([`SimClock`]). The loop paces the ticks to real time (or
//! [`SpeedUp`] times it, or as fast as it can) when the host keeps up, and runs slower
//! than real time when it does not — it never skips a tick.
//!
//! The pty's slave side is what a host program opens (its path is printed on stdout as
//! `chasles-sim: listening on /dev/pts/N`); the simulator keeps the slave open itself,
//! so a host may close and reopen it at will — the controller's watchdog sees the
//! silence, exactly as it would on a real serial line.

use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::os::fd::{AsRawFd, FromRawFd};
use std::os::unix::fs::OpenOptionsExt;
use std::path::PathBuf;
use std::string::String;
use std::time::{Duration, Instant};
use std::vec::Vec;
use std::{eprintln, format, write, writeln};

use std::cell::Cell;
use std::rc::Rc;

use crate::board::physics::arm::{UR5_ARMATURE, UR5_TORQUE_LIMITS};
use crate::board::physics::feetech_servo::ServoParams;
use crate::board::physics::servo_arm::{ServoArm, ServoFaults};
use crate::board::physics::stepper_arm::{StepperArm, StepperArmSpec};
use crate::board::physics::torque_arm::{self, Faults, JointSpec, TorqueArm, TorquePlantSpec};
use crate::board::sim_drives::{SimDrives, TrueDrive};
use crate::board::{self, StartError};
use crate::controller::Controller;
use crate::hardware::{ByteChannel, JointIo, TickSource};
use crate::plant::TrueJoints;
use crate::run::{self, Platform};
use crate::wire::{CostUnit, DeviceConfig, MAX_JOINTS};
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

/// The simulation's tick counter: advanced one tick at a time by the loop's pacing
/// ([`Pace`]), never by the wall clock, so the controller never sees a missed tick.
/// The cost counter is the nanoseconds since the step began.
#[derive(Clone, Debug)]
pub struct SimClock {
    ticks: Rc<Cell<u32>>,
    began: Instant,
}

impl SimClock {
    /// At tick 0.
    #[must_use]
    pub fn new() -> Self {
        Self {
            ticks: Rc::new(Cell::new(0)),
            began: Instant::now(),
        }
    }

    /// Moves to the next tick.
    pub fn tick(&self) {
        self.ticks.set(self.ticks.get().wrapping_add(1));
    }
}

impl Default for SimClock {
    fn default() -> Self {
        Self::new()
    }
}

impl TickSource for SimClock {
    fn now(&self) -> u32 {
        self.ticks.get()
    }

    fn step_cost(&self) -> u32 {
        u32::try_from(self.began.elapsed().as_nanos()).unwrap_or(u32::MAX)
    }

    fn begin_step(&mut self, _tick: u32) {
        self.began = Instant::now();
    }
}

/// How fast simulated time runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpeedUp {
    /// This many times real time (> 0; 1: real time).
    Factor(f64),
    /// As fast as the host can.
    Max,
}

impl Default for SpeedUp {
    fn default() -> Self {
        Self::Factor(1.0)
    }
}

impl std::str::FromStr for SpeedUp {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "max" {
            return Ok(Self::Max);
        }
        match s.parse::<f64>() {
            Ok(k) if k.is_finite() && k > 0.0 => Ok(Self::Factor(k)),
            _ => Err(format!(
                "--speed-up {s} is not a positive factor; give e.g. --speed-up 10, or --speed-up max"
            )),
        }
    }
}

/// The simulated plant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PlantKind {
    /// Velocity-commanded joints integrated per tick ([`Plant`](crate::Plant)).
    #[default]
    Ideal,
    /// The rigid-body arm on current-controlled drives ([`TorqueArm`]).
    Torque,
    /// The rigid-body arm on STS3215 bus servos, through the firmware's Feetech driver
    /// on the emulated bus ([`ServoArm`]).
    Servo,
    /// The rigid-body arm on geared hybrid steppers, through the firmware's step
    /// generator and stepper driver ([`StepperArm`]).
    Stepper,
}

impl std::str::FromStr for PlantKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "ideal" => Ok(Self::Ideal),
            "torque" => Ok(Self::Torque),
            "servo" => Ok(Self::Servo),
            "stepper" => Ok(Self::Stepper),
            _ => Err(format!(
                "--plant {s} is not a plant; give --plant ideal, torque, servo or stepper"
            )),
        }
    }
}

/// The physical plant's settings (with [`PlantKind::Torque`], [`PlantKind::Servo`] or
/// [`PlantKind::Stepper`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Physics {
    /// A payload point mass at the tool (kg).
    pub payload_kg: f64,
    /// Gravity on.
    pub gravity: bool,
    /// Faults on demand (obstacles and the brown-out on both plants, encoder noise on
    /// the torque plant; the seed is the noise's and the bus corruption's).
    pub faults: Faults,
    /// Servo plant: servos that stop answering, (joint from 0, from this simulated
    /// time in s).
    pub unplug: Vec<(usize, f64)>,
    /// Servo plant: the fraction of the servos' replies corrupted on the bus.
    pub bus_corruption: f64,
}

impl Default for Physics {
    fn default() -> Self {
        Self {
            payload_kg: 0.0,
            gravity: true,
            faults: Faults::default(),
            unplug: Vec::new(),
            bus_corruption: 0.0,
        }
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
    /// The arm (None: the built-in UR5-class arm).
    pub arm: Option<DeviceConfig>,
    /// Each joint's hardware, one per joint (empty: every joint
    /// [`TrueDrive::Direct`]).
    pub truth: Vec<TrueDrive>,
    /// Write the true joint positions to this CSV file (`t,q1,...,qN`, every
    /// [`TRUTH_EVERY`] ticks, flushed line by line).
    pub truth_file: Option<PathBuf>,
    /// The configuration flash: this file (created if absent). With it the simulator
    /// boots as a board does — the stored configuration, or unconfigured — and saves
    /// there; without it, on its built-in configuration, configured.
    pub flash: Option<PathBuf>,
    /// The plant.
    pub plant: PlantKind,
    /// The physical plant's payload, gravity and faults (not used by the ideal plant).
    pub physics: Physics,
    /// How fast simulated time runs.
    pub speed_up: SpeedUp,
    /// Stepper plant: an encoder on every joint (the driver's lost-step check).
    pub stepper_encoder: bool,
}

/// The true joint positions are written every this many ticks (10 ms at 1 kHz).
pub const TRUTH_EVERY: u64 = 10;

fn start_error(e: StartError) -> io::Error {
    io::Error::other(match e {
        StartError::Model => "the arm's model with its hard limits is not a valid chain".into(),
        StartError::Config => "the arm's configuration was refused (its gains, or a record this firmware does not read)".into(),
        StartError::JointCount { got } => {
            format!("the arm has {got} joints; the simulator runs 1 to {MAX_JOINTS}")
        }
        StartError::Refused { command, refusal } => {
            format!("the controller refused the arm's {command}: {refusal:?}")
        }
    })
}

fn truth_array<const N: usize>(truth: &[TrueDrive]) -> io::Result<[TrueDrive; N]> {
    if truth.is_empty() {
        return Ok([TrueDrive::Direct; N]);
    }
    <[TrueDrive; N]>::try_from(truth).map_err(|_| {
        io::Error::other(format!(
            "{} joint drives given for an arm of {N} joints",
            truth.len()
        ))
    })
}

fn identity() -> Identity {
    Identity::new(BOARD, CostUnit::Nanoseconds)
}

/// Runs the simulator: opens the pty, prints its path, ticks forever (or as long as
/// `opts` says).
///
/// # Errors
/// The pty could not be opened, or the controller did not start (the arm's
/// configuration was refused).
pub fn run(opts: &Options) -> io::Result<()> {
    if opts.plant == PlantKind::Ideal && opts.physics != Physics::default() {
        return Err(io::Error::other(
            "--payload, --gravity, --obstacle, --brownout and --encoder-noise need a physical plant; add --plant torque, servo or stepper",
        ));
    }
    check_servo_options(opts)?;
    let Some(dc) = &opts.arm else {
        let (ctl, plant) = board::simulated_arm(identity()).map_err(start_error)?;
        let truth = truth_array(&opts.truth)?;
        return match opts.plant {
            PlantKind::Ideal => serve(ctl, SimDrives::new(plant, truth), opts),
            PlantKind::Torque => {
                let dt = 1.0 / f64::from(ctl.config().tick_hz.max(1));
                let p = ur5_torque_plant(&opts.physics, dt)?;
                serve(ctl, SimDrives::new(p, truth), opts)
            }
            PlantKind::Servo => Err(io::Error::other(
                "--plant servo needs an arm STS3215 servos can carry, and the built-in arm is the UR5-class one (joints of two turns, 150 N·m); give the arm with --arm (e.g. `chasles sim --urdf so101.urdf --base base_link --tip gripper_frame_link --plant servo`)",
            )),
            PlantKind::Stepper => Err(io::Error::other(
                "--plant stepper needs an arm geared NEMA 17 steppers (4.5 N·m) can carry, and the built-in arm is the UR5-class one (150 N·m); give the arm with --arm (e.g. `chasles sim --urdf so101.urdf --base base_link --tip gripper_frame_link --plant stepper`)",
            )),
        };
    };
    match dc.model.screws.len() {
        1 => configured::<1>(dc, opts),
        2 => configured::<2>(dc, opts),
        3 => configured::<3>(dc, opts),
        4 => configured::<4>(dc, opts),
        5 => configured::<5>(dc, opts),
        6 => configured::<6>(dc, opts),
        7 => configured::<7>(dc, opts),
        8 => configured::<8>(dc, opts),
        got => Err(start_error(StartError::JointCount { got })),
    }
}

#[allow(clippy::needless_pass_by_value)]
fn physics_error(e: impl core::fmt::Debug) -> io::Error {
    io::Error::other(format!(
        "the physical arm cannot be built: {e:?}; check the arm's inertias and --payload"
    ))
}

fn spec(physics: &Physics, dt: f64) -> TorquePlantSpec {
    TorquePlantSpec {
        payload_kg: physics.payload_kg,
        gravity: physics.gravity,
        dt,
    }
}

/// The built-in UR5-class arm on torque drives: [`UR5_LINKS`](crate::board::physics::arm::UR5_LINKS),
/// [`UR5_ARMATURE`], UR's torque limits,
/// the ideal plant's end stops, at rest at [`READY`](crate::model::READY).
///
/// # Errors
/// The model or its inertias do not build (a bad payload).
pub fn ur5_torque_plant(physics: &Physics, dt: f64) -> io::Result<TorqueArm<6>> {
    let chain = crate::model::ur5().map_err(physics_error)?.cast::<f64>();
    let dynamics = crate::wire::dynamics_from_wire::<f64, 6>(
        chain,
        &crate::board::physics::arm::ur5_wire_inertias(),
    )
    .map_err(physics_error)?;
    let lim = chain.limits();
    let m = f64::from(board::PLANT_END_STOP_MARGIN);
    let p = torque_arm::torque_plant(
        chain,
        dynamics.home_inertias(),
        &JointSpec {
            stops: (lim.map(|l| l.lower - m), lim.map(|l| l.upper + m)),
            q0: crate::model::READY.map(f64::from),
            armature: UR5_ARMATURE,
            limits: Some(UR5_TORQUE_LIMITS),
            acceleration: lim.map(|l| l.acceleration),
        },
        spec(physics, dt),
    )
    .map_err(physics_error)?;
    Ok(p.with_faults(&physics.faults))
}

/// The arm of a device configuration on torque drives: its inertias (which it must
/// have), torque limits by [`default_torque_limits`](torque_arm::default_torque_limits),
/// end stops at its hard limits, at rest at `q0`.
///
/// # Errors
/// The configuration has no inertias, or they do not build.
pub fn configured_torque_plant<const N: usize>(
    dc: &DeviceConfig,
    q0: [f64; N],
    physics: &Physics,
    dt: f64,
) -> io::Result<TorqueArm<N>> {
    if dc.inertias.is_empty() {
        return Err(io::Error::other(
            "--plant torque needs the arm's link inertias, and the --arm record has none; give a URDF whose links have <inertial> elements",
        ));
    }
    let hard = crate::wire::Model {
        screws: dc.model.screws.clone(),
        home: dc.model.home,
        limits: dc.hard_limits.clone(),
    };
    let chain = hard.to_chain::<f64, N>().map_err(physics_error)?;
    let dynamics =
        crate::wire::dynamics_from_wire::<f64, N>(chain, &dc.inertias).map_err(physics_error)?;
    let lim = chain.limits();
    let p = torque_arm::torque_plant(
        chain,
        dynamics.home_inertias(),
        &JointSpec {
            stops: (lim.map(|l| l.lower), lim.map(|l| l.upper)),
            q0,
            armature: [0.0; N],
            limits: None,
            acceleration: lim.map(|l| l.acceleration),
        },
        spec(physics, dt),
    )
    .map_err(physics_error)?;
    Ok(p.with_faults(&physics.faults))
}

/// The servo plant's joint tolerance (rad): two counts of the STS3215's encoder
/// (3.07 mrad). The firmware's default, 1 mrad, is less than one count (1.53 mrad),
/// which the servo, stopping anywhere within its one-count deadband, does not reliably
/// settle inside.
pub const SERVO_JOINT_TOLERANCE: f32 = 2.0 * core::f32::consts::TAU / 4096.0;

/// The servo plant's stall window (ms): the servo's soft position loop lets the arm
/// sag under gravity (0.1 rad at 1 N·m), which the firmware's 5/s joint gain winds the
/// goals ahead of in about 1.5 s, more than the default 1 s.
pub const SERVO_STALL_WINDOW_MS: u16 = 2000;

/// The emulator's configuration for `plant`: the servo plant's tolerances
/// ([`SERVO_JOINT_TOLERANCE`], [`SERVO_STALL_WINDOW_MS`]), the others' unchanged.
fn tuned(plant: PlantKind) -> impl FnOnce(crate::Config) -> crate::Config {
    move |c| match plant {
        PlantKind::Servo => crate::Config {
            joint_tolerance: SERVO_JOINT_TOLERANCE,
            stall_window_ms: SERVO_STALL_WINDOW_MS,
            ..c
        },
        PlantKind::Ideal | PlantKind::Torque | PlantKind::Stepper => c,
    }
}

fn configured<const N: usize>(dc: &DeviceConfig, opts: &Options) -> io::Result<()> {
    let arm = board::simulated_arm_from_config_tuned::<N>(
        identity(),
        dc,
        truth_array(&opts.truth)?,
        tuned(opts.plant),
    )
    .map_err(start_error)?;
    let dt = 1.0 / f64::from(arm.controller.config().tick_hz.max(1));
    let q0 = arm.drives.plant().positions().map(f64::from);
    match opts.plant {
        PlantKind::Ideal => serve(arm.controller, arm.drives, opts),
        PlantKind::Torque => {
            let p = configured_torque_plant::<N>(dc, q0, &opts.physics, dt)?;
            serve(arm.controller, SimDrives::new(p, *arm.drives.truth()), opts)
        }
        PlantKind::Servo => {
            let p = configured_servo_plant::<N>(dc, q0, &opts.physics, dt)?;
            serve(arm.controller, p, opts)
        }
        PlantKind::Stepper => {
            let p = configured_stepper_plant::<N>(dc, q0, &opts.physics, opts.stepper_encoder, dt)?;
            serve(arm.controller, p, opts)
        }
    }
}

/// The options the servo plant does not take, refused: the physical-drive options
/// (its joints are STS3215s at their nominal zero) and encoder noise (the servo reads
/// its own encoder); and the servo plant's faults on another plant.
fn check_servo_options(opts: &Options) -> io::Result<()> {
    if opts.plant == PlantKind::Stepper {
        if !opts.truth.is_empty() {
            return Err(io::Error::other(
                "--plant stepper: the joints are steppers whose step count 0 is where they start, so --raw-offsets, --reversed, --seed, --steppers and --switches do not apply; drop them, or use --plant ideal or torque",
            ));
        }
        if opts.physics.faults.encoder_noise.is_some() {
            return Err(io::Error::other(
                "--plant stepper: --encoder-noise models the torque plant's joint sensors, and a stepper's encoder (--stepper-encoder) counts quadrature edges; drop it, or use --plant torque",
            ));
        }
    } else if opts.stepper_encoder {
        return Err(io::Error::other(
            "--stepper-encoder puts an encoder on the stepper plant's joints; add --plant stepper",
        ));
    }
    if opts.plant == PlantKind::Servo {
        if !opts.truth.is_empty() {
            return Err(io::Error::other(
                "--plant servo: the joints are STS3215 servos at their nominal zero 2048, so --raw-offsets, --reversed, --seed, --steppers and --switches do not apply; drop them, or use --plant ideal or torque",
            ));
        }
        if opts.physics.faults.encoder_noise.is_some() {
            return Err(io::Error::other(
                "--plant servo: --encoder-noise models the torque plant's joint sensors, and a servo reads its own 12-bit encoder; drop it, or use --plant torque",
            ));
        }
    } else if !opts.physics.unplug.is_empty() || opts.physics.bus_corruption > 0.0 {
        return Err(io::Error::other(
            "--unplug and --bus-corruption are faults of the servo bus; add --plant servo",
        ));
    }
    Ok(())
}

/// The arm of a device configuration on STS3215 servos behind the firmware's Feetech
/// driver ([`ServoArm`]): its inertias (which it must have), `physics`' payload,
/// gravity and faults, end stops at its hard limits, at rest at `q0`. Every joint's
/// range must be less than a turn (a servo's encoder reads one).
///
/// # Errors
/// The configuration has no inertias, a joint's range is a turn or more, or the arm
/// does not build.
pub fn configured_servo_plant<const N: usize>(
    dc: &DeviceConfig,
    q0: [f64; N],
    physics: &Physics,
    dt: f64,
) -> io::Result<ServoArm<N>> {
    if dc.inertias.is_empty() {
        return Err(io::Error::other(
            "--plant servo needs the arm's link inertias, and the --arm record has none; give a URDF whose links have <inertial> elements",
        ));
    }
    if let Some((j, l)) = dc.hard_limits.iter().enumerate().find(|(_, l)| {
        (l.upper - l.lower).partial_cmp(&core::f32::consts::TAU) != Some(core::cmp::Ordering::Less)
    }) {
        return Err(io::Error::other(format!(
            "--plant servo: joint {}'s range [{}, {}] is a turn (2π rad) or more, which an STS3215's encoder cannot read; use --plant torque",
            j + 1,
            l.lower,
            l.upper
        )));
    }
    let hard = crate::wire::Model {
        screws: dc.model.screws.clone(),
        home: dc.model.home,
        limits: dc.hard_limits.clone(),
    };
    let chain = hard.to_chain::<f64, N>().map_err(physics_error)?;
    let dynamics =
        crate::wire::dynamics_from_wire::<f64, N>(chain, &dc.inertias).map_err(physics_error)?;
    let lim = chain.limits();
    let faults = ServoFaults {
        obstacles: physics.faults.obstacles.clone(),
        brownout: physics.faults.brownout,
        unplug: physics.unplug.clone(),
        corruption: physics.bus_corruption,
        seed: physics.faults.seed,
    };
    ServoArm::new(
        chain,
        dynamics.home_inertias(),
        physics.payload_kg,
        physics.gravity,
        (lim.map(|l| l.lower), lim.map(|l| l.upper)),
        q0,
        ServoParams::sts3215(),
        dt,
        &faults,
    )
    .map_err(physics_error)
}

/// The arm of a device configuration on geared NEMA 17 steppers behind the firmware's
/// step generator and stepper driver ([`StepperArm`]): its inertias (which it must
/// have), `physics`' payload, gravity, obstacles and brown-out, an encoder on every
/// joint when `encoders`, end stops at its hard limits, at rest at `q0`.
///
/// # Errors
/// The configuration has no inertias, a joint is too fast for the step rate, or the
/// arm does not build.
pub fn configured_stepper_plant<const N: usize>(
    dc: &DeviceConfig,
    q0: [f64; N],
    physics: &Physics,
    encoders: bool,
    dt: f64,
) -> io::Result<StepperArm<N>> {
    if dc.inertias.is_empty() {
        return Err(io::Error::other(
            "--plant stepper needs the arm's link inertias, and the --arm record has none; give a URDF whose links have <inertial> elements",
        ));
    }
    let hard = crate::wire::Model {
        screws: dc.model.screws.clone(),
        home: dc.model.home,
        limits: dc.hard_limits.clone(),
    };
    let chain = hard.to_chain::<f64, N>().map_err(physics_error)?;
    let dynamics =
        crate::wire::dynamics_from_wire::<f64, N>(chain, &dc.inertias).map_err(physics_error)?;
    let lim = chain.limits();
    let spec = StepperArmSpec {
        payload_kg: physics.payload_kg,
        gravity: physics.gravity,
        encoders,
        obstacles: physics.faults.obstacles.clone(),
        brownout: physics.faults.brownout,
    };
    StepperArm::new(
        chain,
        dynamics.home_inertias(),
        (lim.map(|l| l.lower), lim.map(|l| l.upper)),
        q0,
        dt,
        &spec,
    )
    .map_err(|e| match e {
        crate::board::physics::stepper_arm::StepperArmError::Step(
            crate::drivers::stepper::StepConfigError::Scale { joint },
        ) => io::Error::other(format!(
            "--plant stepper: joint {}'s velocity limit needs more steps a second than 80 % of the drivers' 100 kHz at {} microsteps a radian; lower it in the arm's configuration",
            u32::from(joint) + 1,
            crate::board::physics::stepper_arm::motor_params().steps_per_rad().round()
        )),
        other => physics_error(other),
    })
}

/// What the command line says about the drives (`--raw-offsets`, `--reversed`,
/// `--seed`, `--steppers`, `--switches`); joints are numbered from 1, as `q1`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DriveSpec {
    /// `--raw-offsets`: each encoder joint's raw count at true position 0 (one per
    /// joint, `0..4096`; a stepper's entry is not used).
    pub raw_offsets: Option<Vec<i32>>,
    /// `--reversed`: the joints whose count runs against them.
    pub reversed: Option<Vec<usize>>,
    /// `--seed`: draws the offsets (`0..4096`), the directions and the steppers' start
    /// counts that the other options leave open.
    pub seed: Option<u64>,
    /// `--steppers`: the joints that are steppers with a home switch.
    pub steppers: Vec<usize>,
    /// `--switches`: the steppers' switch positions (rad or m), in `steppers`' order.
    pub switches: Option<Vec<f32>>,
}

impl DriveSpec {
    /// True when any option is given: the joints are then encoders and steppers, else
    /// ideal ([`TrueDrive::Direct`]).
    #[must_use]
    pub fn physical(&self) -> bool {
        self.raw_offsets.is_some()
            || self.reversed.is_some()
            || self.seed.is_some()
            || !self.steppers.is_empty()
    }
}

/// SplitMix64: the seed's draws.
struct Draws(u64);

impl Draws {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u32) -> i32 {
        i32::try_from(self.next() % u64::from(n)).unwrap_or(0)
    }
}

/// Where a stepper's home switch is when no position is given: 5 % of the joint's
/// range below its upper limit.
#[must_use]
pub fn default_switch(lower: f32, upper: f32) -> f32 {
    upper - 0.05 * (upper - lower)
}

/// Each joint's hardware from `spec`, for an arm whose hard limits are `limits`
/// (`[lower, upper]` per joint) and whose configured joint setups are `setups` (the
/// steppers' steps per radian and switch positions are the configuration's when it
/// says so; else [`NOMINAL_STEPS_PER_RAD`](crate::board::sim_drives::NOMINAL_STEPS_PER_RAD) and `--switches` or
/// [`default_switch`]). Empty without any option.
///
/// # Errors
/// A one-line message naming the option, the joint and the value, and what to do.
pub fn truth_from(
    spec: &DriveSpec,
    limits: &[(f32, f32)],
    setups: &[crate::wire::JointSetup],
) -> Result<Vec<TrueDrive>, String> {
    use crate::board::sim_drives::{ENCODER_COUNTS, ENCODER_COUNTS_PER_RAD, NOMINAL_STEPS_PER_RAD};
    use crate::wire::{DriveKind, HomingMethod};
    if !spec.physical() {
        if spec.switches.is_some() {
            return Err(
                "--switches needs --steppers: name the stepper joints, e.g. --steppers 1,2".into(),
            );
        }
        return Ok(Vec::new());
    }
    let n = limits.len();
    let joint_ok = |flag: &str, j: usize| {
        if (1..=n).contains(&j) {
            Ok(())
        } else {
            Err(format!(
                "{flag} names joint {j}; the arm's joints are 1 to {n} (q1..q{n})"
            ))
        }
    };
    for &j in &spec.steppers {
        joint_ok("--steppers", j)?;
    }
    for &j in spec.reversed.iter().flatten() {
        joint_ok("--reversed", j)?;
    }
    if let Some(o) = &spec.raw_offsets {
        if o.len() != n {
            return Err(format!(
                "--raw-offsets has {} values for {n} joints; give one per joint (a stepper's is not used)",
                o.len()
            ));
        }
        if let Some((i, v)) = o.iter().enumerate().find(|(_, v)| !(0..4096).contains(*v)) {
            return Err(format!(
                "--raw-offsets: joint {} offset {v} is outside 0..4096; give encoder counts in 0..4095",
                i + 1
            ));
        }
    }
    if let Some(s) = &spec.switches {
        if s.len() != spec.steppers.len() {
            return Err(format!(
                "--switches has {} positions for {} steppers; give one per --steppers joint, in its order",
                s.len(),
                spec.steppers.len()
            ));
        }
    }
    let mut draws = spec.seed.map(Draws);
    let mut out = Vec::with_capacity(n);
    for (i, &(lower, upper)) in limits.iter().enumerate() {
        let j = i + 1;
        // Three draws per joint whatever it is, so a joint's draws depend only on the
        // seed and its index.
        let (d_offset, d_reversed, d_start) = match &mut draws {
            Some(d) => (
                Some(d.below(ENCODER_COUNTS)),
                Some(d.next() & 1 == 1),
                Some(d.below(200_001) - 100_000),
            ),
            None => (None, None, None),
        };
        let reversed = match &spec.reversed {
            Some(r) => r.contains(&j),
            None => d_reversed.unwrap_or(false),
        };
        let setup = setups.get(i);
        if let Some(k) = spec.steppers.iter().position(|&s| s == j) {
            let steps_per_rad = setup
                .filter(|s| s.drive.kind == DriveKind::Stepper)
                .map_or(NOMINAL_STEPS_PER_RAD, |s| s.drive.counts_per_unit);
            let homing = setup
                .map(|s| s.homing)
                .filter(|h| h.method == HomingMethod::LimitSwitch);
            let (switch, toward_upper) = match (&spec.switches, homing) {
                (Some(s), h) => (
                    s.get(k).copied().unwrap_or(f32::NAN),
                    h.is_none_or(|h| h.toward_upper),
                ),
                (None, Some(h)) => (h.switch_position, h.toward_upper),
                (None, None) => {
                    if !(lower.is_finite() && upper.is_finite()) {
                        return Err(format!(
                            "joint {j} has no finite position limits, so its switch has no default position; give it with --switches"
                        ));
                    }
                    (default_switch(lower, upper), true)
                }
            };
            if !switch.is_finite() {
                return Err(format!(
                    "--switches: joint {j} switch position {switch} is not a number"
                ));
            }
            out.push(TrueDrive::Stepper {
                start: d_start.unwrap_or(0),
                reversed,
                steps_per_rad,
                switch,
                toward_upper,
            });
        } else {
            let range = upper - lower;
            #[allow(clippy::cast_precision_loss)]
            let turn = ENCODER_COUNTS as f32;
            if !(range.is_finite() && range * ENCODER_COUNTS_PER_RAD < turn) {
                return Err(format!(
                    "joint {j}'s range [{lower}, {upper}] is a turn (2π rad) or more, which an absolute encoder cannot read; make it a stepper (--steppers {j})"
                ));
            }
            let offset = spec
                .raw_offsets
                .as_ref()
                .and_then(|o| o.get(i).copied())
                .or(d_offset)
                .unwrap_or(2048);
            out.push(TrueDrive::Encoder { offset, reversed });
        }
    }
    Ok(out)
}

/// The true positions' CSV file.
struct TruthLog {
    out: BufWriter<File>,
    dt: f64,
    ticks: u64,
    line: String,
}

impl TruthLog {
    fn create(path: &std::path::Path, n: usize, dt: f64) -> io::Result<Self> {
        let file = File::create(path).map_err(|e| {
            io::Error::new(e.kind(), format!("cannot create {}: {e}", path.display()))
        })?;
        let mut out = BufWriter::new(file);
        write!(out, "t")?;
        for i in 1..=n {
            write!(out, ",q{i}")?;
        }
        writeln!(out)?;
        out.flush()?;
        Ok(Self {
            out,
            dt,
            ticks: 0,
            line: String::new(),
        })
    }

    /// One plant tick: every [`TRUTH_EVERY`] ticks (and the first), a line. A write
    /// error stops the log (the simulation goes on).
    fn tick(log: &mut Option<Self>, q: &[f32]) {
        let Some(l) = log else { return };
        let due = l.ticks % TRUTH_EVERY == 0;
        l.ticks += 1;
        if !due {
            return;
        }
        use std::fmt::Write as _;
        l.line.clear();
        #[allow(clippy::cast_precision_loss)]
        let t = (l.ticks - 1) as f64 * l.dt;
        let _ = write!(l.line, "{t:.3}");
        for x in q {
            let _ = write!(l.line, ",{x:.6}");
        }
        l.line.push('\n');
        if l.out
            .write_all(l.line.as_bytes())
            .and_then(|()| l.out.flush())
            .is_err()
        {
            eprintln!("chasles-sim: the truth file could not be written; it stops here");
            *log = None;
        }
    }
}

/// What the simulator's loop runs the controller on: the joints it reads and drives
/// ([`JointIo`]) and the plant behind them, advanced one control tick at a time. The
/// ideal and torque plants are [`SimDrives`] over a [`TrueJoints`] plant; the servo
/// plant is the Feetech driver itself on the emulated bus ([`ServoArm`]).
pub trait SimJoints<const N: usize>: JointIo<N> {
    /// Advances the plant one control tick (before the controller's step).
    fn plant_step(&mut self);
    /// The true joint positions (for `--truth`).
    fn true_positions(&self) -> [f32; N];
}

impl<const N: usize, P: TrueJoints<N>> SimJoints<N> for SimDrives<N, P> {
    fn plant_step(&mut self) {
        self.plant_mut().step();
    }
    fn true_positions(&self) -> [f32; N] {
        self.plant().true_positions()
    }
}

impl<const N: usize> SimJoints<N> for ServoArm<N> {
    fn plant_step(&mut self) {
        self.step();
    }
    fn true_positions(&self) -> [f32; N] {
        ServoArm::true_positions(self)
    }
}

impl<const N: usize> SimJoints<N> for StepperArm<N> {
    fn plant_step(&mut self) {
        self.step();
    }
    fn true_positions(&self) -> [f32; N] {
        StepperArm::true_positions(self)
    }
}

fn serve<const N: usize, J: SimJoints<N>>(
    mut ctl: Controller<N>,
    mut drives: J,
    opts: &Options,
) -> io::Result<()> {
    let store = match &opts.flash {
        Some(path) => {
            let mut s = crate::storage::file::open_store(path)?;
            let boot = run::load_configuration(&mut ctl, &mut s);
            let mut out = io::stdout().lock();
            match boot {
                run::Boot::Loaded { hash } => writeln!(
                    out,
                    "chasles-sim: configuration {hash:08x} loaded from {}",
                    path.display()
                )?,
                run::Boot::Empty => writeln!(
                    out,
                    "chasles-sim: {} holds no configuration: unconfigured (commission it, then `chasles config save`)",
                    path.display()
                )?,
                other => writeln!(
                    out,
                    "chasles-sim: the configuration in {} was not installed ({other:?}): unconfigured",
                    path.display()
                )?,
            }
            Some(s)
        }
        None => None,
    };
    let hz = ctl.config().tick_hz;
    let truth = match &opts.truth_file {
        Some(p) => Some(TruthLog::create(p, N, 1.0 / f64::from(hz.max(1)))?),
        None => None,
    };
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
    let mut clock = SimClock::new();
    let mut host = Host::<N> {
        joints: core::marker::PhantomData,
        channel_fd: pty.master.as_raw_fd(),
        pace: Pace::new(clock.clone(), hz, opts.speed_up),
        started: Instant::now(),
        run_for: opts.run_for,
        truth,
        store,
    };
    run::run(&mut ctl, &mut drives, &mut pty, &mut clock, &mut host);
    Ok(())
}

/// The pacing of simulated time: tick `k` is due at `start + k · period / speed-up`
/// of wall time; a tick is never run before it is due, and when the host falls
/// behind, the ticks run back to back — up to [`CATCH_UP`] behind, beyond which the
/// schedule restarts from now (simulated time has then run slower than real time, by
/// the host's stall). [`SpeedUp::Max`] never waits.
#[derive(Debug)]
pub struct Pace {
    clock: SimClock,
    /// Wall time per tick (None: as fast as possible).
    period: Option<Duration>,
    next: Instant,
}

/// How far behind its schedule the simulation runs its ticks back to back before it
/// restarts the schedule (wall time).
pub const CATCH_UP: Duration = Duration::from_millis(20);

impl Pace {
    /// Pacing `clock` at `hz` ticks per second of simulated time, `speed` times real
    /// time; the first tick is due now.
    #[must_use]
    pub fn new(clock: SimClock, hz: u16, speed: SpeedUp) -> Self {
        let period = match speed {
            SpeedUp::Max => None,
            SpeedUp::Factor(k) => {
                let k = if k.is_finite() && k > 0.0 { k } else { 1.0 };
                Some(Duration::from_secs_f64(1.0 / (f64::from(hz.max(1)) * k)))
            }
        };
        Self {
            clock,
            period,
            next: Instant::now(),
        }
    }

    /// How long until the next tick is due (zero: due now).
    fn left(&self) -> Duration {
        match self.period {
            None => Duration::ZERO,
            Some(_) => self.next.saturating_duration_since(Instant::now()),
        }
    }

    /// Runs the next tick if it is due; true if it did.
    fn try_tick(&mut self) -> bool {
        let Some(period) = self.period else {
            self.clock.tick();
            return true;
        };
        let now = Instant::now();
        if now < self.next {
            return false;
        }
        self.clock.tick();
        self.next += period;
        if now.saturating_duration_since(self.next) > CATCH_UP {
            self.next = now + period;
        }
        true
    }
}

/// The loop's platform hooks on the host: the pacing of simulated time (each tick
/// runs, none is skipped: [`Pace`]), the simulated plant, the optional run time.
struct Host<const N: usize> {
    /// The joints' count (the plant's `N`).
    joints: core::marker::PhantomData<[f32; N]>,
    /// The pty's master: the wait for the next tick also ends when bytes arrive.
    channel_fd: std::os::fd::RawFd,
    pace: Pace,
    started: Instant,
    run_for: Option<Duration>,
    /// The true positions' log, if asked for.
    truth: Option<TruthLog>,
    /// The configuration flash (`--flash`).
    store: Option<crate::storage::ConfigStore<crate::storage::file::FileFlash>>,
}

impl<const N: usize, J: SimJoints<N>> Platform<J> for Host<N> {
    /// Runs the next tick when it is due; until then sleeps until it is, or a byte
    /// arrives from the host (the "receive interrupt" of the pty), whichever is first.
    fn wait_for_interrupt(&mut self, idle: &dyn Fn() -> bool) {
        if !idle() || self.pace.try_tick() {
            return;
        }
        let left = self.pace.left();
        if left > Duration::ZERO {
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
            // SAFETY: one valid pollfd for the call's duration, a valid timespec, no
            // signal mask.
            let r = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
            if r < 0 {
                // Interrupted or failed: fall back to sleeping to the tick.
                std::thread::sleep(left);
            }
        }
        self.pace.try_tick();
    }

    fn feed_watchdog(&mut self) {}

    /// One plant tick per control tick (the clock advances one tick at a time).
    fn before_step(&mut self, drives: &mut J, elapsed: u32) {
        for _ in 0..elapsed.clamp(1, 1000) {
            drives.plant_step();
            TruthLog::tick(&mut self.truth, &drives.true_positions());
        }
    }

    fn keep_running(&mut self) -> bool {
        self.run_for.is_none_or(|d| self.started.elapsed() < d)
    }

    fn with_storage(
        &mut self,
        op: &mut dyn FnMut(&mut dyn crate::hardware::ConfigStorage),
    ) -> bool {
        match self.store.as_mut() {
            Some(s) => {
                op(s);
                true
            }
            None => false,
        }
    }

    fn lockstep(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{DriveCal, DriveKind, Homing, HomingMethod, JointSetup};
    use std::vec;

    const SO101ISH: [(f32, f32); 3] = [(-1.9, 1.9), (-1.7, 1.7), (-2.7, 2.8)];

    /// A planar arm of two revolute joints about z, 1 m apart.
    fn two_joints() -> DeviceConfig {
        use crate::wire::{Model, WireJointLimits, WirePose, CONFIG_FORMAT};
        let lim = |lower, upper| WireJointLimits {
            lower,
            upper,
            velocity: 2.0,
            acceleration: 10.0,
            jerk: 100.0,
        };
        let limits: heapless::Vec<_, 8> = [lim(-1.0, 2.0), lim(0.5, 1.5)].into_iter().collect();
        DeviceConfig {
            format: CONFIG_FORMAT,
            model: Model {
                screws: [
                    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
                    [0.0, -1.0, 0.0, 0.0, 0.0, 1.0],
                ]
                .into_iter()
                .collect(),
                home: WirePose {
                    rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                    translation: [2.0, 0.0, 0.0],
                },
                limits: limits.clone(),
            },
            inertias: heapless::Vec::new(),
            hard_limits: limits,
            joints: [JointSetup::DIRECT; 2].into_iter().collect(),
            gains: crate::Config::default().gains,
        }
    }

    #[test]
    fn the_pace_runs_every_tick_and_never_before_it_is_due() {
        let clock = SimClock::new();
        let mut max = Pace::new(clock.clone(), 1000, SpeedUp::Max);
        for _ in 0..10_000 {
            assert!(max.try_tick());
        }
        assert_eq!(clock.now(), 10_000);
        // Real time at 10 Hz: the first tick is due at once, the next 100 ms later.
        let clock = SimClock::new();
        let mut slow = Pace::new(clock.clone(), 10, SpeedUp::Factor(1.0));
        assert!(slow.try_tick());
        assert!(!slow.try_tick());
        assert_eq!(clock.now(), 1);
        assert!(slow.left() > Duration::from_millis(50));
        // 10x: 10 ms per tick of a 10 Hz loop.
        let clock = SimClock::new();
        let mut fast = Pace::new(clock.clone(), 10, SpeedUp::Factor(10.0));
        assert!(fast.try_tick());
        assert!(fast.left() <= Duration::from_millis(10));
        std::thread::sleep(Duration::from_millis(12));
        assert!(fast.try_tick());
        assert_eq!(clock.now(), 2);
    }

    #[test]
    fn a_host_stall_slows_simulated_time_instead_of_skipping_ticks() {
        let clock = SimClock::new();
        let mut p = Pace::new(clock.clone(), 1000, SpeedUp::Factor(1.0));
        assert!(p.try_tick());
        // The host is away for 100 ms: one tick runs, then the schedule restarts from
        // now rather than replaying 100 ticks back to back.
        std::thread::sleep(Duration::from_millis(100));
        assert!(p.try_tick());
        assert_eq!(clock.now(), 2);
        assert!(!p.try_tick() || clock.now() == 3);
        assert!(clock.now() <= 3);
    }

    #[test]
    fn plant_and_speed_values_parse_or_say_what_to_give() {
        assert_eq!("ideal".parse::<PlantKind>(), Ok(PlantKind::Ideal));
        assert_eq!("torque".parse::<PlantKind>(), Ok(PlantKind::Torque));
        assert_eq!("servo".parse::<PlantKind>(), Ok(PlantKind::Servo));
        assert_eq!("stepper".parse::<PlantKind>(), Ok(PlantKind::Stepper));
        assert!("x".parse::<PlantKind>().unwrap_err().contains("--plant x"));
        assert_eq!("max".parse::<SpeedUp>(), Ok(SpeedUp::Max));
        assert_eq!("2.5".parse::<SpeedUp>(), Ok(SpeedUp::Factor(2.5)));
        for bad in ["0", "-1", "inf", "fast"] {
            let e = bad.parse::<SpeedUp>().unwrap_err();
            assert!(e.contains(&format!("--speed-up {bad}")), "{e}");
        }
    }

    /// Link inertias for [`two_joints`]: 1 kg and 0.5 kg at the links' middles.
    fn give_inertias(dc: &mut DeviceConfig) {
        let link = |mass, x| crate::wire::WireInertia {
            mass,
            com: [x, 0.0, 0.0],
            inertia: [0.01, 0.0, 0.0, 0.01, 0.0, 0.01],
        };
        dc.inertias = [link(1.0, 0.5), link(0.5, 1.5)].into_iter().collect();
    }

    #[test]
    fn the_torque_plant_of_a_configuration_needs_its_inertias() {
        let mut dc = two_joints();
        let e = match configured_torque_plant::<2>(&dc, [0.0, 1.0], &Physics::default(), 1e-3) {
            Ok(_) => panic!("a plant without inertias"),
            Err(e) => format!("{e}"),
        };
        assert!(
            e.contains("--plant torque needs the arm's link inertias"),
            "{e}"
        );
        give_inertias(&mut dc);
        let p = configured_torque_plant::<2>(&dc, [0.0, 1.0], &Physics::default(), 1e-3)
            .expect("the plant builds");
        assert_eq!(p.true_positions(), [0.0, 1.0]);
        assert!(p.drives().iter().all(|d| d.limit >= 1.0 && d.kp > 0.0));
    }

    #[test]
    fn the_stepper_plant_of_a_configuration_needs_its_inertias_and_steps_fast_enough() {
        let mut dc = two_joints();
        let plant = |dc: &DeviceConfig| {
            configured_stepper_plant::<2>(dc, [0.0, 1.0], &Physics::default(), true, 1e-3)
        };
        let e = format!("{}", plant(&dc).map(|_| ()).unwrap_err());
        assert!(
            e.contains("--plant stepper needs the arm's link inertias"),
            "{e}"
        );
        give_inertias(&mut dc);
        let mut p = plant(&dc).expect("the plant builds");
        // Each joint rests within a full step of its field (the static lag under
        // gravity), read by its encoder.
        let q = p.read_positions().unwrap();
        let full_step = crate::board::physics::stepper_arm::full_step();
        assert!(
            q[0].abs() < 1e-6 && (f64::from(q[1]) - 1.0).abs() < full_step,
            "{q:?}"
        );
        p.plant_step();
        assert_eq!(SimJoints::true_positions(&p)[0], 0.0);
        for l in dc.model.limits.iter_mut().chain(dc.hard_limits.iter_mut()) {
            l.velocity = 40.0;
        }
        let e = format!("{}", plant(&dc).map(|_| ()).unwrap_err());
        assert!(
            e.contains("--plant stepper: joint 1's velocity limit"),
            "{e}"
        );
    }

    #[test]
    fn without_options_the_joints_are_ideal() {
        assert!(truth_from(&DriveSpec::default(), &SO101ISH, &[])
            .unwrap()
            .is_empty());
        let e = truth_from(
            &DriveSpec {
                switches: Some(vec![1.0]),
                ..DriveSpec::default()
            },
            &SO101ISH,
            &[],
        )
        .unwrap_err();
        assert!(e.contains("--switches needs --steppers"), "{e}");
    }

    #[test]
    fn offsets_directions_and_steppers_are_as_given() {
        let spec = DriveSpec {
            raw_offsets: Some(vec![100, 4000, 7]),
            reversed: Some(vec![2]),
            steppers: vec![3],
            switches: Some(vec![2.5]),
            ..DriveSpec::default()
        };
        let t = truth_from(&spec, &SO101ISH, &[]).unwrap();
        assert_eq!(
            t[0],
            TrueDrive::Encoder {
                offset: 100,
                reversed: false
            }
        );
        assert_eq!(
            t[1],
            TrueDrive::Encoder {
                offset: 4000,
                reversed: true
            }
        );
        assert_eq!(
            t[2],
            TrueDrive::Stepper {
                start: 0,
                reversed: false,
                steps_per_rad: crate::board::sim_drives::NOMINAL_STEPS_PER_RAD,
                switch: 2.5,
                toward_upper: true
            }
        );
    }

    #[test]
    fn a_seed_draws_the_same_hardware_every_time() {
        let spec = DriveSpec {
            seed: Some(42),
            steppers: vec![1],
            ..DriveSpec::default()
        };
        let a = truth_from(&spec, &SO101ISH, &[]).unwrap();
        assert_eq!(a, truth_from(&spec, &SO101ISH, &[]).unwrap());
        let other = truth_from(
            &DriveSpec {
                seed: Some(43),
                ..spec.clone()
            },
            &SO101ISH,
            &[],
        )
        .unwrap();
        assert_ne!(a, other);
        for t in &a[1..] {
            let TrueDrive::Encoder { offset, .. } = t else {
                panic!("{t:?}")
            };
            assert!((0..4096).contains(offset));
        }
        // The default switch: 5 % of the range below the upper limit.
        let TrueDrive::Stepper { switch, start, .. } = a[0] else {
            panic!("{:?}", a[0])
        };
        assert!((switch - (1.9 - 0.05 * 3.8)).abs() < 1e-6);
        assert!((-100_000..=100_000).contains(&start));
    }

    #[test]
    fn a_configured_stepper_keeps_its_gearing_and_switch() {
        let setup = JointSetup {
            drive: DriveCal {
                kind: DriveKind::Stepper,
                id: 0,
                counts_per_unit: 1234.0,
                counts_per_turn: 0,
                reversed: false,
                zero: 0,
            },
            homing: Homing {
                method: HomingMethod::LimitSwitch,
                toward_upper: false,
                switch_position: -1.5,
                ..Homing::NONE
            },
            calibrated: false,
        };
        let spec = DriveSpec {
            steppers: vec![1],
            ..DriveSpec::default()
        };
        let t = truth_from(&spec, &SO101ISH, &[setup]).unwrap();
        assert_eq!(
            t[0],
            TrueDrive::Stepper {
                start: 0,
                reversed: false,
                steps_per_rad: 1234.0,
                switch: -1.5,
                toward_upper: false
            }
        );
    }

    #[test]
    fn bad_drive_options_name_the_joint_and_the_value() {
        let err =
            |spec: DriveSpec, limits: &[(f32, f32)]| truth_from(&spec, limits, &[]).unwrap_err();
        let e = err(
            DriveSpec {
                seed: Some(1),
                ..DriveSpec::default()
            },
            &[(-6.3, 6.3)],
        );
        assert!(
            e.contains("joint 1's range") && e.contains("--steppers 1"),
            "{e}"
        );
        let e = err(
            DriveSpec {
                steppers: vec![4],
                ..DriveSpec::default()
            },
            &SO101ISH,
        );
        assert!(
            e.contains("--steppers names joint 4") && e.contains("1 to 3"),
            "{e}"
        );
        let e = err(
            DriveSpec {
                raw_offsets: Some(vec![1, 2, 4096]),
                ..DriveSpec::default()
            },
            &SO101ISH,
        );
        assert!(e.contains("joint 3 offset 4096"), "{e}");
        let e = err(
            DriveSpec {
                steppers: vec![1],
                ..DriveSpec::default()
            },
            &[(f32::NEG_INFINITY, f32::INFINITY)],
        );
        assert!(e.contains("give it with --switches"), "{e}");
    }
}
