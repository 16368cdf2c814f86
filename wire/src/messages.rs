//! The messages: what the host sends ([`Request`] = sequence number + [`Command`]) and
//! what the device sends ([`DeviceMsg`]: a [`Response`] echoing the sequence number, a
//! periodic [`Telemetry`] frame, an [`Event`], or a [`Refusal`] for a frame that could
//! not be attributed to a request).
//!
//! Scalars are `f32` on the wire. Joint vectors are length-prefixed (at most
//! [`MAX_JOINTS`]); the device checks the length against its own number of joints.
//! Twists are `(v, ω)`, linear first; rotations are row-major 3×3 matrices.
//!
//! **Append only.** postcard encodes an enum variant by its index and a struct by the
//! order of its fields: reordering a variant or field changes the bytes (the golden-byte
//! tests in `wire/tests/wire_golden.rs` fail on purpose). New commands go at the end of
//! [`Command`], and a change of meaning bumps [`PROTOCOL_VERSION`].
//!
//! One file, ~950 lines: the protocol's message set is one definition, read (and
//! reviewed against the golden byte tests) as a whole.

use core::fmt;

use heapless::{String, Vec};
use serde::{Deserialize, Serialize};

use crate::core_errors::{WireChainError, WireInertiaError};
use crate::setup::{ConfigStatus, JointSetup};

/// The protocol version the host checks on connect ([`Info::protocol_version`]).
///
/// - 1: the first protocol.
/// - 2: acceleration and jerk limits in [`WireJointLimits`]; jerk-limited, time-synchronised
///   joint moves and straight-line pose moves ([`Command::MoveJoints`] and
///   [`Command::MoveToPose`] change meaning; [`Command::MoveJointsScaled`],
///   [`Command::MoveLine`], [`Reply::MovePlanned`] appended); faults
///   [`Fault::TrackingError`], [`Fault::StopTimeout`], [`Fault::Overrun`]; the tracking
///   error in [`Telemetry`]; [`Counters::rx_overruns`] and [`Counters::link_errors`];
///   [`MoveStatus::Blocked`].
/// - 3: link inertias ([`Command::SetInertias`], [`Command::GetInertias`],
///   [`Reply::Inertias`], the `ModelError` inertia variants) and the gravity torques
///   `g(q)` in [`Telemetry::gravity_torque`]; exactly-once execution: the device answers
///   a repeated state-changing request (same sequence number, same bytes, within 2 s)
///   with its stored reply instead of executing it again, so hosts retry every request
///   with one sequence number.
/// - 4: faults are cleared by name ([`Command::ClearFault`] carries the fault it clears
///   and is refused with [`Refusal::FaultMismatch`] when another one is active);
///   only control frames and [`Command::Heartbeat`] feed the motion watchdog, queries
///   do not ([`Command::is_query`]); [`Refusal::OutOfRange`] names its [`Param`];
///   [`ModelError`] carries the core's chain and inertia errors whole
///   ([`WireChainError`], [`WireInertiaError`]);
///   frame-layer errors left [`Refusal`] for [`ChannelError`] (the bytes of
///   [`DeviceMsg::FrameDropped`] are unchanged); [`Refusal::NotController`] and
///   [`Refusal::PlanningFailed`] appended.
/// - 5: a retry is answered from the reply cache only within [`RETRY_WINDOW_MS`] of the
///   request's first copy; a later copy of a request that already ran is refused with
///   [`Refusal::StaleRetry`] (appended) and never executed again; a model whose
///   acceleration or jerk limit is below [`MIN_ACCELERATION`] / [`MIN_JERK`] is refused
///   with [`ModelError::LimitBelowFloor`] (appended).
/// - 6: commissioning: hard limits, joint setups, the stored configuration, homing and
///   calibration (commands 21 to 30 and their replies, refusals, mode and fault).
/// - 7: streamed targets: [`Command::StreamJoints`], [`Command::StreamPose`],
///   [`Reply::StreamTarget`], [`Mode::Streaming`], [`MoveStatus::StreamEnded`],
///   [`Refusal::StaleTarget`], [`Refusal::PoseUnreachable`] (all appended).
/// - 8: waypoint programs: [`Command::ProgramClear`], [`Command::ProgramAppend`],
///   [`Command::ProgramRun`], their replies, [`Mode::Program`],
///   [`Event::SegmentFinished`], [`Param::BlendTolerance`] and the program refusals
///   (appended); [`Telemetry::program`] (a field appended at the end).
/// - 9: [`Command::JogRenew`] renews only the jog it names, [`Refusal::JogEnded`]
///   (both appended): a stop from elsewhere is no longer overridden by the jogging
///   host's next renewal.
pub const PROTOCOL_VERSION: u16 = 9;

/// How long after a request's first copy a host may send a retry of it (same sequence
/// number, same bytes), in milliseconds. The device keeps each state-changing reply for
/// longer than this ([`REPLY_TTL_MS`]), so every retry sent within the window is
/// answered from the cache; hosts (and brokers) never send one later.
pub const RETRY_WINDOW_MS: u32 = 1500;

/// How long the device keeps a state-changing request's reply for its retries, in
/// milliseconds: the retry window plus margin for the link's latency. A copy that
/// arrives later still is refused ([`Refusal::StaleRetry`]), not executed.
pub const REPLY_TTL_MS: u32 = 2000;

// Every retry a host may send is answered from the device's reply cache.
const _: () = assert!(RETRY_WINDOW_MS < REPLY_TTL_MS);

/// The smallest acceleration limit a model may set (rad/s² or m/s²): below it a stop
/// from any speed would take longer than the controller's stop timeout allows.
pub const MIN_ACCELERATION: f32 = 1e-2;

/// The smallest jerk limit a model may set (rad/s³ or m/s³).
pub const MIN_JERK: f32 = 1e-1;

/// The largest number of joints a message can carry.
pub const MAX_JOINTS: usize = 8;

/// A joint vector on the wire (positions in rad or m, velocities per second).
pub type JointVec = Vec<f32, MAX_JOINTS>;

/// A rigid transform on the wire: row-major rotation `R` and translation `p` (metres);
/// `g = (R, p)` maps child (tool) coordinates to parent (base) coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WirePose {
    /// `rotation[r][c] = R_rc`.
    pub rotation: [[f32; 3]; 3],
    /// `p`.
    pub translation: [f32; 3],
}

impl WirePose {
    /// The identity transform.
    pub const IDENTITY: Self = Self {
        rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.0, 0.0, 0.0],
    };
}

/// Position, velocity, acceleration and jerk limits of one joint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WireJointLimits {
    /// Lowest position (rad or m).
    pub lower: f32,
    /// Highest position.
    pub upper: f32,
    /// Largest speed (> 0, finite).
    pub velocity: f32,
    /// Largest acceleration (> 0, finite).
    pub acceleration: f32,
    /// Largest jerk (> 0, finite).
    pub jerk: f32,
}

