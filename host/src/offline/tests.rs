use chasles_core::Pose;

use super::*;
use crate::urdf::chain_from_str;

const TWO_R: &str = r#"<robot name="r">
      <link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
      <joint name="j2" type="continuous"><parent link="b"/><child link="c"/>
        <origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint>
    </robot>"#;

#[test]
fn joint_checks() {
    let arm = chain_from_str(TWO_R, "a", "c").unwrap();
    assert_eq!(
        fk(&arm, &[0.0]),
        Err(JointsError::Count {
            expected: 2,
            found: 1
        })
    );
    assert_eq!(
        fk(&arm, &[0.0, f64::NAN]),
        Err(JointsError::NonFinite { index: 1 })
    );
    assert_eq!(outside_limits(&arm, &[1.5, 100.0]), vec![0]);
}

#[test]
fn two_r_closed_form() {
    let arm = chain_from_str(TWO_R, "a", "c").unwrap();
    let r = fk(&arm, &[0.3, 0.5]).unwrap();
    assert!((r.pose[0][3] - 0.3f64.cos()).abs() < 1e-15);
    assert!((r.pose[1][3] - 0.3f64.sin()).abs() < 1e-15);
    assert!((r.rpy()[2] - 0.8).abs() < 1e-15);
    assert_eq!(r.jacobian_space.len(), 6);
    assert!(r.jacobian_space.iter().all(|row| row.len() == 2));
    assert_eq!(r.joint_names, ["j1", "j2"]);
    assert_eq!(r.manipulability.singular_values.len(), 2);
}

