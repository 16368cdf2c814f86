//! `chasles sim`: start an emulated controller, print its port, stop it on Ctrl-C.

use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use chasles_host::client::model_from_chain;
use chasles_host::emulator::{
    self, Emulator, EmulatorError, EmulatorKind, EmulatorOptions, PlantKind, SimDrives, SimPlant,
    SpeedUp,
};
use chasles_host::urdf::{self, UrdfError};
use clap::Args;

use super::device;
use super::model::{model_usage, wire_inertias};
use super::{urdf_usage, ChainArgs, UsageError};

/// Arguments of `chasles sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// The firmware image under QEMU (mps2-an386); needs `qemu-system-arm` and the
    /// image (`cargo xtask firmware`, or CHASLES_QEMU_ELF).
    #[arg(long, conflicts_with = "host")]
    qemu: bool,
    /// The host simulator `chasles-sim` (the default when QEMU is not available).
    #[arg(long)]
    host: bool,
    /// Also make PATH a symbolic link to the port: a restarted emulator with the same
    /// --link is found there again (clients reconnect). Only an earlier emulator's link
    /// (one to a pseudo-terminal) is replaced; anything else at PATH is left alone and
    /// the command fails.
    #[arg(long, value_name = "PATH")]
    link: Option<PathBuf>,
    /// Stop after this many seconds (default: run until Ctrl-C).
    #[arg(long = "for", value_name = "SECONDS")]
    seconds: Option<f64>,
    /// Simulate the arm of this URDF (the chain --base to --tip, 1 to 8 joints) instead
    /// of the built-in UR5-class arm: its limits are the simulated arm's hard limits and
    /// end stops (acceleration and jerk: the upload defaults), its <inertial>s its
    /// inertias. Host simulator only.
    #[arg(long, value_name = "FILE", requires_all = ["base", "tip"], conflicts_with = "qemu")]
    urdf: Option<PathBuf>,
    /// With --urdf: the link whose frame is the chain's base frame.
    #[arg(long, value_name = "LINK", requires = "urdf")]
    base: Option<String>,
    /// With --urdf: the link whose frame is the tool frame.
    #[arg(long, value_name = "LINK", requires = "urdf")]
    tip: Option<String>,
    /// Physical drives: each joint's absolute-encoder count at true position 0
    /// (0..4095, one per joint; a stepper's is not used). The firmware is configured
    /// with the nominal zero 2048 and must be calibrated.
    #[arg(
        long,
        value_name = "A,B,..",
        value_delimiter = ',',
        conflicts_with = "qemu"
    )]
    raw_offsets: Option<Vec<i32>>,
    /// Physical drives: these joints (q1 = 1) count against the joint.
    #[arg(
        long,
        value_name = "J,J",
        value_delimiter = ',',
        conflicts_with = "qemu"
    )]
    reversed: Option<Vec<usize>>,
    /// Physical drives: draw the encoder offsets (0..4095), the directions and the
    /// steppers' start counts that the other options leave open.
    #[arg(long, value_name = "S", conflicts_with = "qemu")]
    seed: Option<u64>,
    /// Physical drives: these joints (q1 = 1) are steppers with a home switch (the
    /// others are absolute encoders).
    #[arg(
        long,
        value_name = "J,J",
        value_delimiter = ',',
        conflicts_with = "qemu"
    )]
    steppers: Option<Vec<usize>>,
    /// The steppers' switch positions (rad or m), in --steppers order; default 5 % of
    /// each joint's range below its upper limit.
    #[arg(
        long,
        value_name = "P,P",
        value_delimiter = ',',
        allow_hyphen_values = true,
        requires = "steppers"
    )]
    switches: Option<Vec<f32>>,
    /// Write the arm's true joint positions to FILE as CSV (t,q1..qN, every 10 ms,
    /// flushed line by line).
    #[arg(long, value_name = "FILE", conflicts_with = "qemu")]
    truth: Option<PathBuf>,
    /// The configuration flash: FILE (created if absent). The simulator boots from the
    /// configuration saved there, or unconfigured (every motion refused until it is
    /// commissioned and `chasles config save`d), as a board with flash does. Without
    /// it the simulator runs on its built-in configuration. (The QEMU image's flash is
    /// `chasles-flash.bin` in QEMU's working directory.)
    #[arg(long, value_name = "FILE", conflicts_with = "qemu")]
    flash: Option<PathBuf>,
    /// The simulated plant: `ideal` (default) integrates the commanded velocities;
    /// `torque` is the rigid-body arm (its URDF inertias; the built-in arm's are the
    /// UR5's) with gravity, friction and end stops, each joint on a current-controlled
    /// drive fed by the firmware's torque feed-forward; `servo` is the --urdf arm on
    /// STS3215 bus servos (their own position loop, torque-speed curve, backlash) on an
    /// emulated 1 Mbaud bus, read and driven by the firmware's Feetech driver;
    /// `stepper` is the --urdf arm on NEMA 17 steppers (10:1 gear, pull-out torque
    /// falling with speed, steps lost past it) driven by the firmware's step generator
    /// and stepper driver, open loop unless --stepper-encoder. Host simulator only.
    #[arg(long, value_name = "PLANT", value_enum, conflicts_with = "qemu")]
    plant: Option<PlantArg>,
    /// With --plant torque or servo: a payload point mass at the tool (kg).
    #[arg(long, value_name = "KG", requires = "plant")]
    payload: Option<f64>,
    /// With --plant torque or servo: gravity on (default) or off.
    #[arg(long, value_name = "on|off", value_parser = ["on", "off"], requires = "plant")]
    gravity: Option<String>,
    /// Run simulated time K times real time, or `max` (as fast as the host can).
    /// Every control tick runs whatever the speed; --for stays wall-clock time.
    #[arg(long, value_name = "K|max", conflicts_with = "qemu")]
    speed_up: Option<String>,
    /// With --plant torque or servo: a stiff obstacle on joint J (q1 = 1) at POS (rad
    /// or m), met when the joint moves onto it; repeatable.
    #[arg(
        long,
        value_name = "J:POS",
        allow_hyphen_values = true,
        requires = "plant"
    )]
    obstacle: Vec<String>,
    /// With --plant torque or servo: from T seconds of simulated time on, the drives
    /// (the servos' torque limit) have the fraction F (0..1) of their torque.
    #[arg(long, value_name = "T:F", requires = "plant")]
    brownout: Option<String>,
    /// With --plant torque: Gaussian reading noise of this standard deviation (rad or
    /// m) on every joint, seeded (--fault-seed: the same noise every run).
    #[arg(long, value_name = "RAD", requires = "plant")]
    encoder_noise: Option<f64>,
    /// With --plant servo: joint J's servo (bus id J) stops answering from T seconds of
    /// simulated time on; repeatable.
    #[arg(long, value_name = "J:T", requires = "plant")]
    unplug: Vec<String>,
    /// With --plant servo: the fraction F (0..1) of the servos' replies corrupted on
    /// the line (a flipped byte, a bad checksum), seeded (--fault-seed).
    #[arg(long, value_name = "F", requires = "plant")]
    bus_corruption: Option<f64>,
    /// The seed of --encoder-noise and --bus-corruption (default: a fixed one, the same
    /// faults every run).
    #[arg(long, value_name = "S", requires = "plant")]
    fault_seed: Option<u64>,
    /// With --plant stepper: an encoder (4000 counts a motor turn) on every joint, read
    /// by the driver, which faults (SensorFault) when the steps and the encoder part:
    /// lost steps. Without it the steppers run open loop and lost steps go unseen.
    #[arg(long, requires = "plant")]
    stepper_encoder: bool,
}

