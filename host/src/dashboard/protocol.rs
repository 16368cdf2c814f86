//! The typed JSON messages between the page and the server.
//!
//! ```text
//!   page ── POST /api/command  {"type":"jog","frame":"base","twist":[..6]} ──▶ server
//!        ◀── 200 {"ok":true,"message":".."}  or  {"ok":false,"error":"<refusal>"}
//!   page ◀── GET /events (server-sent events), one JSON object per `data:` line:
//!            {"type":"hello",..}      what is connected: device or viewer, joints, limits
//!            {"type":"state",..}      telemetry (device) or offline FK (viewer), ≥ 30 Hz
//!            {"type":"link",..}       the device went away / came back
//! ```
//!
//! Every command is answered on its own request, so the page shows each refusal (the
//! server's own checks, the rate limit, or the device's [`Refusal`]) beside the
//! button that caused it.
//!
//! [`Refusal`]: chasles_wire::Refusal

use serde::{Deserialize, Serialize};

use super::geometry::{Frames, Matrix16};

/// The frame a jog twist is given in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum JogFrameName {
    /// Tool-origin velocity and angular velocity in base coordinates.
    Base,
    /// The body twist in tool coordinates.
    Tool,
}

/// A command from the page (the body of `POST /api/command`).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
// Commands without arguments are empty struct variants: serde refuses unknown fields
// only there, not on unit variants.
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum PageCommand {
    /// Emergency stop: never rate-limited, sent ahead of anything queued.
    Estop {},
    /// Clear a fault or a latched e-stop.
    Clear {},
    /// Decelerate to a stop and hold (also what releasing a jog button sends).
    Stop {},
    /// Start or renew a jog; the page repeats it every 100 ms while the button is held.
    Jog {
        /// Frame of the twist.
        frame: JogFrameName,
        /// `(vx, vy, vz, wx, wy, wz)`, m/s and rad/s.
        twist: Vec<f64>,
    },
    /// A jerk-limited joint move.
    MoveJoints {
        /// Target, one value per joint.
        q: Vec<f64>,
        /// Fraction of the velocity limits, [0.01, 1].
        speed: f64,
        /// Fraction of the acceleration limits, [0.01, 1].
        accel: f64,
    },
    /// Viewer without a device: the sliders' joint values.
    SetJoints {
        /// One value per joint.
        q: Vec<f64>,
    },
}

impl PageCommand {
    /// Its name, for messages and the rate limiter.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::Estop {} => "estop",
            Self::Clear {} => "clear",
            Self::Stop {} => "stop",
            Self::Jog { .. } => "jog",
            Self::MoveJoints { .. } => "move_joints",
            Self::SetJoints { .. } => "set_joints",
        }
    }
}

/// The answer to one command.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CommandReply {
    /// Done (or, for a move, started).
    pub ok: bool,
    /// What happened, for the page's log.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    /// Why it was refused: by the server's checks, the rate limit, or the device.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl CommandReply {
    /// Done.
    #[must_use]
    pub fn ok(message: impl Into<String>) -> Self {
        Self {
            ok: true,
            message: Some(message.into()),
            error: None,
        }
    }

    /// Refused.
    #[must_use]
    pub fn refused(error: impl Into<String>) -> Self {
        Self {
            ok: false,
            message: None,
            error: Some(error.into()),
        }
    }
}

/// The device as it introduced itself.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DeviceInfo {
    /// The port.
    pub port: String,
    /// Firmware name and version.
    pub firmware: String,
    /// Board name.
    pub board: String,
    /// Control rate.
    pub tick_hz: u32,
    /// Ticks between telemetry frames.
    pub telemetry_period: u16,
    /// The command watchdog's timeout while moving.
    pub watchdog_ms: u16,
}

/// A message on the event stream.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServerMsg {
    /// Sent first on every stream, and again after the device came back.
    Hello {
        /// `device` or `viewer`.
        source: &'static str,
        /// Joint names, base to tool.
        joint_names: Vec<String>,
        /// Position limits `[lower, upper]` per joint (`null` for unlimited).
        limits: Vec<[Option<f64>; 2]>,
        /// The device, when there is one.
        device: Option<DeviceInfo>,
        /// The URDF file, in viewer mode.
        urdf: Option<String>,
    },
    /// The arm's state.
    State(Box<StateMsg>),
    /// The link went away or came back.
    Link {
        /// Whether the device answers.
        connected: bool,
        /// What happened.
        message: String,
    },
}

