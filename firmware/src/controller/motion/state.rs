//! The motion's mode and what goes with it: the state machine's states, what the
//! last step saw (for telemetry), and the thresholds the modes share.

use chasles_core::control::{self, LimitReport, ReferenceFrame};
use chasles_core::trajectory::{AxisLimits, AxisState, MoveTime};
use chasles_core::{Joints, Pose, Twist};
use chasles_wire::{flags, Fault, Mode, MotionScale, Tolerance};

/// A straight-line move waiting for the arm to stop before it starts.
#[derive(Clone, Copy, Debug)]
pub(super) struct PendingLine {
    pub target: Pose<f32>,
    pub tolerance: Tolerance,
    pub scale: MotionScale,
}

/// What to do once a stop has finished.
#[derive(Clone, Copy, Debug)]
pub(super) enum AfterStop {
    Hold,
    Fault(Fault),
    Line(PendingLine),
    /// A program whose first segment is a line, waiting for the arm to stop
    /// ([`super::program`]).
    Program,
    /// A move ended within its tolerance with the command still moving (the feedback
    /// on the last of a line's pose error): the ramp down into hold. Reported as hold,
    /// and a new move may start from it (planned from the state it ramps through).
    Settle,
}

/// The mode with its data.
#[derive(Clone, Copy, Debug)]
// One mode at a time, in one slot of the controller; no heap to box the big ones.
#[allow(clippy::large_enum_variant)]
pub(super) enum State<const N: usize> {
    Idle,
    Hold {
        target: Joints<f32, N>,
    },
    /// Following the controller's joint trajectory (kept outside the state, so the
    /// state stays small to copy).
    JointMove {
        /// The time into the move (compensated: no drift over hours of ticks).
        t: MoveTime<f32>,
        target: Joints<f32, N>,
    },
    /// Following the controller's straight line (kept outside the state).
    LineMove,
    /// Following a stream's latest target on the controller's joint trajectory (as a
    /// joint move; the stream's own state is kept outside).
    Stream {
        /// The time into the latest target's trajectory.
        t: MoveTime<f32>,
        target: Joints<f32, N>,
    },
    /// Running a program's joint segment on the controller's joint trajectory (as a
    /// joint move; the program's queue is kept outside the state).
    Program {
        /// The time into the segment's trajectory.
        t: MoveTime<f32>,
        /// The segment's end point.
        target: Joints<f32, N>,
    },
    /// Running a program's line segment on the controller's straight line.
    ProgramLine,
    Jog {
        twist: Twist<f32>,
        frame: ReferenceFrame,
        until: u32,
        /// The fraction of the twist commanded (`velocity`), with its rate and jerk
        /// limited: a jog and its stop ramp the twist, so the tool stays on the
        /// commanded direction ([`super::jog`]).
        ramp: AxisState<f32>,
        /// Stopping (deadline or `Stop`): the fraction ramps to zero, then hold.
        ending: bool,
        /// A renewal with a twist of another direction: the fraction ramps to zero
        /// on this twist's line, then the jog goes on with that one.
        next: Option<(Twist<f32>, ReferenceFrame)>,
        /// Ending in a fault (the watchdog, an overrun, a sensor): latched once the
        /// fraction is at rest, the stop on the jog's line like any other.
        fault: Option<Fault>,
    },
    Stopping {
        then: AfterStop,
        /// The stop's profile, frozen when it started.
        limits: [AxisLimits<f32>; N],
        /// Control steps the stop may still take (counted in steps, not in clock
        /// ticks: a stalled loop does not time a stop out).
        ticks_left: u32,
    },
    Faulted {
        fault: Fault,
    },
    /// Homing joints by their limit switches (the run is kept outside the state).
    Homing,
}

impl<const N: usize> State<N> {
    pub(super) fn mode(&self) -> Mode {
        match self {
            Self::Idle => Mode::Idle,
            Self::Hold { .. } => Mode::Hold,
            Self::JointMove { .. } => Mode::JointMove,
            Self::LineMove => Mode::PoseMove,
            Self::Stream { .. } => Mode::Streaming,
            Self::Program { .. } | Self::ProgramLine => Mode::Program,
            Self::Jog { ending: true, .. } => Mode::Stopping,
            Self::Jog { .. } => Mode::Jog,
            Self::Stopping {
                then: AfterStop::Settle,
                ..
            } => Mode::Hold,
            Self::Stopping { .. } => Mode::Stopping,
            Self::Faulted { .. } => Mode::Faulted,
            Self::Homing => Mode::Homing,
        }
    }

    pub(super) fn moving(&self) -> bool {
        matches!(
            self,
            Self::JointMove { .. }
                | Self::LineMove
                | Self::Jog { .. }
                | Self::Homing
                | Self::Stream { .. }
                | Self::Program { .. }
                | Self::ProgramLine
        )
    }

    /// Ramping down into hold after a move ended (see [`AfterStop::Settle`]).
    pub(super) fn settling(&self) -> bool {
        matches!(
            self,
            Self::Stopping {
                then: AfterStop::Settle,
                ..
            }
        )
    }

    pub(super) fn pending_fault(&self) -> Option<Fault> {
        match self {
            Self::Stopping {
                then: AfterStop::Fault(f),
                ..
            }
            | Self::Jog { fault: Some(f), .. } => Some(*f),
            _ => None,
        }
    }
}

/// What the last control step saw (for telemetry).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(in crate::controller) struct Diag {
    /// The position error (m) to the target or the reference.
    pub position_error: Option<f32>,
    /// The orientation error (rad).
    pub orientation_error: Option<f32>,
    /// The joint-space error to a joint target.
    pub joint_error: Option<f32>,
    /// The smallest singular value the law's DLS solve saw.
    pub sigma_min: Option<f32>,
    /// The `flags::*` of what limited or damped the command.
    pub flags: u16,
}

impl Diag {
    pub(super) fn of(d: &control::Diagnostics<f32>) -> Self {
        Self {
            position_error: d.position_error,
            orientation_error: d.orientation_error,
            joint_error: d.joint_error,
            sigma_min: d.sigma_min,
            flags: limit_flags(&d.limits) | if d.damping > 0.0 { flags::DAMPED } else { 0 },
        }
    }
}

fn limit_flags(r: &LimitReport<f32>) -> u16 {
    let mut f = 0;
    if r.scale < 1.0 {
        f |= flags::VELOCITY_LIMITED;
    }
    if r.position_limited_count > 0 {
        f |= flags::POSITION_LIMITED;
    }
    f
}

/// `now` is at or past `t` (wrapping tick arithmetic).
pub(super) fn reached(now: u32, t: u32) -> bool {
    now.wrapping_sub(t) < (1 << 31)
}

/// The fraction of each joint's acceleration and jerk limits a ramped stop uses.
pub(super) const STOP_HEADROOM: f32 = 0.98;

/// A stop into a fault ends (the drives get zero) once every command is below this.
pub(super) const FAULT_AT_REST: f32 = 1e-7;

/// Velocities below this count as stopped (rad/s or m/s).
pub(super) const STOPPED: f32 = 1e-4;

/// What the output guard did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Guarded<const N: usize> {
    pub velocity: Joints<f32, N>,
    /// The acceleration each joint's step implies over the tick.
    pub acceleration: Joints<f32, N>,
    /// The fraction of the requested change that was applied (1: none withheld).
    pub scale: f32,
    pub flags: u16,
}
