//! How the device's messages read to people: joints by name, faults, refusals, modes
//! and move statuses in words (never Rust's `Debug` text).
//!
//! The wire numbers joints from 0; people read `q1 … qN`, or the URDF's joint names
//! when the model came from one. Every user-facing string that names a joint goes
//! through [`JointNames::name`].
//!
//! ```
//! use chasles_wire::Fault;
//! use chasles_host::text::{self, JointNames};
//!
//! let numbered = JointNames::numbered();
//! assert_eq!(text::fault(Fault::TrackingError { joint: 0 }, &numbered),
//!            "tracking error on q1 (it lagged its trajectory beyond the controller's bound)");
//! let named = JointNames::new(vec!["shoulder_pan".into(), "elbow".into()]);
//! assert_eq!(named.name(1u8), "elbow");
//! assert_eq!(named.name(2u8), "q3");
//! ```

use chasles_core::chain::ChainError;
use chasles_wire::{Fault, Mode, ModelError, MoveStatus, Refusal, MIN_ACCELERATION, MIN_JERK};

/// The names joints are shown by: the URDF's when known, else `q1 … qN`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct JointNames(Vec<String>);

impl JointNames {
    /// No names known: joints read `q1 … qN`.
    #[must_use]
    pub fn numbered() -> Self {
        Self(Vec::new())
    }

    /// The given names, in the device's joint order (e.g. a URDF chain's joints).
    #[must_use]
    pub fn new(names: Vec<String>) -> Self {
        Self(names)
    }

    /// The name of the joint with 0-based wire index `index`: its URDF name, or
    /// `q{index + 1}` when none is known (or the name is empty).
    #[must_use]
    pub fn name(&self, index: impl Into<usize>) -> String {
        let i = index.into();
        match self.0.get(i) {
            Some(n) if !n.trim().is_empty() => n.clone(),
            _ => format!("q{}", i + 1),
        }
    }

    /// The names of the first `n` joints.
    #[must_use]
    pub fn first(&self, n: usize) -> Vec<String> {
        (0..n).map(|i| self.name(i)).collect()
    }
}

/// A mode in words: `idle`, `holding`, `joint move`, ...
#[must_use]
pub fn mode(m: Mode) -> &'static str {
    match m {
        Mode::Idle => "idle",
        Mode::Hold => "holding",
        Mode::JointMove => "joint move",
        Mode::PoseMove => "pose move",
        Mode::Jog => "jogging",
        Mode::Stopping => "stopping",
        Mode::Faulted => "faulted",
        Mode::Homing => "homing",
        Mode::Streaming => "streaming",
        Mode::Program => "running a program",
    }
}

/// A move's status in words: `running`, `reached`, `stopped`, ...
#[must_use]
pub fn move_status(s: MoveStatus) -> &'static str {
    match s {
        MoveStatus::None => "none yet",
        MoveStatus::Active => "running",
        MoveStatus::Reached => "reached",
        MoveStatus::Stopped => "stopped",
        MoveStatus::Preempted => "replaced by another move",
        MoveStatus::Stalled => "stalled",
        MoveStatus::Aborted => "aborted by a fault",
        MoveStatus::Blocked => "blocked by the joint limits",
        MoveStatus::StreamEnded => "stream ended (no target within its deadline)",
    }
}

