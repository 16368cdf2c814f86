//! Control laws: DLS accuracy, limit handling near singularities, non-finite inputs,
//! and a simulated 1 kHz resolved-rate loop on a UR5-class arm.

use chasles_core::control::{
    apply_limits, body_twist_error, dls, jog, joint_p, pose_law, ControlError, DlsConfig,
    JogConfig, JointPConfig, PoseLaw, PoseLawConfig, ReferenceFrame,
};
use chasles_core::{Chain, JointLimits, Joints, Pose, Real, Twist};

mod common;
use common::{ur5_with, Rng};

fn vel_limits<T: Real>(v: f64) -> [JointLimits<T>; 6] {
    let mut l = JointLimits::unlimited();
    l.velocity = T::of_f64(v);
    [l; 6]
}

#[test]
fn dls_is_exact_away_from_singularities_f64_and_f32() {
    let c = ur5_with::<f64>(vel_limits(10.0));
    let c32 = c.cast::<f32>();
    let mut rng = Rng(7);
    let mut checked = 0;
    for _ in 0..500 {
        let q = rng.joints_in::<6>(-3.0, 3.0);
        let k = c.kinematics(&q);
        let sv = chasles_core::singular_values(&k.jacobian_body);
        if sv.min() < 0.1 {
            continue;
        }
        checked += 1;
        let v = Twist::from_vector(chasles_core::nalgebra::Vector6::from_fn(|_, _| {
            rng.range(-1.0, 1.0)
        }));
        let s = dls(&k.jacobian_body, &v, &DlsConfig::default()).unwrap();
        assert_eq!(s.damping, 0.0);
        assert!((k.jacobian_body * s.velocity - v.to_vector()).amax() < 1e-9);
        // The σ_min estimate is an upper bound, within a small factor of the true value
        // (it lands between σ_min and σ_{min+1} when those two are close).
        assert!(
            s.sigma_min >= sv.min() * (1.0 - 1e-9),
            "{} {}",
            s.sigma_min,
            sv.min()
        );
        assert!(
            s.sigma_min <= sv.min() * 2.0,
            "{} vs {}",
            s.sigma_min,
            sv.min()
        );
        let k32 = c32.kinematics(&q.cast::<f32>());
        let s32 = dls(&k32.jacobian_body, &v.cast::<f32>(), &DlsConfig::default()).unwrap();
        assert!((k32.jacobian_body * s32.velocity - v.cast::<f32>().to_vector()).amax() < 2e-3);
    }
    assert!(checked > 100);
}

#[test]
fn sigma_estimate_tracks_singular_value_near_singularity() {
    let c = ur5_with::<f64>(vel_limits(10.0));
    // Wrist singularity of the UR5: θ5 = 0 (axes 4 and 6 parallel).
    for eps in [0.0, 1e-6, 1e-3, 1e-2] {
        let q = Joints::<f64, 6>::new(0.3, -1.0, 1.2, 0.4, eps, 0.7);
        let j = c.kinematics(&q).jacobian_body;
        let sv = chasles_core::singular_values(&j).min();
        let est = chasles_core::control::sigma_min_estimate(&j, 3);
        assert!(
            (est - sv).abs() < 1e-5 + 0.05 * sv,
            "eps {eps}: {est} vs {sv}"
        );
    }
}

