//! What can go wrong talking to a device, one variant per cause, each saying what was
//! being done (`timed out after 200 ms waiting for reply to MoveToPose #17`), never a
//! bare `Io(..)`. Each message already says its cause, so none has a `source()` to be
//! printed a second time by `{:#}`.

use std::fmt;
use std::io;
use std::time::Duration;

use chasles_wire::{FrameError, Refusal, RETRY_WINDOW_MS};

/// A duration as people read it: `200 ms`, `1.5 s`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Millis(pub Duration);

impl fmt::Display for Millis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ms = self.0.as_secs_f64() * 1e3;
        if ms < 1000.0 {
            write!(f, "{ms:.0} ms")
        } else {
            write!(f, "{:.1} s", ms / 1e3)
        }
    }
}

/// Why a request, a connection or a wait failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ClientError {
    /// The port could not be opened.
    #[error("cannot open {port}: {cause}")]
    Open {
        /// The port's path.
        port: String,
        /// What the OS said.
        cause: io::Error,
    },
    /// Nothing answered the connection pings.
    #[error(
        "no answer from {port}: {attempts} pings over {} got no reply (is a controller running on this port?)",
        Millis(*waited)
    )]
    NoAnswer {
        /// The port's path.
        port: String,
        /// Pings sent.
        attempts: u32,
        /// How long the pings went on.
        waited: Duration,
    },
    /// The device speaks another protocol version.
    #[error(
        "protocol version mismatch: the device on {port} ({firmware} {version} on board {board}) speaks protocol version {device}, this host speaks version {host}; use a host tool and firmware of the same release"
    )]
    VersionMismatch {
        /// The port's path.
        port: String,
        /// The device's protocol version.
        device: u16,
        /// This crate's [`PROTOCOL_VERSION`](chasles_wire::PROTOCOL_VERSION).
        host: u16,
        /// Firmware name.
        firmware: String,
        /// Firmware version `a.b.c`.
        version: String,
        /// Board name.
        board: String,
    },
    /// Something answers, but in frames that do not decode as this protocol's messages.
    #[error(
        "the device on {port} answers, but {frames} of its frames do not decode as chasles protocol version {host} messages: it probably speaks another protocol version; use a host tool and firmware of the same release"
    )]
    Undecodable {
        /// The port's path.
        port: String,
        /// Frames with a good CRC that did not decode.
        frames: u32,
        /// This crate's protocol version.
        host: u16,
    },
    /// No reply came in time (after every retry).
    #[error("timed out after {} waiting for reply to {command} #{seq}{}", Millis(*waited), attempts_note(*attempts))]
    Timeout {
        /// The command's name.
        command: &'static str,
        /// The request's sequence number.
        seq: u32,
        /// Time spent waiting over all attempts.
        waited: Duration,
        /// Times the request was sent (the same sequence number each time).
        attempts: u32,
    },
    /// No reply came, and the retry window closed before the retries were used up:
    /// another copy could no longer be told from a new request, so none was sent. The
    /// request may or may not have run.
    #[error(
        "no reply to {command} #{seq} within {}{}; it may or may not have run, and is not sent again after the {} retry window (read the state to see)",
        Millis(*waited),
        attempts_note(*attempts),
        Millis(Duration::from_millis(u64::from(RETRY_WINDOW_MS)))
    )]
    RetryWindowClosed {
        /// The command's name.
        command: &'static str,
        /// The request's sequence number.
        seq: u32,
        /// Time spent waiting over all attempts.
        waited: Duration,
        /// Times the request was sent.
        attempts: u32,
    },
    /// A copy of the request reached the device (or the broker) after the retry window
    /// and was refused, not executed: an earlier copy may have run, its reply was lost.
    #[error(
        "{command} #{seq}: a late copy{} was refused, not run again; an earlier copy may have run (read the state to see)",
        attempts_of(*attempts)
    )]
    StaleRetry {
        /// The command's name.
        command: &'static str,
        /// The request's sequence number.
        seq: u32,
        /// Times the request was sent.
        attempts: u32,
    },
    /// The device refused the request; nothing changed on it.
    #[error("{}", crate::text::refused(command, *seq, *error, &crate::text::refusal(*error, &crate::text::JointNames::numbered())))]
    Refused {
        /// The command's name.
        command: &'static str,
        /// The request's sequence number.
        seq: u32,
        /// Why.
        error: Refusal,
    },
    /// The device answered with a reply of the wrong kind.
    #[error("unexpected reply {got} to {command} #{seq}")]
    UnexpectedReply {
        /// The command's name.
        command: &'static str,
        /// The request's sequence number.
        seq: u32,
        /// The reply's kind.
        got: &'static str,
    },
    /// A request carries more entries than a message can hold; it was not sent (a
    /// host-side check: the device never saw it).
    #[error("{what} has {got} entries, a message carries at most {max}; nothing was sent")]
    TooMany {
        /// What was too long, e.g. `joint vector`.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The most a message carries.
        max: usize,
    },
    /// The message does not fit in a frame.
    #[error("cannot encode {command}: {cause}")]
    Encode {
        /// The command's name.
        command: &'static str,
        /// Why.
        cause: FrameError,
    },
    /// Reading or writing the port failed.
    #[error("{doing} on {port} failed: {cause}")]
    Io {
        /// The port's path.
        port: String,
        /// What was being done, e.g. `sending GetState #4`.
        doing: String,
        /// What the OS said.
        cause: io::Error,
    },
    /// The other end went away (the emulator exited, the USB cable was pulled).
    #[error("lost the link to {port} while {doing} (the device closed the port or reset)")]
    Disconnected {
        /// The port's path.
        port: String,
        /// What was being done.
        doing: String,
    },
    /// The device restarted: its tick counter went backwards.
    #[error("the device on {port} restarted (its tick went from {from} back to {to}); state and moves from before are gone")]
    DeviceRestarted {
        /// The port's path.
        port: String,
        /// The last tick seen before.
        from: u32,
        /// The first tick seen after.
        to: u32,
    },
    /// The device's model cannot be used on the host (for inverse kinematics).
    #[error("the device's model cannot be used for inverse kinematics: {}", crate::text::model_error(*error, &crate::text::JointNames::numbered()))]
    BadModel {
        /// Why.
        error: chasles_wire::ModelError,
    },
    /// No joint configuration within the limits reaches a pose (joint-space pose move).
    #[error("no joint configuration within the limits reaches the pose (closest: position error {:.3} mm, orientation error {orientation_error:.5} rad)", position_error * 1e3)]
    Unreachable {
        /// Of the closest configuration found (m).
        position_error: f64,
        /// Of the closest configuration found (rad).
        orientation_error: f64,
    },
    /// The inverse-kinematics solver failed on the device's model.
    #[error("inverse kinematics failed: {message}")]
    Ik {
        /// The solver's message.
        message: String,
    },
    /// A move did not end in time.
    #[error("move #{move_id} did not finish within {}", Millis(*timeout))]
    MoveTimeout {
        /// The move.
        move_id: u32,
        /// The time allowed.
        timeout: Duration,
    },
    /// The device is no longer streaming: the stream was ended (its deadline, a stop,
    /// a fault, another move) and its later targets move nothing.
    #[error("the device ended the stream (it is now {}): a stop, a fault, another move or the stream's deadline ended it; start a new stream to move again", crate::text::mode(*mode))]
    StreamEnded {
        /// The device's mode.
        mode: chasles_wire::Mode,
    },
    /// The program the device started is not the one uploaded (its segment count
    /// differs): it was stopped at once.
    #[error("the device started a program of {running} segments where {uploaded} were uploaded; it was stopped: upload the program again")]
    ProgramChanged {
        /// The segments uploaded.
        uploaded: u8,
        /// The segments the device started.
        running: u8,
    },
}