/// A fault in words, naming its joint: `e-stop latched`, `tracking error on elbow (…)`.
#[must_use]
pub fn fault(f: Fault, joints: &JointNames) -> String {
    match f {
        Fault::EStop => "e-stop latched".to_owned(),
        Fault::LinkLost => {
            "link lost (no valid frame within the watchdog timeout while moving)".to_owned()
        }
        Fault::SensorFault { joint } => format!(
            "sensor fault on {} (its drive's position could not be read: not a finite number, no reply, or an encoder parting from the step count: lost steps)",
            joints.name(joint)
        ),
        Fault::LimitViolation { joint } => format!(
            "limit violation on {} (outside its position limits by more than the margin)",
            joints.name(joint)
        ),
        Fault::ControlFailure => {
            "control failure (the control law gave a non-finite or singular result)".to_owned()
        }
        Fault::TrackingError { joint } => format!(
            "tracking error on {} (it lagged its trajectory beyond the controller's bound)",
            joints.name(joint)
        ),
        Fault::StopTimeout => {
            "stop timeout (a ramped stop took longer than its profile)".to_owned()
        }
        Fault::Overrun => "loop overrun (too many control ticks missed in a row)".to_owned(),
        Fault::HomingFailed { joint } => format!(
            "homing failed on {} (its limit switch was not found within the travel limit or the timeout)",
            joints.name(joint)
        ),
    }
}

/// A fault's short name for tables and JSON: `e-stop`, `tracking error on q2`.
#[must_use]
pub fn fault_short(f: Fault, joints: &JointNames) -> String {
    match f {
        Fault::EStop => "e-stop".to_owned(),
        Fault::LinkLost => "link lost".to_owned(),
        Fault::SensorFault { joint } => format!("sensor fault on {}", joints.name(joint)),
        Fault::LimitViolation { joint } => format!("limit violation on {}", joints.name(joint)),
        Fault::ControlFailure => "control failure".to_owned(),
        Fault::TrackingError { joint } => format!("tracking error on {}", joints.name(joint)),
        Fault::StopTimeout => "stop timeout".to_owned(),
        Fault::Overrun => "loop overrun".to_owned(),
        Fault::HomingFailed { joint } => format!("homing failed on {}", joints.name(joint)),
    }
}

/// A chain the device refused, in words, naming its joint.
#[must_use]
pub fn chain_error(e: ChainError, joints: &JointNames) -> String {
    match e {
        ChainError::NonFinite { joint: Some(j) } => {
            format!("{} has a non-finite value", joints.name(j))
        }
        ChainError::AxisNotUnit { joint } => {
            format!("{}'s rotation axis is not unit length", joints.name(joint))
        }
        ChainError::BadPrismatic { joint } => format!(
            "{}'s prismatic screw must be (unit v, 0)",
            joints.name(joint)
        ),
        ChainError::LimitsOrder { joint } => {
            format!(
                "{}'s lower limit is above its upper limit",
                joints.name(joint)
            )
        }
        ChainError::VelocityLimit { joint } => {
            format!("{}'s velocity limit must be positive", joints.name(joint))
        }
        ChainError::AccelerationLimit { joint } => {
            format!(
                "{}'s acceleration limit must be positive",
                joints.name(joint)
            )
        }
        ChainError::JerkLimit { joint } => {
            format!("{}'s jerk limit must be positive", joints.name(joint))
        }
        ChainError::OutOfReach { joint: Some(j) } => {
            format!(
                "{}'s axis lies farther than 100 m from the base",
                joints.name(j)
            )
        }
        // The rest name no joint.
        other => other.to_string(),
    }
}

/// A model the device refused, in words, naming its joint.
#[must_use]
pub fn model_error(e: ModelError, joints: &JointNames) -> String {
    match e {
        ModelError::Chain(c) => chain_error(c.into(), joints),
        ModelError::PositionLimitInfinite { joint } => format!(
            "prismatic joint {} has an infinite position limit",
            joints.name(joint)
        ),
        ModelError::WiderThanHardLimits { joint } => format!(
            "{}'s limits are wider than the firmware's hard limits",
            joints.name(joint)
        ),
        ModelError::Inertia { link, error } => {
            format!("the link {} moves: {error}", joints.name(link))
        }
        ModelError::LimitBelowFloor { joint } => format!(
            "{}'s acceleration or jerk limit is below the floor ({MIN_ACCELERATION} rad/s², {MIN_JERK} rad/s³)",
            joints.name(joint)
        ),
        // The rest name no joint.
        other => other.to_string(),
    }
}