/// `--plant`'s values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PlantArg {
    Ideal,
    Torque,
    Servo,
    Stepper,
}

impl PlantArg {
    /// The library's plant.
    pub fn kind(self) -> PlantKind {
        match self {
            Self::Ideal => PlantKind::Ideal,
            Self::Torque => PlantKind::Torque,
            Self::Servo => PlantKind::Servo,
            Self::Stepper => PlantKind::Stepper,
        }
    }
}

/// `A:B` as two numbers.
fn pair(s: &str) -> Option<(f64, f64)> {
    let (a, b) = s.split_once(':')?;
    let (a, b) = (a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?);
    (a.is_finite() && b.is_finite()).then_some((a, b))
}

/// The physical plant's options checked against the plant: a usage error naming
/// the options and the plant to add.
pub(super) fn check_plant(p: &SimPlant) -> Result<(), UsageError> {
    let physical = p.payload_kg.is_some()
        || p.gravity.is_some()
        || !p.obstacles.is_empty()
        || p.brownout.is_some()
        || p.encoder_noise.is_some()
        || !p.unplug.is_empty()
        || p.bus_corruption.is_some()
        || p.fault_seed.is_some();
    if physical && p.kind == PlantKind::Ideal {
        return Err(UsageError::new(
            "--payload, --gravity, --obstacle, --brownout, --encoder-noise, --unplug, --bus-corruption and --fault-seed model a physical arm, and the plant is ideal",
            "add --plant torque, servo or stepper",
        ));
    }
    if p.kind != PlantKind::Servo && (!p.unplug.is_empty() || p.bus_corruption.is_some()) {
        return Err(UsageError::new(
            "--unplug and --bus-corruption are faults of the servo bus",
            "add --plant servo",
        ));
    }
    if p.stepper_encoder && p.kind != PlantKind::Stepper {
        return Err(UsageError::new(
            "--stepper-encoder puts an encoder on the stepper plant's joints",
            "add --plant stepper",
        ));
    }
    if p.kind == PlantKind::Stepper && p.encoder_noise.is_some() {
        return Err(UsageError::new(
            "--encoder-noise models the torque plant's joint sensors, and a stepper's encoder (--stepper-encoder) counts quadrature edges",
            "drop it, or use --plant torque",
        ));
    }
    if p.kind == PlantKind::Servo && p.encoder_noise.is_some() {
        return Err(UsageError::new(
            "--encoder-noise models the torque plant's joint sensors, and a servo reads its own 12-bit encoder",
            "drop it, or use --plant torque",
        ));
    }
    Ok(())
}

