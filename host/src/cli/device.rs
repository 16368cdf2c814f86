//! What the device subcommands share: choosing and connecting to the port, Ctrl-C,
//! and the state as text and JSON.

use std::fmt::Write as _;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use anyhow::{Context, Result};
use chasles_core::so3;
use chasles_host::client::{Client, ClientConfig, ClientError};
use chasles_host::text::{self, JointNames};
use chasles_host::UrdfChain;
use chasles_wire::{Info, Telemetry, WirePose};
use clap::Args;
use serde_json::{json, Value};

use super::UsageError;

/// Which device, and how patiently to talk to it.
#[derive(Debug, Args)]
pub struct DeviceArgs {
    /// Serial port or pseudo-terminal of the controller (`chasles sim` prints one).
    #[arg(long, env = "CHASLES_PORT", value_name = "PATH")]
    pub port: Option<String>,
    /// How long one request waits for its reply, in milliseconds.
    #[arg(long, value_name = "MS", default_value_t = 200)]
    pub reply_timeout: u64,
    /// How many times a request is sent again when no reply comes (with its sequence
    /// number: the device runs it once). Every retry must go out within the protocol's
    /// retry window: retries x reply timeout below 1500 ms.
    #[arg(long, value_name = "N", default_value_t = 2)]
    pub retries: u32,
    /// How long to keep pinging the device on connect, in seconds.
    #[arg(long, value_name = "SECONDS", default_value_t = 5.0)]
    pub connect_timeout: f64,
    /// Long-running commands (state --watch, record): how long to try reconnecting
    /// when the device goes away, in seconds.
    #[arg(long, value_name = "SECONDS", default_value_t = 5.0)]
    pub reconnect_timeout: f64,
}

/// `--flag SECONDS`: a finite, non-negative duration.
fn check_seconds(flag: &str, seconds: f64) -> Result<(), UsageError> {
    if seconds.is_finite() && seconds >= 0.0 {
        return Ok(());
    }
    Err(UsageError::new(
        format!("--{flag} {seconds} is not a duration"),
        format!("give a number of seconds, e.g. --{flag} 5"),
    ))
}

/// `--reply-timeout MS --retries N`: the last retry goes `N x MS` after the first copy,
/// which must be within the protocol's retry window (a later copy would be refused, or
/// worse, taken for a new request).
fn check_retry_window(reply_timeout_ms: u64, retries: u32) -> Result<(), UsageError> {
    let window = u64::from(chasles_wire::RETRY_WINDOW_MS);
    let last = reply_timeout_ms.saturating_mul(u64::from(retries));
    if last < window {
        return Ok(());
    }
    let fits = window.saturating_sub(1) / reply_timeout_ms.max(1);
    let longest = window.saturating_sub(1) / u64::from(retries.max(1));
    Err(UsageError::new(
        format!(
            "--reply-timeout {reply_timeout_ms} with --retries {retries} sends the last retry {last} ms after the first copy, past the {window} ms retry window"
        ),
        format!(
            "give --retries {fits} or fewer, or a --reply-timeout of at most {longest} ms"
        ),
    ))
}

impl DeviceArgs {
    /// The port, or a usage error saying how to give one.
    pub fn port(&self) -> Result<&str, UsageError> {
        match self.port.as_deref() {
            Some(p) if !p.trim().is_empty() => Ok(p),
            _ => Err(UsageError::new(
                "no device port given",
                "pass --port PATH or set CHASLES_PORT (`chasles ports` lists serial ports, `chasles sim` starts an emulated controller and prints its port)",
            )),
        }
    }

    /// The client settings these arguments ask for.
    pub fn config(&self) -> Result<ClientConfig, UsageError> {
        check_seconds("connect-timeout", self.connect_timeout)?;
        check_seconds("reconnect-timeout", self.reconnect_timeout)?;
        if self.reply_timeout == 0 {
            return Err(UsageError::new(
                "--reply-timeout is 0",
                "give a number of milliseconds, e.g. --reply-timeout 200",
            ));
        }
        check_retry_window(self.reply_timeout, self.retries)?;
        let mut cfg = ClientConfig::default();
        cfg.reply_timeout = Duration::from_millis(self.reply_timeout);
        cfg.retries = self.retries;
        cfg.connect_timeout = Duration::from_secs_f64(self.connect_timeout);
        Ok(cfg)
    }

