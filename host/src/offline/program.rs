//! Offline waypoint programs: the device's program execution (`chasles run`) replayed
//! on the host with the same planner and the same rules, against an ideal arm, to give
//! the program's time blended and the same program's time stop-and-go.
//!
//! As on the device: every joint segment is the core's [`JointTrajectory`] within the
//! limits scaled by its speed fraction and the controller's 95 % headroom
//! (`JOINT_MOVE_HEADROOM`), planned from the commanded state one period on; a via point
//! with blend tolerance `r > 0` between two joint segments starts the next one once the
//! commanded position is within `r` of it (joint-space max-norm), checked every
//! period; a via point with `r = 0` and the one before a line are stops. A line is the
//! straight line's time scaling ([`plan_line`]) from rest; with `r > 0` before a joint
//! segment it blends into it from the first sample whose tool origin is within `r` (m)
//! of the line's end, its joints' state there the joint segment's start.

use chasles_core::trajectory::{AxisLimits, AxisState, JointTrajectory, MoveTime};
use chasles_core::{Chain, JointLimits, Pose};
use serde::Serialize;

use super::{check_joints, outside_limits, plan_line, PlanError, Sampling};
use crate::urdf::UrdfChain;
use crate::with_chain;

/// The fraction of the limits a joint move's reference uses on the device.
const HEADROOM: f64 = 0.95;

/// Periods a program may take before it is refused (one hour at 1 kHz).
const MAX_TICKS: usize = 3_600_000;

/// Where a waypoint goes.
#[derive(Clone, Debug, PartialEq)]
pub enum WaypointGoal {
    /// A joint move to these positions.
    Joints(Vec<f64>),
    /// A straight line of the tool to this pose.
    Line(Pose<f64>),
}

/// One waypoint of a program.
#[derive(Clone, Debug, PartialEq)]
pub struct Waypoint {
    /// Where it goes.
    pub goal: WaypointGoal,
    /// Fraction of the velocity limits, in `(0, 1]`.
    pub speed: f64,
    /// Blend tolerance at its end point (0: stop there).
    pub blend: f64,
}

/// How one segment of a planned program ended.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SegmentEnd {
    /// Time from the program's start (s).
    pub t: f64,
    /// Blended into the next segment (not stopped).
    pub blended: bool,
}

/// A program planned offline.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ProgramPlan {
    /// The program's time with its blends (s).
    pub total: f64,
    /// Each segment's end.
    pub segments: Vec<SegmentEnd>,
    /// The same program with every blend 0 (s).
    pub stop_and_go: f64,
}

/// Plans `waypoints` from rest at `from` (see the module docs) every `period` seconds,
/// within `limits`; and the same program stop-and-go.
///
/// # Errors
/// [`PlanError`]: joints that do not fit or lie outside the limits, a bad period, a
/// line that leaves the workspace, what the planner refuses, or a program longer than
/// an hour at the period.
pub fn plan_program(
    arm: &UrdfChain,
    limits: &[JointLimits<f64>],
    from: &[f64],
    waypoints: &[Waypoint],
    period: f64,
) -> Result<ProgramPlan, PlanError> {
    super::plan::check_period(period)?;
    for (which, q) in
        core::iter::once(("from", from)).chain(waypoints.iter().filter_map(|w| match &w.goal {
            WaypointGoal::Joints(q) => Some(("a waypoint", q.as_slice())),
            WaypointGoal::Line(_) => None,
        }))
    {
        check_joints(arm, q).map_err(|error| PlanError::Joints { which, error })?;
        if let Some(&joint) = outside_limits(arm, q).first() {
            return Err(PlanError::OutsideLimits { which, joint });
        }
    }
    let (total, segments) = run(arm, limits, from, waypoints, period)?;
    let stops: Vec<Waypoint> = waypoints
        .iter()
        .map(|w| Waypoint {
            blend: 0.0,
            ..w.clone()
        })
        .collect();
    let (stop_and_go, _) = run(arm, limits, from, &stops, period)?;
    Ok(ProgramPlan {
        total,
        segments,
        stop_and_go,
    })
}

fn run(
    arm: &UrdfChain,
    limits: &[JointLimits<f64>],
    from: &[f64],
    waypoints: &[Waypoint],
    period: f64,
) -> Result<(f64, Vec<SegmentEnd>), PlanError> {
    with_chain!(&arm.chain, c => run_for(c, arm, limits, from, waypoints, period))
}

fn axis_limits<const N: usize>(limits: &[JointLimits<f64>], speed: f64) -> [AxisLimits<f64>; N] {
    core::array::from_fn(|i| {
        let l = limits
            .get(i)
            .copied()
            .unwrap_or_else(JointLimits::unlimited);
        AxisLimits {
            velocity: l.velocity * speed * HEADROOM,
            acceleration: l.acceleration * HEADROOM,
            jerk: l.jerk * HEADROOM,
        }
    })
}

