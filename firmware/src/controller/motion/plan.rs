//! Planning moves: jerk-limited joint trajectories from the commanded state, and
//! straight lines — checked against the workspace and the joint limits before they
//! start, time-scaled so no joint exceeds its limits, and slowed online where the
//! output guard has to hold a joint back.

use chasles_core::control::dls;
use chasles_core::nalgebra::ComplexField;
use chasles_core::path::LinePath;
use chasles_core::trajectory::{AxisLimits, AxisState, MoveTime, Profile};
use chasles_core::{so3, Joints, Pose, Twist};
use chasles_wire::{Fault, MotionScale, MoveStatus, Refusal, Tolerance};

use super::state::{AfterStop, Diag, PendingLine, State, STOPPED};
use super::{reach, Ctx, Motion};

/// Samples of a straight line checked before it starts.
const LINE_SAMPLES: usize = 16;
/// Newton steps per sample when following the line in joint space.
const LINE_NEWTON: usize = 4;
/// A sample is reached when within this (m) and this (rad).
const LINE_TOL_P: f32 = 2e-4;
const LINE_TOL_R: f32 = 2e-3;
/// Below this fraction of its planned rate, for this long (s), a line is blocked.
const BLOCKED_FRACTION: f32 = 0.02;
const BLOCKED_TIME: f32 = 0.2;
/// How fast the online slow-down recovers (fraction per second).
const RECOVER_RATE: f32 = 2.0;

/// The fraction of each joint's velocity, acceleration and jerk limits a joint move's
/// reference uses. The command is the reference's velocity plus P on the tracking
/// error; a reference at the full limits leaves that term no room, the output guard
/// clips it at `a_max`, and the command's acceleration kinks: 9x to 16x the jerk
/// limit in full-speed moves (measured; 50x to 100x before the per-joint velocity
/// clamp). With 5 % the guard does not act in a move and the command's jerk stays
/// within the limit (`firmware/tests/motion.rs`).
pub const JOINT_MOVE_HEADROOM: f32 = 0.95;

/// How a line's tick left it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum LineEnd {
    /// Going on (or faulted: the ramped stop has started).
    Running,
    /// Its profile ended inside the tolerance (`Reached`) or settled out of it
    /// (`Stalled`); `moving` when the command is not at rest yet.
    Ended { status: MoveStatus, moving: bool },
    /// Held back below its planned rate for too long.
    Blocked,
}

/// A straight-line move in progress.
#[derive(Clone, Copy, Debug)]
pub(super) struct LineMove {
    path: LinePath<f32>,
    profile: Profile<f32>,
    /// Path time (advances by `dt · warp`; compensated, no drift over hours).
    t: MoveTime<f32>,
    /// Online slow-down factor in `[0, 1]` on the path's time.
    warp: f32,
    slow_for: f32,
    /// Time spent past the profile's end, settling into the tolerance.
    settling: f32,
    tolerance: Tolerance,
    /// The errors to the target (m, rad), recomputed every [`ERROR_EVERY`] ticks while
    /// moving and every tick once the profile has ended.
    to_target: (f32, f32),
    ticks: u16,
}

/// Ticks between evaluations of the error to the target while a line runs (an SE(3)
/// log; telemetry reports it, nothing decides on it before the profile ends).
const ERROR_EVERY: u16 = 8;

impl LineMove {
    /// No line: at the identity, at rest (the controller's initial value).
    pub(super) fn idle() -> Self {
        Self {
            path: LinePath::at(&Pose::identity()),
            profile: Profile::at_rest(0.0),
            t: MoveTime::zero(),
            warp: 1.0,
            slow_for: 0.0,
            settling: 0.0,
            tolerance: Tolerance {
                position: 1.0,
                orientation: 1.0,
            },
            to_target: (0.0, 0.0),
            ticks: 0,
        }
    }

    /// The planned duration (s) at full rate.
    pub(super) fn duration(&self) -> f32 {
        self.profile.duration()
    }

    /// The pose the line ends at.
    pub(super) fn end(&self) -> &Pose<f32> {
        self.path.end()
    }

    /// The guard withheld part of the command: slow the path's time by as much, and
    /// let it recover slowly otherwise.
    pub(super) fn observe_guard(&mut self, scale: f32, dt: f32) {
        if scale < 1.0 {
            self.warp = (self.warp * scale.max(0.0)).min(self.warp);
        } else {
            self.warp = (self.warp + RECOVER_RATE * dt).min(1.0);
        }
        if self.warp < BLOCKED_FRACTION && self.t.seconds() < self.profile.duration() {
            self.slow_for += dt;
        } else {
            self.slow_for = 0.0;
        }
    }
}

