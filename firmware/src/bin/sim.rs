//! `chasles-sim`: the controller on the host behind a pseudo-terminal.
//!
//! ```text
//! chasles-sim [--exit-on-eof] [--run-for SECONDS] [--arm FILE]
//!             [--raw-offsets A,B,..] [--reversed J,J] [--seed S]
//!             [--steppers J,J] [--switches P,P] [--truth FILE] [--flash FILE]
//!             [--plant ideal|torque|servo|stepper] [--stepper-encoder]
//!             [--payload KG] [--gravity on|off]
//!             [--speed-up K|max] [--obstacle J:POS] [--brownout T:FRACTION]
//!             [--encoder-noise RAD] [--unplug J:T] [--bus-corruption FRACTION]
//!             [--fault-seed S]
//! ```
//! Prints `chasles-sim: listening on /dev/pts/N`, then runs the 1 kHz loop.

use std::process::ExitCode;
use std::time::Duration;

use chasles_firmware::board::physics::torque_arm::Brownout;
use chasles_firmware::board::sim::{self, DriveSpec};
use chasles_firmware::model;
use chasles_firmware::wire::DeviceConfig;

const USAGE: &str = "usage: chasles-sim [--exit-on-eof] [--run-for SECONDS] [--arm FILE]
                   [--raw-offsets A,B,..] [--reversed J,J] [--seed S]
                   [--steppers J,J] [--switches P,P] [--truth FILE] [--flash FILE]
                   [--plant ideal|torque|servo|stepper] [--stepper-encoder]
                   [--payload KG] [--gravity on|off]
                   [--speed-up K|max] [--obstacle J:POS] [--brownout T:FRACTION]
                   [--encoder-noise RAD] [--unplug J:T] [--bus-corruption FRACTION]
                   [--fault-seed S]

