//! Waypoint programs: a queue of segments (joint moves and straight lines, each with its
//! own fraction of the limits and a blend tolerance for its end point) uploaded to the
//! device and executed back to back.
//!
//! A joint segment is planned exactly as a joint move that preempts a running one (from
//! where the last command takes the arm, one tick on: `Motion::plan_joints`), so the
//! command stays continuous in velocity and acceleration from one segment to the next
//! and within every limit. Through a via point with blend tolerance `r > 0` the next
//! joint segment starts once the commanded position is within `r` of it (the
//! joint-space max-norm `max_i |q_i − w_i|`): the reference passes within `r` of the via
//! point by construction, and it never stops there, because the trajectory toward the
//! via point is still moving when it comes within `r` (it reaches the point itself at
//! rest) and the next plan starts from that moving state. A via point with `r = 0` is a
//! stop: the segment ends inside the joint tolerance at rest, as a joint move does.
//!
//! A straight line is planned from rest (the line planner cannot start in motion), so
//! the via point before a line is a stop whatever its blend tolerance (a line that
//! ends inside its tolerance still moving on the feedback ramps to a stop before the
//! next line starts). A line's end
//! point with `r > 0` followed by a joint segment blends the same way, measured as the
//! distance of the tool's origin from the line's end (m): the joint segment is planned
//! from the moving commanded state once the tool is within `r`; otherwise a line ends
//! inside its tolerance at rest.
//!
//! The program is named: [`Command::ProgramClear`](chasles_wire::Command::ProgramClear)
//! opens a new one and answers its name, and appending to or running a program needs
//! that name ([`Refusal::ProgramMismatch`] otherwise). A host that uploaded a program
//! runs it; another session's upload replaces it under a new name, so what runs is
//! always what the host that runs it uploaded.

use chasles_core::{Joints, Pose};
use chasles_wire::{
    DeviceMsg, Event, MotionScale, MoveStatus, ProgramProgress, Refusal, Tolerance,
    PROGRAM_CAPACITY,
};
use heapless::Vec;

use super::plan::LineEnd;
use super::state::{AfterStop, State};
use super::{Ctx, Motion, Priority};
use crate::controller::index_u8;

/// Where a segment goes (checked when it was appended).
#[derive(Clone, Copy, Debug)]
pub(in crate::controller) enum Goal<const N: usize> {
    /// A joint move to these positions.
    Joints(Joints<f32, N>),
    /// A straight line to this tool pose, done inside `tolerance`.
    Line {
        target: Pose<f32>,
        tolerance: Tolerance,
    },
}

/// One segment of a program.
#[derive(Clone, Copy, Debug)]
pub(in crate::controller) struct Segment<const N: usize> {
    pub goal: Goal<N>,
    pub scale: MotionScale,
    /// The blend tolerance at its end point (0: stop there).
    pub blend: f32,
}

/// The program queue and the segment running.
#[derive(Clone, Debug)]
pub(super) struct ProgramQueue<const N: usize> {
    /// The current program's name (0 before the first `ProgramClear`).
    id: u32,
    segments: Vec<Segment<N>, PROGRAM_CAPACITY>,
    /// The segment running (while a program runs).
    running: usize,
}

impl<const N: usize> ProgramQueue<N> {
    pub(super) fn empty() -> Self {
        Self {
            id: 0,
            segments: Vec::new(),
            running: 0,
        }
    }

    fn check(&self, program: u32) -> Result<(), Refusal> {
        if program == self.id && self.id != 0 {
            Ok(())
        } else {
            Err(Refusal::ProgramMismatch { current: self.id })
        }
    }
}