/// Fractions of the limits a move may use: velocity limits are multiplied by `speed`,
/// acceleration limits by `accel` (each in `[MIN_SCALE, 1]`; jerk limits are kept).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotionScale {
    /// Fraction of the velocity limits, in `[MIN_SCALE, 1]`.
    pub speed: f32,
    /// Fraction of the acceleration limits, in `[MIN_SCALE, 1]`.
    pub accel: f32,
}

impl MotionScale {
    /// The whole limits.
    pub const FULL: Self = Self {
        speed: 1.0,
        accel: 1.0,
    };
}

/// A robot model: space screws `ξ_i = (v_i, ω_i)` at the home configuration, the home
/// pose `g_st(0)` and the joint limits. Validated by the device with the core's
/// [`Chain::new`](chasles_core::Chain::new) and [`Chain::with_limits`](chasles_core::Chain::with_limits)
/// (see [`Model::to_chain`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Model {
    /// One `(v, ω)` screw per joint, base frame.
    pub screws: Vec<[f32; 6], MAX_JOINTS>,
    /// `g_st(0)`.
    pub home: WirePose,
    /// One entry per joint.
    pub limits: Vec<WireJointLimits, MAX_JOINTS>,
}

/// The inertia of one moving link (link `i` is what joint `i` moves), in base
/// coordinates at the home configuration: mass, centre of mass and the rotational
/// inertia about the centre of mass. Validated by the device with the core's
/// [`LinkInertia::new`](chasles_core::LinkInertia::new) (see
/// [`WireInertia::to_inertia`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WireInertia {
    /// Mass `m` (kg, ≥ 0).
    pub mass: f32,
    /// Centre of mass `c` (m), base frame at home.
    pub com: [f32; 3],
    /// `I_c` about the centre of mass (kg m²), base axes: `[xx, xy, xz, yy, yz, zz]`.
    pub inertia: [f32; 6],
}

/// The links' inertias on the wire: one per joint, or none.
pub type WireInertias = Vec<WireInertia, MAX_JOINTS>;

/// The frame a jog twist is given in: the core's
/// [`ReferenceFrame`](chasles_core::ReferenceFrame) on the wire, variant for variant
/// (append only: the golden-byte tests pin the encoding), converted both ways.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ReferenceFrame {
    /// World-aligned `(ṗ, ω)`: the tool origin's velocity and the angular velocity, both
    /// in base coordinates (Pinocchio's LOCAL_WORLD_ALIGNED; not the space twist `V^s`).
    WorldAligned,
    /// The body twist `V^b = (v, ω)` in tool coordinates.
    Body,
    /// The spatial twist `V^s = (v, ω)` in base coordinates, whose `v` is the velocity
    /// of the body point passing through the base origin.
    Space,
}

impl From<chasles_core::ReferenceFrame> for ReferenceFrame {
    fn from(f: chasles_core::ReferenceFrame) -> Self {
        match f {
            chasles_core::ReferenceFrame::WorldAligned => Self::WorldAligned,
            chasles_core::ReferenceFrame::Body => Self::Body,
            chasles_core::ReferenceFrame::Space => Self::Space,
        }
    }
}

impl From<ReferenceFrame> for chasles_core::ReferenceFrame {
    fn from(f: ReferenceFrame) -> Self {
        match f {
            ReferenceFrame::WorldAligned => Self::WorldAligned,
            ReferenceFrame::Body => Self::Body,
            ReferenceFrame::Space => Self::Space,
        }
    }
}

/// When a pose move is done: both errors at or below these.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tolerance {
    /// `‖p_d − p‖` in metres (> 0).
    pub position: f32,
    /// Rotation angle of `R⁻¹ R_d` in radians (> 0).
    pub orientation: f32,
}

/// Controller gains and settings (all finite and within the ranges the device states
/// in its `OutOfRange` replies; see the firmware's README).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// Resolved-rate gain on the linear body-twist error (1/s).
    pub linear: f32,
    /// Resolved-rate gain on the angular body-twist error (1/s).
    pub angular: f32,
    /// Joint-space P gain (1/s) for joint moves and hold.
    pub joint: f32,
    /// DLS: largest damping `λ_max`.
    pub damping: f32,
    /// DLS: damping starts when `σ_min` falls below this.
    pub sigma_threshold: f32,
    /// Deceleration used to stop (rad/s², or m/s² for prismatic joints), > 0.
    pub deceleration: f32,
}