fn attempts_of(attempts: u32) -> String {
    match attempts {
        0 | 1 => String::new(),
        n => format!(" (attempt {n})"),
    }
}

fn attempts_note(attempts: u32) -> String {
    match attempts {
        1 => String::new(),
        n => format!(" ({n} attempts)"),
    }
}

impl ClientError {
    /// True when the link itself is gone (a reconnect may help).
    #[must_use]
    pub fn is_disconnect(&self) -> bool {
        matches!(
            self,
            Self::Disconnected { .. } | Self::DeviceRestarted { .. }
        )
    }
}

/// True when opening a port failed because another program holds it (its exclusive
/// lock: `EBUSY`).
#[must_use]
pub fn is_busy(e: &io::Error) -> bool {
    let m = e.to_string();
    e.kind() == io::ErrorKind::WouldBlock
        || e.kind() == io::ErrorKind::ResourceBusy
        || m.contains("exclusive lock")
        || m.contains("busy")
        || e.raw_os_error() == Some(16) // EBUSY
}

/// True for the errors a pseudo-terminal or USB serial port gives once its other end
/// is closed.
#[must_use]
pub fn is_hangup(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::BrokenPipe
            | io::ErrorKind::UnexpectedEof
            | io::ErrorKind::ConnectionReset
            | io::ErrorKind::NotConnected
    ) || e.raw_os_error() == Some(5) // EIO: pty master closed
        || e.to_string().contains("Input/output error")
        || e.to_string().contains("Broken pipe")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timeout_message_names_the_request() {
        let e = ClientError::Timeout {
            command: "MoveToPose",
            seq: 17,
            waited: Duration::from_millis(200),
            attempts: 1,
        };
        let s = e.to_string();
        assert!(
            s.starts_with("timed out after 200 ms waiting for reply to MoveToPose #17"),
            "{s}"
        );
        let e = ClientError::Timeout {
            command: "GetState",
            seq: 3,
            waited: Duration::from_millis(600),
            attempts: 3,
        };
        assert_eq!(
            e.to_string(),
            "timed out after 600 ms waiting for reply to GetState #3 (3 attempts)"
        );
        assert_eq!(Millis(Duration::from_millis(1500)).to_string(), "1.5 s");
    }
}
