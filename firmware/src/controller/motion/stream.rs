//! Streaming: the arm follows the latest of a stream of targets (a teleoperation
//! leader, a learned policy, a servoing loop), re-planning a jerk-limited trajectory
//! from the commanded state each time one arrives, and ramps to a stop when the stream
//! stops for longer than its deadline.
//!
//! Each target is planned exactly as a joint move that preempts a running one (from
//! where the last command takes the arm, one tick on: `Motion::plan_joints`), so the
//! command stays continuous in velocity and acceleration across re-plans and within
//! every limit. The trajectory ends at the target at rest: a stream whose targets keep
//! coming is never stopped, because each new target replaces the plan before it ends;
//! one whose targets stop coming holds the last of them until its deadline, then
//! stops. A pose target is solved on the device by damped least squares from the
//! commanded configuration (the previous target's solution while streaming).

use chasles_core::control::dls;
use chasles_core::{so3, Joints, Pose, Twist};
use chasles_wire::{MotionScale, MoveStatus, Refusal};

use super::state::{reached, AfterStop, State};
use super::{Ctx, Motion};

/// Damped-least-squares steps a streamed pose may take to converge.
const POSE_STEPS: usize = 12;
/// A streamed pose is solved when within this (m) and this (rad).
const POSE_TOL_P: f32 = 1e-4;
const POSE_TOL_R: f32 = 1e-3;

/// The host's stream: the latest target seen and when the next one is due.
///
/// A stream opens with its target `stream_seq` 1. It starts moving with the first of
/// its targets taken, and ends for good when the arm leaves streaming (its deadline,
/// a stop, a fault, another move): a later target of it — one that was late, or a
/// host that kept streaming through a stop — is refused and moves nothing; the host
/// opens a new stream.
#[derive(Clone, Copy, Debug)]
pub(super) struct StreamRun<const N: usize> {
    /// The latest target's `stream_seq` (taken, or seen and not reachable).
    latest: u32,
    /// The tick by which the next target must arrive.
    until: u32,
    /// The latest target taken (joint space).
    target: Joints<f32, N>,
    /// A stream is open (its first target came).
    open: bool,
    /// A target of it was taken: it has moved the arm.
    started: bool,
}

impl<const N: usize> StreamRun<N> {
    pub(super) fn idle() -> Self {
        Self {
            latest: 0,
            until: 0,
            target: Joints::zeros(),
            open: false,
            started: false,
        }
    }
}

/// `seq` comes after `latest` (sequence numbers wrap).
fn after(seq: u32, latest: u32) -> bool {
    seq != latest && seq.wrapping_sub(latest) < (1 << 31)
}

impl<const N: usize> Motion<N> {
    /// Whether a stream is running.
    fn streaming(&self) -> bool {
        matches!(self.state, State::Stream { .. })
    }

    /// Admits target `stream_seq` of a stream before anything is done with it: a
    /// `stream_seq` of 1 opens a new stream (while one streams too: its first target
    /// preempts); while streaming, any other must come after the latest one
    /// ([`Refusal::StaleTarget`]); else it belongs to the open stream none of whose
    /// targets was taken yet, and a target of a stream that ended is refused
    /// [`Refusal::WrongMode`]. It becomes the latest target seen (this is the one
    /// refusal-side change: a refused target still counts as seen).
    ///
    /// Streams carry no name: a second host's targets, numbered past the latest, would
    /// be taken as the stream's (the port broker lets only the controlling session
    /// stream).
    pub(in crate::controller) fn stream_admit(&mut self, stream_seq: u32) -> Result<(), Refusal> {
        if self.streaming() && stream_seq == 1 && self.stream.latest != 1 {
            // A new stream while the last one's deadline runs (the host went on to
            // its next stream at once): its first target preempts, as any does.
            self.stream.started = false;
        } else if self.streaming() {
            if !after(stream_seq, self.stream.latest) {
                return Err(Refusal::StaleTarget {
                    latest: self.stream.latest,
                });
            }
        } else if stream_seq == 1 {
            self.stream.open = true;
            self.stream.started = false;
        } else if !(self.stream.open
            && !self.stream.started
            && after(stream_seq, self.stream.latest))
        {
            return Err(Refusal::WrongMode { mode: self.mode() });
        }
        self.stream.latest = stream_seq;
        Ok(())
    }