/// Host → device: what to do. Variant indices are part of the protocol (append only).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
// No heap to box the big variant into; a message is decoded into one stack slot.
#[allow(clippy::large_enum_variant)]
pub enum Command {
    /// Liveness check; the reply echoes the nonce. A query: it does not feed the
    /// motion watchdog (send [`Command::Heartbeat`] for that).
    Ping {
        /// Echoed in [`Reply::Pong`].
        nonce: u32,
    },
    /// Protocol version, firmware identity and device parameters ([`Reply::Info`]).
    GetInfo,
    /// The active robot model ([`Reply::Model`]).
    GetModel,
    /// Replace the robot model (idle, hold or faulted only). Invalid → the old model
    /// stays.
    SetModel(Model),
    /// The current state ([`Reply::State`]).
    GetState,
    /// Move the joints to `target` on a jerk-limited, time-synchronised trajectory
    /// from the current state, at the full limits (as [`Command::MoveJointsScaled`]
    /// with [`MotionScale::FULL`]).
    MoveJoints {
        /// One entry per joint, inside the position limits.
        target: JointVec,
    },
    /// Straight-line move of the tool to `target` (tool to base) at the full Cartesian
    /// limits (as [`Command::MoveLine`] with [`MotionScale::FULL`]); done when inside
    /// `tolerance`.
    MoveToPose {
        /// `g_d`.
        target: WirePose,
        /// When the move is done.
        tolerance: Tolerance,
    },
    /// Move the tool with `twist` `(v, ω)` in `frame` until `duration_ms` from now
    /// (each jog command renews the deadline), then stop and hold.
    Jog {
        /// `(v, ω)` in m/s and rad/s.
        twist: [f32; 6],
        /// Frame of `twist`.
        frame: ReferenceFrame,
        /// Deadline, from receipt (1..=[`MAX_JOG_MS`]).
        duration_ms: u16,
    },
    /// Decelerate to a stop and hold the position reached.
    Stop,
    /// Emergency stop: zero velocity now; latched (faulted) until [`Command::ClearFault`].
    EStop,
    /// Clear the active fault, named (including a latched e-stop): faulted → idle.
    /// Refused with [`Refusal::FaultMismatch`] when the active fault is another one
    /// (or none), so a fault that latched after the host looked is never cleared
    /// unseen.
    ClearFault {
        /// The fault the host saw and clears.
        fault: Fault,
    },
    /// The current gains ([`Reply::Gains`]).
    GetGains,
    /// Replace the gains (validated; invalid → nothing changes).
    SetGains(Gains),
    /// Telemetry every `period_ticks` control ticks; 0 turns it off.
    SetTelemetry {
        /// 0 or [`MIN_TELEMETRY_PERIOD`]..=u16::MAX.
        period_ticks: u16,
    },
    /// The command watchdog's timeout while moving.
    SetWatchdog {
        /// [`MIN_WATCHDOG_MS`]..=[`MAX_WATCHDOG_MS`].
        timeout_ms: u16,
    },
    /// Forward kinematics of the active model at `joints`, on the device (diagnostic).
    ComputeFk {
        /// One entry per joint.
        joints: JointVec,
    },
    /// Move the joints to `target` on a jerk-limited, time-synchronised trajectory from
    /// the current state with the limits scaled by `scale`
    /// ([`Reply::MovePlanned`] gives the planned duration).
    MoveJointsScaled {
        /// One entry per joint, inside the position limits.
        target: JointVec,
        /// Fractions of the limits.
        scale: MotionScale,
    },
    /// Straight-line move of the tool (industrial `MoveL`): the tool origin on the
    /// segment to `target`, the orientation by slerp, one jerk-limited time scaling
    /// within the Cartesian limits scaled by `scale`, slowed where a joint would exceed
    /// its limits. Refused ([`Refusal::PathUnreachable`]) when the line leaves the
    /// workspace or the joint limits. A move started while the arm moves first stops
    /// it with a ramp.
    MoveLine {
        /// `g_d`.
        target: WirePose,
        /// When the move is done.
        tolerance: Tolerance,
        /// Fractions of the Cartesian limits.
        scale: MotionScale,
    },
    /// Replace the links' inertias (idle, hold or faulted only), one per joint, base
    /// frame at home; an empty list clears them. With inertias the device computes the
    /// gravity torques every tick ([`Telemetry::gravity_torque`]) and feeds torques
    /// forward to drives that take them. Invalid → the old inertias stay
    /// ([`Refusal::InvalidModel`]). A [`Command::SetModel`] clears them.
    SetInertias {
        /// One per joint, or none.
        links: WireInertias,
    },
    /// The links' inertias in use ([`Reply::Inertias`]; empty when none are set).
    GetInertias,
    /// "The controlling host is alive": feeds the motion watchdog and changes nothing
    /// else ([`Reply::Done`]). A host that waits on a move it started sends these;
    /// queries from observers do not keep a move alive.
    Heartbeat,
    /// The hard limits ([`Reply::HardLimits`]).
    GetHardLimits,
    /// Replace the hard limits, one per joint (commissioning: only while the drives
    /// are disabled — the e-stop latched, or the device unconfigured —
    /// [`Refusal::DrivesEnabled`] otherwise). The active model's limits are narrowed
    /// to fit inside them. Invalid → nothing changes.
    SetHardLimits {
        /// One per joint.
        limits: Vec<WireJointLimits, MAX_JOINTS>,
    },
    /// One joint's drive calibration and homing ([`Reply::JointSetup`]).
    GetJointSetup {
        /// The joint.
        joint: u8,
    },
    /// Replace one joint's drive calibration and homing (only while the drives are
    /// disabled, as [`Command::SetHardLimits`]); the joint must be homed or
    /// calibrated again unless `setup.calibrated`.
    SetJointSetup {
        /// The joint.
        joint: u8,
        /// Its new setup.
        setup: JointSetup,
    },
    /// Write the configuration in force to storage (only while the drives are
    /// disabled: a flash erase stalls the core). [`Reply::Done`] when the save has
    /// started; [`Info::config`] says when it is done and whether it failed. A device
    /// without storage refuses it ([`Refusal::NoStorage`]).
    SaveConfig,
    /// Erase the stored configuration and return to the board's factory one,
    /// unconfigured (only while the drives are disabled).
    FactoryReset,
    /// Home `joint` (or, with `None`, every joint whose homing is a limit switch, one
    /// after the other) by its limit switch: seek, back off, re-seek slower, set the
    /// zero ([`Mode::Homing`]; [`Fault::HomingFailed`] when the switch is not found
    /// within the travel limit or the timeout).
    Home {
        /// The joint, or all switch joints.
        joint: Option<u8>,
    },
    /// Calibrate `joint`'s zero so that its present raw reading is joint position
    /// `position` (the arm held at a reference pose, drives disabled); marks the joint
    /// calibrated. The new zero is in [`Command::GetJointSetup`] and kept by
    /// [`Command::SaveConfig`].
    CalibrateZero {
        /// The joint.
        joint: u8,
        /// Its position at the reference pose (rad or m).
        position: f32,
    },
    /// The operator confirms the arm is at `positions`: every joint whose homing is
    /// [`HomingMethod::AssumedPose`](crate::HomingMethod::AssumedPose) takes its position from it and is flagged as
    /// assumed ([`Telemetry::assumed`]).
    ConfirmPose {
        /// One entry per joint (only the assumed-pose joints' entries are used).
        positions: JointVec,
    },
    /// The drives' raw readings ([`Reply::Raw`]), for calibration.
    GetRaw,
    /// Streaming ([`Mode::Streaming`]): follow `target`, the latest of a stream of joint
    /// targets, on a jerk-limited trajectory re-planned from the commanded state as
    /// each target arrives (time-optimal to it at rest, within the limits scaled by
    /// `scale`). A target outside the position limits is clamped to them
    /// ([`Reply::StreamTarget`] says so). A stream opens with `stream_seq` 1 (also
    /// while another streams: its first target preempts); a later target whose
    /// `stream_seq` is not after the latest one seen is refused
    /// ([`Refusal::StaleTarget`]) and changes nothing. When no target arrives for
    /// `deadline_ms`, the arm ramps to a stop and holds ([`MoveStatus::StreamEnded`]).
    /// Once the arm leaves streaming (its deadline, a stop, a fault, another move) the
    /// stream is over: its later targets are refused ([`Refusal::WrongMode`]) and move
    /// nothing, and a new stream starts again at 1.
    StreamJoints {
        /// Increases with each target of the stream (wrapping).
        stream_seq: u32,
        /// One entry per joint.
        target: JointVec,
        /// Fractions of the limits.
        scale: MotionScale,
        /// Stop when the next target is later than this ([`MIN_STREAM_DEADLINE_MS`]..=[`MAX_JOG_MS`]).
        deadline_ms: u16,
    },
    /// As [`Command::StreamJoints`], with a tool pose solved on the device (IK from the
    /// commanded configuration). A pose with no solution within the limits is refused
    /// ([`Refusal::PoseUnreachable`]): the last reachable target stays, the deadline is
    /// renewed.
    StreamPose {
        /// As in [`Command::StreamJoints`].
        stream_seq: u32,
        /// `g_d`, tool to base.
        target: WirePose,
        /// Fractions of the limits.
        scale: MotionScale,
        /// As in [`Command::StreamJoints`].
        deadline_ms: u16,
    },
    /// Empties the device's program queue and opens a new program
    /// ([`Reply::ProgramOpened`] names it): segments are appended to it by that name,
    /// and only a host that knows it can run it, so another session's upload (which
    /// opens a program of its own) never runs by accident. Refused
    /// ([`Refusal::WrongMode`]) while a program runs.
    ProgramClear,
    /// Appends `segment` to program `program` at position `index`, which must be the
    /// number of segments it holds ([`Refusal::ProgramOrder`] otherwise, so a lost or
    /// repeated append is seen and nothing is lost). Validated here: one entry per
    /// joint inside the limits, a valid pose and tolerance, a scale in `[MIN_SCALE, 1]`, a
    /// blend tolerance in `[0, MAX_BLEND]`. At most [`PROGRAM_CAPACITY`] segments
    /// ([`Refusal::ProgramFull`]).
    ProgramAppend {
        /// The program ([`Reply::ProgramOpened`]).
        program: u32,
        /// Its position in the program (0 first).
        index: u8,
        /// The segment.
        segment: ProgramSegment,
    },
    /// Runs program `program` from its first segment ([`Mode::Program`]): segments back
    /// to back, each planned from the commanded state as the one before it ends or
    /// blends; [`Event::SegmentFinished`] reports each segment's end and
    /// [`Telemetry::program`] the running one; [`Event::MoveFinished`] the program's
    /// end. Stop, e-stop, faults and the watchdog end it as they end a move.
    ProgramRun {
        /// The program ([`Reply::ProgramOpened`]).
        program: u32,
    },
    /// Renew the running jog `move_id` as [`Command::Jog`] would (new twist, new
    /// deadline), and only it: once that jog has ended — stopped by anyone, its
    /// deadline passed, a fault, another move — it is refused with
    /// [`Refusal::JogEnded`] and nothing moves. A host that holds a jog renews it with
    /// this, so that a stop from elsewhere is never overridden by its next renewal;
    /// [`Command::Jog`] starts a jog. Answered with [`Reply::MoveStarted`] (the same id).
    JogRenew {
        /// The jog's move id ([`Reply::MoveStarted`] of its [`Command::Jog`]).
        move_id: u32,
        /// `(v, ω)` in m/s and rad/s.
        twist: [f32; 6],
        /// Frame of `twist`.
        frame: ReferenceFrame,
        /// Deadline, from receipt (1..=[`MAX_JOG_MS`]).
        duration_ms: u16,
    },
}