    /// How long to try reconnecting after the device went away.
    pub fn reconnect_window(&self) -> Duration {
        Duration::from_secs_f64(self.reconnect_timeout.clamp(0.0, 3600.0))
    }

    /// Connects to the device.
    pub fn connect(&self) -> Result<Client> {
        let port = self.port()?;
        let cfg = self.config()?;
        Client::connect_with(port, cfg).with_context(|| format!("connecting to {port}"))
    }
}

/// The chain the device holds as an arm to solve on (joints named `q1`…, or `names`
/// when given), and the arm's joints now.
///
/// # Errors
/// A link error, or a device model that is not a chain.
pub fn device_arm(client: &mut Client, names: Option<&[String]>) -> Result<(UrdfChain, Vec<f64>)> {
    let (mut arm, now) = client.device_arm().map_err(|e| match e {
        ClientError::BadModel { error } => anyhow::anyhow!(
            "the device's model is not a chain ({error:?}); upload one with `chasles model upload`"
        ),
        e => e.into(),
    })?;
    if let Some(n) = names {
        arm.joint_names = n.to_vec();
    }
    Ok((arm, now))
}

/// Runs `f` on Ctrl-C / SIGTERM from now on; the flag it sets. Installed once per
/// process (the handler is process-wide).
pub fn interrupted() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        // If a handler cannot be installed, Ctrl-C simply ends the process.
        let _ = ctrlc::set_handler(move || f.store(true, Ordering::SeqCst));
        flag
    })
    .clone()
}

/// True once Ctrl-C was pressed.
pub fn was_interrupted(flag: &AtomicBool) -> bool {
    flag.load(Ordering::SeqCst)
}

pub use chasles_host::client::flag_names;

/// Translation and roll-pitch-yaw (`R = Rz(y) Ry(p) Rx(r)`) of a wire pose.
pub fn xyz_rpy(p: &WirePose) -> ([f64; 3], [f64; 3]) {
    let g = p.to_pose_unchecked::<f64>();
    let (r, pi, y) = so3::to_rpy(&g.rotation);
    (
        [g.translation.x, g.translation.y, g.translation.z],
        [r, pi, y],
    )
}

/// An `f32` from the wire as the `f64` with the same shortest decimal form, so JSON
/// shows `0.3` rather than `0.30000001192092896`.
pub fn nice(x: f32) -> f64 {
    if x.is_finite() {
        x.to_string().parse().unwrap_or(f64::from(x))
    } else {
        f64::from(x)
    }
}

/// [`nice`] for a slice.
pub fn nice_all(xs: &[f32]) -> Vec<f64> {
    xs.iter().copied().map(nice).collect()
}

/// A wire pose as JSON: `xyz`, `rpy`, and the row-major `rotation`.
pub fn pose_json(p: &WirePose) -> Value {
    let (_, rpy) = xyz_rpy(p);
    let rotation: Vec<Vec<f64>> = p.rotation.iter().map(|r| nice_all(r)).collect();
    json!({ "xyz": nice_all(&p.translation), "rpy": rpy, "rotation": rotation })
}

/// The state as one JSON object.
pub fn state_json(info: &Info, t: &Telemetry) -> Value {
    json!({
        "tick": t.tick,
        "time_s": f64::from(t.tick) / f64::from(info.tick_hz.max(1)),
        "mode": format!("{:?}", t.mode),
        "fault": t.fault.map(|f| format!("{f:?}")),
        "fault_text": t.fault.map(|f| text::fault(f, &JointNames::numbered())),
        "flags": flag_names(t.flags),
        "positions": nice_all(&t.positions),
        "velocities": nice_all(&t.velocities),
        "tool": pose_json(&t.tool),
        "position_error": t.position_error.map(nice),
        "orientation_error": t.orientation_error.map(nice),
        "joint_error": t.joint_error.map(nice),
        "sigma_min": t.sigma_min.map(nice),
        "last_move": { "id": t.last_move.id, "status": format!("{:?}", t.last_move.status) },
        "counters": t.counters,
        "configured": info.config.configured,
        "ready": bits(t.ready, t.positions.len()),
        "assumed": bits(t.assumed, t.positions.len()),
    })
}

