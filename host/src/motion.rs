//! A move from start to finish: start it (a jerk-limited joint move with scaled
//! limits, a straight-line pose move, or a joint-space move to the inverse-kinematics
//! solution nearest the current configuration), follow it with a progress bar of the
//! remaining error, stop it on Ctrl-C, record its telemetry, and report how close it
//! got and how long the device planned it to take. What `chasles move`,
//! `chasles record` and the demo share.

use std::time::Duration;

use chasles_wire::{MotionScale, MoveStatus, Telemetry, Tolerance, WirePose};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::client::{
    pose_errors, Cancel, Channel, Client, ClientError, PosePath, Seen, Update, WaitOptions,
    CANCEL_POLL,
};
use crate::record::Recording;

/// Where to move.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// Joint positions (one per joint).
    Joints(Vec<f32>),
    /// A tool pose (tool to base) and when it counts as reached.
    Pose {
        /// `g_d`.
        pose: WirePose,
        /// Done inside this.
        tolerance: Tolerance,
        /// Straight line (default) or joint space.
        path: PosePath,
    },
}

impl Target {
    /// `joints` or `pose`.
    #[must_use]
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Joints(_) => "joints",
            Self::Pose { .. } => "pose",
        }
    }

    /// How the move interpolates: `joint_space` for joint moves and joint-space pose
    /// moves, `line` for straight-line pose moves.
    #[must_use]
    pub fn path(&self) -> &'static str {
        match self {
            Self::Pose {
                path: PosePath::Line,
                ..
            } => "line",
            _ => "joint_space",
        }
    }
}

/// How to follow a move.
#[derive(Clone, Copy, Debug)]
pub struct MoveOptions<'a> {
    /// Give up after this long (the move is stopped).
    pub timeout: Duration,
    /// Show a progress bar on stderr (hidden when stderr is not a terminal).
    pub progress: bool,
    /// Ctrl-C: stop the move when this asks for a halt (an `AtomicBool` set from a
    /// Ctrl-C handler, or the caller's own [`Cancel`]).
    pub cancel: Option<&'a dyn Cancel>,
    /// A label for the progress bar.
    pub label: &'a str,
    /// Fractions of the velocity and acceleration limits the move may use.
    pub scale: MotionScale,
}

impl Default for MoveOptions<'_> {
    fn default() -> Self {
        Self {
            timeout: Duration::from_secs(30),
            progress: true,
            cancel: None,
            label: "",
            scale: MotionScale::FULL,
        }
    }
}

/// How a move went.
#[derive(Clone, Debug, PartialEq)]
pub struct MoveResult {
    /// The device's move id.
    pub move_id: u32,
    /// How it ended.
    pub status: MoveStatus,
    /// It reached its target.
    pub reached: bool,
    /// Stopped by the cancel flag.
    pub cancelled: bool,
    /// Final tool position error against the target pose (m).
    pub position_error: f64,
    /// Final tool orientation error (rad).
    pub orientation_error: f64,
    /// Final largest joint error against the joint target (joint moves and
    /// joint-space pose moves), rad.
    pub joint_error: Option<f64>,
    /// The joint target: the one given, or for a joint-space pose move the
    /// inverse-kinematics solution nearest the start configuration.
    pub joint_target: Option<Vec<f32>>,
    /// The duration the device planned (s), when it reports one.
    pub planned_duration: Option<f64>,
    /// Seconds from start to end.
    pub seconds: f64,
    /// The state at the end.
    pub state: Telemetry,
    /// The target pose (for joint moves: forward kinematics of the target on the device).
    pub target_pose: WirePose,
}

fn largest_joint_error(target: &[f32], q: &[f32]) -> f64 {
    target
        .iter()
        .zip(q)
        .map(|(a, b)| f64::from((a - b).abs()))
        .fold(0.0, f64::max)
}

/// Remaining error of a state against a target: (scalar for the bar, its text).
fn remaining(joints: Option<&[f32]>, target_pose: &WirePose, t: &Telemetry) -> (f64, String) {
    let (p, o) = pose_errors(target_pose, &t.tool);
    match joints {
        Some(q) => {
            let j = largest_joint_error(q, &t.positions);
            (
                j,
                format!("joint error {j:.4} rad   tool {:.1} mm {o:.3} rad", p * 1e3),
            )
        }
        None => (
            p + 0.1 * o,
            format!(
                "position error {:.2} mm   orientation error {o:.4} rad",
                p * 1e3
            ),
        ),
    }
}