/// The most segments a program holds on the device.
pub const PROGRAM_CAPACITY: usize = 16;

/// The largest blend tolerance a segment may ask for (rad for a joint segment's
/// joint-space max-norm; m of tool position for a line).
pub const MAX_BLEND: f32 = 1.0;

/// Where a program segment goes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
// No heap to box the big variant into; a message is decoded into one stack slot.
#[allow(clippy::large_enum_variant)]
pub enum SegmentTarget {
    /// A jerk-limited joint move to these positions (one entry per joint, inside the
    /// position limits).
    Joints(JointVec),
    /// A straight line of the tool to `target` ([`Command::MoveLine`]), done inside
    /// `tolerance` (or blended into a joint segment after it). A line starts at rest:
    /// the via point before it is a stop.
    Line {
        /// `g_d`, tool to base.
        target: WirePose,
        /// When the line is done.
        tolerance: Tolerance,
    },
}

/// One segment of a waypoint program: where it goes, at which fraction of the limits,
/// and how closely its end point must be passed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProgramSegment {
    /// Where it goes.
    pub target: SegmentTarget,
    /// Fractions of the limits (as [`Command::MoveJointsScaled`] / [`Command::MoveLine`]).
    pub scale: MotionScale,
    /// The blend tolerance at its end point: `0` stops there; `r > 0` starts the next
    /// segment, when it is a joint segment (re-planned from the moving commanded
    /// state), once the arm is within `r` of the end point: the commanded position in
    /// the joint-space max-norm (rad or m) after a joint segment, the tool's origin (m)
    /// after a line. The end point of the last segment and of a segment followed by a
    /// line (which starts at rest) is a stop whatever `blend` says.
    pub blend: f32,
}

/// The program that runs: the segment being executed and how many there are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProgramProgress {
    /// The segment running (0 first).
    pub segment: u8,
    /// The program's segments.
    pub segments: u8,
}

impl Command {
    /// The number of variants: a variant index at or above it is
    /// [`Refusal::UnknownCommand`].
    pub const COUNT: u32 = 37;

    /// True for the read-only queries (ping, info, model, state, gains, FK,
    /// inertias): they change nothing on the device, may be executed any number of
    /// times, and do not feed the motion watchdog. Every other command is a control
    /// command.
    #[must_use]
    pub fn is_query(&self) -> bool {
        matches!(
            self,
            Self::Ping { .. }
                | Self::GetInfo
                | Self::GetModel
                | Self::GetState
                | Self::GetGains
                | Self::ComputeFk { .. }
                | Self::GetInertias
                | Self::GetHardLimits
                | Self::GetJointSetup { .. }
                | Self::GetRaw
        )
    }

