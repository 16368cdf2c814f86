//! The controller's settings, its identity, and the checks every command's values go
//! through (one function per kind of value, used by the command handler and by
//! [`Controller::try_new`](super::Controller::try_new) alike).

use chasles_core::path::CartesianLimits;
use chasles_core::Twist;
use chasles_wire::{
    CostUnit, Gains, MotionScale, Param, Refusal, Tolerance, MAX_JOG_MS, MAX_WATCHDOG_MS,
    MIN_TELEMETRY_PERIOD, MIN_WATCHDOG_MS,
};

/// Bytes of output the controller can queue while the link drains.
pub const TX_CAPACITY: usize = 2048;
/// Most bytes read from the link in one tick (bounds the work per tick).
pub const RX_BUDGET: usize = 1024;

/// Largest jog speed accepted (m/s, tool-origin linear velocity).
pub const MAX_JOG_LINEAR: f32 = 1.0;
/// Largest jog angular speed accepted (rad/s).
pub const MAX_JOG_ANGULAR: f32 = core::f32::consts::PI;
/// Accepted pose-move tolerances: position in `[MIN, 1 m]`.
pub const MIN_POSITION_TOLERANCE: f32 = 1e-5;
/// Accepted pose-move tolerances: orientation in `[MIN, π]`.
pub const MIN_ORIENTATION_TOLERANCE: f32 = 1e-4;
/// Largest accepted gain (1/s).
pub const MAX_GAIN: f32 = 100.0;
/// Largest accepted deceleration.
pub const MAX_DECELERATION: f32 = 1000.0;
/// Smallest accepted deceleration (rad/s² or m/s²): a stop always ends.
pub const MIN_DECELERATION: f32 = 0.5;
/// Smallest accepted DLS damping `λ_max`: the solve stays bounded at a singularity.
pub const MIN_DAMPING: f32 = 0.005;
/// Smallest accepted DLS threshold on `σ_min`.
pub const MIN_SIGMA_THRESHOLD: f32 = 0.005;
/// Smallest accepted motion scale (fraction of the limits): the protocol's.
pub use chasles_wire::MIN_SCALE;

/// Controller settings (defaults: 1 kHz, telemetry at 50 Hz, 500 ms watchdog).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct Config {
    /// Control rate (ticks per second), > 0.
    pub tick_hz: u16,
    /// Telemetry every this many ticks (0 = off).
    pub telemetry_period: u16,
    /// Command watchdog timeout while moving.
    pub watchdog_ms: u16,
    /// Control gains.
    pub gains: Gains,
    /// A joint move is done when every joint is within this of its target.
    pub joint_tolerance: f32,
    /// A joint this far outside its position limits, and commanded further out, faults.
    pub limit_margin: f32,
    /// A move whose error did not shrink by 10 % over this long is stalled.
    pub stall_window_ms: u16,
    /// Largest `|θ_ref − θ|` (rad or m) while following a trajectory before the
    /// controller faults with `TrackingError`.
    pub tracking_limit: f32,
    /// This many control ticks missed in a row fault the controller (`Overrun`).
    pub max_missed_ticks: u16,
    /// A reading that moved more than `sensor_margin ×` the velocity limit allows in
    /// one tick (plus [`Config::sensor_slack`]) faults with `SensorFault`.
    pub sensor_margin: f32,
    /// Absolute slack of the jump check (encoder resolution, noise), rad or m.
    pub sensor_slack: f32,
    /// Cartesian limits of straight-line moves.
    pub cartesian: CartesianLimits<f32>,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            tick_hz: 1000,
            telemetry_period: 20,
            watchdog_ms: 500,
            gains: Gains {
                linear: 4.0,
                angular: 4.0,
                joint: 5.0,
                damping: 0.05,
                sigma_threshold: 0.05,
                deceleration: 10.0,
            },
            joint_tolerance: 1e-3,
            limit_margin: 0.05,
            stall_window_ms: 1000,
            tracking_limit: 0.05,
            max_missed_ticks: 5,
            sensor_margin: 2.0,
            sensor_slack: 1e-3,
            cartesian: CartesianLimits::default(),
        }
    }
}

/// Who the firmware is (reported in [`Info`](chasles_wire::Info)).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Identity {
    /// Firmware name.
    pub firmware: &'static str,
    /// Firmware version.
    pub version: [u8; 3],
    /// Board name.
    pub board: &'static str,
    /// Unit of the board's [`TickSource::step_cost`](crate::hardware::TickSource::step_cost).
    pub cost_unit: CostUnit,
}

const fn parse_u8(s: &str) -> u8 {
    let mut b = s.as_bytes();
    let mut v = 0u8;
    while let [d, rest @ ..] = b {
        v = v.wrapping_mul(10).wrapping_add(d.wrapping_sub(b'0'));
        b = rest;
    }
    v
}

impl Identity {
    /// This crate's name and version on `board`.
    #[must_use]
    pub const fn new(board: &'static str, cost_unit: CostUnit) -> Self {
        Self {
            firmware: "chasles-firmware",
            version: [
                parse_u8(env!("CARGO_PKG_VERSION_MAJOR")),
                parse_u8(env!("CARGO_PKG_VERSION_MINOR")),
                parse_u8(env!("CARGO_PKG_VERSION_PATCH")),
            ],
            board,
            cost_unit,
        }
    }
}

