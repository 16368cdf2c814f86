//! A path of partial goals solved into joint targets: each tool position (with a
//! constraint: position only, or a tool axis along a direction) solved by the numeric
//! IK — what a stream of positions sends as joint targets.
//!
//! The first goal is solved as `chasles ik` does, from where the arm is and then from
//! restarts: it is a move from here. Every later goal is solved from the previous
//! goal's solution ([`ik_constrained_local`]); when that start stalls (at the edge of
//! the reach the elbow straightens, and the solver cannot cross the singularity), from
//! restarts, the solution's revolute joints turned by whole turns toward the previous
//! one. A solution farther than `max_step` from the previous one on any joint is
//! refused, naming the goal, never sent: on a UR5 the other solution of a point at the
//! edge of the reach can be the base turned half round, which a stream would sweep the
//! arm through.

use chasles_core::{Pose, Vec3};

use super::ik::{
    ik_constrained, ik_constrained_local, nearest_turns, Constraint, IkRequestError, Solver,
};
use crate::UrdfChain;

/// The convergence test of each goal (m, rad): above an f32 device model's rounding.
const PATH_TOLERANCE: [f64; 2] = [1e-7, 1e-6];

/// Why a path could not be solved.
#[derive(Debug, Clone, PartialEq)]
pub enum IkPathError {
    /// The request itself is unusable (a zero axis, a seed outside the limits).
    Request(IkRequestError),
    /// Goal `index` (from 0) has no configuration within the joint limits that
    /// reaches it within the allowance; the closest found misses by these errors.
    Unreachable {
        /// The goal (from 0).
        index: usize,
        /// The closest configuration's position error (m).
        position_error: f64,
        /// The closest configuration's orientation error (rad; the axis's angle).
        orientation_error: f64,
    },
    /// Goal `index`'s only solution found moves joint `joint` (from 0) by `step` from
    /// the previous goal's, more than the path's `max_step`.
    Jump {
        /// The goal (from 0).
        index: usize,
        /// The joint (from 0).
        joint: usize,
        /// Its change from the previous goal's solution (rad, or m for a prismatic
        /// joint).
        step: f64,
        /// The largest change allowed.
        max_step: f64,
    },
}

impl std::fmt::Display for IkPathError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Request(e) => write!(f, "{e}"),
            Self::Unreachable {
                index,
                position_error,
                orientation_error,
            } => write!(
                f,
                "goal {index} has no joint configuration within the limits (closest: position error {position_error:.3e} m, orientation error {orientation_error:.3e} rad)"
            ),
            Self::Jump {
                index,
                joint,
                step,
                max_step,
            } => write!(
                f,
                "goal {index} is reached only with joint {} {step:.3} from goal {}'s solution, more than {max_step}: the path leaves the arm's reach there, or passes to another branch of its inverse kinematics",
                joint + 1,
                index - 1
            ),
        }
    }
}

impl std::error::Error for IkPathError {}