    /// The command's name as the protocol documents it (for logs and messages).
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::Ping { .. } => "Ping",
            Self::GetInfo => "GetInfo",
            Self::GetModel => "GetModel",
            Self::SetModel(_) => "SetModel",
            Self::GetState => "GetState",
            Self::MoveJoints { .. } => "MoveJoints",
            Self::MoveToPose { .. } => "MoveToPose",
            Self::Jog { .. } => "Jog",
            Self::Stop => "Stop",
            Self::EStop => "EStop",
            Self::ClearFault { .. } => "ClearFault",
            Self::GetGains => "GetGains",
            Self::SetGains(_) => "SetGains",
            Self::SetTelemetry { .. } => "SetTelemetry",
            Self::SetWatchdog { .. } => "SetWatchdog",
            Self::ComputeFk { .. } => "ComputeFk",
            Self::MoveJointsScaled { .. } => "MoveJointsScaled",
            Self::MoveLine { .. } => "MoveLine",
            Self::SetInertias { .. } => "SetInertias",
            Self::GetInertias => "GetInertias",
            Self::Heartbeat => "Heartbeat",
            Self::GetHardLimits => "GetHardLimits",
            Self::SetHardLimits { .. } => "SetHardLimits",
            Self::GetJointSetup { .. } => "GetJointSetup",
            Self::SetJointSetup { .. } => "SetJointSetup",
            Self::SaveConfig => "SaveConfig",
            Self::FactoryReset => "FactoryReset",
            Self::Home { .. } => "Home",
            Self::CalibrateZero { .. } => "CalibrateZero",
            Self::ConfirmPose { .. } => "ConfirmPose",
            Self::GetRaw => "GetRaw",
            Self::StreamJoints { .. } => "StreamJoints",
            Self::StreamPose { .. } => "StreamPose",
            Self::ProgramClear => "ProgramClear",
            Self::ProgramAppend { .. } => "ProgramAppend",
            Self::ProgramRun { .. } => "ProgramRun",
            Self::JogRenew { .. } => "JogRenew",
        }
    }
}

/// Shortest telemetry period in ticks: every tick (1 kHz on the default loop) for
/// fast links — a pseudo-terminal, USB CDC. A telemetry frame is ~150 bytes, so a
/// 115200-baud UART carries about 70 a second: choose a period to suit the link (what
/// the device cannot send it counts in [`Counters::tx_dropped`]; replies always have
/// room).
pub const MIN_TELEMETRY_PERIOD: u16 = 1;
/// Shortest allowed watchdog timeout.
pub const MIN_WATCHDOG_MS: u16 = 20;
/// Longest allowed watchdog timeout.
pub const MAX_WATCHDOG_MS: u16 = 10_000;
/// Longest jog deadline (and stream deadline).
pub const MAX_JOG_MS: u16 = 5_000;
/// Shortest stream deadline ([`Command::StreamJoints`]).
pub const MIN_STREAM_DEADLINE_MS: u16 = 20;
/// Smallest fraction of the limits a [`MotionScale`] may give (speed or acceleration):
/// below it a move would take minutes and its tolerances would not be met.
pub const MIN_SCALE: f32 = 0.01;

/// A request: a sequence number chosen by the host, echoed in the [`Response`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Request {
    /// Echoed in the response.
    pub seq: u32,
    /// What to do.
    pub command: Command,
}

/// The firmware's identity and parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Info {
    /// [`PROTOCOL_VERSION`] of the firmware.
    pub protocol_version: u16,
    /// Firmware name, e.g. `chasles-firmware`.
    pub firmware: String<24>,
    /// Firmware version `[major, minor, patch]`.
    pub version: [u8; 3],
    /// Board name, e.g. `qemu-mps2-an386` or `sim`.
    pub board: String<24>,
    /// Number of joints of the active model.
    pub dof: u8,
    /// Control loop rate.
    pub tick_hz: u16,
    /// Largest frame payload the device accepts (bytes before CRC and COBS).
    pub max_payload: u16,
    /// Telemetry period in ticks (0 = off).
    pub telemetry_period: u16,
    /// Command watchdog timeout while moving.
    pub watchdog_ms: u16,
    /// Unit of [`Counters::worst_step_cost`] and [`Counters::last_step_cost`].
    pub cost_unit: CostUnit,
    /// The configuration in force and in storage.
    pub config: ConfigStatus,
}

/// The unit a board measures the control step's cost in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CostUnit {
    /// CPU cycles (SysTick counts scaled to the core clock).
    Cycles,
    /// Nanoseconds of wall-clock time.
    Nanoseconds,
}

/// The controller's mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// Zero velocity commanded; nothing held.
    Idle,
    /// Holding a joint position (joint-space P).
    Hold,
    /// Joint-space move to a target.
    JointMove,
    /// Straight-line move to a tool pose ([`Command::MoveToPose`], [`Command::MoveLine`]).
    PoseMove,
    /// Jogging with a commanded twist.
    Jog,
    /// Decelerating to a stop (then hold, or faulted when the stop is a fault's).
    Stopping,
    /// Stopped by a fault; motion commands are refused until it is cleared.
    Faulted,
    /// Homing a joint by its limit switch ([`Command::Home`]).
    Homing,
    /// Following a stream of targets ([`Command::StreamJoints`], [`Command::StreamPose`]).
    Streaming,
    /// Running a waypoint program ([`Command::ProgramRun`]).
    Program,
}

/// Why the controller faulted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Fault {
    /// Emergency stop (latched until cleared).
    EStop,
    /// No valid frame within the watchdog timeout while moving.
    LinkLost,
    /// A joint position reading was not finite.
    SensorFault {
        /// The joint.
        joint: u8,
    },
    /// A joint is outside its position limits by more than the allowed margin.
    LimitViolation {
        /// The joint.
        joint: u8,
    },
    /// The control law failed (non-finite result or singular without damping).
    ControlFailure,
    /// A joint lagged its trajectory by more than the controller's tracking bound.
    TrackingError {
        /// The joint.
        joint: u8,
    },
    /// A ramped stop lasted longer than its profile plus a margin.
    StopTimeout,
    /// Too many consecutive control ticks were missed (the loop overran).
    Overrun,
    /// A joint's limit switch was not found within its homing travel limit or timeout.
    HomingFailed {
        /// The joint.
        joint: u8,
    },
}

/// Why a model or the links' inertias were rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ModelError {
    /// The model (or the inertia list) has a different number of joints than the
    /// device.
    WrongJointCount {
        /// The device's joints.
        expected: u8,
        /// The model's screws or limits, or the inertias.
        got: u8,
    },
    /// The core refused the chain ([`Chain::new`](chasles_core::Chain::new),
    /// [`Chain::with_limits`](chasles_core::Chain::with_limits)); the core's error,
    /// whole.
    Chain(WireChainError),
    /// A prismatic joint has an infinite position limit.
    PositionLimitInfinite {
        /// The joint.
        joint: u8,
    },
    /// A limit is wider than the firmware's hard limit for that joint (an upload may
    /// narrow the hard limits, never widen them).
    WiderThanHardLimits {
        /// The joint.
        joint: u8,
    },
    /// A link's inertia is not a physical rigid body
    /// ([`LinkInertia::new`](chasles_core::LinkInertia::new)).
    Inertia {
        /// The link (= its joint).
        link: u8,
        /// Why.
        error: WireInertiaError,
    },
    /// Every link is massless without rotational inertia (send an empty list to clear).
    NoInertia,
    /// A link's frame at home, or gravity, is not finite.
    NonFinite,
    /// A joint's acceleration or jerk limit is below the floor a model may set
    /// ([`MIN_ACCELERATION`], [`MIN_JERK`]).
    LimitBelowFloor {
        /// The joint.
        joint: u8,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::WrongJointCount { expected, got } => {
                write!(f, "the device has {expected} joints, the model {got}")
            }
            Self::Chain(e) => fmt::Display::fmt(&e, f),
            Self::PositionLimitInfinite { joint } => {
                write!(f, "prismatic joint {joint} has an infinite position limit")
            }
            Self::WiderThanHardLimits { joint } => write!(
                f,
                "joint {joint}'s limits are wider than the firmware's hard limits"
            ),
            Self::Inertia { link, error } => write!(f, "link {link}: {error}"),
            Self::NoInertia => f.write_str("every link is massless"),
            Self::NonFinite => f.write_str("a link frame or gravity is not finite"),
            Self::LimitBelowFloor { joint } => write!(
                f,
                "joint {joint}'s acceleration or jerk limit is below the floor ({MIN_ACCELERATION} rad/s², {MIN_JERK} rad/s³)"
            ),
        }
    }
}