impl<const N: usize> Motion<N> {
    /// Plans a joint move to `target` with the limits scaled by `scale` into the
    /// reference trajectory (in place: no trajectory is copied; unchanged when the
    /// plan fails), and returns the move's time to start at, `−dt` (so the next step
    /// samples the plan at its start): from rest at the measured position; from a
    /// moving state where the last command takes the arm, one tick on.
    #[inline(never)]
    pub(super) fn plan_joints(
        &mut self,
        cx: &Ctx<'_, N>,
        target: &Joints<f32, N>,
        scale: &MotionScale,
    ) -> Result<MoveTime<f32>, Refusal> {
        let moving = self.state.moving() || self.state.settling();
        let start = if let State::JointMove { t, .. }
        | State::Stream { t, .. }
        | State::Program { t, .. } = self.state
        {
            // The last command, the reference's mean over the tick, takes the arm to
            // the running reference one tick on: the new move starts there.
            let mut next = t;
            next.advance(cx.model.dt());
            self.traj.sample(next).map(|s| s.state())
        } else if moving {
            // The last command holds for this tick: start where it takes the arm.
            let dt = cx.model.dt();
            let mut s = self.cmd;
            for c in s.iter_mut() {
                c.position += c.velocity * dt;
                c.velocity += 0.5 * c.acceleration * dt;
            }
            s
        } else {
            // At rest or holding: from the position estimate and what the drives were
            // sent (a hold on an encoder's counts commands small corrections; a plan
            // from rest against a command that is not would step it).
            let mut s = self.cmd;
            for (((c, q), v), a) in s
                .iter_mut()
                .zip(cx.estimate.iter())
                .zip(self.qd.iter())
                .zip(self.qdd.iter())
            {
                *c = AxisState {
                    position: *q,
                    velocity: *v,
                    acceleration: *a,
                };
            }
            s
        };
        // The reference leaves the feedback term room under the guard's limits.
        let limits = |scale: &MotionScale| {
            cx.model.axis_limits(scale).map(|l| AxisLimits {
                velocity: l.velocity * JOINT_MOVE_HEADROOM,
                acceleration: l.acceleration * JOINT_MOVE_HEADROOM,
                jerk: l.jerk * JOINT_MOVE_HEADROOM,
            })
        };
        let goal: [f32; N] = (*target).into();
        self.traj
            .replan(&start, &goal, &limits(scale))
            .map_err(|_| Refusal::PlanningFailed)?;
        // A plan from motion that cannot brake before a position limit at its
        // acceleration scale brakes at the full acceleration instead (its speed scale
        // kept: see `reach`); were that plan to fail, the first one stays.
        if moving && scale.accel < 1.0 && reach::leaves_limits(&self.traj, cx.model.guard_limits())
        {
            let braking = MotionScale {
                speed: scale.speed,
                accel: 1.0,
            };
            let _ = self.traj.replan(&start, &goal, &limits(&braking));
        }
        // One tick before the plan's start: the first step samples the plan's first
        // tick (its mean velocity from 0 to dt), whose change from rest is within the
        // jerk limit; sampling from dt on stepped by 7/6 of it.
        Ok(MoveTime::at(-cx.model.dt()))
    }

    /// Starts a joint move; returns its id and planned duration.
    pub(in crate::controller) fn move_joints(
        &mut self,
        cx: &mut Ctx<'_, N>,
        target: Joints<f32, N>,
        scale: &MotionScale,
    ) -> Result<(u32, f32), Refusal> {
        let t = self.plan_joints(cx, &target, scale)?;
        let d = self.traj.duration();
        let id = self.start_move(cx, State::JointMove { t, target });
        Ok((id, d))
    }

