//! Numeric IK on 6-DoF and 7-DoF chains: success rate from nearby seeds, joint limits,
//! unreachable targets, restarts, f32.

use chasles_core::ik::{solve_numeric, IkError, NumericConfig};
use chasles_core::{Chain, JointLimits, Joints, Pose, Vec3};

mod common;
use common::{panda_with, ur5_unlimited, Rng};

fn success_rate<const N: usize>(c: &Chain<f64, N>, n: usize, seed: u64) -> f64 {
    let mut rng = Rng(seed);
    let mut cfg = NumericConfig::default();
    cfg.position_tolerance = 1e-6;
    cfg.orientation_tolerance = 1e-6;
    let mut ok = 0;
    for _ in 0..n {
        let q = rng.joints::<N>(3.0);
        let g = c.fk(&q);
        let seed = q + rng.joints::<N>(0.3);
        let r = solve_numeric(c, &g, &[seed], &cfg).unwrap();
        assert!(r.q.iter().all(|x| x.is_finite()));
        assert!(r.iterations <= u32::from(cfg.max_iterations));
        if r.converged {
            let p = c.fk(&r.q);
            assert!(r.position_error <= 1e-6 && r.orientation_error <= 1e-6);
            assert!((p.translation - g.translation).norm() < 1e-6);
            ok += 1;
        }
    }
    ok as f64 / n as f64
}

#[test]
fn six_dof_success_rate() {
    let rate = success_rate(&ur5_unlimited::<f64>(), 10_000, 1);
    assert!(rate >= 0.995, "success rate {rate}");
}

#[test]
fn seven_dof_success_rate() {
    let rate = success_rate(&panda_with([JointLimits::unlimited(); 7]), 10_000, 2);
    assert!(rate >= 0.995, "success rate {rate}");
}

#[test]
fn joint_limits_are_respected() {
    let mut lim = [JointLimits::<f64>::unlimited(); 7];
    for (i, l) in lim.iter_mut().enumerate() {
        l.lower = -1.5 - 0.1 * i as f64;
        l.upper = 1.2 + 0.1 * i as f64;
    }
    let c = panda_with(lim);
    let mut rng = Rng(3);
    let mut cfg = NumericConfig::default();
    cfg.restarts = 3;
    let mut conv = 0;
    for _ in 0..2000 {
        let q = Joints::<f64, 7>::from_fn(|i, _| {
            lim[i].lower + (lim[i].upper - lim[i].lower) * rng.unit()
        });
        let g = c.fk(&q);
        let seed = q + rng.joints::<7>(0.3);
        let r = solve_numeric(&c, &g, &[seed], &cfg).unwrap();
        for (x, l) in r.q.iter().zip(lim.iter()) {
            assert!(l.contains(*x), "{x} outside [{}, {}]", l.lower, l.upper);
        }
        conv += usize::from(r.converged);
    }
    assert!(conv >= 1900, "{conv}/2000");
}

#[test]
fn unreachable_target_stops_within_the_bound() {
    let c = ur5_unlimited::<f64>();
    let mut cfg = NumericConfig::default();
    cfg.max_iterations = 50;
    cfg.restarts = 2;
    let g = Pose::from_translation(Vec3::new(3.0, 0.0, 0.0));
    let r = solve_numeric(&c, &g, &[Joints::zeros()], &cfg).unwrap();
    assert!(!r.converged);
    assert!(r.iterations <= 3 * 50);
    assert!(r.position_error > 1.9 && r.position_error.is_finite());
    assert!(r.q.iter().all(|x| x.is_finite()));
    // Non-finite inputs.
    let mut bad = g;
    bad.translation.y = f64::NAN;
    assert_eq!(
        solve_numeric(&c, &bad, &[], &cfg),
        Err(IkError::NonFiniteTarget)
    );
    let mut s = Joints::<f64, 6>::zeros();
    s[2] = f64::INFINITY;
    assert_eq!(
        solve_numeric(&c, &g, &[s], &cfg),
        Err(IkError::NonFiniteSeed)
    );
    cfg.max_step = 0.0;
    assert_eq!(
        solve_numeric(&c, &g, &[], &cfg),
        Err(IkError::InvalidConfig)
    );
}

#[test]
fn restarts_find_far_solutions() {
    let c = ur5_unlimited::<f64>();
    let mut rng = Rng(4);
    let mut cfg = NumericConfig::default();
    cfg.restarts = 20;
    let mut ok = 0;
    for _ in 0..200 {
        let g = c.fk(&rng.joints::<6>(3.0));
        let r = solve_numeric(&c, &g, &[], &cfg).unwrap();
        ok += usize::from(r.converged);
    }
    assert!(ok >= 195, "{ok}/200");
}

#[test]
fn f32_solver() {
    let c = ur5_unlimited::<f64>().cast::<f32>();
    let mut rng = Rng(5);
    let mut cfg = NumericConfig::<f32>::default();
    cfg.position_tolerance = 1e-4;
    cfg.orientation_tolerance = 1e-4;
    let mut ok = 0;
    for _ in 0..1000 {
        let q = rng.joints::<6>(3.0);
        let g = c.fk(&q.cast());
        let seed = (q + rng.joints::<6>(0.3)).cast::<f32>();
        let r = solve_numeric(&c, &g, &[seed], &cfg).unwrap();
        assert!(r.q.iter().all(|x| x.is_finite()));
        ok += usize::from(r.converged);
    }
    assert!(ok >= 980, "{ok}/1000");
}

/// A helical joint's position is not an angle modulo 2π: a turn moves the tool by 2π
/// times its pitch. The solver's final wrap into (−π, π] must leave it alone (it moved
/// the tool by 0.31 m here, and the answer was reported converged).
#[test]
fn a_helical_joint_is_not_wrapped_by_whole_turns() {
    let ur5 = ur5_unlimited::<f64>();
    let pitch = 0.05;
    let mut screws = *ur5.space_screws();
    let w = screws[0].angular();
    let v = screws[0].linear() + w * pitch;
    screws[0] = chasles_core::Twist::from_parts(&v, &w);
    let mut limits = *ur5.limits();
    limits[0] = JointLimits::new(-7.0, 7.0, 3.0);
    let c = Chain::new(screws, *ur5.home())
        .unwrap()
        .with_limits(limits)
        .unwrap();
    assert!(!c.turns_modulo_2pi(0) && c.turns_modulo_2pi(1));
    let q = Joints::<f64, 6>::from_column_slice(&[4.0, -1.0, 1.2, -0.4, 1.1, 0.3]);
    let g = c.fk(&q);
    let seed = q.add_scalar(0.05);
    let r = solve_numeric(&c, &g, &[seed], &NumericConfig::default()).unwrap();
    assert!(r.converged, "{r:?}");
    let p = c.fk(&r.q);
    assert!(
        (p.translation - g.translation).norm() < 1e-6,
        "the returned q is {} m off the target: {:?}",
        (p.translation - g.translation).norm(),
        r.q
    );
    assert!((r.q[0] - 4.0).abs() < 1e-4, "{:?}", r.q);
}