/// The value an [`Refusal::OutOfRange`] refusal is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Param {
    /// [`Gains::linear`].
    LinearGain,
    /// [`Gains::angular`].
    AngularGain,
    /// [`Gains::joint`].
    JointGain,
    /// [`Gains::damping`].
    Damping,
    /// [`Gains::sigma_threshold`].
    SigmaThreshold,
    /// [`Gains::deceleration`].
    Deceleration,
    /// [`Command::SetTelemetry`]'s period.
    TelemetryPeriod,
    /// [`Command::SetWatchdog`]'s timeout.
    WatchdogTimeout,
    /// A jog twist's linear speed.
    JogLinearSpeed,
    /// A jog twist's angular speed.
    JogAngularSpeed,
    /// A jog's deadline.
    JogDuration,
    /// [`Tolerance::position`].
    PositionTolerance,
    /// [`Tolerance::orientation`].
    OrientationTolerance,
    /// [`MotionScale::speed`].
    SpeedScale,
    /// [`MotionScale::accel`].
    AccelScale,
    /// A stream's deadline ([`Command::StreamJoints`]).
    StreamDeadline,
    /// A program segment's blend tolerance ([`ProgramSegment::blend`]).
    BlendTolerance,
}

impl Param {
    /// The parameter's name as the host's options and messages spell it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::LinearGain => "linear gain",
            Self::AngularGain => "angular gain",
            Self::JointGain => "joint gain",
            Self::Damping => "damping",
            Self::SigmaThreshold => "sigma threshold",
            Self::Deceleration => "deceleration",
            Self::TelemetryPeriod => "telemetry period",
            Self::WatchdogTimeout => "watchdog timeout",
            Self::JogLinearSpeed => "jog linear speed",
            Self::JogAngularSpeed => "jog angular speed",
            Self::JogDuration => "jog duration",
            Self::PositionTolerance => "position tolerance",
            Self::OrientationTolerance => "orientation tolerance",
            Self::SpeedScale => "speed fraction",
            Self::AccelScale => "acceleration fraction",
            Self::StreamDeadline => "stream deadline",
            Self::BlendTolerance => "blend tolerance",
        }
    }
}

/// Why a received frame was dropped before it reached the application
/// ([`DeviceMsg::FrameDropped`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ChannelError {
    /// The frame's CRC did not match.
    BadCrc,
    /// The frame's COBS structure was broken or it was shorter than its CRC.
    Truncated,
    /// The frame exceeded the maximum frame length.
    TooLong,
    /// The payload was not a request, and not even its sequence number could be read.
    Undecodable,
}

impl fmt::Display for ChannelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::BadCrc => "frame CRC mismatch",
            Self::Truncated => "frame truncated or badly COBS-encoded",
            Self::TooLong => "frame longer than the maximum",
            Self::Undecodable => "payload is not a valid message",
        })
    }
}