fn ur5_with_joint1_limits(lower: f64, upper: f64) -> UrdfChain {
    let xml = include_str!("../../data/ur5.urdf").replacen(
        r#"<limit lower="-6.283185307179586" upper="6.283185307179586""#,
        &format!(r#"<limit lower="{lower}" upper="{upper}""#),
        1,
    );
    chain_from_str(&xml, "base_link", "tool0").unwrap()
}

fn pose_of(arm: &UrdfChain, q: &[f64]) -> Pose<f64> {
    let r = fk(arm, q).unwrap();
    Pose::new(r.rotation(), r.translation())
}

#[test]
fn analytic_solutions_respect_limits() {
    // q1 = 3.7 lies outside (−π, π]: the closed form's −2.58 must come back as 3.7.
    let arm = ur5_with_joint1_limits(3.5, 4.0);
    let q = [3.7, -0.9, 1.2, 0.3, 0.8, -0.2];
    let r = ik(&arm, &pose_of(&arm, &q), None, Solver::Auto).unwrap();
    assert!(r.converged);
    assert_eq!(r.solver, "analytic");
    assert_eq!(
        r.solutions.len(),
        4,
        "the other shoulder branch is outside the limits"
    );
    for s in &r.solutions {
        assert!((s[0] - 3.7).abs() < 1e-9, "{s:?}");
        assert!(pose_of(&arm, s).max_abs_diff(&pose_of(&arm, &q)) < 1e-9);
    }
}

#[test]
fn auto_falls_back_to_numeric_when_no_branch_fits() {
    // Joint 1 limited to a sliver that no closed-form branch hits exactly for this
    // pose: nothing within the limits reaches it; the report says so.
    let arm = ur5_with_joint1_limits(1.0, 1.1);
    let free = ur5_with_joint1_limits(-6.3, 6.3);
    let target = pose_of(&free, &[0.3, -0.9, 1.2, 0.3, 0.8, -0.2]);
    let r = ik(&arm, &target, None, Solver::Auto).unwrap();
    assert_eq!(r.solver, "analytic+numeric");
    assert!(!r.converged && r.solutions.is_empty());
    let closest = r.closest.unwrap();
    assert!((1.0..=1.1).contains(&closest[0]), "{closest:?}");
    assert!(r.position_error > 1e-3);
    let a = ik(&arm, &target, None, Solver::Analytic).unwrap();
    assert_eq!(a.solver, "analytic");
    assert!(!a.converged && a.closest.is_some());
}

#[test]
fn analytic_needs_a_closed_form_chain() {
    let arm = chain_from_str(TWO_R, "a", "c").unwrap();
    let g = Pose::identity();
    assert_eq!(
        ik(&arm, &g, None, Solver::Analytic),
        Err(IkRequestError::AnalyticDof { dof: 2 })
    );
    assert_eq!(
        ik(&arm, &g, Some(&[0.0]), Solver::Auto),
        Err(IkRequestError::Seed(JointsError::Count {
            expected: 2,
            found: 1
        }))
    );
    // Auto on a 2R: numeric, and it reaches a reachable pose.
    let target = pose_of(&arm, &[0.5, -1.0]);
    let r = ik(&arm, &target, None, Solver::Auto).unwrap();
    assert!(r.converged, "{r:?}");
    assert_eq!(r.solver, "numeric");
    assert_eq!(r.joint_names, ["j1", "j2"]);
}

#[test]
fn ik_nearest_picks_the_closest_branch_and_turn() {
    let arm = crate::urdf::load_chain(
        &std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/ur5.urdf"),
        "base_link",
        "tool0",
    )
    .unwrap();
    let q0 = [0.3, -1.1, 1.3, -0.4, 1.0, -0.5];
    let target = fk(&arm, &q0).unwrap();
    let g = Pose::new(target.rotation(), target.translation());
    // From near q0, q0 itself is the nearest solution (other branches are far).
    let near = [0.32, -1.12, 1.28, -0.41, 1.02, -0.47];
    let r = ik_nearest(&arm, &g, &near).unwrap();
    assert!(r.converged && r.solutions.len() > 1, "{r:?}");
    let d0 = r.solutions[0]
        .iter()
        .zip(q0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(d0 < 1e-6, "{:?}", r.solutions[0]);
    // Seeded a turn away on the last joint, the answer follows the seed's turn.
    let mut far = near;
    far[5] += std::f64::consts::TAU;
    let r = ik_nearest(&arm, &g, &far).unwrap();
    assert!((r.solutions[0][5] - (q0[5] + std::f64::consts::TAU)).abs() < 1e-6);
    // Every solution reaches the pose.
    for q in &r.solutions {
        let f = fk(&arm, q).unwrap();
        assert!((f.translation() - g.translation).norm() < 1e-8);
    }
    // Sorted nearest first.
    let dist = |q: &Vec<f64>| q.iter().zip(far).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
    assert!(r.solutions.windows(2).all(|w| dist(&w[0]) <= dist(&w[1])));
}

#[test]
fn dynamics_of_the_bundled_ur5() {
    let d = crate::urdf::load_dynamics(
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/ur5.urdf")),
        "base_link",
        "tool0",
    )
    .unwrap();
    let q = [0.1, -0.7, 1.2, 0.3, -0.5, 0.9];
    let r = dynamics(
        &d,
        &DynamicsInput {
            q: &q,
            ..DynamicsInput::default()
        },
    )
    .unwrap();
    // At rest, τ is the gravity torque and the Coriolis torques vanish.
    for (t, g) in r.tau.iter().zip(&r.gravity_torque) {
        assert!((t - g).abs() < 1e-12, "{t} vs {g}");
    }
    assert!(r.coriolis.iter().all(|x| *x == 0.0));
    assert!((r.total_mass - 16.9939).abs() < 1e-12);
    assert_eq!(r.mass_matrix.len(), 6);
    // Gravity about the vertical base joint: none.
    assert!(r.gravity_torque[0].abs() < 1e-12);
    let bad = dynamics(
        &d,
        &DynamicsInput {
            q: &q,
            qd: Some(&[0.0]),
            ..DynamicsInput::default()
        },
    );
    assert_eq!(
        bad,
        Err(DynamicsRequestError::Joints {
            which: "qd",
            error: JointsError::Count {
                expected: 6,
                found: 1
            }
        })
    );
    let nan = dynamics(
        &d,
        &DynamicsInput {
            q: &q,
            gravity: Some([0.0, f64::NAN, 0.0]),
            ..DynamicsInput::default()
        },
    );
    assert_eq!(
        nan,
        Err(DynamicsRequestError::NonFinite { which: "gravity" })
    );
}
