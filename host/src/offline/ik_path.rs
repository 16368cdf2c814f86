//! A path of partial goals solved into joint targets: each tool position (with a
//! constraint: position only, or a tool axis along a direction) solved by the numeric
//! IK — what a stream of positions sends as joint targets.
//!
//! Every goal is solved first from the solution before it alone (the first goal from
//! where the arm is: [`ik_constrained_local`]), so consecutive solutions stay on one
//! branch of the arm's inverse kinematics. When that start stalls without reaching the
//! goal (at the edge of the reach the elbow straightens, and the solver cannot cross
//! the singularity), its closest configuration is kept if it is within the allowance;
//! otherwise the goal is solved from restarts. Each solution's revolute joints are
//! turned by whole turns toward the one before. A solution farther than `max_step`
//! from the one before on any joint — the first from where the arm is — is refused,
//! naming the goal, never sent: on a UR5 the other solution of a point at the edge of
//! the reach can be the base turned half round, which a stream would sweep the arm
//! through.

use chasles_core::{Pose, Vec3};

use super::ik::{
    ik_constrained, ik_constrained_local, nearest_turns, Constraint, IkReport, IkRequestError,
    Solver,
};
use crate::UrdfChain;

/// The convergence test of each goal (m, rad): above an f32 device model's rounding.
const PATH_TOLERANCE: [f64; 2] = [1e-7, 1e-6];

/// Why a path could not be solved. Goals count from 0, joints from 0 (`q1` is 0).
#[derive(Debug, Clone, PartialEq)]
pub enum IkPathError {
    /// The request itself is unusable (a zero axis, a seed of the wrong length or not
    /// finite).
    Request(IkRequestError),
    /// Goal `index` has no configuration within the joint limits that reaches it
    /// within the allowance; the closest found misses by these errors.
    Unreachable {
        /// The goal.
        index: usize,
        /// The closest configuration's position error (m).
        position_error: f64,
        /// The closest configuration's orientation error (rad; the axis's angle).
        orientation_error: f64,
    },
    /// Goal `index`'s only solution found moves joint `joint` by `step` from the
    /// previous goal's solution (for goal 0: from the seed), more than `max_step`.
    Jump {
        /// The goal.
        index: usize,
        /// The joint.
        joint: usize,
        /// Its change (rad, or m for a prismatic joint).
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
            } => {
                let from = if *index == 0 {
                    "the seed".to_owned()
                } else {
                    format!("goal {}'s solution", index - 1)
                };
                write!(
                    f,
                    "goal {index} is reached only with q{} moving {step:.3} from {from}, more than the {max_step} allowed: the path leaves the arm's reach there, or passes to another branch of its inverse kinematics",
                    joint + 1
                )
            }
        }
    }
}

impl std::error::Error for IkPathError {}

/// The joint that moves most from `from` to `to`, and by how much (a value that is not
/// finite counts as infinitely far).
fn largest_step(from: &[f64], to: &[f64]) -> (usize, f64) {
    from.iter()
        .zip(to)
        .map(|(a, b)| {
            let d = (a - b).abs();
            if d.is_nan() {
                f64::INFINITY
            } else {
                d
            }
        })
        .enumerate()
        .fold((0, 0.0), |m, (j, d)| if d > m.1 { (j, d) } else { m })
}

