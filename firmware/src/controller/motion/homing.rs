//! Homing by a limit switch, one joint at a time: seek the switch at the homing's seek
//! speed, back off until it releases and then by the back-off distance, re-seek at the
//! slow speed, and take the raw count at the slow trigger as the switch position. A
//! switch already pressed at the start is left first. Each seek is bounded by the
//! travel limit and the whole homing of a joint by its timeout: either ends in
//! [`Fault::HomingFailed`] with a ramped stop, never in an endless seek.
//!
//! The homed joint's velocity follows a jerk-limited ramp ([`velocity_step`]) within
//! its limits as the guard sees them (reduced while it is not homed); the other joints
//! are commanded to rest. The guard still shapes the whole command.

use chasles_core::trajectory::{velocity_step, AxisLimits, AxisState};
use chasles_core::Joints;
use chasles_wire::{Fault, Homing, HomingMethod, MoveStatus};

use super::state::{State, STOPPED};
use super::{Ctx, Motion};

/// The phase of a joint's homing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Phase {
    /// The switch was pressed at the start: move off it, then back off.
    Leave,
    /// Toward the switch at the seek speed.
    Seek,
    /// Away from the switch until it releases, then by the back-off distance.
    BackOff,
    /// Toward the switch at the slow speed.
    SlowSeek,
    /// Triggered: ramp to rest.
    Settle,
}

/// A homing in progress (see the module docs).
#[derive(Clone, Copy, Debug)]
pub(super) struct HomingRun {
    /// The joint being homed.
    pub joint: usize,
    /// The joints still to home after it (bit per joint).
    pub queue: u16,
    pub phase: Phase,
    /// Its settings, copied when it started.
    pub homing: Homing,
    /// Where the current seek started (its travel is bounded).
    pub from: f32,
    /// Where the switch released during the back-off.
    pub released: Option<f32>,
    /// The raw count at the slow trigger.
    pub trigger: Option<i32>,
    /// The joint's commanded velocity ramp.
    pub ramp: AxisState<f32>,
    /// The tick the joint's homing started.
    pub started: u32,
}

impl HomingRun {
    pub(super) fn idle() -> Self {
        Self {
            joint: 0,
            queue: 0,
            phase: Phase::Settle,
            homing: Homing::NONE,
            from: 0.0,
            released: None,
            trigger: None,
            ramp: AxisState::at_rest(0.0),
            started: 0,
        }
    }
}

/// The lowest joint in `mask`.
fn first(mask: u16) -> Option<usize> {
    (mask != 0).then(|| mask.trailing_zeros() as usize)
}

impl<const N: usize> Motion<N> {
    /// Starts homing the joints of `mask` (each a switch joint, checked by the caller),
    /// lowest first: the move id.
    pub(in crate::controller) fn home(&mut self, cx: &mut Ctx<'_, N>, mask: u16) -> u32 {
        let id = self.start_move(cx, State::Homing);
        self.homed = None;
        self.next_homing(cx, mask);
        id
    }

    /// The joint that finished homing on the last tick and the raw count at its switch,
    /// once.
    pub(in crate::controller) fn take_homed(&mut self) -> Option<(usize, i32)> {
        self.homed.take()
    }

    /// Begins the next joint of `mask`, or holds when none is left.
    fn next_homing(&mut self, cx: &mut Ctx<'_, N>, mask: u16) {
        let Some((j, setup)) = first(mask).and_then(|j| cx.setups.get(j).map(|s| (j, s))) else {
            self.finish_move(cx, MoveStatus::Reached);
            self.hold_here(cx);
            return;
        };
        let q = cx.q.get(j).copied().unwrap_or(0.0);
        let pressed = cx.switches & (1 << j) != 0;
        self.homing = HomingRun {
            joint: j,
            queue: mask & !(1 << j),
            phase: if pressed { Phase::Leave } else { Phase::Seek },
            homing: setup.homing,
            from: q,
            released: None,
            trigger: None,
            ramp: AxisState::at_rest(q),
            started: cx.now,
        };
    }

    /// One tick of homing: the velocity command.
    pub(super) fn homing_step(&mut self, cx: &mut Ctx<'_, N>, h: f32) -> Joints<f32, N> {
        let mut run = self.homing;
        let j = run.joint;
        let Some(&q) = cx.q.get(j) else {
            return Joints::zeros();
        };
        let hm = run.homing;
        let pressed = cx.switches & (1 << j) != 0;
        let toward = if hm.toward_upper { 1.0 } else { -1.0 };
        let failed = Fault::HomingFailed {
            joint: super::index_u8(j),
        };
        let timeout = cx.model.ms_to_ticks_u32(hm.timeout_ms);
        let travelled = (q - run.from).abs();
        if hm.method != HomingMethod::LimitSwitch
            || cx.now.wrapping_sub(run.started) > timeout
            || (run.phase != Phase::Settle && travelled > hm.travel_limit)
        {
            self.homing = run;
            self.fault_with_ramp(cx, failed);
            return Joints::zeros();
        }
        let speed = match run.phase {
            Phase::Leave => {
                if !pressed {
                    run.phase = Phase::BackOff;
                    run.released = Some(q);
                    run.from = q;
                }
                -toward * hm.seek_speed
            }
            Phase::Seek => {
                if pressed {
                    run.phase = Phase::BackOff;
                    run.from = q;
                    -toward * hm.seek_speed
                } else {
                    toward * hm.seek_speed
                }
            }
            Phase::BackOff => {
                if !pressed && run.released.is_none() {
                    run.released = Some(q);
                }
                match run.released {
                    Some(r) if (q - r).abs() >= hm.backoff => {
                        run.phase = Phase::SlowSeek;
                        run.from = q;
                        toward * hm.slow_speed
                    }
                    _ => -toward * hm.seek_speed,
                }
            }
            Phase::SlowSeek => {
                if pressed {
                    run.phase = Phase::Settle;
                    run.trigger = cx.raw.get(j).copied();
                    0.0
                } else {
                    toward * hm.slow_speed
                }
            }
            Phase::Settle => 0.0,
        };
        let l = cx.model.guard_limits().get(j).copied();
        let limits = l.map_or(
            AxisLimits {
                velocity: hm.seek_speed,
                acceleration: 1.0,
                jerk: 10.0,
            },
            |l| AxisLimits::from(&l),
        );
        run.ramp = velocity_step(run.ramp, speed, &limits, h);
        let at_rest = run.ramp.velocity.abs() <= STOPPED && run.ramp.acceleration == 0.0;
        let mut out = Joints::<f32, N>::zeros();
        if let Some(o) = out.get_mut(j) {
            *o = run.ramp.velocity;
        }
        self.homing = run;
        if run.phase == Phase::Settle && at_rest {
            if let Some(raw) = run.trigger {
                self.homed = Some((j, raw));
            }
            self.next_homing(cx, run.queue);
        }
        out
    }
}
