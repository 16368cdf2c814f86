//! Streaming targets: the device follows the latest of a stream of joint targets or
//! tool poses (`StreamJoints` / `StreamPose`), each sent at its time.
//!
//! [`Client::stream_joints`] and [`Client::stream_poses`] take any iterator of
//! timestamped targets (a file, a channel's receiver, a generator) and send each when
//! its time comes. Each target carries the stream's deadline: by default three times
//! the gap since the previous target, from 50 ms to 5 s (the first target: 100 ms).
//! A caller that holds the whole schedule (a file, arrays) sets
//! [`StreamOptions::look_ahead`]: each target's deadline is then three times the gap
//! to the *next* target, so a pause in the schedule does not end the stream, and
//! [`check_schedule`] refuses, before anything is sent, a gap no deadline covers. When
//! the iterator ends, no more targets come and the device ramps to a stop once the
//! deadline has passed ([`MoveStatus::StreamEnded`](chasles_wire::MoveStatus)).
//!
//! A stream's first target is `stream_seq` 1. Once the device leaves streaming (the
//! deadline passed, someone stopped the arm, a fault, another move), the stream is
//! over: its later targets are refused ([`ClientError::StreamEnded`]) and move
//! nothing; sending from 1 again opens a new stream.
//!
//! A stream's [`StreamOptions::cancel`] is asked before each target is sent and at
//! least every [`CANCEL_POLL`] while waiting for the next one's time: when it asks
//! for a halt, the stream sends it (a ramped stop, or an e-stop), no further target,
//! and returns its report with [`StreamReport::cancelled`] set.

use std::time::{Duration, Instant};

use chasles_wire::{Command, MotionScale, Refusal, Reply, WirePose};

use super::waiting::Halts;
use super::{Cancel, Channel, Client, ClientError, CANCEL_POLL};

/// The shortest deadline the client gives a stream by default.
pub const MIN_DEFAULT_DEADLINE: Duration = Duration::from_millis(50);
/// The first target's default deadline (no gap to go by yet).
pub const FIRST_DEADLINE: Duration = Duration::from_millis(100);
/// The longest deadline the client gives a stream by default: the longest the device
/// takes (a stream of targets seconds apart).
pub const MAX_DEFAULT_DEADLINE: Duration = Duration::from_millis(chasles_wire::MAX_JOG_MS as u64);

/// The longest gap between two targets of a schedule under the default deadline: the
/// longest the device holds a stream, less a margin for the host's own lateness.
pub const MAX_SCHEDULE_GAP: Duration =
    Duration::from_millis(chasles_wire::MAX_JOG_MS as u64 - SCHEDULE_MARGIN_MS);

/// What a schedule's gap leaves the sender to be late by under the default deadline.
const SCHEDULE_MARGIN_MS: u64 = 100;

/// The longest a stream's sender waits between targets without a heartbeat.
const HEARTBEAT_EVERY: Duration = Duration::from_millis(100);

/// How a stream is sent.
#[derive(Clone, Copy, Debug)]
pub struct StreamOptions<'a> {
    /// Fractions of the device's limits the stream's trajectories use.
    pub scale: MotionScale,
    /// The stream's deadline; `None`: three target gaps, from
    /// [`MIN_DEFAULT_DEADLINE`] to [`MAX_DEFAULT_DEADLINE`].
    pub deadline: Option<Duration>,
    /// The targets are a schedule held in full (a file, arrays), whose iterator yields
    /// each next target at once: without `deadline`, each target's deadline is three
    /// times the gap to the next one (the last's: to the one before). Never set for a
    /// live source (a channel, a policy): the sender would wait for the next target
    /// before sending this one.
    pub look_ahead: bool,
    /// Asked before each target is sent and at least every [`CANCEL_POLL`] between
    /// targets (e.g. an `AtomicBool` set from a Ctrl-C handler): when it asks for a
    /// halt, the stream sends the stop (or e-stop) and no further target, and returns
    /// with [`StreamReport::cancelled`]. A live iterator's own wait inside `next` is not
    /// interrupted (a channel, [`stream_joints_from`](Client::stream_joints_from), is).
    pub cancel: Option<&'a dyn Cancel>,
    /// Without `deadline` and `look_ahead`: the first target's deadline, before any gap
    /// is known; `None`: [`FIRST_DEADLINE`]. A caller that knows the first gap (a live
    /// source's first two rows, a fixed rate) sets it ([`StreamOptions::first_gap`]),
    /// so a slow stream does not end at its first target.
    pub first_deadline: Option<Duration>,
}