/// Link quality as the client sees it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct LinkQuality {
    /// Telemetry frames received.
    pub telemetry: u64,
    /// Telemetry frames lost (gaps in the tick sequence).
    pub telemetry_missed: u64,
    /// Requests sent again after a timeout.
    pub retries: u64,
    /// Frames that failed their CRC on the host.
    pub bad_crc: u64,
    /// Replies nobody waited for.
    pub stale_replies: u64,
    /// Round trip of the latest ping (ms).
    pub rtt_ms: Option<f64>,
    /// Times the link was re-established.
    pub reconnects: u64,
}

/// One state update: the device's telemetry, or the viewer's offline FK.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StateMsg {
    /// Counts the updates this server sent (the page shows it; tests watch it advance).
    pub seq: u64,
    /// Seconds on the device's clock (viewer: since the server started).
    pub time_s: f64,
    /// Control tick (viewer: 0).
    pub tick: u32,
    /// Mode (`Viewer` without a device).
    pub mode: String,
    /// The mode in words (`joint move`, `faulted`, ...).
    pub mode_text: String,
    /// The active fault (its protocol name, e.g. `EStop`).
    pub fault: Option<String>,
    /// The active fault in words, naming its joint (`tracking error on elbow (…)`).
    pub fault_text: Option<String>,
    /// Names of the flags set.
    pub flags: Vec<&'static str>,
    /// Joint positions.
    pub positions: Vec<f64>,
    /// Commanded joint velocities.
    pub velocities: Vec<f64>,
    /// The tool position in the base frame (m).
    pub tool_xyz: Option<[f64; 3]>,
    /// The tool orientation as roll, pitch, yaw (rad; `R = Rz(y) Ry(p) Rx(r)`).
    pub tool_rpy: Option<[f64; 3]>,
    /// Pose move: position error (m).
    pub position_error: Option<f64>,
    /// Pose move: orientation error (rad).
    pub orientation_error: Option<f64>,
    /// Joint move / hold: joint error (rad).
    pub joint_error: Option<f64>,
    /// Trajectory tracking error (rad).
    pub tracking_error: Option<f64>,
    /// σ_min: the device's estimate, or (viewer) of the body Jacobian.
    pub sigma_min: Option<f64>,
    /// The latest move `{id, status}`, its status in words.
    pub last_move: Option<(u32, String)>,
    /// The device's counters.
    pub counters: Option<chasles_wire::Counters>,
    /// The arm drawn at `positions`.
    pub frames: Option<Frames>,
    /// The target of the current move (tool frame), when this server started it.
    pub target: Option<Matrix16>,
    /// Link quality (device only).
    pub link: Option<LinkQuality>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_parse_from_the_pages_json() {
        let c: PageCommand =
            serde_json::from_str(r#"{"type":"jog","frame":"tool","twist":[0.01,0,0,0,0,0]}"#)
                .unwrap();
        assert_eq!(
            c,
            PageCommand::Jog {
                frame: JogFrameName::Tool,
                twist: vec![0.01, 0.0, 0.0, 0.0, 0.0, 0.0]
            }
        );
        let c: PageCommand = serde_json::from_str(r#"{"type":"estop"}"#).unwrap();
        assert_eq!(c, PageCommand::Estop {});
        // Unknown commands, unknown fields and wrong types are refused.
        for bad in [
            r#"{"type":"self_destruct"}"#,
            r#"{"type":"estop","now":true}"#,
            r#"{"type":"move_joints","q":"1,2","speed":1,"accel":1}"#,
            r#"{"type":"jog","frame":"world","twist":[0,0,0,0,0,0]}"#,
            r#"{"frame":"base"}"#,
        ] {
            assert!(serde_json::from_str::<PageCommand>(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn server_messages_are_tagged() {
        let m = ServerMsg::Link {
            connected: false,
            message: "gone".into(),
        };
        let v = serde_json::to_value(&m).unwrap();
        assert_eq!(v["type"], "link");
        assert_eq!(v["connected"], false);
        let r = serde_json::to_value(CommandReply::refused("Faulted")).unwrap();
        assert_eq!(r, serde_json::json!({"ok": false, "error": "Faulted"}));
    }
}