/// Starts the move to `target` and follows it to its end (see the module docs),
/// adding every telemetry frame to `recording` when given.
///
/// # Errors
/// A refused move (`JointOutOfLimits`, `Faulted`, ...), a timeout (after which the
/// move is stopped), or a lost link.
pub fn run_move<L: Channel>(
    client: &mut Client<L>,
    target: &Target,
    opts: &MoveOptions<'_>,
    mut recording: Option<&mut Recording>,
) -> Result<MoveResult, ClientError> {
    let target_pose = match target {
        Target::Joints(q) => client.compute_fk(q)?,
        Target::Pose { pose, .. } => *pose,
    };
    if let Some(r) = recording.as_deref_mut() {
        r.set_target(Some(target_pose));
    }
    let (planned, joint_target) = match target {
        Target::Joints(q) => (client.move_joints_scaled(q, opts.scale)?, Some(q.clone())),
        Target::Pose {
            pose,
            tolerance,
            path,
        } => {
            let m = client.move_pose(*pose, *tolerance, opts.scale, *path)?;
            (m.planned, m.joints)
        }
    };
    let id = planned.move_id;
    let bar = if opts.progress {
        ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {elapsed_precise} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix(format!("{} move #{id}", opts.label).trim().to_owned());
    let mut first: Option<f64> = None;
    let mut show = |t: &Telemetry| {
        let (e, text) = remaining(joint_target.as_deref(), &target_pose, t);
        let e0 = *first.get_or_insert(e.max(1e-9));
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        bar.set_position(((1.0 - e / e0).clamp(0.0, 1.0) * 1000.0) as u64);
        bar.set_message(text);
    };
    let wait = WaitOptions {
        timeout: opts.timeout,
        cancel: opts.cancel,
        ..WaitOptions::default()
    };
    let out = client.wait_move(id, &wait, |seen| match seen {
        Seen::Update(Update::Telemetry(t)) => {
            if let Some(r) = recording.as_deref_mut() {
                r.push(t);
            }
            show(t);
        }
        Seen::Update(Update::Gap(g)) => {
            if let Some(r) = recording.as_deref_mut() {
                r.missed += g.missed;
            }
        }
        Seen::State(t) => show(t),
        Seen::Update(_) => {}
    });
    let out = match out {
        Ok(o) => o,
        Err(e @ ClientError::MoveTimeout { .. }) => {
            bar.abandon();
            let _ = client.stop();
            return Err(e);
        }
        Err(e) => {
            bar.abandon();
            return Err(e);
        }
    };
    let (p, o) = pose_errors(&target_pose, &out.state.tool);
    let joint_error = joint_target
        .as_deref()
        .map(|q| largest_joint_error(q, &out.state.positions));
    bar.set_position(if out.status == MoveStatus::Reached {
        1000
    } else {
        bar.position()
    });
    bar.finish_with_message(format!("{:?}", out.status));
    Ok(MoveResult {
        move_id: id,
        status: out.status,
        reached: out.status == MoveStatus::Reached,
        cancelled: out.cancelled,
        position_error: p,
        orientation_error: o,
        joint_error,
        joint_target,
        planned_duration: planned.duration.map(|d| d.as_secs_f64()),
        seconds: out.elapsed.as_secs_f64(),
        state: out.state,
        target_pose,
    })
}

/// A jog's deadline on the device: renewed every [`JOG_RENEW`] while the jog goes on,
/// so a host that dies (or a page that goes away) stops the arm within it.
pub const JOG_LEASE: Duration = Duration::from_millis(400);

/// How often a running jog is renewed.
pub const JOG_RENEW: Duration = Duration::from_millis(100);

/// A speed or acceleration fraction outside `[MIN_SCALE, 1]` (what the device takes).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error(
    "{which} {value} is not a fraction of the limits in [{}, 1]",
    chasles_wire::MIN_SCALE
)]
pub struct ScaleError {
    /// `speed` or `accel`.
    pub which: &'static str,
    /// The value given.
    pub value: f64,
}

/// The motion scale of the fractions `speed` and `accel`, each checked to lie in
/// `[MIN_SCALE, 1]` (what the device takes: `--speed`/`--accel`, a program's and the
/// dashboard's speeds are checked with it before anything is sent).
///
/// # Errors
/// [`ScaleError`] for the first fraction outside `[MIN_SCALE, 1]`.
pub fn motion_scale(speed: f64, accel: f64) -> Result<MotionScale, ScaleError> {
    Ok(MotionScale {
        speed: fraction("speed", speed)?,
        accel: fraction("accel", accel)?,
    })
}

/// One fraction of the limits (`which` names it in the error), checked as
/// [`motion_scale`] checks each.
///
/// # Errors
/// [`ScaleError`] outside `[MIN_SCALE, 1]` (or not a number).
pub fn fraction(which: &'static str, value: f64) -> Result<f32, ScaleError> {
    // The device compares in f32: 0.01 is taken as the f32 nearest to it.
    #[allow(clippy::cast_possible_truncation)]
    let f = value as f32;
    if (chasles_wire::MIN_SCALE..=1.0).contains(&f) {
        Ok(f)
    } else {
        Err(ScaleError { which, value })
    }
}

