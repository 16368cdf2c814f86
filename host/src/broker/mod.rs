//! Sharing one controller between several `chasles` programs: the port broker
//! (`chasles serve`).
//!
//! A serial port is point to point and opened exclusively, so two programs cannot talk
//! to one controller at once — and the device cannot tell two hosts apart on one line.
//! The broker holds the port and serves any number of local clients over a Unix socket,
//! one *session* per connection, speaking the same frames as the serial line:
//!
//! ```text
//!  chasles move ─┐  (controller: its commands and heartbeats reach the device)
//!  dashboard ────┼── Unix socket ── chasles serve ── serial port ── controller
//!  state --watch ┘  (observers: queries, Stop and EStop only)
//! ```
//!
//! - **One controlling session at a time.** A session takes control with its first
//!   control command (anything but a query, [`Command::is_query`]) when no other
//!   session holds it, and keeps it while it sends control commands or
//!   [`Command::Heartbeat`]s at least every [`CONTROL_LEASE`]. Another session's control
//!   commands are refused by the broker with [`Refusal::NotController`]; its queries
//!   are forwarded, and so is its `Stop` (a ramped stop is anyone's, as the e-stop is;
//!   it does not take control). The device feeds its motion watchdog only with control frames
//!   (protocol version 4), so an observer polling the state never keeps a move alive.
//! - **The e-stop is anyone's, and waits for no one.** `EStop` is forwarded from every
//!   session, the moment it is decoded, ahead of every frame queued for the device (a
//!   `ClearFault` it overtook is followed by the e-stop again, so arrival order still
//!   decides). Nothing in the broker blocks: sessions are read in turn, a slice each,
//!   frames for the device wait in the broker and go out as the port takes them, and
//!   each session has at most [`MAX_IN_FLIGHT`] requests forwarded and unanswered —
//!   beyond that its requests are refused [`Refusal::Busy`] at once, never queued. A
//!   flood from one session delays nobody's e-stop, and replies and telemetry keep
//!   flowing to every session; a session that does not read what it is sent is
//!   dropped.
//! - **A controller that goes away stops the arm.** When the controlling session's
//!   connection closes (the program ended or died), the broker sends `Stop` (a ramped
//!   stop; a no-op when the arm is still) instead of waiting for the device's
//!   watchdog.
//! - **Exactly once is kept, at any age.** Each session's sequence numbers are mapped
//!   to the broker's own, unique on the line; a retry (same sequence number, same
//!   bytes) of a state-changing request maps to the same number, so the device answers
//!   it from its reply cache — within [`RETRY_WINDOW_MS`] of the first copy. A later
//!   copy is refused [`Refusal::StaleRetry`] by the broker and never forwarded.
//! - **A waypoint program is its uploader's.** The session whose `ProgramClear` opened
//!   the device's program is the only one whose `ProgramAppend` and `ProgramRun` for it
//!   are forwarded; anyone else's are refused `ProgramMismatch` (naming no program, as
//!   is every `ProgramMismatch` the device sends to a session that does not own its
//!   program). A session that takes control after another's lease lapsed uploads its
//!   own.
//! - Telemetry, events and frame errors go to every session.
//! - **Only the arm's owner uses the socket.** The socket's directory must belong to
//!   this user and be writable by no one else (created `0700`; checked with `lstat`, a
//!   symbolic link is refused, not followed), by the broker and by its clients alike;
//!   the socket is `0600` whatever the umask; the broker turns away a session of
//!   another user, and a client a broker of another user (`SO_PEERCRED`). A client
//!   that finds a socket it does not trust says so on stderr and opens the port
//!   itself.
//! - **Only its own socket is removed.** A stale socket at the socket's path (no
//!   broker answers) is replaced; anything else there — a file, a directory, a
//!   symbolic link — is refused and left alone, and a broker that ends removes its
//!   socket only if it is still the one it made.
//!
//! Programs find the broker by the port: [`socket_for`] names the socket of a port, and
//! [`DeviceChannel::open`](crate::client::DeviceChannel::open) goes through it when a broker
//! answers there, else opens the port itself. `unix:PATH` names a socket directly.

mod server;

use std::time::Duration;

pub use crate::client::BrokerChannel;
pub use crate::socket::{answers, socket_dir, socket_for, SOCKET_PREFIX};
pub use server::{Broker, BrokerError};

#[cfg(doc)]
use chasles_wire::{Command, Refusal, RETRY_WINDOW_MS};

/// How long a session keeps control without a control command or heartbeat.
pub const CONTROL_LEASE: Duration = Duration::from_secs(2);

/// Requests of one session forwarded to the device and not answered yet beyond which
/// its requests are refused [`Refusal::Busy`] (the e-stop is never refused).
pub const MAX_IN_FLIGHT: usize = 8;