/// A refusal in words, naming its joint, fault or mode.
#[must_use]
pub fn refusal(r: Refusal, joints: &JointNames) -> String {
    match r {
        Refusal::WrongMode { mode: m } => format!("not allowed while {}", mode(m)),
        Refusal::Faulted { fault: f } => {
            format!("the controller is faulted: {}", fault_short(f, joints))
        }
        Refusal::JointOutOfLimits { joint } => {
            format!("the target of {} is outside its limits", joints.name(joint))
        }
        Refusal::InvalidModel(e) => format!("invalid model: {}", model_error(e, joints)),
        Refusal::FaultMismatch { active: Some(a) } => format!(
            "the active fault is {}, not the one named",
            fault_short(a, joints)
        ),
        Refusal::NotHomed { joints: mask } => format!(
            "{} not homed or calibrated: run `chasles home` / `chasles calibrate` (jogging works at 10 % speed until then)",
            joint_list(mask, joints)
        ),
        Refusal::Unconfigured => "the device is not configured: commission it (`chasles config`) and `chasles config save`, or `chasles config restore FILE`".to_owned(),
        Refusal::DrivesEnabled => "the drives are enabled: latch the e-stop first (`chasles estop`), then commission".to_owned(),
        Refusal::InvalidSetup { joint } => format!("the setup of {} is invalid", joints.name(joint)),
        Refusal::NoHoming { joint: u8::MAX } => "no joint homes by a limit switch".to_owned(),
        Refusal::NoHoming { joint } => format!("{} does not home by a limit switch", joints.name(joint)),
        Refusal::JogEnded => "the jog has ended (a stop from anywhere, its deadline, a fault or another move): start a new jog to move again".to_owned(),
        // The rest name no joint, mode or fault.
        other => other.to_string(),
    }
}