/// Solves `positions` in order under `constraint` from `seed` (one value per joint;
/// see the module docs): each goal to 1e-7 m and 1e-6 rad (its axis's angle), or —
/// when that is not met — the closest configuration when its errors are within
/// `within` (m, rad). No joint may change by more than `max_step` (rad, or m) from the
/// seed to the first goal's solution nor from one goal's solution to the next. One
/// joint vector per goal.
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
    // A bound that is not a number allows no step at all.
    let max_step = if max_step.is_nan() { 0.0 } else { max_step };
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(positions.len());
    let close = |r: &IkReport| r.position_error <= within[0] && r.orientation_error <= within[1];
    for (index, p) in positions.iter().enumerate() {
        let target = Pose::from_translation(Vec3::from(*p));
        let last = out.last().map_or(seed, Vec::as_slice);
        let local = ik_constrained_local(arm, &target, constraint, last, PATH_TOLERANCE)
            .map_err(IkPathError::Request)?;
        // The solution from the last one, or its closest when near enough and no jump.
        let near = local
            .solutions
            .first()
            .or(local.closest.as_ref().filter(|_| close(&local)))
            .map(|q| nearest_turns(arm, q, last))
            .filter(|q| largest_step(last, q).1 <= max_step);
        let q = if let Some(q) = near {
            q
        } else {
            let r = ik_constrained(
                arm,
                &target,
                constraint,
                Some(last),
                Solver::Numeric,
                PATH_TOLERANCE,
            )
            .map_err(IkPathError::Request)?;
            let ok = close(&r);
            let Some(q) = r.solutions.into_iter().next().or(r.closest.filter(|_| ok)) else {
                return Err(IkPathError::Unreachable {
                    index,
                    position_error: r.position_error,
                    orientation_error: r.orientation_error,
                });
            };
            nearest_turns(arm, &q, last)
        };
        let (joint, step) = largest_step(last, &q);
        if step > max_step || step.is_nan() {
            return Err(IkPathError::Jump {
                index,
                joint,
                step,
                max_step,
            });
        }
        out.push(q);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;
    use crate::offline::fk;

    fn ur5() -> UrdfChain {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/ur5.urdf"));
        crate::urdf::load_chain(path, "base_link", "tool0").unwrap()
    }

    /// 60 points of a circle of radius 8 cm through the tool's origin at `seed`, drawn
    /// toward the base (`side` 1) or away from it (`side` −1).
    fn circle(seed: &[f64], side: f64) -> Vec<[f64; 3]> {
        let c = origin(seed);
        (0..60)
            .map(|k| {
                let a = std::f64::consts::TAU * f64::from(k) / 60.0;
                [
                    c.x + side * 0.08 * (1.0 - a.cos()),
                    c.y + 0.08 * a.sin(),
                    c.z,
                ]
            })
            .collect()
    }

    fn origin(q: &[f64]) -> Vec3<f64> {
        let m = fk(&ur5(), q).unwrap().pose;
        Vec3::new(m[0][3], m[1][3], m[2][3])
    }

    /// A circle of the tool's origin, 60 goals: every goal reached within 1e-7 m, the
    /// tool axis along the direction within 1e-6 rad, and consecutive solutions close
    /// without a step bound asked for (one branch: no joint moves more than 0.3 rad
    /// between goals 8 mm apart; a branch flip moves joints by radians).
    #[test]
    fn a_circle_is_solved_goal_by_goal_on_one_branch() {
        let arm = ur5();
        let seed = [0.0, -1.2, 1.4, -0.3, 1.1, 0.4];
        let positions = circle(&seed, 1.0);
        for constraint in [
            Constraint::PositionOnly,
            Constraint::Axis {
                tool_axis: [0.0, 0.0, 1.0],
                // Down: the first goal turns the tool from where it points at `seed`.
                direction: [0.0, 0.0, -1.0],
            },
        ] {
            // No step bound here: the branch is kept by the warm start itself.
            let q = ik_path(&arm, &positions, &constraint, &seed, [0.0, 0.0], 10.0).unwrap();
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
        let axis = Constraint::Axis {
            tool_axis: [0.0, 0.0, 1.0],
            direction: [0.0, 0.0, -1.0],
        };
        // The arm first turned to point its tool down where it is.
        let ready = [0.0, -1.2, 1.4, -0.3, 1.1, 0.4];
        let down = ik_path(
            &arm,
            &[origin(&ready).into()],
            &axis,
            &ready,
            [0.0, 0.0],
            10.0,
        );
        let seed = down.unwrap().remove(0);
        let positions = circle(&seed, -1.0);
        // Too far a first row is refused too: from where the arm is, 0.3 rad at most.
        let e = ik_path(&arm, &positions, &axis, &ready, [1e-3, 1e-2], 0.3).unwrap_err();
        assert!(matches!(e, IkPathError::Jump { index: 0, .. }), "{e:?}");
        assert!(e.to_string().contains("from the seed"), "{e}");
        let e = ik_path(&arm, &positions, &axis, &seed, [1e-3, 1e-2], 0.3).unwrap_err();
        let IkPathError::Jump { index, step, .. } = e else {
            panic!("{e:?}")
        };
        assert!((10..50).contains(&index) && step > 1.0, "{e:?}");
        assert!(
            e.to_string()
                .contains(&format!("goal {index} is reached only with q")),
            "{e}"
        );
        // Every goal before it is solved, each a small step from the one before.
        let solved = ik_path(&arm, &positions[..index], &axis, &seed, [0.0, 0.0], 0.3).unwrap();
        assert_eq!(solved.len(), index);
    }

    /// A wrist whose limits span four turns each way, three turns round: holding the
    /// tool where it is keeps the wrist there (the solver's answer turned by three
    /// whole turns back toward it), not a 2π spin, and a solution no turn brings within
    /// the step is refused.
    #[test]
    fn a_joint_many_turns_round_stays_there() {
        let xml =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/data/ur5.urdf")).unwrap();
        let at = xml.find(r#"name="wrist_3_joint""#).unwrap();
        let limit = r#"<limit lower="-6.283185307179586" upper="6.283185307179586""#;
        let k = at + xml[at..].find(limit).unwrap();
        let wide = format!("<limit lower=\"{}\" upper=\"{}\"", -8.0 * PI, 8.0 * PI);
        let xml = format!("{}{wide}{}", &xml[..k], &xml[k + limit.len()..]);
        let arm = crate::urdf::chain_from_str(&xml, "base_link", "tool0").unwrap();
        let seed = [0.0, -1.2, 1.4, -0.3, 1.1, 20.0];
        let here: [f64; 3] = origin(&seed).into();
        for constraint in [
            Constraint::PositionOnly,
            Constraint::Axis {
                tool_axis: [1.0, 0.0, 0.0],
                direction: {
                    let m = fk(&arm, &seed).unwrap().pose;
                    [m[0][0], m[1][0], m[2][0]]
                },
            },
        ] {
            let q = ik_path(&arm, &[here; 10], &constraint, &seed, [0.0, 0.0], 0.1).unwrap();
            for qk in &q {
                assert!(
                    (qk[5] - 20.0).abs() < 1e-3,
                    "{}: q6 {}",
                    constraint.name(),
                    qk[5]
                );
            }
        }
    }

    #[test]
    fn an_unreachable_goal_is_named() {
        let arm = ur5();
        let seed = [0.0, -1.2, 1.4, -0.3, 1.1, 0.4];
        let e = ik_path(
            &arm,
            &[origin(&seed).into(), [3.0, 0.0, 0.0]],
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
