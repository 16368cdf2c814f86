//! Waiting for a move to end: state polls with heartbeats (the waiting client owns
//! the move's watchdog), cancellation, device restarts, and how the move ended.
//!
//! A blocking call (a move's wait, a stream, a jog) takes a [`Cancel`]: an
//! [`AtomicBool`] set from a Ctrl-C handler, or the caller's own (Python's `Device`
//! has one that passes on `stop()` and `estop()` from other threads, and Ctrl-C). It is
//! asked at least every [`CANCEL_POLL`], and what it asks for is sent at once.

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use chasles_wire::{Event, Mode, MoveStatus, Telemetry, WirePose};

use super::{Channel, Client, ClientError, Update};

/// The longest a blocking call with a [`Cancel`] goes without asking it.
pub const CANCEL_POLL: Duration = Duration::from_millis(10);

/// What a [`Cancel`] asks a blocking call in flight to do to the arm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Halt {
    /// Stop with a jerk-limited ramp (`Stop`).
    Stop,
    /// Emergency stop (`EStop`): the drives stop at once, latched until cleared.
    EStop,
}

/// A caller's way into a blocking call (a move's wait, a stream, a jog): asked at
/// least every [`CANCEL_POLL`]; when it asks for a [`Halt`], the call sends it (a stop
/// once, an e-stop once; no stop after an e-stop), sends nothing else, and ends as its
/// docs say (a wait waits for the arm to stop).
pub trait Cancel: Sync + fmt::Debug {
    /// What to do now (`None`: go on).
    fn check(&self) -> Option<Halt>;
    /// Told after each `check` that asked for `halt`: whether it went out (`Ok` also
    /// when it had already been sent).
    fn halted(&self, _halt: Halt, _sent: Result<(), &ClientError>) {}
}

/// True: stop (a Ctrl-C handler's flag).
impl Cancel for AtomicBool {
    fn check(&self) -> Option<Halt> {
        self.load(Ordering::SeqCst).then_some(Halt::Stop)
    }
}

impl<T: Cancel + Send + ?Sized> Cancel for Arc<T> {
    fn check(&self) -> Option<Halt> {
        (**self).check()
    }
    fn halted(&self, halt: Halt, sent: Result<(), &ClientError>) {
        (**self).halted(halt, sent);
    }
}

/// What a blocking call has sent for its [`Cancel`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Halts {
    pub stopped: bool,
    pub estopped: bool,
}

impl Halts {
    /// A halt was asked for.
    pub fn any(self) -> bool {
        self.stopped || self.estopped
    }
}

/// How [`Client::wait_move`] waits.
#[derive(Clone, Copy, Debug)]
#[non_exhaustive]
pub struct WaitOptions<'a> {
    /// Give up (with [`ClientError::MoveTimeout`]) after this long.
    pub timeout: Duration,
    /// Ask for the state this often; the requests also feed the device's command
    /// watchdog, which stops a move whose host went quiet.
    pub poll: Duration,
    /// When this asks for a halt the move is stopped (`Stop`, or `EStop`) and
    /// waited for — e.g. an [`AtomicBool`] set from a Ctrl-C handler. Asked at least
    /// every [`CANCEL_POLL`].
    pub cancel: Option<&'a dyn Cancel>,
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
    /// The wait's `cancel` stopped it.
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
    /// Asks `cancel` and sends what it asks for that `done` has not (a stop after an
    /// e-stop is not sent), telling it; `done` then shows what was asked.
    ///
    /// # Errors
    /// The halt's request failed.
    pub(crate) fn poll_cancel(
        &mut self,
        cancel: Option<&dyn Cancel>,
        done: &mut Halts,
    ) -> Result<(), ClientError> {
        let Some(cancel) = cancel else {
            return Ok(());
        };
        let Some(halt) = cancel.check() else {
            return Ok(());
        };
        let sent = match halt {
            Halt::EStop if !done.estopped => self.estop(),
            Halt::Stop if !done.any() => self.stop(),
            _ => Ok(()),
        };
        cancel.halted(halt, sent.as_ref().map(|_| ()));
        match halt {
            Halt::EStop => done.estopped = true,
            Halt::Stop => done.stopped = true,
        }
        sent
    }

    /// Waits until move `move_id` ends (and, when it was stopped, until the arm has
    /// finished decelerating), polling the state and sending a heartbeat every
    /// `opts.poll` (the heartbeat keeps the device's watchdog fed: this client owns the
    /// move) and showing every update and poll answer to `on_progress`: every update
    /// received before the answer that shows the move's end is shown before it
    /// returns. When `opts.cancel` asks for a halt the move is stopped (or e-stopped)
    /// and waited for.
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
        let mut halts = Halts::default();
        let mut last_tick: Option<u32> = None;
        loop {
            let before = halts;
            self.poll_cancel(opts.cancel, &mut halts)?;
            if halts != before {
                next_poll = Instant::now();
            }
            let cancelled = halts.any();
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
            let mut wait = next_poll.saturating_duration_since(Instant::now());
            if opts.cancel.is_some() {
                wait = wait.min(CANCEL_POLL);
            }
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
