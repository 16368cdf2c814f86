//! Every validation error of chains and poses: bad input gets its own error, no panic.

use chasles_core::{
    twist, Chain, ChainBuilder, ChainError, JointKind, JointLimits, Mat3, Mat4, Pose, PoseError,
    Twist, Vec3,
};

fn rev() -> Twist<f64> {
    twist::revolute(&Vec3::z(), &Vec3::x())
}

#[test]
fn chain_rejects_each_bad_input() {
    let home = Pose::identity();
    let nan = Twist::new(f64::NAN, 0.0, 0.0, 0.0, 0.0, 1.0);
    assert_eq!(
        Chain::new([rev(), nan], home),
        Err(ChainError::NonFinite { joint: Some(1) })
    );
    let long = Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.1);
    assert_eq!(
        Chain::new([long], home),
        Err(ChainError::AxisNotUnit { joint: 0 })
    );
    let short_slide = Twist::new(0.5, 0.0, 0.0, 0.0, 0.0, 0.0);
    assert_eq!(
        Chain::new([rev(), short_slide], home),
        Err(ChainError::BadPrismatic { joint: 1 })
    );
    let zero = Twist::zeros();
    assert_eq!(
        Chain::new([zero], home),
        Err(ChainError::BadPrismatic { joint: 0 })
    );
    let sheared = Pose::new(
        Mat3::new(1.0, 0.1, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        Vec3::zeros(),
    );
    assert_eq!(Chain::new([rev()], sheared), Err(ChainError::HomeNotRigid));
    let reflect = Pose::new(
        Mat3::from_diagonal(&Vec3::new(1.0, 1.0, -1.0)),
        Vec3::zeros(),
    );
    assert_eq!(Chain::new([rev()], reflect), Err(ChainError::HomeNotRigid));
    let inf_home = Pose::from_translation(Vec3::new(f64::INFINITY, 0.0, 0.0));
    assert_eq!(
        Chain::new([rev()], inf_home),
        Err(ChainError::NonFinite { joint: None })
    );

    let c = Chain::new([rev(), rev()], home).unwrap();
    let ok = JointLimits::new(-1.0, 1.0, 2.0);
    assert_eq!((ok.acceleration, ok.jerk), (10.0, 100.0));
    let swapped = JointLimits::new(1.0, -1.0, 2.0);
    assert_eq!(
        c.with_limits([ok, swapped]),
        Err(ChainError::LimitsOrder { joint: 1 })
    );
    let still = JointLimits {
        velocity: 0.0,
        ..ok
    };
    assert_eq!(
        c.with_limits([still, ok]),
        Err(ChainError::VelocityLimit { joint: 0 })
    );
    let still = JointLimits {
        acceleration: 0.0,
        ..ok
    };
    assert_eq!(
        c.with_limits([ok, still]),
        Err(ChainError::AccelerationLimit { joint: 1 })
    );
    let still = JointLimits { jerk: -1.0, ..ok };
    assert_eq!(
        c.with_limits([still, ok]),
        Err(ChainError::JerkLimit { joint: 0 })
    );
    let nan_lim = JointLimits {
        jerk: f64::NAN,
        ..ok
    };
    assert_eq!(
        c.with_limits([ok, nan_lim]),
        Err(ChainError::NonFinite { joint: Some(1) })
    );
    let nan_lim = JointLimits {
        lower: f64::NAN,
        ..ok
    };
    assert_eq!(
        c.with_limits([ok, nan_lim]),
        Err(ChainError::NonFinite { joint: Some(1) })
    );
    assert!(c.with_limits([ok, ok]).is_ok());
    // Nearly-unit axes are renormalised exactly.
    let almost = Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0 + 1e-10);
    let c = Chain::new([almost], home).unwrap();
    assert_eq!(c.space_screws()[0].angular().z, 1.0);
    assert_eq!(c.kinds()[0], JointKind::Revolute);
}

#[test]
fn axes_and_home_beyond_reach_are_refused() {
    // A revolute axis 1e35 m from the base (what the fuzzer found the device took):
    // its f32 space and body kinematics disagree by 1e29.
    let far = Twist::new(1e35, 0.0, 0.0, 0.0, 0.0, 1.0);
    assert_eq!(
        Chain::new([rev(), far], Pose::identity()),
        Err(ChainError::OutOfReach { joint: Some(1) })
    );
    let far = twist::revolute(&Vec3::z(), &Vec3::new(150.0, 0.0, 0.0));
    assert_eq!(
        Chain::new([far], Pose::identity()),
        Err(ChainError::OutOfReach { joint: Some(0) })
    );
    // 50 m is a big gantry, not an error.
    let near = twist::revolute(&Vec3::z(), &Vec3::new(50.0, 0.0, 0.0));
    assert!(Chain::new([near], Pose::identity()).is_ok());
    let home = Pose::from_translation(Vec3::new(0.0, 0.0, 1e3));
    assert_eq!(
        Chain::new([rev()], home),
        Err(ChainError::OutOfReach { joint: None })
    );
    // A prismatic joint's direction is unit: its reach is its limits'.
    let slide = twist::prismatic(&Vec3::<f64>::x());
    assert!(Chain::new([slide], Pose::identity()).is_ok());
}

#[test]
fn builder_counts_joints() {
    let mut b = ChainBuilder::<f64, 2>::new();
    b.joint(JointKind::Revolute, &Vec3::z(), JointLimits::unlimited());
    assert_eq!(
        b.build().unwrap_err(),
        ChainError::TooFewJoints { found: 1 }
    );
    b.joint(JointKind::Prismatic, &Vec3::x(), JointLimits::unlimited());
    b.joint(JointKind::Revolute, &Vec3::z(), JointLimits::unlimited());
    assert_eq!(b.build().unwrap_err(), ChainError::TooManyJoints);
}

#[test]
fn homogeneous_matrices_are_checked() {
    let good = Pose::new(
        chasles_core::so3::from_rpy(0.1, 0.2, 0.3),
        Vec3::new(1.0, 2.0, 3.0),
    );
    let m = good.to_homogeneous();
    assert!(Pose::try_from_homogeneous(&m).unwrap().max_abs_diff(&good) < 1e-15);
    let mut bad = m;
    bad[(3, 0)] = 0.5;
    assert_eq!(
        Pose::try_from_homogeneous(&bad),
        Err(PoseError::BadBottomRow)
    );
    let mut bad = m;
    bad[(0, 0)] = 2.0;
    assert_eq!(
        Pose::try_from_homogeneous(&bad),
        Err(PoseError::NotRotation)
    );
    let mut bad = m;
    bad[(1, 3)] = f64::NAN;
    assert_eq!(Pose::try_from_homogeneous(&bad), Err(PoseError::NonFinite));
    assert_eq!(
        Pose::try_from_homogeneous(&Mat4::<f64>::zeros()),
        Err(PoseError::BadBottomRow)
    );
}