/// Why a request was refused. One variant per reason; a refused request changes
/// nothing on the device. (Frames dropped before a request could be read are
/// [`ChannelError`]s.)
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Refusal {
    /// The payload was not a valid request (its sequence number could be read).
    Undecodable,
    /// The command's variant index is not known to this firmware.
    UnknownCommand,
    /// The command is not allowed in the current mode.
    WrongMode {
        /// The current mode.
        mode: Mode,
    },
    /// The controller is faulted; clear the fault first.
    Faulted {
        /// The active fault.
        fault: Fault,
    },
    /// A value was NaN or infinite.
    NotFinite,
    /// A joint target is outside that joint's position limits.
    JointOutOfLimits {
        /// The joint.
        joint: u8,
    },
    /// A non-joint value is out of its range (the firmware's README lists them).
    OutOfRange {
        /// Which value.
        param: Param,
    },
    /// A joint vector has the wrong length.
    WrongJointCount {
        /// The device's joints.
        expected: u8,
        /// The vector's length.
        got: u8,
    },
    /// A pose's rotation is not a rotation matrix.
    InvalidPose,
    /// The uploaded model was invalid; the old one stays.
    InvalidModel(ModelError),
    /// The device cannot take the command now (e.g. still decelerating); retry.
    Busy,
    /// A straight-line move's segment leaves the workspace or the joint limits.
    PathUnreachable,
    /// [`Command::ClearFault`] named a fault that is not the active one.
    FaultMismatch {
        /// The active fault (none: nothing to clear).
        active: Option<Fault>,
    },
    /// Another session controls the device (sent by a port broker shared by several
    /// host programs, never by the firmware): observers may query, stop and e-stop only.
    NotController,
    /// The move's trajectory could not be planned from the current state.
    PlanningFailed,
    /// A copy of a request that already ran arrived after its reply was forgotten
    /// (later than [`REPLY_TTL_MS`] after the first, or behind too many newer
    /// requests): it was not executed again. Read the state to see what it did.
    StaleRetry,
    /// The device has no configuration in force: commission it (hard limits, model,
    /// joints) and save, or restore a backup.
    Unconfigured,
    /// These joints (bit `i` = joint `i`) are not homed or calibrated: only homing,
    /// calibration and jogging at reduced speed are accepted.
    NotHomed {
        /// Bit `i` set: joint `i` is not ready.
        joints: u16,
    },
    /// Commissioning commands need the drives disabled: latch the e-stop first.
    DrivesEnabled,
    /// The device has no storage for its configuration.
    NoStorage,
    /// A joint's setup is invalid (a scale not positive or not finite, homing speeds or
    /// bounds not positive, a homing the drive cannot do).
    InvalidSetup {
        /// The joint.
        joint: u8,
    },
    /// The joint's homing is not by a limit switch (for [`Command::Home`]), or no
    /// joint's is.
    NoHoming {
        /// The joint (`u8::MAX`: none of them).
        joint: u8,
    },
    /// A stream target that is not after the latest one seen (a late or repeated
    /// target): ignored.
    StaleTarget {
        /// The latest target's `stream_seq`.
        latest: u32,
    },
    /// A streamed pose with no joint solution within the limits near the commanded
    /// configuration: the last reachable target is kept.
    PoseUnreachable,
    /// The program named is not the device's current one (another upload replaced it,
    /// or it was never opened): open one with [`Command::ProgramClear`].
    ProgramMismatch {
        /// The current program.
        current: u32,
    },
    /// The program holds [`PROGRAM_CAPACITY`] segments already.
    ProgramFull {
        /// The most segments a program holds.
        capacity: u8,
    },
    /// A segment appended out of order (lost or repeated): nothing was added.
    ProgramOrder {
        /// The index the next segment must have (the segments held).
        expected: u8,
    },
    /// The program has no segments.
    ProgramEmpty,
    /// [`Command::JogRenew`] of a jog that is no longer running (stopped by anyone, its
    /// deadline passed, a fault, another move): nothing moved.
    JogEnded,
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Undecodable => f.write_str("payload is not a valid message"),
            Self::UnknownCommand => f.write_str("unknown command"),
            Self::WrongMode { mode } => write!(f, "not allowed in mode {mode:?}"),
            Self::Faulted { fault } => write!(f, "controller is faulted ({fault:?})"),
            Self::NotFinite => f.write_str("value is not finite"),
            Self::JointOutOfLimits { joint } => {
                write!(f, "joint {joint} target is outside its limits")
            }
            Self::OutOfRange { param } => write!(f, "{} out of range", param.name()),
            Self::WrongJointCount { expected, got } => {
                write!(f, "expected {expected} joints, got {got}")
            }
            Self::InvalidPose => f.write_str("rotation is not a rotation matrix"),
            Self::InvalidModel(e) => write!(f, "invalid model: {e}"),
            Self::Busy => f.write_str("device busy, retry"),
            Self::PathUnreachable => {
                f.write_str("the straight line leaves the workspace or the joint limits")
            }
            Self::FaultMismatch { active: Some(a) } => {
                write!(f, "the active fault is {a:?}, not the one named")
            }
            Self::FaultMismatch { active: None } => f.write_str("no fault is active"),
            Self::NotController => f.write_str(
                "another session controls the device (observers may query, stop and e-stop)",
            ),
            Self::PlanningFailed => f.write_str("the move could not be planned"),
            Self::StaleRetry => f.write_str(
                "a late retry of a request that already ran was not executed again; read the state",
            ),
            Self::Unconfigured => f.write_str("the device is not configured"),
            Self::NotHomed { joints } => write!(f, "joints not homed (mask {joints:#06x})"),
            Self::DrivesEnabled => {
                f.write_str("the drives are enabled: latch the e-stop to commission")
            }
            Self::NoStorage => f.write_str("the device has no configuration storage"),
            Self::InvalidSetup { joint } => write!(f, "joint {joint}'s setup is invalid"),
            Self::NoHoming { joint } => write!(f, "joint {joint} has no limit-switch homing"),
            Self::StaleTarget { latest } => {
                write!(
                    f,
                    "the stream target is not after the latest one ({latest})"
                )
            }
            Self::PoseUnreachable => {
                f.write_str("the pose has no joint solution within the limits near the arm")
            }
            Self::ProgramMismatch { current } => write!(
                f,
                "the program named is not the device's current one ({current})"
            ),
            Self::ProgramFull { capacity } => {
                write!(f, "the program holds its {capacity} segments already")
            }
            Self::ProgramOrder { expected } => {
                write!(
                    f,
                    "segment appended out of order (expected index {expected})"
                )
            }
            Self::ProgramEmpty => f.write_str("the program has no segments"),
            Self::JogEnded => f.write_str("the jog is no longer running"),
        }
    }
}

impl core::error::Error for Refusal {}

/// A successful reply.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
// No heap to box the big variant into; a message is decoded into one stack slot.
#[allow(clippy::large_enum_variant)]
pub enum Reply {
    /// To [`Command::Ping`].
    Pong {
        /// The request's nonce.
        nonce: u32,
    },
    /// To [`Command::GetInfo`].
    Info(Info),
    /// To [`Command::GetModel`].
    Model(Model),
    /// To [`Command::GetState`].
    State(Telemetry),
    /// The command was applied (stop, e-stop, clear fault, set model/gains/rates).
    Done,
    /// A move or jog was started (or a jog renewed); completion is reported by
    /// [`Event::MoveFinished`] and in [`Telemetry::last_move`].
    MoveStarted {
        /// The move's id.
        move_id: u32,
    },
    /// To [`Command::GetGains`].
    Gains(Gains),
    /// To [`Command::ComputeFk`]: the tool pose.
    Fk(WirePose),
    /// To [`Command::MoveJointsScaled`] and [`Command::MoveLine`]: the move started,
    /// planned to take `duration` seconds (a straight line may take longer where the
    /// joint limits slow it).
    MovePlanned {
        /// The move's id.
        move_id: u32,
        /// Planned duration in seconds.
        duration: f32,
    },
    /// To [`Command::GetInertias`]: the links' inertias (empty when none are set).
    Inertias {
        /// One per joint, or none.
        links: WireInertias,
    },
    /// To [`Command::GetHardLimits`].
    HardLimits {
        /// One per joint.
        limits: Vec<WireJointLimits, MAX_JOINTS>,
    },
    /// To [`Command::GetJointSetup`].
    JointSetup(JointSetup),
    /// To [`Command::GetRaw`]: each drive's raw count (0 for direct drives).
    Raw {
        /// One per joint.
        counts: Vec<i32, MAX_JOINTS>,
    },
    /// To [`Command::StreamJoints`] / [`Command::StreamPose`]: the target was taken.
    StreamTarget {
        /// The stream's move id (one per stream, as [`Reply::MoveStarted`]).
        move_id: u32,
        /// The planned time to reach it at rest (s).
        duration: f32,
        /// Bit per joint: clamped to its position limits.
        clamped: u16,
    },
    /// To [`Command::ProgramClear`]: the queue is empty, program `program` is open.
    ProgramOpened {
        /// The program's name, for [`Command::ProgramAppend`] and [`Command::ProgramRun`].
        program: u32,
    },
    /// To [`Command::ProgramAppend`]: the segment was added.
    ProgramAppended {
        /// The segments the program now holds.
        count: u8,
    },
    /// To [`Command::ProgramRun`]: the program started as move `move_id`.
    ProgramStarted {
        /// The move's id (one for the whole program).
        move_id: u32,
        /// Its segments.
        segments: u8,
        /// The first segment's planned duration (s).
        duration: f32,
    },
}