fn run_for<const N: usize>(
    _chain: &Chain<f64, N>,
    arm: &UrdfChain,
    limits: &[JointLimits<f64>],
    from: &[f64],
    waypoints: &[Waypoint],
    period: f64,
) -> Result<(f64, Vec<SegmentEnd>), PlanError> {
    let mut state: [AxisState<f64>; N] =
        core::array::from_fn(|i| AxisState::at_rest(from.get(i).copied().unwrap_or(0.0)));
    // Time so far: the joint segments' periods and the lines' durations (counted, not
    // summed period by period: no rounding drift).
    let mut lines = 0.0;
    let mut ends = Vec::with_capacity(waypoints.len());
    let mut i = 0;
    // The running joint segment: its trajectory, target and time.
    let mut running: Option<(JointTrajectory<f64, N>, [f64; N], MoveTime<f64>)> = None;
    let mut ticks = 0usize;
    while i < waypoints.len() {
        let w = &waypoints[i];
        match (&w.goal, running.take()) {
            (WaypointGoal::Line(pose), _) => {
                let q: Vec<f64> = state.iter().map(|s| s.position).collect();
                let sampling = Sampling {
                    speed: w.speed,
                    accel: 1.0,
                    period,
                };
                let line = plan_line(arm, limits, &q, pose, &sampling)?;
                // Into a joint segment with a blend: from the first sample within the
                // blend tolerance of the line's end (tool origin), moving.
                let into_joints = matches!(
                    waypoints.get(i + 1).map(|n| &n.goal),
                    Some(WaypointGoal::Joints(_))
                );
                let end_xyz = line.points.last().map(|p| p.xyz);
                let within = |p: &super::LinePoint| {
                    end_xyz.is_some_and(|e| {
                        let d: f64 = (0..3).map(|k| (p.xyz[k] - e[k]).powi(2)).sum();
                        d.sqrt() <= w.blend
                    })
                };
                let blend_at = if w.blend > 0.0 && into_joints {
                    line.points
                        .iter()
                        .position(within)
                        .and_then(|k| line.joints.samples.get(k))
                } else {
                    None
                };
                let (sample, blended) = match (blend_at, line.joints.samples.last()) {
                    (Some(s), _) => (s, true),
                    (None, Some(s)) => (s, false),
                    (None, None) => return Err(PlanError::Period),
                };
                lines += if blended {
                    sample.t
                } else {
                    line.joints.duration
                };
                state = core::array::from_fn(|j| {
                    let g = |v: &[f64]| v.get(j).copied().unwrap_or(0.0);
                    if blended {
                        AxisState {
                            position: g(&sample.q),
                            velocity: g(&sample.qd),
                            acceleration: g(&sample.qdd),
                        }
                    } else {
                        AxisState::at_rest(g(&sample.q))
                    }
                });
                ends.push(SegmentEnd {
                    t: at(ticks, period, lines),
                    blended,
                });
                i += 1;
            }
            (WaypointGoal::Joints(q), None) => {
                let goal: [f64; N] = core::array::from_fn(|j| q.get(j).copied().unwrap_or(0.0));
                let traj = JointTrajectory::plan(&state, &goal, &axis_limits::<N>(limits, w.speed))
                    .map_err(PlanError::Trajectory)?;
                running = Some((traj, goal, MoveTime::zero()));
            }
            (WaypointGoal::Joints(_), Some((traj, goal, mut t))) => {
                ticks += 1;
                if ticks > MAX_TICKS {
                    return Err(PlanError::TooManySamples {
                        duration: at(ticks, period, lines),
                        period,
                    });
                }
                t.advance(period);
                state = traj.sample(t).map(|s| s.state());
                let next = waypoints.get(i + 1);
                let far = state
                    .iter()
                    .zip(goal.iter())
                    .fold(0f64, |m, (s, g)| m.max((s.position - g).abs()));
                let blend_to = match next.map(|n| &n.goal) {
                    Some(WaypointGoal::Joints(nq)) if w.blend > 0.0 && far <= w.blend => Some(nq),
                    _ => None,
                };
                if let Some(nq) = blend_to {
                    let n = &waypoints[i + 1];
                    let ngoal: [f64; N] =
                        core::array::from_fn(|j| nq.get(j).copied().unwrap_or(0.0));
                    // From the commanded state one period on, as the device plans.
                    let mut ahead = t;
                    ahead.advance(period);
                    let start = traj.sample(ahead).map(|s| s.state());
                    if let Ok(nt) =
                        JointTrajectory::plan(&start, &ngoal, &axis_limits::<N>(limits, n.speed))
                    {
                        ends.push(SegmentEnd {
                            t: at(ticks, period, lines),
                            blended: true,
                        });
                        i += 1;
                        // The device samples the new plan's start on the next tick.
                        running = Some((nt, ngoal, MoveTime::at(-period)));
                        continue;
                    }
                }
                if t.seconds() >= traj.duration() {
                    state = goal.map(AxisState::at_rest);
                    ends.push(SegmentEnd {
                        t: at(ticks, period, lines),
                        blended: false,
                    });
                    i += 1;
                } else {
                    running = Some((traj, goal, t));
                }
            }
        }
    }
    Ok((at(ticks, period, lines), ends))
}