Runs the chasles arm controller (built-in UR5-class model, or the arm of a device
configuration) on simulated joints at 1 kHz and serves its wire protocol on a new
pseudo-terminal, whose path it prints. Time is simulated: every control tick runs
(its control step, then its plant step), paced to real time when the host keeps up
and slower when it does not.

  --exit-on-eof        exit when standard input is closed (for a supervising process)
  --run-for SECONDS    exit after this long
  --arm FILE           the arm: a device configuration record (postcard, as
                       `chasles sim --urdf` writes): model, hard limits (the plant's end
                       stops), inertias, joint setups, gains; 1 to 8 joints
  --raw-offsets A,..   physical drives: each joint's encoder count at true position 0
                       (0..4095, one per joint)
  --reversed J,..      physical drives: these joints (1-based, q1..) count backwards
  --seed S             physical drives: draw the offsets, directions and stepper start
                       counts the other options leave open
  --steppers J,..      physical drives: these joints are steppers with a home switch
  --switches P,..      the steppers' switch positions (rad or m; default: the arm's
                       configured homing, else 5 % of the range below the upper limit)
  --truth FILE         write the true joint positions as CSV (t,q1..qN) every 10 ticks
                       (10 ms), flushed line by line
  --flash FILE         the configuration flash (created if absent): boot from the
                       configuration saved there, or unconfigured (every motion refused
                       until commissioned and saved); `chasles config save` writes it.
                       Without it the simulator runs on its built-in configuration.
  --plant PLANT        the plant: `ideal` (default) integrates the commanded velocities;
                       `torque` is the rigid-body arm (its inertias; the built-in arm's
                       are the UR5's) with gravity, friction and spring-damper end stops,
                       each joint on a current-controlled drive (PD on the commanded
                       velocity plus the firmware's torque feed-forward, saturating);
                       `servo` is the same arm (--arm only, with inertias, every joint
                       less than a turn) on STS3215 bus servos (their own position loop,
                       torque-speed curve, deadband, backlash, 12-bit encoder) on an
                       emulated 1 Mbaud bus, read and driven by the firmware's Feetech
                       driver (one SYNC READ and one SYNC WRITE a tick); `stepper` is
                       the same arm (--arm only, with inertias) on NEMA 17 steppers
                       (0.45 N·m, 8 microsteps, 10:1 gear; pull-out torque falling with
                       speed, steps lost past it) driven by the firmware's step
                       generator at 200 kHz and its stepper driver, open loop
  --stepper-encoder    stepper plant: a 4000-count encoder on every motor, read by the
                       driver, which faults (SensorFault) on lost steps
  --payload KG         physical plant: a point mass at the tool (default 0)
  --gravity on|off     physical plant: gravity (default on)
  --speed-up K|max     run simulated time K times real time, or as fast as possible
                       (default 1); --run-for stays wall-clock time
  --obstacle J:POS     physical plant: a stiff obstacle on joint J (1-based) at POS
                       (rad or m), met when the joint moves onto it; repeatable
  --brownout T:F       physical plant: from T s of simulated time on, the drives
                       (the servos' torque limit register, the steppers' current) have
                       the fraction F (0..1) of their torque
  --encoder-noise RAD  torque plant: Gaussian reading noise of this standard deviation
                       on every joint
  --unplug J:T         servo plant: joint J's servo (bus id J) stops answering from T s
                       of simulated time on; repeatable
  --bus-corruption F   servo plant: the fraction F (0..1) of the servos' replies
                       corrupted on the line (a flipped byte: a bad checksum)
  --fault-seed S       the seed of the encoder noise and of the bus corruption (default
                       0x5EED: the same faults every run)

Without any of the physical-drive options the joints are ideal (read as joint units).
With any, the joints not named by --steppers are 4096-count absolute encoders.
";

/// The encoder noise's seed: the same noise every run.
const NOISE_SEED: u64 = 0x5EED;

/// `A:B` as two numbers.
fn pair(s: &str) -> Option<(f64, f64)> {
    let (a, b) = s.split_once(':')?;
    let (a, b) = (a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?);
    (a.is_finite() && b.is_finite()).then_some((a, b))
}

/// A usage error (exit 2) or a runtime error (exit 1).
enum Failure {
    Usage(String),
    Runtime(String),
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(Failure::Usage(e)) => {
            eprintln!("chasles-sim: error: {e}");
            ExitCode::from(2)
        }
        Err(Failure::Runtime(e)) => {
            eprintln!("chasles-sim: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn list<T: std::str::FromStr>(flag: &str, s: &str, ex: &str) -> Result<Vec<T>, Failure>
where
    T::Err: std::fmt::Display,
{
    s.split(',')
        .map(|x| {
            x.trim().parse::<T>().map_err(|e| {
                Failure::Usage(format!(
                    "{flag} {s}: `{x}` is not a number ({e}); give a comma-separated list, e.g. {flag} {ex}"
                ))
            })
        })
        .collect()
}

fn run() -> Result<ExitCode, Failure> {
    let mut opts = sim::Options::default();
    let mut spec = DriveSpec::default();
    let mut arm: Option<String> = None;
    let mut obstacles: Vec<String> = Vec::new();
    let mut unplugs: Vec<String> = Vec::new();
    let mut fault_seed = NOISE_SEED;
    let mut args = std::env::args().skip(1);
    let usage = |m: String| Failure::Usage(m);
    while let Some(a) = args.next() {
        let mut value = |what: &str| {
            args.next()
                .ok_or_else(|| usage(format!("{a} needs {what}\n\n{USAGE}")))
        };
        match a.as_str() {
            "--exit-on-eof" => opts.exit_on_stdin_eof = true,
            "--run-for" => {
                let s = value("SECONDS")?;
                let secs: f64 = s
                    .parse()
                    .map_err(|e| usage(format!("--run-for {s}: {e}")))?;
                if !(secs.is_finite() && secs >= 0.0) {
                    return Err(usage(format!("--run-for {s}: not a duration")));
                }
                opts.run_for = Some(Duration::from_secs_f64(secs));
            }
            "--arm" => arm = Some(value("FILE")?),
            "--raw-offsets" => {
                spec.raw_offsets = Some(list("--raw-offsets", &value("A,B,..")?, "100,4000,2048")?);
            }
            "--reversed" => spec.reversed = Some(list("--reversed", &value("J,J")?, "1,3")?),
            "--seed" => {
                let s = value("S")?;
                spec.seed = Some(s.parse().map_err(|e| {
                    usage(format!(
                        "--seed {s}: {e}; give an unsigned integer, e.g. --seed 7"
                    ))
                })?);
            }
            "--steppers" => spec.steppers = list("--steppers", &value("J,J")?, "1,2")?,
            "--switches" => spec.switches = Some(list("--switches", &value("P,P")?, "1.5,0.8")?),
            "--truth" => opts.truth_file = Some(value("FILE")?.into()),
            "--flash" => opts.flash = Some(value("FILE")?.into()),
            "--plant" => {
                opts.plant = value("ideal|torque|servo|stepper")?
                    .parse()
                    .map_err(usage)?;
            }
            "--stepper-encoder" => opts.stepper_encoder = true,
            "--unplug" => unplugs.push(value("J:T")?),
            "--bus-corruption" => {
                let s = value("FRACTION")?;
                opts.physics.bus_corruption = match s.parse::<f64>() {
                    Ok(f) if (0.0..=1.0).contains(&f) => f,
                    _ => {
                        return Err(usage(format!(
                            "--bus-corruption {s} is not a fraction; give 0..1, e.g. --bus-corruption 0.01"
                        )))
                    }
                };
            }
            "--fault-seed" => {
                let s = value("S")?;
                fault_seed = s.parse().map_err(|e| {
                    usage(format!(
                        "--fault-seed {s}: {e}; give an unsigned integer, e.g. --fault-seed 7"
                    ))
                })?;
            }
            "--payload" => {
                let s = value("KG")?;
                opts.physics.payload_kg = match s.parse::<f64>() {
                    Ok(m) if m.is_finite() && m >= 0.0 => m,
                    _ => {
                        return Err(usage(format!(
                            "--payload {s} is not a mass; give kilograms >= 0, e.g. --payload 0.5"
                        )))
                    }
                };
            }
            "--gravity" => {
                opts.physics.gravity = match value("on|off")?.as_str() {
                    "on" => true,
                    "off" => false,
                    other => {
                        return Err(usage(format!(
                            "--gravity {other}: give --gravity on or --gravity off"
                        )))
                    }
                };
            }
            "--speed-up" => opts.speed_up = value("K|max")?.parse().map_err(usage)?,
            "--obstacle" => obstacles.push(value("J:POS")?),
            "--brownout" => {
                let s = value("T:FRACTION")?;
                let (t, f) = pair(&s).filter(|(t, f)| *t >= 0.0 && (0.0..=1.0).contains(f)).ok_or_else(|| {
                    usage(format!(
                        "--brownout {s} is not TIME:FRACTION; give seconds >= 0 and a fraction in 0..1, e.g. --brownout 2.5:0.3"
                    ))
                })?;
                opts.physics.faults.brownout = Some(Brownout { at: t, fraction: f });
            }
            "--encoder-noise" => {
                let s = value("RAD")?;
                opts.physics.faults.encoder_noise = match s.parse::<f64>() {
                    Ok(x) if x.is_finite() && x >= 0.0 => Some(x),
                    _ => {
                        return Err(usage(format!(
                            "--encoder-noise {s} is not a standard deviation; give rad (or m) >= 0, e.g. --encoder-noise 0.001"
                        )))
                    }
                };
            }
            "-h" | "--help" => {
                print!("{USAGE}");
                return Ok(ExitCode::SUCCESS);
            }
            other => return Err(usage(format!("unknown argument `{other}`\n\n{USAGE}"))),
        }
    }
    if let Some(path) = &arm {
        let bytes = std::fs::read(path)
            .map_err(|e| Failure::Runtime(format!("cannot read --arm {path}: {e}")))?;
        let dc = DeviceConfig::decode(&bytes).map_err(|e| {
            Failure::Runtime(format!(
                "--arm {path}: {e}; write it with `chasles sim --urdf` (or DeviceConfig::encode)"
            ))
        })?;
        opts.arm = Some(dc);
    }
    let (limits, setups): (Vec<(f32, f32)>, Vec<_>) = match &opts.arm {
        Some(dc) => (
            dc.hard_limits.iter().map(|l| (l.lower, l.upper)).collect(),
            dc.joints.to_vec(),
        ),
        None => (
            model::ur5()
                .map_err(|e| Failure::Runtime(format!("the built-in model: {e:?}")))?
                .limits()
                .iter()
                .map(|l| (l.lower, l.upper))
                .collect(),
            Vec::new(),
        ),
    };
    opts.truth = sim::truth_from(&spec, &limits, &setups).map_err(Failure::Usage)?;
    for o in &obstacles {
        let bad = || {
            Failure::Usage(format!(
                "--obstacle {o} is not JOINT:POSITION for a joint 1 to {}; give e.g. --obstacle 2:-0.5",
                limits.len()
            ))
        };
        let (j, p) = o.split_once(':').ok_or_else(bad)?;
        let j: usize = j.trim().parse().map_err(|_| bad())?;
        let p: f64 = p.trim().parse().map_err(|_| bad())?;
        if !(1..=limits.len()).contains(&j) || !p.is_finite() {
            return Err(bad());
        }
        opts.physics.faults.obstacles.push((j - 1, p));
    }
    for u in &unplugs {
        let bad = || {
            Failure::Usage(format!(
                "--unplug {u} is not JOINT:TIME for a joint 1 to {}; give e.g. --unplug 3:2.5 (joint 3's servo silent from 2.5 s)",
                limits.len()
            ))
        };
        let (j, t) = u.split_once(':').ok_or_else(bad)?;
        let j: usize = j.trim().parse().map_err(|_| bad())?;
        let t: f64 = t.trim().parse().map_err(|_| bad())?;
        if !((1..=limits.len()).contains(&j) && t.is_finite() && t >= 0.0) {
            return Err(bad());
        }
        opts.physics.unplug.push((j - 1, t));
    }
    if opts.physics.faults.encoder_noise.is_some() || opts.physics.bus_corruption > 0.0 {
        opts.physics.faults.seed = fault_seed;
    }
    if opts.plant == sim::PlantKind::Ideal && opts.physics != sim::Physics::default() {
        return Err(Failure::Usage(
            "--payload, --gravity, --obstacle, --brownout, --encoder-noise, --unplug and --bus-corruption model a physical arm, and the plant is ideal; add --plant torque, servo or stepper".into(),
        ));
    }
    if opts.plant != sim::PlantKind::Servo
        && (!opts.physics.unplug.is_empty() || opts.physics.bus_corruption > 0.0)
    {
        return Err(Failure::Usage(
            "--unplug and --bus-corruption are faults of the servo bus; add --plant servo".into(),
        ));
    }
    if opts.stepper_encoder && opts.plant != sim::PlantKind::Stepper {
        return Err(Failure::Usage(
            "--stepper-encoder puts an encoder on the stepper plant's joints; add --plant stepper"
                .into(),
        ));
    }
    sim::run(&opts).map_err(|e| Failure::Runtime(e.to_string()))?;
    Ok(ExitCode::SUCCESS)
}