    /// Follows the line from `q0` in joint space (Newton on the base-frame twist error
    /// from each sample to the next) and returns, per joint, the largest joint rate per
    /// unit of the path parameter and the largest change of that rate per unit `s`;
    /// `None` when a sample cannot be reached or leaves the position limits.
    #[inline(never)]
    fn scan_line(
        &self,
        cx: &Ctx<'_, N>,
        path: &LinePath<f32>,
        q0: &Joints<f32, N>,
    ) -> Option<([f32; N], [f32; N])> {
        let mut q = *q0;
        let mut rate = [0f32; N];
        let mut curve = [0f32; N];
        let mut prev: Option<Joints<f32, N>> = None;
        #[allow(clippy::cast_precision_loss)]
        let ds = 1.0 / LINE_SAMPLES as f32;
        for k in 0..=LINE_SAMPLES {
            #[allow(clippy::cast_precision_loss)]
            let s = k as f32 * ds;
            let goal = path.pose(s);
            let mut ok = false;
            for _ in 0..=LINE_NEWTON {
                let kin = cx.model.chain().kinematics(&q);
                let (ep, er) = (
                    goal.translation - kin.pose.translation,
                    so3::log(&(goal.rotation * kin.pose.rotation.transpose())),
                );
                if ep.norm() <= LINE_TOL_P && er.norm() <= LINE_TOL_R {
                    ok = true;
                    // The joint rate per unit s at this sample.
                    let jb = kin.jacobian_world_aligned();
                    let sol = dls(&jb, &path.rate(s), cx.model.dls()).ok()?;
                    for (r, x) in rate.iter_mut().zip(sol.velocity.iter()) {
                        *r = r.max(x.abs());
                    }
                    if let Some(p) = prev {
                        for ((c, x), y) in curve.iter_mut().zip(sol.velocity.iter()).zip(p.iter()) {
                            *c = c.max((x - y).abs() / ds);
                        }
                    }
                    prev = Some(sol.velocity);
                    break;
                }
                let e = Twist::new(ep.x, ep.y, ep.z, er.x, er.y, er.z);
                let sol = dls(&kin.jacobian_world_aligned(), &e, cx.model.dls()).ok()?;
                q += sol.velocity;
            }
            let inside = cx
                .model
                .limits()
                .iter()
                .zip(q.iter())
                .all(|(l, x)| l.contains(*x));
            if !ok || !inside {
                return None;
            }
        }
        Some((rate, curve))
    }

    /// The limits on the path parameter: the Cartesian ones, and for each joint its
    /// velocity (90 %), acceleration and jerk (half each, the other half for the path's
    /// curvature in joint space) through its largest rate along the line.
    #[inline(never)]
    fn line_limits(
        &self,
        cx: &Ctx<'_, N>,
        path: &LinePath<f32>,
        scale: &MotionScale,
        rate: &[f32; N],
        curve: &[f32; N],
    ) -> Result<AxisLimits<f32>, Refusal> {
        let AxisLimits {
            mut velocity,
            mut acceleration,
            mut jerk,
        } = path
            .scalar_limits(&cx.model.config().cartesian, scale.speed, scale.accel)
            .map_err(|_| Refusal::PlanningFailed)?;
        for ((l, r), c) in cx.model.limits().iter().zip(rate.iter()).zip(curve.iter()) {
            if *r > 0.0 {
                velocity = velocity.min(0.9 * l.velocity * scale.speed / r);
                acceleration = acceleration.min(0.5 * l.acceleration * scale.accel / r);
                jerk = jerk.min(0.5 * l.jerk / r);
            }
            if *c > 0.0 {
                velocity = velocity.min(ComplexField::sqrt(0.5 * l.acceleration * scale.accel / c));
            }
        }
        let lim = AxisLimits {
            velocity,
            acceleration,
            jerk,
        };
        if [velocity, acceleration, jerk]
            .iter()
            .all(|x| x.is_finite() && *x > 0.0)
        {
            Ok(lim)
        } else {
            // A path that neither translates nor rotates: any finite limit will do.
            Ok(AxisLimits {
                velocity: 1.0,
                acceleration: 1.0,
                jerk: 1.0,
            })
        }
    }

    /// Plans a straight line from the arm's pose at rest.
    #[inline(never)]
    pub(super) fn plan_line(
        &self,
        cx: &Ctx<'_, N>,
        target: &Pose<f32>,
        tolerance: Tolerance,
        scale: &MotionScale,
    ) -> Result<LineMove, Refusal> {
        let start = cx.model.chain().fk(cx.q);
        let path = LinePath::new(&start, target).map_err(|_| Refusal::NotFinite)?;
        let (rate, curve) = self
            .scan_line(cx, &path, cx.q)
            .ok_or(Refusal::PathUnreachable)?;
        let lim = self.line_limits(cx, &path, scale, &rate, &curve)?;
        let at_rest = AxisState {
            position: 0.0,
            velocity: 0.0,
            acceleration: 0.0,
        };
        let profile = Profile::plan(at_rest, 1.0, &lim).map_err(|_| Refusal::PlanningFailed)?;
        Ok(LineMove {
            path,
            profile,
            t: MoveTime::zero(),
            warp: 1.0,
            slow_for: 0.0,
            settling: 0.0,
            tolerance,
            to_target: (f32::INFINITY, f32::INFINITY),
            ticks: 0,
        })
    }

    /// Starts a straight line, or — when the arm is moving — stops it with a ramp
    /// first. Returns the move's id and planned duration.
    pub(in crate::controller) fn move_line(
        &mut self,
        cx: &mut Ctx<'_, N>,
        target: Pose<f32>,
        tolerance: Tolerance,
        scale: &MotionScale,
    ) -> Result<(u32, f32), Refusal> {
        // Refused before anything changes when the line is not feasible from here.
        let m = self.plan_line(cx, &target, tolerance, scale)?;
        let d = m.duration();
        if self.state.moving() || self.state.settling() {
            let pending = PendingLine {
                target,
                tolerance,
                scale: *scale,
            };
            self.adopt_command();
            let stopping = self.stopping(cx, AfterStop::Line(pending));
            Ok((self.start_move(cx, stopping), d))
        } else {
            self.line = m;
            Ok((self.start_move(cx, State::LineMove), d))
        }
    }

