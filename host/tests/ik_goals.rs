//! Partial IK goals on the SO-101 (5 joints, loaded from its URDF): every reachable
//! position, with the tool's approach axis or a random tool axis pointing where it
//! points there, converges (position-only and axis-constrained), within the limits.

use chasles_core::{Joints, Pose, Vec3};
use chasles_host::offline::{ik_constrained, Constraint, Solver, IK_TOLERANCE};
use chasles_host::{urdf, with_chain, UrdfChain};
use chasles_testkit::rng::Rng;

fn so101() -> UrdfChain {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/arms/so101.urdf");
    urdf::load_chain(&path, "base_link", "gripper_frame_link").expect("the SO-101 loads")
}

fn fk(arm: &UrdfChain, q: &[f64]) -> Pose<f64> {
    with_chain!(&arm.chain, c => c.fk(&Joints::from_column_slice(q)))
}

#[test]
fn every_reachable_so101_target_converges_position_only_and_with_an_axis() {
    let arm = so101();
    let limits = arm.chain.limits();
    let mut rng = Rng(0x5101);
    let tol = [IK_TOLERANCE; 2];
    let (mut ok, mut total) = (0, 0);
    for case in 0..300 {
        let q: Vec<f64> = limits.iter().map(|l| rng.range(l.lower, l.upper)).collect();
        let g = fk(&arm, &q);
        // Half the cases the approach axis (the tool's z, along the wrist roll), half
        // a random tool axis.
        let tool = if case % 2 == 0 {
            Vec3::z()
        } else {
            rng.unit_vec3()
        };
        let dir = g.rotation * tool;
        let goals = [
            Constraint::PositionOnly,
            Constraint::Axis {
                tool_axis: tool.into(),
                direction: dir.into(),
            },
        ];
        for goal in goals {
            total += 1;
            let r = ik_constrained(&arm, &g, &goal, None, Solver::Auto, tol).unwrap();
            let best = r.solutions.first().or(r.closest.as_ref()).unwrap();
            for (x, l) in best.iter().zip(limits.iter()) {
                assert!(l.contains(*x), "{best:?} outside the limits");
            }
            assert_eq!(r.constraint, goal.name());
            if r.converged {
                let h = fk(&arm, best);
                assert!((h.translation - g.translation).norm() <= 1e-9);
                if let Constraint::Axis { .. } = goal {
                    assert!((h.rotation * tool - dir).norm() <= 2e-9);
                }
                ok += 1;
            } else {
                eprintln!("{goal:?} at q {q:?}: {r:?}");
            }
        }
    }
    assert_eq!(ok, total, "{ok} of {total} converged");
}

#[test]
fn a_seed_near_the_answer_converges_from_it() {
    let arm = so101();
    let q = [0.3, -0.8, 1.2, 0.5, 0.2];
    let g = fk(&arm, &q);
    let goal = Constraint::Axis {
        tool_axis: [0.0, 0.0, 1.0],
        direction: (g.rotation * Vec3::z()).into(),
    };
    let seed: Vec<f64> = q.iter().map(|x| x + 0.05).collect();
    let r = ik_constrained(&arm, &g, &goal, Some(&seed), Solver::Numeric, [1e-9; 2]).unwrap();
    assert!(r.converged, "{r:?}");
    // One start, a few Gauss–Newton steps.
    assert!(r.iterations < 30, "{r:?}");
}