impl SimArgs {
    /// The plant options, checked.
    fn plant(&self) -> Result<SimPlant> {
        let mut p = SimPlant {
            kind: self.plant.map_or(PlantKind::Ideal, PlantArg::kind),
            ..SimPlant::default()
        };
        if let Some(m) = self.payload {
            if !(m.is_finite() && m >= 0.0) {
                return Err(UsageError::new(
                    format!("--payload {m} is not a mass"),
                    "give kilograms >= 0, e.g. --payload 0.5",
                )
                .into());
            }
            p.payload_kg = Some(m);
        }
        p.gravity = self.gravity.as_deref().map(|g| g == "on");
        p.speed_up = match self.speed_up.as_deref() {
            None => None,
            Some("max") => Some(SpeedUp::Max),
            Some(k) => match k.parse::<f64>() {
                Ok(k) if k.is_finite() && k > 0.0 => Some(SpeedUp::Factor(k)),
                _ => {
                    return Err(UsageError::new(
                        format!("--speed-up {k} is not a positive factor"),
                        "give e.g. --speed-up 10, or --speed-up max",
                    )
                    .into())
                }
            },
        };
        for o in &self.obstacle {
            let (j, x) = pair(o)
                .filter(|(j, _)| *j >= 1.0 && j.fract() == 0.0)
                .ok_or_else(|| {
                    UsageError::new(
                        format!("--obstacle {o} is not JOINT:POSITION"),
                        "give a joint from 1 and a position, e.g. --obstacle 2:-0.5",
                    )
                })?;
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            p.obstacles.push((j as usize, x));
        }
        if let Some(b) = &self.brownout {
            let (t, f) = pair(b)
                .filter(|(t, f)| *t >= 0.0 && (0.0..=1.0).contains(f))
                .ok_or_else(|| {
                    UsageError::new(
                        format!("--brownout {b} is not TIME:FRACTION"),
                        "give seconds >= 0 and a fraction in 0..1, e.g. --brownout 2.5:0.3",
                    )
                })?;
            p.brownout = Some((t, f));
        }
        if let Some(n) = self.encoder_noise {
            if !(n.is_finite() && n >= 0.0) {
                return Err(UsageError::new(
                    format!("--encoder-noise {n} is not a standard deviation"),
                    "give rad (or m) >= 0, e.g. --encoder-noise 0.001",
                )
                .into());
            }
            p.encoder_noise = Some(n);
        }
        for u in &self.unplug {
            let (j, t) = pair(u)
                .filter(|(j, t)| *j >= 1.0 && j.fract() == 0.0 && *t >= 0.0)
                .ok_or_else(|| {
                    UsageError::new(
                        format!("--unplug {u} is not JOINT:TIME"),
                        "give a joint from 1 and seconds >= 0, e.g. --unplug 3:2.5",
                    )
                })?;
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            p.unplug.push((j as usize, t));
        }
        if let Some(f) = self.bus_corruption {
            if !(0.0..=1.0).contains(&f) {
                return Err(UsageError::new(
                    format!("--bus-corruption {f} is not a fraction"),
                    "give 0..1, e.g. --bus-corruption 0.01",
                )
                .into());
            }
            p.bus_corruption = Some(f);
        }
        p.fault_seed = self.fault_seed;
        p.stepper_encoder = self.stepper_encoder;
        check_plant(&p)?;
        Ok(p)
    }

