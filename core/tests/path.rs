//! Straight-line paths: on the segment, slerp of the relative rotation, the rate is the
//! derivative, and the limits on `s` keep both the linear and the angular motion within
//! theirs.

use chasles_core::path::{CartesianLimits, LinePath, PathError};
use chasles_core::{so3, Pose, Vec3};
use proptest::prelude::*;

fn pose(xyz: [f64; 3], rpy: [f64; 3]) -> Pose<f64> {
    Pose::from_xyz_rpy(xyz, rpy)
}

fn arb_pose() -> impl Strategy<Value = Pose<f64>> {
    (
        prop::array::uniform3(-1.0f64..1.0),
        prop::array::uniform3(-3.0f64..3.0),
    )
        .prop_map(|(p, r)| pose(p, r))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    #[test]
    fn the_origin_stays_on_the_segment_and_the_angle_grows_linearly(
        a in arb_pose(), b in arb_pose(), s in 0.0f64..=1.0,
    ) {
        let path = LinePath::new(&a, &b).unwrap();
        let g = path.pose(s);
        let d = b.translation - a.translation;
        // Distance from the segment, independently: |(p − p0) × d| / |d|.
        let off = g.translation - a.translation;
        if d.norm() > 1e-9 {
            prop_assert!(off.cross(&d).norm() / d.norm() < 1e-12);
            prop_assert!((off.dot(&d) / d.norm_squared() - s).abs() < 1e-12);
        }
        // The rotation from the start grows as s·θ about one fixed axis.
        let rel = so3::log(&(a.rotation.transpose() * g.rotation));
        let theta = path.angle();
        prop_assert!((rel.norm() - s * theta).abs() < 1e-9);
        // The angle to the end is (1 − s)·θ.
        let rest = so3::log(&(g.rotation.transpose() * b.rotation));
        prop_assert!((rest.norm() - (1.0 - s) * theta).abs() < 1e-9);
    }

    #[test]
    fn the_ends_are_exact_and_the_rate_is_the_derivative(
        a in arb_pose(), b in arb_pose(), s in 0.01f64..0.99,
    ) {
        let path = LinePath::new(&a, &b).unwrap();
        prop_assert_eq!(path.pose(0.0), a);
        prop_assert_eq!(path.pose(1.0), b);
        let h = 1e-6;
        let (g0, g1) = (path.pose(s - h), path.pose(s + h));
        let v = (g1.translation - g0.translation) / (2.0 * h);
        let w = so3::log(&(g1.rotation * g0.rotation.transpose())) / (2.0 * h);
        let r = path.rate(s);
        prop_assert!((r.linear() - v).amax() < 1e-6);
        prop_assert!((r.angular() - w).amax() < 1e-6);
    }

    #[test]
    fn scalar_limits_keep_both_motions_within_theirs(
        a in arb_pose(), b in arb_pose(), speed in 0.05f64..=1.0, accel in 0.05f64..=1.0,
    ) {
        let path = LinePath::new(&a, &b).unwrap();
        let lim = CartesianLimits::default();
        let sl = path.scalar_limits(&lim, speed, accel).unwrap();
        let (len, ang) = (path.length(), path.angle());
        prop_assert!(sl.velocity * len <= lim.linear_velocity * speed * (1.0 + 1e-12));
        prop_assert!(sl.velocity * ang <= lim.angular_velocity * speed * (1.0 + 1e-12));
        prop_assert!(sl.acceleration * len <= lim.linear_acceleration * accel * (1.0 + 1e-12));
        prop_assert!(sl.acceleration * ang <= lim.angular_acceleration * accel * (1.0 + 1e-12));
        prop_assert!(sl.jerk * len <= lim.linear_jerk * (1.0 + 1e-12));
        prop_assert!(sl.jerk * ang <= lim.angular_jerk * (1.0 + 1e-12));
        // And one of each is active (the limit is not needlessly low).
        let tight = |x: f64, y: f64| (x - y).abs() <= 1e-12 * y.max(1.0);
        prop_assert!(
            tight(sl.velocity * len, lim.linear_velocity * speed)
                || tight(sl.velocity * ang, lim.angular_velocity * speed)
        );
    }
}

#[test]
fn a_pure_translation_is_limited_by_the_linear_speed_only() {
    let a = pose([0.4, 0.0, 0.3], [0.0, 0.0, 0.0]);
    let b = pose([0.4, 0.5, 0.3], [0.0, 0.0, 0.0]);
    let path = LinePath::new(&a, &b).unwrap();
    assert_eq!(path.angle(), 0.0);
    let sl = path
        .scalar_limits(&CartesianLimits::default(), 1.0, 1.0)
        .unwrap();
    // 0.25 m/s over 0.5 m: ṡ ≤ 0.5 /s; 1 m/s² → s̈ ≤ 2 /s².
    assert!((sl.velocity - 0.5).abs() < 1e-15);
    assert!((sl.acceleration - 2.0).abs() < 1e-15);
    assert_eq!(
        path.rate(0.3),
        chasles_core::Twist::new(0.0, 0.5, 0.0, 0.0, 0.0, 0.0)
    );
}

#[test]
fn bad_input_is_refused() {
    let a = pose([0.0; 3], [0.0; 3]);
    let mut b = a;
    b.translation = Vec3::new(f64::NAN, 0.0, 0.0);
    assert_eq!(LinePath::new(&a, &b), Err(PathError::NonFinite));
    let p = LinePath::new(&a, &pose([0.1, 0.0, 0.0], [0.0; 3])).unwrap();
    let lim = CartesianLimits::default();
    for (speed, accel) in [(0.0, 1.0), (1.5, 1.0), (1.0, f64::NAN)] {
        assert_eq!(
            p.scalar_limits(&lim, speed, accel),
            Err(PathError::ScaleOutOfRange),
            "speed {speed}, accel {accel}"
        );
    }
    let bad = CartesianLimits {
        angular_jerk: f64::INFINITY,
        ..lim
    };
    assert_eq!(
        p.scalar_limits(&bad, 1.0, 1.0),
        Err(PathError::NonPositiveLimit)
    );
    // A bad limit is reported before a bad scale.
    assert_eq!(
        p.scalar_limits(&bad, 2.0, 1.0),
        Err(PathError::NonPositiveLimit)
    );
}