/// The name after `previous`, opened at tick `now`: never 0 (the name of "no
/// program") nor `previous`, and not counted up from it: a name from before a reset
/// names the next program only if it was opened at the same tick after boot (likely
/// only for a script that uploads at a fixed time after every boot). Not a secret: the
/// port broker ties a program to the session that opened it.
fn next_program_id(previous: u32, now: u32) -> u32 {
    // MurmurHash3's 32-bit finaliser: every input bit moves every output bit.
    let mut h = previous ^ now.rotate_left(16) ^ 0x9e37_79b9;
    h ^= h >> 16;
    h = h.wrapping_mul(0x85eb_ca6b);
    h ^= h >> 13;
    h = h.wrapping_mul(0xc2b2_ae35);
    h ^= h >> 16;
    if h == 0 || h == previous || h == previous.wrapping_add(1) {
        // Odd, so never 0; the constant is neither 0, 1 nor −1, so neither `previous`
        // nor the next number.
        previous.wrapping_add(0x9e37_79b9) | 1
    } else {
        h
    }
}

impl<const N: usize> Motion<N> {
    /// A program runs (a segment, or the stop before its first line).
    fn program_running(&self) -> bool {
        matches!(
            self.state,
            State::Program { .. }
                | State::ProgramLine
                | State::Stopping {
                    then: AfterStop::Program,
                    ..
                }
        )
    }

    /// The program running, for telemetry.
    pub(in crate::controller) fn program_progress(&self) -> Option<ProgramProgress> {
        self.program_running().then(|| ProgramProgress {
            segment: index_u8(self.program.running),
            segments: index_u8(self.program.segments.len()),
        })
    }

    /// `ProgramClear` at tick `now`: empties the queue and opens a new program; its
    /// name.
    pub(in crate::controller) fn program_clear(&mut self, now: u32) -> Result<u32, Refusal> {
        if self.program_running() {
            return Err(Refusal::WrongMode { mode: self.mode() });
        }
        let id = next_program_id(self.program.id, now);
        self.program = ProgramQueue {
            id,
            segments: Vec::new(),
            running: 0,
        };
        Ok(id)
    }

    /// `ProgramAppend`: `segment` (checked by the caller) at `index`; the segments held.
    pub(in crate::controller) fn program_append(
        &mut self,
        program: u32,
        index: u8,
        segment: Segment<N>,
    ) -> Result<u8, Refusal> {
        self.program.check(program)?;
        if self.program_running() {
            return Err(Refusal::WrongMode { mode: self.mode() });
        }
        let held = self.program.segments.len();
        if usize::from(index) != held {
            return Err(Refusal::ProgramOrder {
                expected: index_u8(held),
            });
        }
        self.program
            .segments
            .push(segment)
            .map_err(|_| Refusal::ProgramFull {
                capacity: index_u8(PROGRAM_CAPACITY),
            })?;
        Ok(index_u8(self.program.segments.len()))
    }

    /// `ProgramRun`: starts program `program` at its first segment (a line while the
    /// arm moves stops it with a ramp first). Every joint target is checked against the
    /// limits in force; refused before anything changes when the first segment cannot
    /// be planned from here. Returns the move id, the segments and the first segment's
    /// planned duration.
    pub(in crate::controller) fn program_run(
        &mut self,
        cx: &mut Ctx<'_, N>,
        program: u32,
    ) -> Result<(u32, u8, f32), Refusal> {
        self.program.check(program)?;
        let Some(first) = self.program.segments.first().copied() else {
            return Err(Refusal::ProgramEmpty);
        };
        for s in &self.program.segments {
            if let Goal::Joints(t) = s.goal {
                if let Some(j) = cx
                    .model
                    .limits()
                    .iter()
                    .zip(t.iter())
                    .position(|(l, x)| !l.contains(*x))
                {
                    return Err(Refusal::JointOutOfLimits { joint: index_u8(j) });
                }
            }
        }
        let count = index_u8(self.program.segments.len());
        let (state, duration) = match first.goal {
            Goal::Joints(target) => {
                let t = self.plan_joints(cx, &target, &first.scale)?;
                let d = self.traj.duration();
                (State::Program { t, target }, d)
            }
            Goal::Line { target, tolerance } => {
                let m = self.plan_line(cx, &target, tolerance, &first.scale)?;
                let d = m.duration();
                if self.state.moving() || self.state.settling() {
                    self.adopt_command();
                    (self.stopping(cx, AfterStop::Program), d)
                } else {
                    self.line = m;
                    (State::ProgramLine, d)
                }
            }
        };
        self.program.running = 0;
        let id = self.start_move(cx, state);
        Ok((id, count, duration))
    }