/// Bit `i` of `mask` for each of `n` joints.
fn bits(mask: u16, n: usize) -> Vec<bool> {
    (0..n.min(16)).map(|i| mask & (1 << i) != 0).collect()
}

fn opt(x: Option<f32>, unit: &str) -> String {
    x.map_or_else(|| "-".to_owned(), |v| format!("{v:.6} {unit}"))
}

/// The state as a table for people.
pub fn state_text(info: &Info, t: &Telemetry) -> String {
    let mut s = String::new();
    let secs = f64::from(t.tick) / f64::from(info.tick_hz.max(1));
    let _ = writeln!(
        s,
        "{} {} on {}  ({} joints, {} Hz)   tick {} ({secs:.1} s)",
        info.firmware,
        info.version.map(|v| v.to_string()).join("."),
        info.board,
        info.dof,
        info.tick_hz,
        t.tick
    );
    let names = JointNames::numbered();
    let fault = t
        .fault
        .map_or_else(|| "none".to_owned(), |f| text::fault(f, &names));
    let fl = flag_names(t.flags);
    let _ = writeln!(
        s,
        "mode: {}   fault: {fault}   flags: {}   last move: #{} {}",
        text::mode(t.mode),
        if fl.is_empty() {
            "-".into()
        } else {
            fl.join(",")
        },
        t.last_move.id,
        text::move_status(t.last_move.status)
    );
    if !info.config.configured {
        let _ = writeln!(
            s,
            "configuration: none in force: every motion is refused (`chasles config`, then `chasles config save`)"
        );
    }
    let _ = writeln!(s, "\n  joint   position (rad)   velocity (rad/s)");
    for (i, (q, v)) in t.positions.iter().zip(t.velocities.iter()).enumerate() {
        let bit = 1u16 << i.min(15);
        let note = if t.ready & bit == 0 {
            "   not homed or calibrated"
        } else if t.assumed & bit != 0 {
            "   position assumed"
        } else {
            ""
        };
        let _ = writeln!(s, "  {:<6} {q:>14.6}   {v:>16.6}{note}", names.name(i));
    }
    let (xyz, rpy) = xyz_rpy(&t.tool);
    let _ = writeln!(
        s,
        "\ntool  xyz {:>10.6} {:>10.6} {:>10.6} m   rpy {:>9.5} {:>9.5} {:>9.5} rad",
        xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2]
    );
    let _ = writeln!(
        s,
        "errors  position {}   orientation {}   joint {}   sigma_min {}",
        opt(t.position_error, "m"),
        opt(t.orientation_error, "rad"),
        opt(t.joint_error, "rad"),
        opt(t.sigma_min, "")
    );
    let c = &t.counters;
    let unit = match info.cost_unit {
        chasles_wire::CostUnit::Cycles => "cycles",
        chasles_wire::CostUnit::Nanoseconds => "ns",
    };
    let _ = writeln!(
        s,
        "device counters since boot ({secs:.1} s ago):\n  frames received {}   dropped: bad crc {}, truncated {}, oversized {}, undecodable {}\n  \
         replies/telemetry dropped (tx queue full) {}   received bytes lost {}   serial errors {}\n  \
         control ticks missed {}   step cost {} {unit} (worst {})",
        c.frames_ok,
        c.crc_errors,
        c.truncated,
        c.oversized,
        c.undecodable,
        c.tx_dropped,
        c.rx_overruns,
        c.link_errors,
        c.loop_overruns,
        c.last_step_cost,
        c.worst_step_cost
    );
    s
}

/// Says on stderr that the link was lost and tries to get it back for `wait`.
pub fn recover(client: &mut Client, err: ClientError, wait: Duration) -> Result<()> {
    if !err.is_disconnect() {
        return Err(err.into());
    }
    let port = client.port().to_owned();
    eprintln!("chasles: {err}; reconnecting to {port} ...");
    match client.reconnect(wait) {
        Ok(()) => {
            eprintln!(
                "chasles: reconnected to {port} ({} {} on {})",
                client.info().firmware,
                client.info().version.map(|v| v.to_string()).join("."),
                client.info().board
            );
            Ok(())
        }
        Err(e) => Err(anyhow::Error::new(e).context(format!(
            "{err}; reconnecting within {:.0} s failed",
            wait.as_secs_f64()
        ))),
    }
}