/// The joints whose bits are set in `mask`, by name: `shoulder_lift, elbow`.
#[must_use]
pub fn joint_list(mask: u16, joints: &JointNames) -> String {
    (0..16u8)
        .filter(|j| mask & (1 << j) != 0)
        .map(|j| joints.name(j).to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// A client error's message, naming joints by `joints` (the error's own `Display`
/// numbers them `q1 … qN`, not knowing the names).
#[must_use]
pub fn client_error(e: &crate::client::ClientError, joints: &JointNames) -> String {
    match e {
        crate::client::ClientError::Refused {
            command,
            seq,
            error,
        } => refused(command, *seq, *error, &refusal(*error, joints)),
        e => e.to_string(),
    }
}

/// What a request asked for, in words (`MoveJointsScaled` → "the joint move"); the
/// protocol's name for a command with no better one.
#[must_use]
pub fn command(name: &str) -> &str {
    match name {
        "MoveJoints" | "MoveJointsScaled" => "the joint move",
        "MoveToPose" | "MoveLine" => "the pose move",
        "Jog" => "the jog",
        "Stop" => "the stop",
        "ClearFault" => "the fault clear",
        "SetModel" => "the model upload",
        "SetInertias" => "the inertia upload",
        "SetGains" => "the gains",
        "SetTelemetry" => "the telemetry period",
        "SetWatchdog" => "the watchdog timeout",
        "ComputeFk" => "the forward kinematics",
        "SetHardLimits" => "the hard limits",
        "SetJointSetup" => "the joint setup",
        "SaveConfig" => "the configuration save",
        "FactoryReset" => "the factory reset",
        "Home" => "the homing",
        "CalibrateZero" => "the calibration",
        "ConfirmPose" => "the pose confirmation",
        other => other,
    }
}

/// The one-line message of a refused request: who refused what, its request number
/// (the sequence number on the line, for the logs), and why (`error` in words). Only
/// `chasles serve` refuses a session that does not control the arm.
#[must_use]
pub fn refused(command_name: &str, seq: u32, error: Refusal, why: &str) -> String {
    let by = if error == Refusal::NotController {
        "chasles serve"
    } else {
        "the device"
    };
    format!(
        "{by} refused {} (request #{seq}): {why}",
        command(command_name)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joints_are_one_based_or_named() {
        let q = JointNames::numbered();
        assert_eq!(q.name(0u8), "q1");
        assert_eq!(q.name(5u8), "q6");
        let n = JointNames::new(vec!["pan".into(), String::new()]);
        assert_eq!(n.name(0u8), "pan");
        assert_eq!(n.name(1u8), "q2");
        assert_eq!(n.first(3), ["pan", "q2", "q3"]);
    }

    #[test]
    fn faults_name_the_joint_and_never_debug_text() {
        let q = JointNames::numbered();
        assert_eq!(fault(Fault::EStop, &q), "e-stop latched");
        let t = fault(Fault::TrackingError { joint: 0 }, &q);
        assert!(t.starts_with("tracking error on q1 "), "{t}");
        let named = JointNames::new(vec!["shoulder".into(), "elbow".into()]);
        assert!(fault(Fault::LimitViolation { joint: 1 }, &named)
            .starts_with("limit violation on elbow "));
        assert!(fault(Fault::SensorFault { joint: 1 }, &named).contains("on elbow"));
        for f in [
            Fault::EStop,
            Fault::LinkLost,
            Fault::ControlFailure,
            Fault::StopTimeout,
            Fault::Overrun,
            Fault::SensorFault { joint: 2 },
        ] {
            let s = fault(f, &q);
            assert!(!s.contains('{') && !s.contains("joint: "), "{s}");
        }
    }

    #[test]
    fn refusals_name_joints_one_based() {
        let q = JointNames::numbered();
        assert_eq!(
            refusal(Refusal::JointOutOfLimits { joint: 0 }, &q),
            "the target of q1 is outside its limits"
        );
        assert_eq!(
            refusal(
                Refusal::Faulted {
                    fault: Fault::EStop
                },
                &q
            ),
            "the controller is faulted: e-stop"
        );
        assert_eq!(
            refusal(Refusal::WrongMode { mode: Mode::Jog }, &q),
            "not allowed while jogging"
        );
        let named = JointNames::new(vec!["a".into(), "wrist".into()]);
        assert_eq!(
            refusal(
                Refusal::InvalidModel(ModelError::WiderThanHardLimits { joint: 1 }),
                &named
            ),
            "invalid model: wrist's limits are wider than the firmware's hard limits"
        );
        assert_eq!(
            refusal(
                Refusal::InvalidModel(ModelError::Chain(
                    ChainError::AxisNotUnit { joint: 0 }.into()
                )),
                &named
            ),
            "invalid model: a's rotation axis is not unit length"
        );
        assert_eq!(
            refusal(
                Refusal::FaultMismatch {
                    active: Some(Fault::TrackingError { joint: 1 })
                },
                &named
            ),
            "the active fault is tracking error on wrist, not the one named"
        );
    }

    #[test]
    fn client_errors_use_the_names_given() {
        let e = crate::client::ClientError::Refused {
            command: "SetModel",
            seq: 4,
            error: Refusal::InvalidModel(ModelError::WiderThanHardLimits { joint: 0 }),
        };
        assert_eq!(
            e.to_string(),
            "the device refused the model upload (request #4): invalid model: q1's limits are wider than the firmware's hard limits"
        );
        assert_eq!(
            client_error(&e, &JointNames::new(vec!["shoulder_pan".into()])),
            "the device refused the model upload (request #4): invalid model: shoulder_pan's limits are wider than the firmware's hard limits"
        );
    }

    #[test]
    fn modes_and_statuses_are_words() {
        assert_eq!(mode(Mode::Faulted), "faulted");
        assert_eq!(mode(Mode::JointMove), "joint move");
        assert_eq!(move_status(MoveStatus::Reached), "reached");
        assert_eq!(move_status(MoveStatus::None), "none yet");
    }
}