#[test]
fn speeds_stay_within_limits_near_singularities() {
    let vmax = [1.0, 1.5, 2.0, 2.5, 3.0, 3.5];
    let mut lim = [JointLimits::<f64>::unlimited(); 6];
    for (l, v) in lim.iter_mut().zip(vmax) {
        l.velocity = v;
    }
    let c = ur5_with(lim);
    let c32 = c.cast::<f32>();
    let mut rng = Rng(11);
    for case in 0..400 {
        let mut q = rng.joints_in::<6>(-3.0, 3.0);
        // Wrist (θ5 ≈ 0), elbow (θ3 ≈ 0) or shoulder-type singular configurations.
        match case % 3 {
            0 => q[4] = rng.range(-1e-4, 1e-4),
            1 => q[2] = rng.range(-1e-4, 1e-4),
            _ => {
                q[4] = 0.0;
                q[2] = 0.0;
            }
        }
        let target = c.fk(&rng.joints_in::<6>(-3.0, 3.0));
        let mut cfg = PoseLawConfig::default();
        cfg.linear_gain = 20.0;
        cfg.angular_gain = 20.0;
        let cmd = pose_law(&c, &q, &target, PoseLaw::ResolvedRate, &cfg).unwrap();
        for (v, m) in cmd.velocity.iter().zip(vmax) {
            assert!(v.is_finite() && v.abs() <= m * (1.0 + 1e-12), "{v} > {m}");
        }
        assert!(cmd.diagnostics.sigma_min.unwrap() < 0.05);
        assert!(cmd.diagnostics.damping > 0.0);
        let tw = Twist::from_vector(chasles_core::nalgebra::Vector6::from_fn(|_, _| {
            rng.range(-1.0, 1.0)
        }));
        for frame in [ReferenceFrame::WorldAligned, ReferenceFrame::Body] {
            let cmd = jog(&c, &q, &tw, frame, &JogConfig::default()).unwrap();
            for (v, m) in cmd.velocity.iter().zip(vmax) {
                assert!(v.abs() <= m * (1.0 + 1e-12));
            }
            let cmd32 = jog(
                &c32,
                &q.cast::<f32>(),
                &tw.cast::<f32>(),
                frame,
                &JogConfig::default(),
            )
            .unwrap();
            for (v, m) in cmd32.velocity.iter().zip(vmax) {
                assert!(v.is_finite() && f64::from(v.abs()) <= m * (1.0 + 1e-6));
            }
        }
    }
}

#[test]
fn velocity_scaling_keeps_direction_and_reports_joint() {
    let mut lim = [JointLimits::<f64>::unlimited(); 3];
    for l in lim.iter_mut() {
        l.velocity = 1.0;
    }
    let q = Joints::<f64, 3>::zeros();
    let mut qd = Joints::<f64, 3>::new(0.5, -4.0, 2.0);
    let orig = qd;
    let r = apply_limits(&lim, &q, &mut qd, 0.0);
    assert_eq!(r.velocity_limited_joint, Some(1));
    assert!((r.scale - 0.25).abs() < 1e-15);
    assert!((qd - orig * 0.25).amax() < 1e-15);
    // Within limits: untouched.
    let mut qd2 = Joints::<f64, 3>::new(0.5, -0.9, 0.1);
    let r = apply_limits(&lim, &q, &mut qd2, 0.0);
    assert_eq!(r.scale, 1.0);
    assert_eq!(r.velocity_limited_joint, None);
}

#[test]
fn position_limits_block_outward_motion_and_report_joint() {
    let mut lim = [JointLimits::<f64>::unlimited(); 6];
    for l in lim.iter_mut() {
        l.lower = -3.0;
        l.upper = 3.0;
        l.velocity = 2.0;
    }
    lim[1].lower = -1.0;
    lim[1].upper = 0.5;
    let c = ur5_with(lim);
    let q = Joints::<f64, 6>::new(0.1, 0.5, 1.0, 0.2, 0.8, 0.0);
    // A jog that would drive joint 1 upward: find one from the Jacobian column.
    let k = c.kinematics(&q);
    let tw = Twist::from_vector(k.jacobian_body.column(1).into_owned());
    let cmd = jog(&c, &q, &tw, ReferenceFrame::Body, &JogConfig::default()).unwrap();
    assert_eq!(cmd.velocity[1], 0.0);
    assert_eq!(cmd.diagnostics.limits.position_limited_joint, Some(1));
    // Moving back inside is allowed.
    let cmd = jog(&c, &q, &(-tw), ReferenceFrame::Body, &JogConfig::default()).unwrap();
    assert!(cmd.velocity[1] < 0.0);
    assert_eq!(cmd.diagnostics.limits.position_limited_joint, None);
    // Joint P: a target beyond the limit is clamped; at the limit nothing moves out.
    let target = Joints::<f64, 6>::new(0.1, 2.0, 1.0, 0.2, 0.8, 0.0);
    let cmd = joint_p(&c, &q, &target, &JointPConfig::default()).unwrap();
    assert_eq!(cmd.velocity, Joints::<f64, 6>::zeros());
    // Look-ahead: no step of length h crosses a limit.
    let q2 = Joints::<f64, 6>::new(0.1, 0.49, 1.0, 0.2, 0.8, 0.0);
    let mut cfg = JointPConfig::default();
    cfg.gain = 10.0;
    cfg.limits.lookahead = 0.01;
    let cmd = joint_p(&c, &q2, &target, &cfg).unwrap();
    assert!(q2[1] + 0.01 * cmd.velocity[1] <= 0.5 + 1e-12);
    assert!(cmd.velocity[1] > 0.0);
    // A joint outside its range (upper 0.5) is held where it is, not pulled to the limit;
    // a target between it and the range is followed; one farther out holds it.
    let out = Joints::<f64, 6>::new(0.1, 1.2, 1.0, 0.2, 0.8, 0.0);
    let cmd = joint_p(&c, &out, &out, &JointPConfig::default()).unwrap();
    assert_eq!(cmd.velocity, Joints::<f64, 6>::zeros());
    let mut back = out;
    back[1] = 0.9;
    let cmd = joint_p(&c, &out, &back, &JointPConfig::default()).unwrap();
    assert!(cmd.velocity[1] < 0.0);
    let gain = JointPConfig::<f64>::default().gain;
    assert!(
        (cmd.velocity[1] - gain * (0.9 - 1.2) * cmd.diagnostics.limits.scale).abs() < 1e-12,
        "{:?}",
        cmd.velocity
    );
    let mut farther = out;
    farther[1] = 1.5;
    let cmd = joint_p(&c, &out, &farther, &JointPConfig::default()).unwrap();
    assert_eq!(cmd.velocity[1], 0.0);
}

