//! Waiting for a move to end: state polls with heartbeats (the waiting client owns
//! the move's watchdog), cancellation, device restarts, and how the move ended.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use chasles_wire::{Event, Mode, MoveStatus, Telemetry, WirePose};

use super::{Channel, Client, ClientError, Update};

/// How [`Client::wait_move`] waits.
#[derive(Clone, Copy, Debug)]
#[non_exhaustive]
pub struct WaitOptions<'a> {
    /// Give up (with [`ClientError::MoveTimeout`]) after this long.
    pub timeout: Duration,
    /// Ask for the state this often; the requests also feed the device's command
    /// watchdog, which stops a move whose host went quiet.
    pub poll: Duration,
    /// When this becomes true the move is stopped (`Stop`) and waited for — e.g. set
    /// from a Ctrl-C handler.
    pub cancel: Option<&'a AtomicBool>,
}

impl Default for WaitOptions<'_> {
    fn default() -> Self {
        Self {
            timeout: Duration::from_secs(60),
            poll: Duration::from_millis(50),
            cancel: None,
        }
    }
}

/// What [`Client::wait_move`] shows its callback.
#[derive(Clone, Copy, Debug)]
pub enum Seen<'a> {
    /// An item of the telemetry stream.
    Update(&'a Update),
    /// The answer to one of the wait's own state polls.
    State(&'a Telemetry),
}

/// How a move ended.
#[derive(Clone, Debug, PartialEq)]
pub struct MoveOutcome {
    /// The move.
    pub move_id: u32,
    /// How it ended (`Reached`, `Stopped`, `Stalled`, `Preempted`, `Aborted`).
    pub status: MoveStatus,
    /// The device's state when the end was seen.
    pub state: Telemetry,
    /// From the start of the wait.
    pub elapsed: Duration,
    /// The wait's `cancel` flag stopped it.
    pub cancelled: bool,
}

/// Position error `‖p_d − p‖` (m) and orientation error (the angle of `Rᵀ R_d`, rad)
/// of the tool pose `actual` against `target`.
#[must_use]
pub fn pose_errors(target: &WirePose, actual: &WirePose) -> (f64, f64) {
    let a = actual.to_pose_unchecked::<f64>();
    a.error_to(&target.to_pose_unchecked::<f64>())
}

impl<L: Channel> Client<L> {
    /// Waits until move `move_id` ends (and, when it was stopped, until the arm has
    /// finished decelerating), polling the state and sending a heartbeat every
    /// `opts.poll` (the heartbeat keeps the device's watchdog fed: this client owns the
    /// move) and showing every update and poll answer to `on_progress`: every update
    /// received before the answer that shows the move's end is shown before it
    /// returns. When `opts.cancel` becomes true the move is stopped and waited for.
    ///
    /// # Errors
    /// [`ClientError::MoveTimeout`] (the move keeps going: stop it),
    /// [`ClientError::DeviceRestarted`] when the device reset meanwhile, or a request
    /// error.
    pub fn wait_move(
        &mut self,
        move_id: u32,
        opts: &WaitOptions<'_>,
        mut on_progress: impl FnMut(Seen<'_>),
    ) -> Result<MoveOutcome, ClientError> {
        let start = Instant::now();
        let mut next_poll = start;
        let mut cancelled = false;
        let mut last_tick: Option<u32> = None;
        loop {
            if !cancelled && opts.cancel.is_some_and(|c| c.load(Ordering::SeqCst)) {
                self.stop()?;
                cancelled = true;
                next_poll = Instant::now();
            }
            let now = Instant::now();
            if now >= next_poll {
                let s = self.state()?;
                // What came before the answer (a move's last events, a program's last
                // segment ends) is shown first, in order.
                while let Some(u) = self.updates.pop_front() {
                    on_progress(Seen::Update(&u));
                    if let Update::Restarted { from, to } = u {
                        return Err(ClientError::DeviceRestarted {
                            port: self.channel.name().to_owned(),
                            from,
                            to,
                        });
                    }
                }
                on_progress(Seen::State(&s));
                let went_back = last_tick.is_some_and(|t| s.tick.wrapping_sub(t) >= 1 << 31);
                if went_back || s.last_move.id < move_id {
                    return Err(ClientError::DeviceRestarted {
                        port: self.channel.name().to_owned(),
                        from: last_tick.unwrap_or(0),
                        to: s.tick,
                    });
                }
                last_tick = Some(s.tick);
                let status = if s.last_move.id != move_id {
                    Some(MoveStatus::Preempted)
                } else if s.last_move.status != MoveStatus::Active && s.mode != Mode::Stopping {
                    // Ended, and (after a stop) done decelerating.
                    Some(s.last_move.status)
                } else {
                    None
                };
                if let Some(status) = status {
                    return Ok(MoveOutcome {
                        move_id,
                        status,
                        state: s,
                        elapsed: start.elapsed(),
                        cancelled,
                    });
                }
                self.heartbeat()?;
                next_poll = Instant::now() + opts.poll;
            }
            if start.elapsed() >= opts.timeout {
                return Err(ClientError::MoveTimeout {
                    move_id,
                    timeout: opts.timeout,
                });
            }
            let wait = next_poll.saturating_duration_since(Instant::now());
            if let Some(u) = self.next_update(wait)? {
                on_progress(Seen::Update(&u));
                match u {
                    Update::Event(Event::MoveFinished { move_id: id, .. }) if id == move_id => {
                        next_poll = Instant::now();
                    }
                    Update::Restarted { from, to } => {
                        return Err(ClientError::DeviceRestarted {
                            port: self.channel.name().to_owned(),
                            from,
                            to,
                        });
                    }
                    _ => {}
                }
            }
        }
    }
}