/// The time after `ticks` periods of joint segments and `lines` seconds of lines.
#[allow(clippy::cast_precision_loss)]
fn at(ticks: usize, period: f64, lines: f64) -> f64 {
    ticks as f64 * period + lines
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ur5() -> UrdfChain {
        let chain = chasles_core::robots::ur5::<f64>().unwrap();
        UrdfChain {
            chain: chain.into(),
            joint_names: (1..=6).map(|i| format!("q{i}")).collect(),
            base: "base".into(),
            tip: "tool".into(),
            robot: "ur5".into(),
        }
    }

    fn joints(q: [f64; 6], speed: f64, blend: f64) -> Waypoint {
        Waypoint {
            goal: WaypointGoal::Joints(q.to_vec()),
            speed,
            blend,
        }
    }

    #[test]
    fn blended_via_points_save_time_and_are_reported() {
        let arm = ur5();
        let limits = arm.chain.limits().to_vec();
        let home = chasles_core::robots::UR5_READY.map(f64::from);
        let a = home.map(|x| x + 0.5);
        let b = core::array::from_fn(|i| home[i] + if i % 2 == 0 { 0.9 } else { -0.2 });
        let wps = [
            joints(a, 1.0, 0.1),
            joints(b, 0.5, 0.0),
            joints(home, 1.0, 0.0),
        ];
        let p = plan_program(&arm, &limits, &home, &wps, 1e-3).unwrap();
        assert_eq!(p.segments.len(), 3);
        assert!(p.segments[0].blended);
        assert!(!p.segments[1].blended && !p.segments[2].blended);
        assert!(p.total < p.stop_and_go, "{} vs {}", p.total, p.stop_and_go);
        // Stop-and-go is the sum of the three rest-to-rest moves.
        let single = |f: [f64; 6], t: [f64; 6], s: f64| {
            JointTrajectory::plan(
                &f.map(AxisState::at_rest),
                &t,
                &axis_limits::<6>(&limits, s),
            )
            .unwrap()
            .duration()
        };
        let sum = single(home, a, 1.0) + single(a, b, 0.5) + single(b, home, 1.0);
        assert!(
            (p.stop_and_go - sum).abs() < 4e-3,
            "{} vs {sum}",
            p.stop_and_go
        );
        let end: f64 = p.segments.last().unwrap().t;
        assert!((end - p.total).abs() < 1e-9);
    }

    #[test]
    fn a_line_blends_into_the_joint_segment_after_it() {
        let arm = ur5();
        let limits = arm.chain.limits().to_vec();
        let home = chasles_core::robots::UR5_READY.map(f64::from);
        let b: [f64; 6] = core::array::from_fn(|i| home[i] + [0.1, -0.1, 0.15, 0.0, 0.1, 0.0][i]);
        let pose = chasles_core::robots::ur5::<f64>()
            .unwrap()
            .fk(&chasles_core::Joints::from(b));
        let line = |blend| Waypoint {
            goal: WaypointGoal::Line(pose),
            speed: 1.0,
            blend,
        };
        let p = plan_program(
            &arm,
            &limits,
            &home,
            &[line(0.01), joints(home, 1.0, 0.0)],
            1e-3,
        )
        .unwrap();
        assert!(p.segments[0].blended && !p.segments[1].blended);
        assert!(p.total < p.stop_and_go, "{} vs {}", p.total, p.stop_and_go);
        // Without a blend the line ends at rest.
        let q = plan_program(
            &arm,
            &limits,
            &home,
            &[line(0.0), joints(home, 1.0, 0.0)],
            1e-3,
        )
        .unwrap();
        assert!(!q.segments[0].blended);
        assert!((q.total - p.stop_and_go).abs() < 1e-9);
    }

    #[test]
    fn a_waypoint_outside_the_limits_is_refused() {
        let arm = ur5();
        let home = chasles_core::robots::UR5_READY.map(f64::from);
        let mut far = home;
        far[1] = 9.0;
        let e = plan_program(
            &arm,
            arm.chain.limits(),
            &home,
            &[joints(far, 1.0, 0.0)],
            1e-3,
        );
        assert!(
            matches!(e, Err(PlanError::OutsideLimits { joint: 1, .. })),
            "{e:?}"
        );
    }
}