/// Why a controller could not be made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ConfigError {
    /// `tick_hz` is 0.
    TickRate,
    /// A gain is invalid (the [`Refusal`] a `SetGains` with it would get).
    Gains(Refusal),
    /// The telemetry period or the watchdog timeout is out of range.
    OutOfRange,
    /// A tracking, sensor or overrun bound is not positive and finite, or the Cartesian
    /// limits are not.
    Bounds,
    /// The model's limits are not finite (velocity, acceleration, jerk; position for
    /// prismatic joints): they become the firmware's hard limits.
    HardLimits {
        /// The joint.
        joint: u8,
    },
}

pub(super) fn all_finite(xs: &[f32]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

/// Checks gains the way `SetGains` does: finite, within range, and above the floors
/// that keep a stop finite ([`MIN_DECELERATION`]) and the DLS solve bounded
/// ([`MIN_DAMPING`], [`MIN_SIGMA_THRESHOLD`]).
pub(super) fn check_gains(g: &Gains) -> Result<(), Refusal> {
    let all = [
        g.linear,
        g.angular,
        g.joint,
        g.damping,
        g.sigma_threshold,
        g.deceleration,
    ];
    if !all_finite(&all) {
        return Err(Refusal::NotFinite);
    }
    let gain_ok = |k: f32| (0.0..=MAX_GAIN).contains(&k);
    let checks = [
        (gain_ok(g.linear), Param::LinearGain),
        (gain_ok(g.angular), Param::AngularGain),
        (g.joint > 0.0 && g.joint <= MAX_GAIN, Param::JointGain),
        ((MIN_DAMPING..=1.0).contains(&g.damping), Param::Damping),
        (
            (MIN_SIGMA_THRESHOLD..=1.0).contains(&g.sigma_threshold),
            Param::SigmaThreshold,
        ),
        (
            (MIN_DECELERATION..=MAX_DECELERATION).contains(&g.deceleration),
            Param::Deceleration,
        ),
    ];
    match checks.iter().find(|(ok, _)| !ok) {
        Some(&(_, param)) => Err(Refusal::OutOfRange { param }),
        None => Ok(()),
    }
}

/// `Ok` when `ok`, else `OutOfRange` in `param`.
pub(super) fn in_range(ok: bool, param: Param) -> Result<(), Refusal> {
    if ok {
        Ok(())
    } else {
        Err(Refusal::OutOfRange { param })
    }
}

/// Checks a jog command's twist and deadline: its speeds within the Cartesian limits
/// of straight lines `cart` (and never above [`MAX_JOG_LINEAR`], [`MAX_JOG_ANGULAR`]).
pub(super) fn check_jog(
    twist: &[f32; 6],
    duration_ms: u16,
    cart: &CartesianLimits<f32>,
) -> Result<Twist<f32>, Refusal> {
    if !all_finite(twist) {
        return Err(Refusal::NotFinite);
    }
    let t = Twist::from(*twist);
    let lin = t.linear().norm();
    let ang = t.angular().norm();
    let param = if lin > MAX_JOG_LINEAR.min(cart.linear_velocity) {
        Param::JogLinearSpeed
    } else if ang > MAX_JOG_ANGULAR.min(cart.angular_velocity) {
        Param::JogAngularSpeed
    } else if duration_ms == 0 || duration_ms > MAX_JOG_MS {
        Param::JogDuration
    } else {
        return Ok(t);
    };
    Err(Refusal::OutOfRange { param })
}

/// Checks a pose move's tolerance.
pub(super) fn check_tolerance(t: &Tolerance) -> Result<(), Refusal> {
    if !all_finite(&[t.position, t.orientation]) {
        return Err(Refusal::NotFinite);
    }
    let position = (MIN_POSITION_TOLERANCE..=1.0).contains(&t.position);
    in_range(position, Param::PositionTolerance)?;
    let orientation = (MIN_ORIENTATION_TOLERANCE..=core::f32::consts::PI).contains(&t.orientation);
    in_range(orientation, Param::OrientationTolerance)
}

/// Checks a motion scale: both fractions in `[MIN_SCALE, 1]`.
pub(super) fn check_scale(s: &MotionScale) -> Result<(), Refusal> {
    if !all_finite(&[s.speed, s.accel]) {
        return Err(Refusal::NotFinite);
    }
    let ok = |f: f32| (MIN_SCALE..=1.0).contains(&f);
    in_range(ok(s.speed), Param::SpeedScale)?;
    in_range(ok(s.accel), Param::AccelScale)
}

pub(super) fn telemetry_period_ok(p: u16) -> bool {
    p == 0 || p >= MIN_TELEMETRY_PERIOD
}

pub(super) fn watchdog_ok(ms: u16) -> bool {
    (MIN_WATCHDOG_MS..=MAX_WATCHDOG_MS).contains(&ms)
}

/// Checks the bounds of a [`Config`] besides gains and rates.
pub(super) fn check_bounds(cfg: &Config) -> Result<(), ConfigError> {
    let c = &cfg.cartesian;
    let pos = [
        cfg.tracking_limit,
        cfg.sensor_margin,
        cfg.sensor_slack,
        cfg.joint_tolerance,
        cfg.limit_margin,
        c.linear_velocity,
        c.linear_acceleration,
        c.linear_jerk,
        c.angular_velocity,
        c.angular_acceleration,
        c.angular_jerk,
    ];
    if pos.iter().all(|x| x.is_finite() && *x > 0.0) && cfg.max_missed_ticks > 0 {
        Ok(())
    } else {
        Err(ConfigError::Bounds)
    }
}