    /// The arm has stopped for a pending line: plan it again from here and start it,
    /// or end the move as blocked.
    pub(super) fn start_pending_line(&mut self, cx: &mut Ctx<'_, N>, p: &PendingLine) {
        match self.plan_line(cx, &p.target, p.tolerance, &p.scale) {
            Ok(m) => {
                self.line = m;
                self.state = State::LineMove;
            }
            Err(_) => {
                self.finish_move(cx, MoveStatus::Blocked);
                self.hold_here(cx);
            }
        }
    }

    /// One tick of a straight-line move: [`Motion::line_tick`], then the move ends
    /// as its outcome says.
    #[inline(never)]
    pub(super) fn line_move_step(
        &mut self,
        cx: &mut Ctx<'_, N>,
        h: f32,
        dt: f32,
    ) -> Option<Joints<f32, N>> {
        let (v, end) = self.line_tick(cx, h, dt)?;
        match end {
            LineEnd::Running => {}
            LineEnd::Ended { status, moving } => {
                if moving {
                    // Still moving (the feedback on the last of the pose error): a
                    // hold at the measured position would demand zero at once, clipped
                    // at a_max (99x the jerk limit, measured). Ramp down into hold; a
                    // new move may start meanwhile.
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

    /// One tick of a straight line: the path's base-frame twist times `ṡ` plus P on the
    /// pose error to the path's reference, through the DLS inverse of the base-frame
    /// Jacobian, and whether the line has ended (a tracking fault is raised here).
    /// `None` when the solve fails. Works on `self.line` in place (the move is not
    /// copied). The path's clock advances by one period `h`; the settle window counts
    /// the time `dt` since the last step.
    #[inline(never)]
    pub(super) fn line_tick(
        &mut self,
        cx: &mut Ctx<'_, N>,
        h: f32,
        dt: f32,
    ) -> Option<(Joints<f32, N>, LineEnd)> {
        let settle = self.settle_time(cx);
        let m = &mut self.line;
        m.t.advance(h * m.warp);
        let st = m.profile.sample(m.t);
        let reference = m.path.pose(st.position);
        let kin = cx.model.chain().kinematics(cx.q);
        let ep = reference.translation - kin.pose.translation;
        let er = so3::log(&(reference.rotation * kin.pose.rotation.transpose()));
        let (kv, kw) = (
            cx.model.config().gains.linear,
            cx.model.config().gains.angular,
        );
        let v = m.path.rate(st.position) * (st.velocity * m.warp)
            + Twist::new(
                kv * ep.x,
                kv * ep.y,
                kv * ep.z,
                kw * er.x,
                kw * er.y,
                kw * er.z,
            );
        let sol = dls(&kin.jacobian_world_aligned(), &v, cx.model.dls()).ok()?;
        let ended = m.t.seconds() >= m.profile.duration();
        if ended || m.ticks.is_multiple_of(ERROR_EVERY) {
            m.to_target = Pose::error_to(&kin.pose, m.path.end());
        }
        m.ticks = m.ticks.wrapping_add(1);
        let (pe, oe) = m.to_target;
        let reached = pe <= m.tolerance.position && oe <= m.tolerance.orientation;
        if ended && !reached {
            m.settling += dt;
        }
        let (settled_out, blocked) = (m.settling > settle, m.slow_for > BLOCKED_TIME);
        self.tool = Some(kin.pose);
        self.diag = Diag {
            position_error: Some(pe),
            orientation_error: Some(oe),
            sigma_min: Some(sol.sigma_min),
            flags: if sol.damping > 0.0 {
                chasles_wire::flags::DAMPED
            } else {
                0
            },
            ..Diag::default()
        };
        let track = ep.norm();
        self.tracking = Some(track);
        let mut end = LineEnd::Running;
        if track > cx.model.config().tracking_limit {
            self.fault_with_ramp(cx, Fault::TrackingError { joint: u8::MAX });
        } else if ended && (reached || settled_out) {
            let status = if reached {
                MoveStatus::Reached
            } else {
                MoveStatus::Stalled
            };
            end = LineEnd::Ended {
                status,
                moving: sol.velocity.amax() > STOPPED,
            };
        } else if blocked {
            end = LineEnd::Blocked;
        }
        Some((sol.velocity, end))
    }
}