    /// Reports the end of the running segment.
    fn segment_finished(&mut self, cx: &mut Ctx<'_, N>, blended: bool) {
        let e = DeviceMsg::Event(Event::SegmentFinished {
            move_id: self.move_id,
            segment: index_u8(self.program.running),
            blended,
        });
        cx.out.send(&e, Priority::Reply);
    }

    /// Starts segment `i` from where the arm is (a joint segment from the commanded
    /// state, moving or not; a line from rest at the measured pose). `false` when it
    /// cannot be planned.
    fn start_segment(&mut self, cx: &mut Ctx<'_, N>, i: usize) -> bool {
        let Some(s) = self.program.segments.get(i).copied() else {
            return false;
        };
        match s.goal {
            Goal::Joints(target) => match self.plan_joints(cx, &target, &s.scale) {
                Ok(t) => {
                    self.state = State::Program { t, target };
                }
                Err(_) => return false,
            },
            Goal::Line { target, tolerance } => {
                match self.plan_line(cx, &target, tolerance, &s.scale) {
                    Ok(m) => {
                        self.line = m;
                        self.state = State::ProgramLine;
                    }
                    Err(_) => return false,
                }
            }
        }
        self.program.running = i;
        true
    }

    /// The running segment ended at rest: the next one starts, or the program ends
    /// (reached, holding `hold`; blocked when the next segment cannot be planned).
    fn next_after_stop(&mut self, cx: &mut Ctx<'_, N>, hold: Option<Joints<f32, N>>) {
        self.segment_finished(cx, false);
        let next = self.program.running + 1;
        if next >= self.program.segments.len() {
            self.finish_move(cx, MoveStatus::Reached);
            match hold {
                Some(target) => self.state = State::Hold { target },
                None => self.hold_here(cx),
            }
        } else if !self.start_segment(cx, next) {
            self.finish_move(cx, MoveStatus::Blocked);
            self.hold_here(cx);
        }
    }

    /// The arm has stopped before the program's first line: start it, or end the
    /// program as blocked.
    pub(super) fn start_pending_program(&mut self, cx: &mut Ctx<'_, N>) {
        if !self.start_segment(cx, self.program.running) {
            self.finish_move(cx, MoveStatus::Blocked);
            self.hold_here(cx);
        }
    }

    /// The next segment blends out of the running one at `target`: it is a joint
    /// segment, the running one's blend tolerance is positive, and the commanded
    /// position is within it. Then it is planned from the moving commanded state and
    /// started (a plan that fails leaves the running segment going on to a stop).
    fn try_blend(&mut self, cx: &mut Ctx<'_, N>, target: &Joints<f32, N>) {
        let i = self.program.running;
        let (Some(cur), Some(next)) = (
            self.program.segments.get(i).copied(),
            self.program.segments.get(i + 1).copied(),
        ) else {
            return;
        };
        let Goal::Joints(next_target) = next.goal else {
            return;
        };
        if cur.blend <= 0.0 {
            return;
        }
        let mut far = 0f32;
        for (c, w) in self.cmd.iter().zip(target.iter()) {
            far = far.max((c.position - w).abs());
        }
        if far > cur.blend {
            return;
        }
        if let Ok(t) = self.plan_joints(cx, &next_target, &next.scale) {
            self.segment_finished(cx, true);
            self.program.running = i + 1;
            self.state = State::Program {
                t,
                target: next_target,
            };
        }
    }

    /// One tick of a joint segment: the blend into the next segment when it is due,
    /// then the trajectory followed as a joint move; at its end inside the tolerance
    /// the next segment starts (or the program ends).
    #[inline(never)]
    pub(super) fn program_step(
        &mut self,
        cx: &mut Ctx<'_, N>,
        target: Joints<f32, N>,
        h: f32,
    ) -> Joints<f32, N> {
        self.try_blend(cx, &target);
        let State::Program { mut t, target } = self.state else {
            return Joints::zeros();
        };
        t.advance(h);
        let (desired, faulted) = self.follow(cx, t, &target, h);
        if faulted {
            return desired;
        }
        let to_go = (target - cx.q).amax();
        let end = self.traj.duration();
        if t.seconds() >= end && to_go <= cx.model.config().joint_tolerance {
            self.state = State::Program { t, target };
            self.next_after_stop(cx, Some(target));
        } else if t.seconds() >= end + self.settle_time(cx) {
            self.finish_move(cx, MoveStatus::Stalled);
            self.state = State::Hold { target };
        } else {
            self.state = State::Program { t, target };
        }
        desired
    }