#[test]
fn non_finite_inputs_are_rejected() {
    let c = ur5_with::<f64>(vel_limits(1.0));
    let q = Joints::<f64, 6>::new(0.1, 0.5, 1.0, 0.2, 0.8, 0.0);
    let mut bad_q = q;
    bad_q[3] = f64::NAN;
    let g = c.fk(&q);
    let mut bad_g = g;
    bad_g.translation.x = f64::INFINITY;
    let cfg = PoseLawConfig::default();
    assert_eq!(
        pose_law(&c, &bad_q, &g, PoseLaw::ResolvedRate, &cfg),
        Err(ControlError::NonFiniteJoints)
    );
    assert_eq!(
        pose_law(&c, &q, &bad_g, PoseLaw::ResolvedRate, &cfg),
        Err(ControlError::NonFiniteTarget)
    );
    let tw = Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, f64::NAN);
    assert_eq!(
        jog(
            &c,
            &q,
            &tw,
            ReferenceFrame::WorldAligned,
            &JogConfig::default()
        ),
        Err(ControlError::NonFiniteTwist)
    );
    let mut t = PoseLawConfig::default();
    t.linear_gain = f64::NAN;
    assert_eq!(
        pose_law(&c, &q, &g, PoseLaw::JacobianTranspose, &t),
        Err(ControlError::InvalidConfig)
    );
    let mut jt = q;
    jt[0] = f64::NEG_INFINITY;
    assert_eq!(
        joint_p(&c, &q, &jt, &JointPConfig::default()),
        Err(ControlError::NonFiniteTarget)
    );
    // Huge but finite inputs never produce NaN.
    let mut far = g;
    far.translation *= 1e300;
    match pose_law(&c, &q, &far, PoseLaw::ResolvedRate, &cfg) {
        Ok(cmd) => assert!(cmd.velocity.iter().all(|v| v.is_finite())),
        Err(e) => assert_eq!(e, ControlError::NumericalFailure),
    }
}

/// Integrates a 1 kHz resolved-rate loop; returns (converged, max direction deviation
/// of the error twist from its initial direction, in radians).
fn run_loop(c: &Chain<f64, 6>, q0: Joints<f64, 6>, target: &Pose<f64>, gain: f64) -> (bool, f64) {
    let dt = 1e-3;
    let mut cfg = PoseLawConfig::default();
    cfg.linear_gain = gain;
    cfg.angular_gain = gain;
    cfg.limits.lookahead = dt;
    let mut q = q0;
    let e0 = body_twist_error(&c.fk(&q), target);
    let n0 = e0.norm();
    let mut dev: f64 = 0.0;
    for _ in 0..6000 {
        let cmd = pose_law(c, &q, target, PoseLaw::ResolvedRate, &cfg).unwrap();
        let d = &cmd.diagnostics;
        if d.position_error.unwrap() < 1e-6 && d.orientation_error.unwrap() < 1e-6 {
            return (true, dev);
        }
        let e = body_twist_error(&c.fk(&q), target);
        if e.norm() > 1e-3 * n0 && d.damping == 0.0 {
            let cos = (e.as_vector().dot(e0.as_vector()) / (e.norm() * n0)).clamp(-1.0, 1.0);
            dev = dev.max(cos.acos());
        }
        q += cmd.velocity * dt;
    }
    (false, dev)
}