    fn drives(&self) -> SimDrives {
        let mut d = SimDrives::default();
        d.raw_offsets.clone_from(&self.raw_offsets);
        d.reversed.clone_from(&self.reversed);
        d.seed = self.seed;
        d.steppers = self.steppers.clone().unwrap_or_default();
        d.switches.clone_from(&self.switches);
        d.truth.clone_from(&self.truth);
        d
    }
}

/// A file removed when dropped.
pub(super) struct TempFile(pub(super) PathBuf);

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// The configuration of the arm `--urdf --base --tip` with the drives `drives`,
/// written to a temporary file for `chasles-sim --arm`.
pub(super) fn arm_file(chain: &ChainArgs, drives: &SimDrives) -> Result<TempFile> {
    let arm = chain.load()?;
    let dynamics = match urdf::load_dynamics(&chain.urdf, &chain.base, &chain.tip) {
        Ok(d) => Some(d),
        Err(UrdfError::NoInertia { .. }) => None,
        Err(e) => return Err(urdf_usage(&e).into()),
    };
    for w in dynamics.iter().flat_map(|d| &d.warnings) {
        eprintln!("chasles: warning: {w}");
    }
    let inertias = dynamics.as_ref().map(wire_inertias).unwrap_or_default();
    let model =
        model_from_chain(&arm.chain).map_err(|e| model_usage(e, chain, &arm.joint_names))?;
    let dc = emulator::sim_arm_config(&model, &inertias, drives)
        .map_err(|e| UsageError::new(e.to_string(), e.todo()))?;
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let path = std::env::temp_dir().join(format!(
        "chasles-sim-arm-{}-{nanos}.bin",
        std::process::id()
    ));
    let file = TempFile(path);
    emulator::write_arm_config(&dc, &file.0)
        .with_context(|| format!("writing the arm's configuration to {}", file.0.display()))?;
    Ok(file)
}

/// The emulator options of `--qemu` / `--host` / neither.
pub fn emulator_options(qemu: bool, host: bool) -> EmulatorOptions {
    let mut o = EmulatorOptions::default();
    o.kind = if qemu {
        Some(EmulatorKind::Qemu)
    } else if host {
        Some(EmulatorKind::Host)
    } else {
        None
    };
    o
}