/// A joint target whose length is not the device's joint count.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{given} joint values given but the device has {dof} joints")]
pub struct JointCountError {
    /// Values given.
    pub given: usize,
    /// The device's joints.
    pub dof: usize,
}

/// Checks that a joint target has one value per joint of a device with `dof` joints.
///
/// # Errors
/// [`JointCountError`] otherwise.
pub fn check_joint_count(q: &[f32], dof: usize) -> Result<(), JointCountError> {
    if q.len() == dof {
        Ok(())
    } else {
        Err(JointCountError {
            given: q.len(),
            dof,
        })
    }
}

/// A jog twist that is not six finite numbers.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TwistError {
    /// Not six values.
    #[error("the twist has {0} values")]
    Count(usize),
    /// A value that is not finite once in `f32` (the wire's precision).
    #[error("value {index} of the twist is not a finite number")]
    NotFinite {
        /// 1-based.
        index: usize,
    },
}

/// The jog twist `(vx, vy, vz, wx, wy, wz)` (m/s, rad/s) as the wire takes it.
///
/// # Errors
/// [`TwistError`] for a count other than six or a value that is not finite in `f32`.
pub fn jog_twist(v: &[f64]) -> Result<[f32; 6], TwistError> {
    let v = <[f64; 6]>::try_from(v).map_err(|_| TwistError::Count(v.len()))?;
    #[allow(clippy::cast_possible_truncation)]
    let t = v.map(|x| x as f32);
    match t.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(TwistError::NotFinite { index: i + 1 }),
        None => Ok(t),
    }
}

/// How a jog went.
#[derive(Clone, Debug, PartialEq)]
pub struct JogResult {
    /// The device's move id.
    pub move_id: u32,
    /// How it ended (`Stopped` when its deadline passed).
    pub status: MoveStatus,
    /// Stopped by the cancel flag.
    pub cancelled: bool,
    /// Ended before its time by something else — anyone's stop, a fault, another move,
    /// its lease passing (this host late): its renewal was refused, and the jog was not
    /// started again.
    pub ended_early: bool,
    /// Tool pose before.
    pub start_tool: WirePose,
    /// The state at the end.
    pub state: Telemetry,
    /// Seconds from start to end.
    pub seconds: f64,
}

/// Jogs with `twist` in `frame` for `duration`, renewing the jog's short deadline as
/// it goes (so a host that dies stops the arm within half a second), then waits for
/// the arm to stop. `cancel` is asked at least every [`CANCEL_POLL`], in the jog and
/// in the wait: a halt it asks for is sent and ends the jog.
///
/// # Errors
/// A refused jog (`OutOfRange` speed, `Faulted`, ...) or a lost link.
pub fn jog_for<L: Channel>(
    client: &mut Client<L>,
    twist: [f32; 6],
    frame: chasles_wire::ReferenceFrame,
    duration: Duration,
    cancel: Option<&dyn Cancel>,
) -> Result<JogResult, ClientError> {
    use std::time::Instant;
    const LEASE: Duration = JOG_LEASE;
    const RENEW: Duration = JOG_RENEW;
    let start_tool = client.state()?.tool;
    let t0 = Instant::now();
    let end = t0 + duration;
    let id = client.jog(twist, frame, duration.min(LEASE))?;
    let mut halts = crate::client::Halts::default();
    let mut ended_early = false;
    'jog: loop {
        client.poll_cancel(cancel, &mut halts)?;
        if halts.any() {
            break;
        }
        let now = Instant::now();
        if now + RENEW >= end {
            break;
        }
        // Read telemetry until the next renewal, asking the cancel between slices.
        let until = now + RENEW;
        loop {
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            let slice = if cancel.is_some() {
                left.min(CANCEL_POLL)
            } else {
                left
            };
            let _ = client.next_update(slice)?;
            client.poll_cancel(cancel, &mut halts)?;
            if halts.any() {
                break 'jog;
            }
        }
        let left = end.saturating_duration_since(Instant::now());
        if left > Duration::from_millis(1) {
            // This jog only: a renewal never starts one someone else ended.
            match client.jog_renew(id, twist, frame, left.min(LEASE)) {
                Ok(()) => {}
                Err(ClientError::Refused {
                    error: chasles_wire::Refusal::JogEnded,
                    ..
                }) => {
                    ended_early = true;
                    break;
                }
                Err(e) => return Err(e),
            }
        }
    }
    let cancelled = halts.any();
    let wait = WaitOptions {
        timeout: Duration::from_secs(10),
        cancel,
        ..WaitOptions::default()
    };
    let out = client.wait_move(id, &wait, |_| {})?;
    Ok(JogResult {
        move_id: id,
        status: out.status,
        cancelled,
        ended_early,
        start_tool,
        state: out.state,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