/// `err` with a hint of what to do, when it is a device error that has an obvious one
/// (the line then reads `error: <what>; <what to do>` like a usage error's).
pub fn with_hint(err: anyhow::Error) -> anyhow::Error {
    use chasles_wire::Refusal;
    let Some(e) = err.chain().find_map(|e| e.downcast_ref::<ClientError>()) else {
        return err;
    };
    let hint = match e {
        ClientError::Refused { error, .. } => match error {
            Refusal::Faulted { .. } => "clear the fault with `chasles clear`",
            Refusal::Busy => {
                "the arm is still stopping, or (through `chasles serve`) too many requests are in flight; try again in a moment"
            }
            Refusal::JointOutOfLimits { .. } => {
                "`chasles model show` lists the joints' limits"
            }
            Refusal::WrongMode { .. } => "stop the arm first (`chasles stop`)",
            Refusal::OutOfRange { param } => {
                let hint = out_of_range_hint(*param);
                return anyhow::anyhow!("{err:#}; {hint}");
            }
            Refusal::FaultMismatch { .. } => {
                "look at the fault with `chasles state` and run `chasles clear` again"
            }
            Refusal::NotController => {
                "wait for the other chasles command to end, or stop it (`chasles stop`)"
            }
            _ => return err,
        },
        ClientError::Timeout { .. } => {
            "check that the controller still runs (`chasles info`) and the port is right"
        }
        ClientError::RetryWindowClosed { .. } | ClientError::StaleRetry { .. } => {
            "`chasles state` shows what the arm is doing now"
        }
        ClientError::Disconnected { .. } => "restart the controller and run the command again",
        ClientError::Open { port, cause } if chasles_host::client::error::is_busy(cause) => {
            return anyhow::anyhow!(
                "{err:#}; another program holds {port}, e.g. a `chasles serve` (commands reach the arm through a running `chasles serve` of the same user and CHASLES_BROKER_DIR) or a second `chasles` command: let it finish or end it (`fuser {port}` names it); `chasles estop` reaches the port anyway"
            );
        }
        _ => return err,
    };
    anyhow::anyhow!("{err:#}; {hint}")
}

/// Which option sets the value an `OutOfRange` refusal names (the accepted ranges are
/// the firmware's: its README lists them).
fn out_of_range_hint(param: chasles_wire::Param) -> &'static str {
    use chasles_wire::Param;
    match param {
        Param::LinearGain => "choose another `chasles gains set --linear`",
        Param::AngularGain => "choose another `chasles gains set --angular`",
        Param::JointGain => "choose another `chasles gains set --joint` (it must be above 0)",
        Param::Damping => "choose another `chasles gains set --damping`",
        Param::SigmaThreshold => "choose another `chasles gains set --sigma-threshold`",
        Param::Deceleration => "choose another `chasles gains set --deceleration`",
        Param::TelemetryPeriod => "choose another `chasles record --period`",
        Param::WatchdogTimeout => "choose another watchdog timeout",
        Param::JogLinearSpeed => "give `chasles jog --twist` a smaller linear speed",
        Param::JogAngularSpeed => "give `chasles jog --twist` a smaller angular speed",
        Param::JogDuration => "give `chasles jog --for` a shorter time",
        Param::PositionTolerance => "choose another position tolerance (`--tol POS,ORI`)",
        Param::OrientationTolerance => "choose another orientation tolerance (`--tol POS,ORI`)",
        Param::SpeedScale => "give `--speed` (or a program's `speed`) a fraction in [0.01, 1]",
        Param::AccelScale => "give `--accel` a fraction in [0.01, 1]",
        Param::StreamDeadline => "give `chasles stream --deadline` 20 to 5000 ms",
        Param::BlendTolerance => "give each waypoint's `blend` 0 to 1 (rad, or m for a line)",
    }
}