pub fn run(args: &SimArgs) -> Result<()> {
    let limit = match args.seconds {
        Some(s) if !(s.is_finite() && s > 0.0) => {
            return Err(UsageError::new(
                format!("--for {s} is not a duration"),
                "give a number of seconds, e.g. --for 60",
            )
            .into())
        }
        s => s.map(Duration::from_secs_f64),
    };
    let drives = args.drives();
    let plant = args.plant()?;
    let chain = match (&args.urdf, &args.base, &args.tip) {
        (Some(urdf), Some(base), Some(tip)) => Some(ChainArgs {
            urdf: urdf.clone(),
            base: base.clone(),
            tip: tip.clone(),
        }),
        _ => None,
    };
    if plant.kind == PlantKind::Servo && chain.is_none() {
        return Err(UsageError::new(
            "--plant servo needs an arm STS3215 servos can carry, and the built-in arm is the UR5-class one",
            "give the arm with --urdf, e.g. --urdf so101.urdf --base base_link --tip gripper_frame_link",
        )
        .into());
    }
    if plant.kind == PlantKind::Stepper && chain.is_none() {
        return Err(UsageError::new(
            "--plant stepper needs an arm geared NEMA 17 steppers (4.5 N·m) can carry, and the built-in arm is the UR5-class one",
            "give the arm with --urdf, e.g. --urdf so101.urdf --base base_link --tip gripper_frame_link",
        )
        .into());
    }
    if plant.kind == PlantKind::Stepper && drives.physical() {
        return Err(UsageError::new(
            "--plant stepper: the joints are steppers counted from where they start, so --raw-offsets, --reversed, --seed and --steppers do not apply",
            "drop them, or use --plant ideal or torque",
        )
        .into());
    }
    if plant.kind == PlantKind::Servo && drives.physical() {
        return Err(UsageError::new(
            "--plant servo: the joints are STS3215 servos at their nominal zero, so --raw-offsets, --reversed, --seed and --steppers do not apply",
            "drop them, or use --plant ideal or torque",
        )
        .into());
    }
    let arm = chain.as_ref().map(|c| arm_file(c, &drives)).transpose()?;
    let stop = device::interrupted();
    // An arm of its own or physical drives: the host simulator, which takes them.
    let host = args.host
        || arm.is_some()
        || drives.physical()
        || drives.truth.is_some()
        || args.flash.is_some()
        || !plant.is_default();
    let mut opts = emulator_options(args.qemu, host);
    opts.link.clone_from(&args.link);
    if let Some(f) = &args.flash {
        opts.sim_args.push("--flash".into());
        opts.sim_args.push(f.clone().into_os_string());
    }
    if let Some(f) = &arm {
        opts.sim_args.push("--arm".into());
        opts.sim_args.push(f.0.clone().into_os_string());
    }
    opts.sim_args.extend(drives.args());
    opts.plant = plant;
    let mut emu = match Emulator::start(&opts) {
        Ok(e) => e,
        // The simulator refused its arguments (ours, passed through): the user's to fix.
        Err(EmulatorError::Exited {
            kind: EmulatorKind::Host,
            code: Some(2),
            output,
            ..
        }) => {
            let said = output
                .lines()
                .find_map(|l| l.strip_prefix("chasles-sim: error: "))
                .unwrap_or("the simulator refused its arguments");
            let (what, todo) = said.split_once("; ").unwrap_or((
                said,
                "fix the drive options (`chasles sim --help` lists them)",
            ));
            return Err(UsageError::new(what, todo).into());
        }
        Err(e) => return Err(e.into()),
    };
    // The simulator has read its configuration before announcing its port.
    drop(arm);
    if emu.kind() == EmulatorKind::Host {
        for line in emu.preamble().lines().filter(|l| !l.trim().is_empty()) {
            eprintln!("{line}");
        }
    }
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "{}", emu.port())?;
        out.flush()?;
    }
    eprintln!(
        "chasles: {} (pid {}) serving {}{}; Ctrl-C stops it",
        emu.kind(),
        emu.pid(),
        emu.port(),
        args.link
            .as_ref()
            .map(|l| format!(" (also at {})", l.display()))
            .unwrap_or_default()
    );
    let start = Instant::now();
    loop {
        if device::was_interrupted(&stop) || limit.is_some_and(|l| start.elapsed() >= l) {
            break;
        }
        if let Some(st) = emu.exited() {
            bail!("the {} exited by itself ({st})", emu.kind());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let kind = emu.kind();
    emu.stop();
    eprintln!("chasles: {kind} stopped");
    Ok(())
}