impl Default for StreamOptions<'_> {
    fn default() -> Self {
        Self {
            scale: MotionScale::FULL,
            deadline: None,
            look_ahead: false,
            cancel: None,
            first_deadline: None,
        }
    }
}

impl StreamOptions<'_> {
    /// The first target's deadline for a stream whose first two targets are `gap`
    /// apart: three times the gap, from [`FIRST_DEADLINE`] to [`MAX_DEFAULT_DEADLINE`].
    #[must_use]
    pub fn first_gap(mut self, gap: Duration) -> Self {
        self.first_deadline = Some(gap_deadline(gap).max(FIRST_DEADLINE));
        self
    }
}

/// What a stream's source gave when asked for its next target.
enum Pulled<T> {
    Target(Duration, T),
    /// Nothing yet (a live source): asked again.
    Waiting,
    Ended,
}

/// Where a stream's targets come from: an iterator (a schedule, or a generator that
/// yields when it has a target) or a channel (a live source, waited for in slices).
trait Source<T> {
    /// The next target, waiting at most `wait` for it.
    fn pull(&mut self, wait: Duration) -> Pulled<T>;
    /// The time of the target after it, when it is already there.
    fn peek_time(&mut self) -> Option<Duration>;
}

impl<T, I: Iterator<Item = (Duration, T)>> Source<T> for std::iter::Peekable<I> {
    fn pull(&mut self, _wait: Duration) -> Pulled<T> {
        match self.next() {
            Some((t, x)) => Pulled::Target(t, x),
            None => Pulled::Ended,
        }
    }

    fn peek_time(&mut self) -> Option<Duration> {
        self.peek().map(|(t, _)| *t)
    }
}

impl<T> Source<T> for &std::sync::mpsc::Receiver<(Duration, T)> {
    fn pull(&mut self, wait: Duration) -> Pulled<T> {
        match self.recv_timeout(wait) {
            Ok((t, x)) => Pulled::Target(t, x),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => Pulled::Waiting,
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => Pulled::Ended,
        }
    }

    fn peek_time(&mut self) -> Option<Duration> {
        None
    }
}

/// The default deadline after a target `gap` before or after its neighbour.
fn gap_deadline(gap: Duration) -> Duration {
    (gap * 3)
        .max(MIN_DEFAULT_DEADLINE)
        .min(MAX_DEFAULT_DEADLINE)
}

/// A gap in a schedule the stream would not live through: the device would end the
/// stream (the arm ramped to a stop) before the target after it came. Its message
/// says what happens; the caller says what to change (a flag, an argument).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "target {} (t = {:.3} s) comes {:.3} s after the one before, {}: the stream would end there (the arm stopped) and take no more targets",
    .index + 1,
    .at.as_secs_f64(),
    .gap.as_secs_f64(),
    match .deadline {
        Some(d) => format!("past the stream's {:.3} s deadline", d.as_secs_f64()),
        None => format!("longer than the {:.1} s a stream waits for its next target", MAX_SCHEDULE_GAP.as_secs_f64()),
    }
)]
pub struct ScheduleGap {
    /// The target after the gap (from 0).
    pub index: usize,
    /// Its time.
    pub at: Duration,
    /// The gap before it.
    pub gap: Duration,
    /// The stream's fixed deadline (`None`: the default, by the gaps).
    pub deadline: Option<Duration>,
}