    /// A line blends into the joint segment after it when the line's blend tolerance
    /// is positive and the tool's origin is within it of the line's end (the tool at
    /// the measured joints): the joint segment is planned from the moving commanded
    /// state, as a joint move that preempts a line. The joint target it starts, when
    /// it did.
    fn try_blend_line(&mut self, cx: &mut Ctx<'_, N>) -> Option<Joints<f32, N>> {
        let i = self.program.running;
        let cur = self.program.segments.get(i)?;
        let next = self.program.segments.get(i + 1)?;
        let Goal::Joints(next_target) = next.goal else {
            return None;
        };
        if cur.blend <= 0.0 {
            return None;
        }
        let tool = cx.model.chain().fk(cx.q);
        if (tool.translation - self.line.end().translation).norm() > cur.blend {
            return None;
        }
        let scale = next.scale;
        let t = self.plan_joints(cx, &next_target, &scale).ok()?;
        self.segment_finished(cx, true);
        self.program.running = i + 1;
        self.state = State::Program {
            t,
            target: next_target,
        };
        Some(next_target)
    }

    /// One tick of a line segment: the blend into the next segment when it is due,
    /// else the line's tick; at its end the next segment starts (or the program ends
    /// as a line move does).
    #[inline(never)]
    pub(super) fn program_line_step(
        &mut self,
        cx: &mut Ctx<'_, N>,
        h: f32,
        dt: f32,
    ) -> Option<Joints<f32, N>> {
        if let Some(target) = self.try_blend_line(cx) {
            return Some(self.program_step(cx, target, h));
        }
        let (v, end) = self.line_tick(cx, h, dt)?;
        match end {
            LineEnd::Running => {}
            LineEnd::Ended {
                status: MoveStatus::Reached,
                moving,
            } if self.program.running + 1 < self.program.segments.len() || !moving => {
                let next = self.program.running + 1;
                let line_next = matches!(
                    self.program.segments.get(next).map(|s| s.goal),
                    Some(Goal::Line { .. })
                );
                if moving && line_next {
                    // A line starts at rest: ramp to a stop first, as before a
                    // program's first line.
                    self.segment_finished(cx, false);
                    self.program.running = next;
                    self.adopt_command();
                    self.state = self.stopping(cx, AfterStop::Program);
                } else {
                    self.next_after_stop(cx, None);
                }
            }
            LineEnd::Ended { status, moving } => {
                if status == MoveStatus::Reached {
                    self.segment_finished(cx, false);
                }
                if moving {
                    // Still moving on the feedback: ramp into hold as a line move
                    // does.
                    self.begin_stop(cx, AfterStop::Settle, status);
                } else {
                    self.finish_move(cx, status);
                    self.hold_here(cx);
                }
            }
            LineEnd::Blocked => self.begin_stop(cx, AfterStop::Hold, MoveStatus::Blocked),
        }
        Some(v)
    }
}

#[cfg(test)]
mod tests {
    use super::next_program_id;

    #[test]
    fn program_names_are_never_zero_repeated_or_counted_up() {
        let mut id = 0;
        let mut seen = std::collections::HashSet::new();
        for tick in 0..10_000u32 {
            let next = next_program_id(id, tick * 7);
            assert!(
                next != 0 && next != id && next != id.wrapping_add(1),
                "{id} → {next}"
            );
            seen.insert(next);
            id = next;
        }
        assert_eq!(seen.len(), 10_000, "no name came back");
        // The first name after a reset depends on when the program is opened.
        assert_ne!(next_program_id(0, 1500), next_program_id(0, 1501));
        assert_ne!(next_program_id(u32::MAX, 0), 0);
    }
}