    /// Takes joint target `target` (inside the limits, admitted by
    /// [`stream_admit`](Self::stream_admit)) of a stream: re-plans toward it and renews
    /// the deadline to `deadline` ticks from now. Returns the stream's move id and the
    /// planned duration.
    #[inline(never)]
    pub(in crate::controller) fn stream_joints(
        &mut self,
        cx: &mut Ctx<'_, N>,
        target: Joints<f32, N>,
        scale: &MotionScale,
        deadline: u32,
    ) -> Result<(u32, f32), Refusal> {
        let t = self.plan_joints(cx, &target, scale)?;
        let duration = self.traj.duration();
        let id = if self.streaming() && self.stream.started {
            self.state = State::Stream { t, target };
            self.move_id
        } else {
            self.start_move(cx, State::Stream { t, target })
        };
        self.stream.until = cx.now.wrapping_add(deadline);
        self.stream.target = target;
        self.stream.started = true;
        Ok((id, duration))
    }

    /// A stream's pose target: the joint solution near the configuration the stream
    /// is heading to (or the commanded one), inside the limits; `None` when there is
    /// none within [`POSE_STEPS`] steps.
    #[inline(never)]
    pub(in crate::controller) fn stream_pose_solution(
        &self,
        cx: &Ctx<'_, N>,
        goal: &Pose<f32>,
    ) -> Option<Joints<f32, N>> {
        let mut q = if self.streaming() {
            self.stream.target
        } else {
            Joints::from_fn(|i, _| self.cmd.get(i).map_or(0.0, |c| c.position))
        };
        for _ in 0..=POSE_STEPS {
            let kin = cx.model.chain().kinematics(&q);
            let ep = goal.translation - kin.pose.translation;
            let er = so3::log(&(goal.rotation * kin.pose.rotation.transpose()));
            if ep.norm() <= POSE_TOL_P && er.norm() <= POSE_TOL_R {
                let inside = cx
                    .model
                    .limits()
                    .iter()
                    .zip(q.iter())
                    .all(|(l, x)| l.contains(*x));
                return inside.then_some(q);
            }
            let e = Twist::new(ep.x, ep.y, ep.z, er.x, er.y, er.z);
            let step = dls(&kin.jacobian_world_aligned(), &e, cx.model.dls()).ok()?;
            q += step.velocity;
            if !q.iter().all(|x| x.is_finite()) {
                return None;
            }
        }
        None
    }

    /// A pose that could not be solved (admitted first) still proves the host streams:
    /// the deadline is renewed, the last reachable target stays.
    pub(in crate::controller) fn renew_stream(&mut self, cx: &Ctx<'_, N>, deadline: u32) {
        if self.streaming() {
            self.stream.until = cx.now.wrapping_add(deadline);
        }
    }

    /// Before the step: a stream whose next target is overdue ramps to a stop.
    pub(super) fn check_stream_deadline(&mut self, cx: &mut Ctx<'_, N>) {
        if self.streaming() && reached(cx.now, self.stream.until) {
            self.begin_stop(cx, AfterStop::Hold, MoveStatus::StreamEnded);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::after;

    #[test]
    fn sequence_numbers_compare_across_the_wrap() {
        assert!(after(1, 0));
        assert!(!after(0, 0));
        assert!(!after(0, 1));
        assert!(after(0, u32::MAX));
        assert!(after(5, u32::MAX - 5));
        assert!(!after(u32::MAX - 5, 5));
    }
}