/// Checks a schedule's non-decreasing `times` before anything is sent, for a stream
/// with the fixed `deadline` (the gap must be shorter) or the default one with
/// [`StreamOptions::look_ahead`] (at most [`MAX_SCHEDULE_GAP`]).
///
/// # Errors
/// The first gap the stream would not live through.
pub fn check_schedule(times: &[Duration], deadline: Option<Duration>) -> Result<(), ScheduleGap> {
    let most = |gap: Duration| match deadline {
        Some(d) => gap < d,
        None => gap <= MAX_SCHEDULE_GAP,
    };
    for (k, pair) in times.windows(2).enumerate() {
        let gap = pair[1].saturating_sub(pair[0]);
        if !most(gap) {
            return Err(ScheduleGap {
                index: k + 1,
                at: pair[1],
                gap,
                deadline,
            });
        }
    }
    Ok(())
}

/// What one target did on the device.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TargetOutcome {
    /// Taken: the planned time to reach it, and the joints clamped to their limits
    /// (bit per joint).
    Taken {
        /// The stream's move id.
        move_id: u32,
        /// Time to reach the target at rest from the commanded state.
        duration: f32,
        /// Bit per joint clamped to its position limits.
        clamped: u16,
    },
    /// A pose with no joint solution within the limits, or a target the device could
    /// not plan from its moving state: the last target stays.
    Unreachable,
    /// Not after the latest target the device took (a late copy): ignored.
    Stale,
}

/// What a stream did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StreamReport {
    /// The stream's move id (0 when no target was taken).
    pub move_id: u32,
    /// Targets sent.
    pub sent: u32,
    /// Targets with at least one joint clamped to its limits.
    pub clamped: u32,
    /// Pose targets with no solution (the last reachable target held).
    pub unreachable: u32,
    /// Targets the device ignored as late.
    pub stale: u32,
    /// The latest a target was sent after its time.
    pub worst_late: Duration,
    /// Time from the first target to the last sent.
    pub span: Duration,
    /// The options' `cancel` ended the stream: the stop (or e-stop) it asked for was
    /// sent, and no target after it.
    pub cancelled: bool,
}

