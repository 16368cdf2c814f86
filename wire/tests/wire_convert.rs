//! Wire ⇄ core conversions validate exactly as the core does (`Chain::new`,
//! `Chain::with_limits`, `Pose::try_new`).

use chasles_core::{robots, Chain, JointLimits, Joints};
use chasles_wire::*;

fn planar() -> Chain<f32, 2> {
    robots::planar_2r(1.0, 1.0)
        .unwrap()
        .with_limits(
            [JointLimits {
                acceleration: 7.0,
                jerk: 70.0,
                ..JointLimits::new(-3.0, 3.0, 2.0)
            }; 2],
        )
        .unwrap()
}

#[test]
fn a_chain_round_trips_through_the_wire_model() {
    let c = planar();
    let m = Model::from_chain(&c);
    assert_eq!(m.screws.len(), 2);
    let back: Chain<f32, 2> = m.to_chain().unwrap();
    assert_eq!(back, c);
    // And into f64 (the host side).
    let h: Chain<f64, 2> = m.to_chain().unwrap();
    assert!((h.limits()[1].velocity - 2.0).abs() < 1e-12);
}

#[test]
fn invalid_models_name_their_fault() {
    let good = Model::from_chain(&planar());
    assert_eq!(
        good.to_chain::<f32, 3>().unwrap_err(),
        ModelError::WrongJointCount {
            expected: 3,
            got: 2
        }
    );
    let mut m = good.clone();
    m.screws[1][5] = 2.0; // |ω| = 2
    assert_eq!(
        m.to_chain::<f32, 2>().unwrap_err(),
        ModelError::Chain(chasles_wire::WireChainError::AxisNotUnit { joint: 1 })
    );
    let mut m = good.clone();
    m.screws[0][0] = f32::NAN;
    assert_eq!(
        m.to_chain::<f32, 2>().unwrap_err(),
        ModelError::Chain(chasles_wire::WireChainError::NonFinite { joint: Some(0) })
    );
    let mut m = good.clone();
    m.limits[1].lower = 4.0;
    assert_eq!(
        m.to_chain::<f32, 2>().unwrap_err(),
        ModelError::Chain(chasles_wire::WireChainError::LimitsOrder { joint: 1 })
    );
    let mut m = good.clone();
    m.limits[0].velocity = 0.0;
    assert_eq!(
        m.to_chain::<f32, 2>().unwrap_err(),
        ModelError::Chain(chasles_wire::WireChainError::VelocityLimit { joint: 0 })
    );
    let mut m = good.clone();
    m.limits[0].velocity = f32::INFINITY;
    assert_eq!(
        m.to_chain::<f32, 2>().unwrap_err(),
        ModelError::Chain(chasles_wire::WireChainError::NonFinite { joint: Some(0) })
    );
    let mut m = good.clone();
    m.home.rotation[0][0] = 0.5;
    assert_eq!(
        m.to_chain::<f32, 2>().unwrap_err(),
        ModelError::Chain(chasles_wire::WireChainError::HomeNotRigid)
    );
    let mut m = good;
    m.limits.pop();
    assert_eq!(
        m.to_chain::<f32, 2>().unwrap_err(),
        ModelError::WrongJointCount {
            expected: 2,
            got: 1
        }
    );
}

#[test]
fn poses_and_joints_are_checked() {
    let g = planar().fk(&Joints::<f32, 2>::new(0.3, -0.2));
    let w = WirePose::from_pose(&g);
    assert!(w.to_pose::<f32>().unwrap().max_abs_diff(&g) < 1e-6);
    let mut bad = w;
    bad.translation[2] = f32::INFINITY;
    assert_eq!(bad.to_pose::<f32>().unwrap_err(), Refusal::NotFinite);
    let mut bad = w;
    bad.rotation[1] = [0.0, 0.0, 0.0];
    assert_eq!(bad.to_pose::<f32>().unwrap_err(), Refusal::InvalidPose);

    let q = JointVec::from_slice(&[0.1, 0.2]).unwrap();
    let j: Joints<f32, 2> = joints_from_wire(&q).unwrap();
    assert_eq!(joints_to_wire(&j), q);
    assert_eq!(
        joints_from_wire::<f32, 3>(&q).unwrap_err(),
        Refusal::WrongJointCount {
            expected: 3,
            got: 2
        }
    );
    let nan = JointVec::from_slice(&[0.1, f32::NAN]).unwrap();
    assert_eq!(
        joints_from_wire::<f32, 2>(&nan).unwrap_err(),
        Refusal::NotFinite
    );
}

/// The wire's copies of the core's errors map every variant both ways, to the same
/// variant, and print the core's message (one source for the text).
#[test]
fn core_errors_cross_the_wire_unchanged() {
    use chasles_core::{ChainError, InertiaError};
    use chasles_wire::{WireChainError, WireInertiaError};
    let chain = [
        ChainError::NonFinite { joint: Some(3) },
        ChainError::NonFinite { joint: None },
        ChainError::AxisNotUnit { joint: 1 },
        ChainError::BadPrismatic { joint: 2 },
        ChainError::HomeNotRigid,
        ChainError::LimitsOrder { joint: 4 },
        ChainError::VelocityLimit { joint: 5 },
        ChainError::TooManyJoints,
        ChainError::AccelerationLimit { joint: 0 },
        ChainError::JerkLimit { joint: 1 },
        ChainError::TooFewJoints { found: 2 },
        ChainError::OutOfReach { joint: Some(1) },
        ChainError::OutOfReach { joint: None },
    ];
    for e in chain {
        let w = WireChainError::from(e);
        assert_eq!(ChainError::from(w), e);
        assert_eq!(w.to_string(), e.to_string());
        assert_eq!(
            ModelError::from(e),
            ModelError::Chain(w),
            "{e:?} reaches the wire as itself"
        );
    }
    let inertia = [
        InertiaError::NonFinite,
        InertiaError::NegativeMass,
        InertiaError::NotSymmetric,
        InertiaError::NotPositiveSemiDefinite,
        InertiaError::TriangleInequality,
    ];
    for e in inertia {
        let w = WireInertiaError::from(e);
        assert_eq!(InertiaError::from(w), e);
        assert_eq!(w.to_string(), e.to_string());
    }
}