/// Solves `positions` in order under `constraint`, the first from `seed` (one value
/// per joint, within the limits) and restarts, each later one from the solution before
/// it (see the module docs): each goal to 1e-7 m and 1e-6 rad (its axis's angle), or —
/// when that is not met — the closest configuration when its errors are within
/// `within` (m, rad). No joint may change by more than `max_step` (rad, or m) from one
/// goal's solution to the next. One joint vector per goal.
///
/// # Errors
/// [`IkPathError::Unreachable`] or [`IkPathError::Jump`] naming the first goal that
/// cannot be solved; [`IkPathError::Request`] for a constraint or seed the solver
/// refuses.
pub fn ik_path(
    arm: &UrdfChain,
    positions: &[[f64; 3]],
    constraint: &Constraint,
    seed: &[f64],
    within: [f64; 2],
    max_step: f64,
) -> Result<Vec<Vec<f64>>, IkPathError> {
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(positions.len());
    for (index, p) in positions.iter().enumerate() {
        let target = Pose::from_translation(Vec3::from(*p));
        let last = out.last().map_or(seed, Vec::as_slice);
        let solve = |local: bool| {
            if local {
                ik_constrained_local(arm, &target, constraint, last, PATH_TOLERANCE)
            } else {
                ik_constrained(
                    arm,
                    &target,
                    constraint,
                    Some(last),
                    Solver::Numeric,
                    PATH_TOLERANCE,
                )
            }
            .map_err(IkPathError::Request)
        };
        let mut r = solve(index > 0)?;
        if index > 0 && !r.converged {
            r = solve(false)?;
        }
        let close = r.position_error <= within[0] && r.orientation_error <= within[1];
        let Some(q) = r
            .solutions
            .into_iter()
            .next()
            .or(r.closest.filter(|_| close))
        else {
            return Err(IkPathError::Unreachable {
                index,
                position_error: r.position_error,
                orientation_error: r.orientation_error,
            });
        };
        let q = nearest_turns(arm, &q, last);
        if index > 0 {
            let (joint, step) = q
                .iter()
                .zip(last)
                .map(|(a, b)| (a - b).abs())
                .enumerate()
                .fold((0, 0.0), |m, (j, d)| if d > m.1 { (j, d) } else { m });
            if step > max_step {
                return Err(IkPathError::Jump {
                    index,
                    joint,
                    step,
                    max_step,
                });
            }
        }
        out.push(q);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::offline::fk;

    fn ur5() -> UrdfChain {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/ur5.urdf"));
        crate::urdf::load_chain(path, "base_link", "tool0").unwrap()
    }

    fn origin(q: &[f64]) -> Vec3<f64> {
        let m = fk(&ur5(), q).unwrap().pose;
        Vec3::new(m[0][3], m[1][3], m[2][3])
    }

    /// A circle of the tool's origin, 60 goals: every goal reached within 1e-7 m, the
    /// tool axis along the direction within 1e-6 rad, and consecutive solutions close
    /// (one branch: no joint moves more than 0.3 rad between goals 8 mm apart; a branch flip moves joints by radians).
    #[test]
    fn a_circle_is_solved_goal_by_goal_on_one_branch() {
        let arm = ur5();
        let seed = [0.0, -1.2, 1.4, -0.3, 1.1, 0.4];
        let c = origin(&seed);
        let positions: Vec<[f64; 3]> = (0..60)
            .map(|k| {
                let a = std::f64::consts::TAU * f64::from(k) / 60.0;
                [c.x + 0.08 * (1.0 - a.cos()), c.y + 0.08 * a.sin(), c.z]
            })
            .collect();
        for constraint in [
            Constraint::PositionOnly,
            Constraint::Axis {
                tool_axis: [0.0, 0.0, 1.0],
                direction: [0.0, 0.0, -1.0],
            },
        ] {
            let q = ik_path(&arm, &positions, &constraint, &seed, [0.0, 0.0], 0.3).unwrap();
            assert_eq!(q.len(), positions.len());
            let mut prev = seed.to_vec();
            let mut worst = 0f64;
            for (qk, p) in q.iter().zip(&positions) {
                let m = fk(&arm, qk).unwrap().pose;
                let e = (Vec3::new(m[0][3], m[1][3], m[2][3]) - Vec3::from(*p)).norm();
                assert!(e < 1e-7, "{} off by {e}", constraint.name());
                if let Constraint::Axis { direction, .. } = constraint {
                    let z = Vec3::new(m[0][2], m[1][2], m[2][2]);
                    let cos = z.dot(&Vec3::from(direction));
                    assert!(cos > 1.0 - 1e-9, "axis off: cos {cos}");
                }
                let step = qk
                    .iter()
                    .zip(&prev)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                if prev != seed {
                    worst = worst.max(step);
                }
                prev.clone_from(qk);
            }
            eprintln!("{}: largest joint step {worst:.4} rad", constraint.name());
            assert!(worst < 0.3, "a jump of {worst} rad");
        }
    }

    /// The same circle drawn outward from the arm leaves the reach (the elbow
    /// straightens, and the solutions past it cross to the elbow's other side with
    /// small steps) until a goal only the base turned half round reaches: that goal is
    /// refused, naming it and the joint, not sent as a jump.
    #[test]
    fn a_path_that_leaves_the_reach_is_refused_where_it_would_jump() {
        let arm = ur5();
        let seed = [0.0, -1.2, 1.4, -0.3, 1.1, 0.4];
        let c = origin(&seed);
        let positions: Vec<[f64; 3]> = (0..60)
            .map(|k| {
                let a = std::f64::consts::TAU * f64::from(k) / 60.0;
                [c.x - 0.08 * (1.0 - a.cos()), c.y + 0.08 * a.sin(), c.z]
            })
            .collect();
        let axis = Constraint::Axis {
            tool_axis: [0.0, 0.0, 1.0],
            direction: [0.0, 0.0, -1.0],
        };
        let e = ik_path(&arm, &positions, &axis, &seed, [1e-3, 1e-2], 0.3).unwrap_err();
        let IkPathError::Jump { index, step, .. } = e else {
            panic!("{e:?}")
        };
        assert!((10..50).contains(&index) && step > 1.0, "{e:?}");
        assert!(
            e.to_string()
                .contains(&format!("goal {index} is reached only with joint")),
            "{e}"
        );
        // Every goal before it is solved, each a small step from the one before.
        let solved = ik_path(&arm, &positions[..index], &axis, &seed, [0.0, 0.0], 0.3).unwrap();
        assert_eq!(solved.len(), index);
    }

    #[test]
    fn an_unreachable_goal_is_named() {
        let arm = ur5();
        let seed = [0.0, -1.2, 1.4, -0.3, 1.1, 0.4];
        let e = ik_path(
            &arm,
            &[[0.3, 0.1, 0.4], [3.0, 0.0, 0.0]],
            &Constraint::PositionOnly,
            &seed,
            [1e-3, 1e-2],
            0.3,
        )
        .unwrap_err();
        let IkPathError::Unreachable {
            index,
            position_error,
            ..
        } = e
        else {
            panic!("{e:?}")
        };
        assert_eq!(index, 1);
        assert!(position_error > 1.0, "{position_error}");
    }
}
