//! The serial client: typed requests to a chasles controller, with timeouts, retries
//! and sequence-number matching, and the telemetry stream beside them.
//!
//! ```text
//!   Client::connect(path) ── open port ── Ping (retried until answered) ── GetInfo ── version check
//!
//!   client.state() ──▶ Request{seq, GetState} ─frame─▶ device
//!                  ◀── Response{seq, State}  ◀─frame─   (a reply with another seq: stale, ignored)
//!                      Telemetry / Event     ◀─frame─   → queued as Updates (next_update / updates)
//! ```
//!
//! - Every request has a timeout ([`ClientConfig::reply_timeout`]) and is sent again on
//!   a timeout up to [`ClientConfig::retries`] times with the same sequence number: the
//!   device executes a state-changing request once and answers a repeated sequence
//!   number with the stored reply (exactly once, protocol version 3), so a late reply
//!   to the first copy still counts and a retried move or `ClearFault` never runs twice.
//! - `ClearFault` names the fault it clears (protocol version 4); queries do not feed
//!   the device's motion watchdog, so [`Client::wait_move`] sends heartbeats for the
//!   move it waits on, and an observer's polling never keeps a dead host's move alive.
//! - Unsolicited messages (periodic [`Telemetry`](chasles_wire::Telemetry),
//!   [`Event`](chasles_wire::Event)s) that arrive while a reply is awaited are
//!   queued, not lost; the stream reports lost frames as
//!   [`Update::Gap`]s (see [`telemetry`]).
//! - Errors say what was being done: `timed out after 200 ms waiting for reply to
//!   MoveToPose #17`.
//!
//! ```no_run
//! use chasles_wire::{MotionScale, Tolerance};
//! use chasles_host::client::{Client, PosePath, WaitOptions};
//!
//! let mut arm = Client::connect("/dev/ttyACM0")?;
//! println!("{} on {}", arm.info().firmware, arm.info().board);
//! let state = arm.state()?;
//! let mut target: Vec<f32> = state.positions.iter().copied().collect();
//! target[0] += 0.2;
//! // A jerk-limited joint move at half the velocity and acceleration limits.
//! let half = MotionScale { speed: 0.5, accel: 0.5 };
//! let planned = arm.move_joints_scaled(&target, half)?;
//! println!("move #{} planned {:?}", planned.move_id, planned.duration);
//! let done = arm.wait_move(planned.move_id, &WaitOptions::default(), |_| {})?;
//! println!("{:?} in {:?}", done.status, done.elapsed);
//! // Back to where the tool was on a straight line (PosePath::JointSpace: a joint
//! // move to the IK solution nearest the current joints instead).
//! let tol = Tolerance { position: 1e-3, orientation: 1e-2 };
//! let back = arm.move_pose(state.tool, tol, MotionScale::FULL, PosePath::Line)?;
//! arm.wait_move(back.planned.move_id, &WaitOptions::default(), |_| {})?;
//! # Ok::<(), chasles_host::client::ClientError>(())
//! ```

mod broker_channel;
pub mod channel;
mod commissioning;
pub mod error;
pub mod model;
mod program;
mod requests;
mod session;
mod stream;
mod streaming;
pub mod telemetry;
mod waiting;

use std::collections::VecDeque;
use std::time::Duration;

use chasles_wire::{Decoder, Info, Response};

pub use broker_channel::BrokerChannel;
pub use channel::{list_ports, Channel, DeviceChannel, PortInfo, SerialChannel, DEFAULT_BAUD};
pub use error::{ClientError, Millis};
pub use model::{chain_from_model, model_difference, model_from_chain};
pub use program::{ProgramProgress, ProgramReport, SegmentReport, UploadedProgram};
pub use requests::{PlannedMove, PoseMove, PosePath};
pub use stream::Updates;
pub use streaming::{
    check_schedule, ScheduleGap, StreamOptions, StreamReport, TargetOutcome, FIRST_DEADLINE,
    MAX_DEFAULT_DEADLINE, MAX_SCHEDULE_GAP, MIN_DEFAULT_DEADLINE,
};
pub use telemetry::{flag_names, ChannelStats, Gap, GapTracker, Update};
pub(crate) use waiting::Halts;
pub use waiting::{pose_errors, Cancel, Halt, MoveOutcome, Seen, WaitOptions, CANCEL_POLL};

/// Client settings (defaults suit a pseudo-terminal, QEMU and a USB serial board).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct ClientConfig {
    /// Baud rate of a real serial port (ignored by pseudo-terminals).
    pub baud: u32,
    /// How long one attempt of a request waits for its reply.
    pub reply_timeout: Duration,
    /// Extra attempts for requests that are safe to repeat (not moves).
    pub retries: u32,
    /// How long `connect` keeps pinging before giving up (QEMU's pseudo-terminal drops
    /// what is sent in the first second; real boards boot slowly).
    pub connect_timeout: Duration,
    /// How long each connection ping waits for its pong.
    pub ping_interval: Duration,
    /// Check the device's protocol version on connect.
    pub check_version: bool,
    /// Most updates kept for a reader that is not reading (oldest dropped first).
    pub max_queued: usize,
}

impl Default for ClientConfig {
    fn default() -> Self {
        Self {
            baud: DEFAULT_BAUD,
            reply_timeout: Duration::from_millis(200),
            retries: 2,
            connect_timeout: Duration::from_secs(5),
            ping_interval: Duration::from_millis(150),
            check_version: true,
            max_queued: 100_000,
        }
    }
}

/// A connection to one controller (see the module docs).
pub struct Client<L: Channel = DeviceChannel> {
    channel: L,
    cfg: ClientConfig,
    rx: Decoder,
    seq: u32,
    info: Info,
    responses: VecDeque<Response>,
    updates: VecDeque<Update>,
    gaps: GapTracker,
    stats: ChannelStats,
}

impl<L: Channel> std::fmt::Debug for Client<L> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Client")
            .field("port", &self.channel.name())
            .field("info", &self.info)
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests;