#[test]
fn resolved_rate_loop_reaches_random_targets_along_a_screw() {
    let c = ur5_with::<f64>(vel_limits(core::f64::consts::PI));
    let mut rng = Rng(2024);
    let (mut ok, mut total) = (0, 0);
    let mut worst_dev: f64 = 0.0;
    while total < 40 {
        let q0 = rng.joints_in::<6>(-3.0, 3.0);
        let qt = q0 + rng.joints_in::<6>(-0.6, 0.6);
        // Keep to well-conditioned starts and goals so the straight screw is feasible.
        let s0 = chasles_core::singular_values(&c.kinematics(&q0).jacobian_body).min();
        let s1 = chasles_core::singular_values(&c.kinematics(&qt).jacobian_body).min();
        if s0 < 0.08 || s1 < 0.08 {
            continue;
        }
        total += 1;
        let (conv, dev) = run_loop(&c, q0, &c.fk(&qt), 5.0);
        if conv {
            ok += 1;
            worst_dev = worst_dev.max(dev);
        }
    }
    assert!(ok >= 38, "{ok}/{total} converged");
    assert!(
        worst_dev < 0.02,
        "error twist direction drifted by {worst_dev} rad"
    );
}

#[test]
fn transpose_and_joint_laws_converge() {
    let c = ur5_with::<f64>(vel_limits(2.0));
    let mut rng = Rng(5);
    for _ in 0..5 {
        let q0 = rng.joints_in::<6>(-2.0, 2.0);
        let qt = q0 + rng.joints_in::<6>(-0.2, 0.2);
        let target = c.fk(&qt);
        let mut q = q0;
        let mut t = PoseLawConfig::default();
        t.linear_gain = 20.0;
        t.angular_gain = 5.0;
        let e0 = body_twist_error(&c.fk(&q), &target).norm();
        for _ in 0..20000 {
            let cmd = pose_law(&c, &q, &target, PoseLaw::JacobianTranspose, &t).unwrap();
            q += cmd.velocity * 1e-3;
        }
        let e1 = body_twist_error(&c.fk(&q), &target).norm();
        assert!(e1 < 0.05 * e0, "{e0} -> {e1}");
        // Joint P reaches its target, all joints arriving together under limits.
        let mut q = q0;
        let mut cfg = JointPConfig::default();
        cfg.gain = 10.0;
        for _ in 0..5000 {
            let cmd = joint_p(&c, &q, &qt, &cfg).unwrap();
            assert!(cmd.velocity.amax() <= 2.0 + 1e-12);
            q += cmd.velocity * 1e-3;
        }
        assert!((q - qt).amax() < 1e-9);
    }
}

#[test]
fn resolved_rate_f32_matches_f64() {
    let c = ur5_with::<f64>(vel_limits(3.0));
    let c32 = c.cast::<f32>();
    let mut rng = Rng(99);
    for _ in 0..200 {
        let q = rng.joints_in::<6>(-3.0, 3.0);
        if chasles_core::singular_values(&c.kinematics(&q).jacobian_body).min() < 0.1 {
            continue;
        }
        let target = c.fk(&(q + rng.joints_in::<6>(-0.3, 0.3)));
        let cmd = pose_law(
            &c,
            &q,
            &target,
            PoseLaw::ResolvedRate,
            &PoseLawConfig::default(),
        )
        .unwrap();
        let cmd32 = pose_law(
            &c32,
            &q.cast::<f32>(),
            &target.cast::<f32>(),
            PoseLaw::ResolvedRate,
            &PoseLawConfig::default(),
        )
        .unwrap();
        let d = (cmd.velocity - cmd32.velocity.cast::<f64>()).amax();
        assert!(d < 1e-3 * (1.0 + cmd.velocity.amax()), "{d}");
    }
}