impl Reply {
    /// The reply's name as the protocol documents it (for logs and messages).
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::Pong { .. } => "Pong",
            Self::Info(_) => "Info",
            Self::Model(_) => "Model",
            Self::State(_) => "State",
            Self::Done => "Done",
            Self::MoveStarted { .. } => "MoveStarted",
            Self::Gains(_) => "Gains",
            Self::Fk(_) => "Fk",
            Self::MovePlanned { .. } => "MovePlanned",
            Self::Inertias { .. } => "Inertias",
            Self::HardLimits { .. } => "HardLimits",
            Self::JointSetup(_) => "JointSetup",
            Self::Raw { .. } => "Raw",
            Self::StreamTarget { .. } => "StreamTarget",
            Self::ProgramOpened { .. } => "ProgramOpened",
            Self::ProgramAppended { .. } => "ProgramAppended",
            Self::ProgramStarted { .. } => "ProgramStarted",
        }
    }
}

/// The reply to one request.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Response {
    /// The request's sequence number.
    pub seq: u32,
    /// What happened.
    pub result: Result<Reply, Refusal>,
}

/// How the latest move ended, or that it is running.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MoveStatus {
    /// No move since boot.
    None,
    /// Running.
    Active,
    /// Reached its target (inside the tolerance); the arm holds there.
    Reached,
    /// Ended by [`Command::Stop`] or a jog deadline.
    Stopped,
    /// Replaced by another move.
    Preempted,
    /// Could not make progress (e.g. blocked by a position limit); holding.
    Stalled,
    /// Ended by a fault.
    Aborted,
    /// Could not continue within the joint limits (a straight line through a
    /// singularity or into a position limit); stopped with a ramp, holding.
    Blocked,
    /// A stream whose next target did not come within its deadline: stopped with a
    /// ramp, holding.
    StreamEnded,
}

/// A move's id and status.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MoveReport {
    /// The id from [`Reply::MoveStarted`] (0 before the first move).
    pub id: u32,
    /// Its status.
    pub status: MoveStatus,
}

/// Bits of [`Telemetry::flags`].
pub mod flags {
    /// The e-stop is latched.
    pub const ESTOP_LATCHED: u16 = 1 << 0;
    /// The last command was scaled down to respect a velocity limit.
    pub const VELOCITY_LIMITED: u16 = 1 << 1;
    /// A joint was blocked at a position limit.
    pub const POSITION_LIMITED: u16 = 1 << 2;
    /// The DLS damping was active (near a singularity).
    pub const DAMPED: u16 = 1 << 3;
    /// The command watchdog is armed (moving).
    pub const WATCHDOG_ARMED: u16 = 1 << 4;
}

/// Link and loop counters (wrapping).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counters {
    /// Frames received that decoded to a request.
    pub frames_ok: u32,
    /// Frames dropped for a CRC mismatch.
    pub crc_errors: u32,
    /// Frames dropped as truncated / badly COBS-encoded.
    pub truncated: u32,
    /// Frames dropped for exceeding the maximum length.
    pub oversized: u32,
    /// Frames with a good CRC that did not decode (or named an unknown command).
    pub undecodable: u32,
    /// Outgoing messages dropped because the transmit queue was full.
    pub tx_dropped: u32,
    /// Control ticks missed because a step ran late.
    pub loop_overruns: u32,
    /// The most expensive control step so far ([`Info::cost_unit`]).
    pub worst_step_cost: u32,
    /// The last control step's cost.
    pub last_step_cost: u32,
    /// Received bytes the board lost before the controller saw them (its receive ring
    /// full, a UART overrun).
    pub rx_overruns: u32,
    /// Read/write errors the board's serial port reported (framing, noise, parity) —
    /// not [`ChannelError`]s, which are counted by cause in the fields above.
    pub link_errors: u32,
}

/// The periodic state report (also the reply to [`Command::GetState`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Telemetry {
    /// Control ticks since boot (wrapping).
    pub tick: u32,
    /// Current mode.
    pub mode: Mode,
    /// The active fault, when faulted.
    pub fault: Option<Fault>,
    /// [`flags`] bits.
    pub flags: u16,
    /// Measured joint positions.
    pub positions: JointVec,
    /// Commanded joint velocities.
    pub velocities: JointVec,
    /// Tool pose `g_st(θ)` at the measured positions.
    pub tool: WirePose,
    /// Pose move: `‖p_d − p‖` (m).
    pub position_error: Option<f32>,
    /// Pose move: rotation angle to the target (rad).
    pub orientation_error: Option<f32>,
    /// Joint move / hold: `‖θ_d − θ‖`.
    pub joint_error: Option<f32>,
    /// Estimated smallest singular value of the Jacobian in use.
    pub sigma_min: Option<f32>,
    /// The latest move.
    pub last_move: MoveReport,
    /// Link and loop counters.
    pub counters: Counters,
    /// Largest `|θ_ref − θ|` over the joints while following a trajectory.
    pub tracking_error: Option<f32>,
    /// Gravity torques `g(q)` at the measured positions (N m, or N for prismatic
    /// joints), when the links' inertias are set ([`Command::SetInertias`]).
    pub gravity_torque: Option<JointVec>,
    /// Bit `i` set: joint `i` is homed or calibrated (its position is known).
    pub ready: u16,
    /// Bit `i` set: joint `i`'s position was assumed ([`Command::ConfirmPose`]), not
    /// measured.
    pub assumed: u16,
    /// The program running ([`Mode::Program`]), when one runs.
    pub program: Option<ProgramProgress>,
}

/// Something that happened, sent once when it happens (telemetry carries the lasting
/// state, so a lost event loses nothing).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Event {
    /// A move ended.
    MoveFinished {
        /// The move.
        move_id: u32,
        /// How.
        status: MoveStatus,
    },
    /// The controller faulted.
    Faulted {
        /// Why.
        fault: Fault,
    },
    /// A segment of the running program ended: blended into the next one (the arm went
    /// on without stopping), or reached at rest.
    SegmentFinished {
        /// The program's move id.
        move_id: u32,
        /// The segment (0 first).
        segment: u8,
        /// Blended into the next segment (not stopped at its end point).
        blended: bool,
    },
}

/// Device → host.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
// No heap to box the big variant into; a message is decoded into one stack slot.
#[allow(clippy::large_enum_variant)]
pub enum DeviceMsg {
    /// The reply to a request.
    Response(Response),
    /// A periodic state report.
    Telemetry(Telemetry),
    /// Something happened.
    Event(Event),
    /// A received frame was dropped before a sequence number could be read from it
    /// (bad CRC, truncated, too long, undecodable header).
    FrameDropped(ChannelError),
}
