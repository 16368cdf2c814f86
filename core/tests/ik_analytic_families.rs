//! Closed-form IK on random arms of each family (random link lengths, offsets, twist
//! angles and tool transforms within the family's geometry), checked against the
//! forward kinematics and against the numeric solver as an independent reference:
//! every exact solution reproduces the pose, the generating configuration is among
//! them, and numeric IK started near the generating configuration converges to a
//! member of the closed-form set.

use chasles_core::ik::{solve_numeric, AnalyticIk, Family, NumericConfig};
use chasles_core::{
    chain_from_dh, wrap_angle, Chain, DhConvention, DhRow, JointLimits, Joints, Pose,
};

use chasles_testkit::rng::Rng;

/// A twist angle away from 0 and ±π (so that the axes are not parallel).
fn twist(rng: &mut Rng) -> f64 {
    let a = rng.range(0.3, core::f64::consts::PI - 0.3);
    if rng.unit() < 0.5 {
        a
    } else {
        -a
    }
}

/// A random arm of `family` as a standard DH table `(a, α, d)` with a random tool.
fn arm(family: Family, rng: &mut Rng) -> Chain<f64, 6> {
    let mut a = [0.0; 6];
    let mut alpha = [0.0; 6];
    let mut d = [0.0; 6];
    for i in 0..6 {
        a[i] = rng.range(-0.5, 0.5);
        alpha[i] = twist(rng);
        d[i] = rng.range(-0.3, 0.3);
    }
    // Spherical wrist: axes 4, 5, 6 through one point (a₄ = a₅ = d₅ = 0).
    let wrist = |a: &mut [f64; 6], d: &mut [f64; 6]| {
        a[3] = 0.0;
        a[4] = 0.0;
        d[4] = 0.0;
    };
    match family {
        Family::SphericalWristIntersecting => {
            // Axes 1 and 2 intersect (a₁ = 0).
            a[0] = 0.0;
            wrist(&mut a, &mut d);
        }
        Family::SphericalWristParallel => {
            // Axes 2 and 3 parallel (α₂ = 0).
            alpha[1] = 0.0;
            wrist(&mut a, &mut d);
        }
        Family::ThreeParallel => {
            // Axes 2, 3, 4 parallel (α₂ = α₃ = 0), axes 5 and 6 intersect (a₅ = 0).
            alpha[1] = 0.0;
            alpha[2] = 0.0;
            a[4] = 0.0;
        }
        _ => unreachable!("no other family"),
    }
    let rows: [DhRow<f64>; 6] =
        core::array::from_fn(|i| DhRow::revolute(a[i], alpha[i], d[i], rng.range(-1.0, 1.0)));
    let tool = Pose::from_xyz_rpy(
        [
            rng.range(-0.1, 0.1),
            rng.range(-0.1, 0.1),
            rng.range(0.0, 0.2),
        ],
        [
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        ],
    );
    chain_from_dh(
        &rows,
        DhConvention::Standard,
        &tool,
        [JointLimits::unlimited(); 6],
    )
    .expect("valid table")
}

fn contains(sols: &[Joints<f64, 6>], q: &Joints<f64, 6>, tol: f64) -> bool {
    sols.iter().any(|s| {
        s.iter()
            .zip(q.iter())
            .all(|(a, b)| wrap_angle(a - b).abs() < tol)
    })
}

fn check_family(family: Family, seed: u64) {
    let mut rng = Rng(seed);
    let (mut poses, mut numeric_checked) = (0, 0);
    let mut cfg = NumericConfig::default();
    cfg.max_iterations = 100;
    for arm_no in 0..40 {
        let c = arm(family, &mut rng);
        let ik = AnalyticIk::new(&c).expect("closed form");
        assert_eq!(ik.classification().family, family, "arm {arm_no}");
        for _ in 0..100 {
            let q = rng.joints::<6>(core::f64::consts::PI);
            let g = c.fk(&q);
            let sols = ik.solve(&g).unwrap();
            poses += 1;
            assert!(
                sols.exact_count() >= 1,
                "arm {arm_no}, {q:?}: no exact solution"
            );
            for (i, s) in sols.as_slice().iter().enumerate() {
                assert!(s.iter().all(|x| x.is_finite()));
                if sols.is_exact(i) {
                    let err = c.fk(s).max_abs_diff(&g);
                    assert!(
                        err < 1e-9,
                        "arm {arm_no}, {q:?}: solution {s:?} off by {err:e}"
                    );
                }
            }
            let exact: Vec<_> = sols.exact().copied().collect();
            assert!(
                contains(&exact, &q, 1e-6),
                "arm {arm_no}: generating configuration {q:?} missing from {exact:?}"
            );
            // The numeric solver from 0.05 rad away lands on a closed-form solution.
            let seed = q + Joints::from_fn(|_, _| rng.range(-0.05, 0.05));
            let r = solve_numeric(&c, &g, &[seed], &cfg).unwrap();
            if r.converged {
                numeric_checked += 1;
                // (within 1e-3 rad: next to an elbow singularity the numeric tolerance,
                // 1e-6 on the pose, allows that much in the joints)
                assert!(
                    contains(&exact, &r.q, 1e-3),
                    "arm {arm_no}: numeric solution {:?} not in the closed-form set {exact:?}",
                    r.q
                );
            }
        }
    }
    assert_eq!(poses, 4000);
    // Near a singularity the numeric solver may stop short; almost never otherwise.
    assert!(
        numeric_checked >= 3900,
        "only {numeric_checked}/4000 numeric references"
    );
}

#[test]
fn random_three_parallel_arms() {
    check_family(Family::ThreeParallel, 21);
}

#[test]
fn random_spherical_wrist_intersecting_arms() {
    check_family(Family::SphericalWristIntersecting, 22);
}

#[test]
fn random_spherical_wrist_parallel_arms() {
    check_family(Family::SphericalWristParallel, 23);
}