/// One target of a stream.
enum Target<'a> {
    Joints(&'a [f32]),
    Pose(&'a WirePose),
}

fn deadline_ms(d: Duration) -> u16 {
    u16::try_from(d.as_millis()).unwrap_or(u16::MAX)
}

impl<L: Channel> Client<L> {
    /// Sends one joint target of a stream (`stream_seq` increasing along the stream).
    ///
    /// # Errors
    /// [`ClientError::Refused`] (`WrongJointCount`, `NotFinite`, `OutOfRange` for the
    /// scale or deadline, `Faulted`, `NotHomed`, ..), or see
    /// [`request`](Self::request). A late target is [`TargetOutcome::Stale`], not an
    /// error.
    pub fn stream_target(
        &mut self,
        stream_seq: u32,
        target: &[f32],
        scale: MotionScale,
        deadline: Duration,
    ) -> Result<TargetOutcome, ClientError> {
        self.send_target(stream_seq, &Target::Joints(target), scale, deadline)
    }

    /// Sends one pose target of a stream (solved on the device).
    ///
    /// # Errors
    /// As [`stream_target`](Self::stream_target); a pose with no solution is
    /// [`TargetOutcome::Unreachable`], not an error.
    pub fn stream_pose(
        &mut self,
        stream_seq: u32,
        target: &WirePose,
        scale: MotionScale,
        deadline: Duration,
    ) -> Result<TargetOutcome, ClientError> {
        self.send_target(stream_seq, &Target::Pose(target), scale, deadline)
    }

    fn send_target(
        &mut self,
        stream_seq: u32,
        target: &Target<'_>,
        scale: MotionScale,
        deadline: Duration,
    ) -> Result<TargetOutcome, ClientError> {
        let deadline_ms = deadline_ms(deadline);
        let command = match target {
            Target::Joints(q) => Command::StreamJoints {
                stream_seq,
                target: Self::joint_vec(q)?,
                scale,
                deadline_ms,
            },
            Target::Pose(p) => Command::StreamPose {
                stream_seq,
                target: **p,
                scale,
                deadline_ms,
            },
        };
        let name = command.name();
        match self.request(command) {
            Ok(Reply::StreamTarget {
                move_id,
                duration,
                clamped,
            }) => Ok(TargetOutcome::Taken {
                move_id,
                duration,
                clamped,
            }),
            Ok(r) => Err(self.unexpected(name, &r)),
            // A target the device could not solve or plan from its moving state: the
            // last plan goes on (and the stream ends at its deadline if no later
            // target can be taken).
            Err(ClientError::Refused {
                error: Refusal::PoseUnreachable | Refusal::PlanningFailed,
                ..
            }) => Ok(TargetOutcome::Unreachable),
            Err(ClientError::Refused {
                error: Refusal::StaleTarget { .. },
                ..
            }) => Ok(TargetOutcome::Stale),
            Err(ClientError::Refused {
                error: Refusal::WrongMode { mode },
                ..
            }) => Err(ClientError::StreamEnded { mode }),
            Err(e) => Err(e),
        }
    }

    /// Streams joint targets `(t, q)`, `t` from the stream's start (non-decreasing),
    /// each sent at its time; returns when the last has been sent (the device then
    /// ramps to a stop at the deadline), or as soon as `opts.cancel` asks for a halt
    /// (sent, [`StreamReport::cancelled`] set, no target after it).
    ///
    /// # Errors
    /// The first target the device refuses (other than late or unreachable ones), or a
    /// link error; the device ramps to a stop at the deadline.
    pub fn stream_joints<I, Q>(
        &mut self,
        targets: I,
        opts: &StreamOptions<'_>,
    ) -> Result<StreamReport, ClientError>
    where
        I: IntoIterator<Item = (Duration, Q)>,
        Q: AsRef<[f32]>,
    {
        self.stream_each(
            targets.into_iter().peekable(),
            opts,
            |c, seq, q: &Q, scale, d| c.stream_target(seq, q.as_ref(), scale, d),
        )
    }

    /// Streams joint targets from a live source: each `(t, q)` received on `targets`
    /// is sent at its time (at once when it comes late), as
    /// [`stream_joints`](Self::stream_joints). While no target has come the link is
    /// kept alive and `opts.cancel` asked every [`CANCEL_POLL`]; the stream ends when
    /// the sender hangs up (the device then ramps to a stop at the deadline), or when no
    /// target came within the deadline (the device ramped to a stop meanwhile: the next
    /// one is refused [`ClientError::StreamEnded`]). `look_ahead` has no effect.
    ///
    /// # Errors
    /// As [`stream_joints`](Self::stream_joints).
    pub fn stream_joints_from(
        &mut self,
        targets: &std::sync::mpsc::Receiver<(Duration, Vec<f32>)>,
        opts: &StreamOptions<'_>,
    ) -> Result<StreamReport, ClientError> {
        self.stream_each(targets, opts, |c, seq, q: &Vec<f32>, scale, d| {
            c.stream_target(seq, q, scale, d)
        })
    }

    /// Streams tool poses from a live source, as
    /// [`stream_joints_from`](Self::stream_joints_from).
    ///
    /// # Errors
    /// As [`stream_joints`](Self::stream_joints).
    pub fn stream_poses_from(
        &mut self,
        targets: &std::sync::mpsc::Receiver<(Duration, WirePose)>,
        opts: &StreamOptions<'_>,
    ) -> Result<StreamReport, ClientError> {
        self.stream_each(targets, opts, |c, seq, p: &WirePose, scale, d| {
            c.stream_pose(seq, p, scale, d)
        })
    }

    /// Streams tool poses `(t, pose)` as [`stream_joints`](Self::stream_joints),
    /// solved on the device.
    ///
    /// # Errors
    /// As [`stream_joints`](Self::stream_joints).
    pub fn stream_poses<I>(
        &mut self,
        targets: I,
        opts: &StreamOptions<'_>,
    ) -> Result<StreamReport, ClientError>
    where
        I: IntoIterator<Item = (Duration, WirePose)>,
    {
        self.stream_each(
            targets.into_iter().peekable(),
            opts,
            |c, seq, p: &WirePose, scale, d| c.stream_pose(seq, p, scale, d),
        )
    }

    fn stream_each<T>(
        &mut self,
        mut targets: impl Source<T>,
        opts: &StreamOptions<'_>,
        mut send: impl FnMut(
            &mut Self,
            u32,
            &T,
            MotionScale,
            Duration,
        ) -> Result<TargetOutcome, ClientError>,
    ) -> Result<StreamReport, ClientError> {
        let start = Instant::now();
        let mut report = StreamReport::default();
        let mut previous: Option<Duration> = None;
        let mut seq = 0u32;
        let mut halts = Halts::default();
        // The last request, which fed the device's watchdog.
        let mut fed = start;
        loop {
            // A live source's next target is waited for in slices: the link kept
            // alive, the cancel asked between them.
            let (t, target) = match targets.pull(CANCEL_POLL) {
                Pulled::Target(t, x) => (t, x),
                Pulled::Ended => break,
                Pulled::Waiting => {
                    self.poll_cancel(opts.cancel, &mut halts)?;
                    if halts.any() {
                        report.cancelled = true;
                        return Ok(report);
                    }
                    if fed.elapsed() >= HEARTBEAT_EVERY {
                        self.heartbeat()?;
                        fed = Instant::now();
                    }
                    continue;
                }
            };
            let due = start + t;
            let now = Instant::now();
            if due > now {
                // A long gap keeps the link alive: the device's watchdog (500 ms by
                // default) would fault the arm in a quiet one. Slept in slices, the
                // cancel asked between them.
                loop {
                    self.poll_cancel(opts.cancel, &mut halts)?;
                    if halts.any() {
                        report.cancelled = true;
                        return Ok(report);
                    }
                    let now = Instant::now();
                    let left = due.saturating_duration_since(now);
                    if left.is_zero() {
                        break;
                    }
                    if left > HEARTBEAT_EVERY && now - fed >= HEARTBEAT_EVERY {
                        self.heartbeat()?;
                        fed = Instant::now();
                        continue;
                    }
                    // Until the next heartbeat (none in the last 100 ms before the
                    // target), or the target's time.
                    let to_beat = (fed + HEARTBEAT_EVERY).saturating_duration_since(now);
                    let mut nap = if left > HEARTBEAT_EVERY {
                        left.min(to_beat)
                    } else {
                        left
                    };
                    if opts.cancel.is_some() {
                        nap = nap.min(CANCEL_POLL);
                    }
                    std::thread::sleep(nap);
                }
            } else {
                report.worst_late = report.worst_late.max(now - due);
            }
            self.poll_cancel(opts.cancel, &mut halts)?;
            if halts.any() {
                report.cancelled = true;
                return Ok(report);
            }
            // Peeked only for a schedule: a live source's next target is not there yet.
            let next = if opts.look_ahead {
                targets.peek_time()
            } else {
                None
            };
            let deadline = opts.deadline.unwrap_or_else(|| match (next, previous) {
                (Some(n), _) => gap_deadline(n.saturating_sub(t)),
                (None, Some(p)) => gap_deadline(t.saturating_sub(p)),
                (None, None) => opts.first_deadline.unwrap_or(FIRST_DEADLINE),
            });
            previous = Some(t);
            seq = seq.wrapping_add(1);
            report.sent += 1;
            report.span = t;
            let outcome = send(self, seq, &target, opts.scale, deadline)?;
            fed = Instant::now();
            match outcome {
                TargetOutcome::Taken {
                    move_id, clamped, ..
                } => {
                    report.move_id = move_id;
                    if clamped != 0 {
                        report.clamped += 1;
                    }
                }
                TargetOutcome::Unreachable => report.unreachable += 1,
                TargetOutcome::Stale => report.stale += 1,
            }
        }
        Ok(report)
    }
}
