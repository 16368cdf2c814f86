//! Closed-form IK: all solutions on a UR5-class arm, a PUMA-560-class arm, an
//! offset-shoulder spherical-wrist arm and reversed chains; singular configurations;
//! an unsupported chain.

use chasles_core::ik::{solve_numeric, AnalyticIk, Family, IkError, NumericConfig};
use chasles_core::{
    chain_from_dh, robots, wrap_angle, Chain, DhConvention, DhRow, JointLimits, Joints, Pose, Real,
    Twist,
};
use core::f64::consts::PI;

mod common;
use common::{ur5_unlimited, Rng};

const H: f64 = core::f64::consts::FRAC_PI_2;

/// A 6R chain from a standard-DH table and a tool transform, without joint limits.
fn dh(table: &[robots::DhLengths; 6], tool: &Pose<f64>) -> Chain<f64, 6> {
    robots::revolute_dh(
        table,
        DhConvention::Standard,
        tool,
        [JointLimits::unlimited(); 6],
    )
    .expect("chain")
}

fn puma<T: Real>() -> Chain<T, 6> {
    robots::puma560().expect("PUMA-560")
}

/// An offset-shoulder industrial arm (axes 1, 2 do not intersect; 2 ∥ 3), with a tool
/// offset and a rotated base.
fn offset_shoulder() -> Chain<f64, 6> {
    let tool = Pose::from_xyz_rpy([0.01, -0.02, 0.12], [0.1, 0.2, 0.3]);
    let c = dh(
        &[
            (0.15, -H, 0.45),
            (0.6, 0.0, 0.0),
            (0.12, -H, 0.0),
            (0.0, H, 0.64),
            (0.0, -H, 0.0),
            (0.0, 0.0, 0.1),
        ],
        &tool,
    );
    rebase(&c, &Pose::from_xyz_rpy([0.3, 0.1, -0.2], [0.0, 0.0, 0.7]))
}

/// The same chain seen from another base frame `b` (base' ← base).
fn rebase(c: &Chain<f64, 6>, b: &Pose<f64>) -> Chain<f64, 6> {
    let s = c.space_screws().map(|x| b.act(&x));
    Chain::new(s, b.compose(c.home())).unwrap()
}

/// The reversed chain: joints in the opposite order, spherical wrist at the base.
fn reversed(c: &Chain<f64, 6>) -> Chain<f64, 6> {
    // g(θ)⁻¹ = g0⁻¹ e^{−ξ₆θ₆}⋯e^{−ξ₁θ₁}: as a space-form chain in the tool frame with
    // home g0⁻¹ and joint variables −θ: screws Ad_{g0⁻¹} ξ reversed, negated.
    let gi = c.home().inverse();
    let s = c.space_screws();
    let r: [Twist<f64>; 6] = core::array::from_fn(|i| -gi.act(&s[5 - i]));
    Chain::new(r, gi).unwrap()
}

fn contains(sols: &[Joints<f64, 6>], q: &Joints<f64, 6>, tol: f64) -> bool {
    sols.iter().any(|s| {
        s.iter()
            .zip(q.iter())
            .all(|(a, b)| wrap_angle(a - b).abs() < tol)
    })
}

fn check_arm(c: &Chain<f64, 6>, family: Family, reversed: bool, n: usize, seed: u64) {
    let ik = AnalyticIk::new(c).unwrap();
    assert_eq!(ik.classification().family, family);
    assert_eq!(ik.classification().reversed, reversed);
    let mut rng = Rng(seed);
    let mut eight = 0;
    let mut complete_checked = 0;
    for case in 0..n {
        let q = rng.joints::<6>(PI);
        let g = c.fk(&q);
        let sols = ik.solve(&g).unwrap();
        assert!(sols.exact_count() >= 1);
        for (i, s) in sols.as_slice().iter().enumerate() {
            assert!(s.iter().all(|x| x.is_finite()));
            if sols.is_exact(i) {
                let err = c.fk(s).max_abs_diff(&g);
                assert!(err < 1e-9, "solution {i} of {q:?}: error {err:e}");
            }
        }
        assert!(
            contains(sols.as_slice(), &q, 1e-6),
            "generating configuration {q:?} missing from {:?}",
            sols.as_slice()
        );
        assert!(
            sols.len() <= 8 && sols.exact_count().is_multiple_of(2),
            "{}",
            sols.exact_count()
        );
        if sols.exact_count() == 8 {
            eight += 1;
        }
        // Completeness: numeric IK from random seeds finds nothing the closed form
        // missed.
        if case % 100 == 0 {
            complete_checked += 1;
            let exact: Vec<_> = sols.exact().copied().collect();
            let mut cfg = NumericConfig::default();
            cfg.max_iterations = 60;
            for _ in 0..24 {
                let seed = rng.joints::<6>(PI);
                let r = solve_numeric(c, &g, &[seed], &cfg).unwrap();
                // 1e-3, not 1e-5: next to a wrist singularity (θ₅ ≈ 1e-3) the branches
                // merge and a whole stretch of θ₄ − θ₆ meets the 1e-9 tolerance; distinct
                // branches elsewhere lie far further apart.
                if r.converged {
                    assert!(
                        contains(&exact, &r.q, 1e-3),
                        "numeric solution {:?} not in the closed-form set {exact:?}",
                        r.q
                    );
                }
            }
        }
    }
    assert!(complete_checked > 0);
    // Eight real solutions are common (always, for a PUMA-like arm) but not universal.
    assert!(
        eight * 10 >= n,
        "only {eight}/{n} cases with 8 exact solutions"
    );
}

#[test]
fn ur5_all_solutions() {
    check_arm(&ur5_unlimited(), Family::ThreeParallel, false, 10_000, 1);
}

#[test]
fn puma_all_solutions() {
    check_arm(
        &puma(),
        Family::SphericalWristIntersecting,
        false,
        10_000,
        2,
    );
}

#[test]
fn offset_shoulder_all_solutions() {
    check_arm(
        &offset_shoulder(),
        Family::SphericalWristParallel,
        false,
        3000,
        3,
    );
}

#[test]
fn reversed_chains() {
    check_arm(
        &reversed(&puma()),
        Family::SphericalWristIntersecting,
        true,
        2000,
        4,
    );
    let r = rebase(
        &ur5_unlimited(),
        &Pose::from_xyz_rpy([0.1, 0.0, 0.5], [0.3, -0.2, 0.1]),
    );
    check_arm(&reversed(&r), Family::ThreeParallel, true, 2000, 5);
}

#[test]
fn ur5_with_base_and_tool_transforms() {
    let c = ur5_unlimited::<f64>();
    let tool = Pose::from_xyz_rpy([0.0, 0.05, 0.2], [0.4, 0.0, -0.3]);
    let c2 = Chain::new(*c.space_screws(), c.home().compose(&tool)).unwrap();
    check_arm(
        &rebase(&c2, &Pose::from_xyz_rpy([1.0, 2.0, 0.5], [3.0, 0.2, 1.0])),
        Family::ThreeParallel,
        false,
        2000,
        6,
    );
}

#[test]
fn singular_configurations_give_finite_solutions() {
    for c in [ur5_unlimited::<f64>(), puma::<f64>()] {
        let ik = AnalyticIk::new(&c).unwrap();
        let mut rng = Rng(9);
        for case in 0..300 {
            let mut q = rng.joints::<6>(PI);
            match case % 4 {
                0 => q[4] = 0.0, // wrist singular (UR5: θ5 = 0; PUMA: θ5 = 0)
                1 => q[2] = 0.0, // elbow
                2 => {
                    q[4] = 0.0;
                    q[2] = 0.0;
                }
                _ => q = Joints::zeros(),
            }
            let g = c.fk(&q);
            let sols = ik.solve(&g).unwrap();
            assert!(!sols.is_empty());
            let mut best = f64::INFINITY;
            for s in sols.as_slice() {
                assert!(s.iter().all(|x| x.is_finite()), "{s:?}");
                best = best.min(c.fk(s).max_abs_diff(&g));
            }
            assert!(best < 1e-6, "case {case} {q:?}: best error {best:e}");
        }
    }
    // Shoulder singularity of the PUMA: wrist centre on axis 1.
    let c = puma::<f64>();
    let ik = AnalyticIk::new(&c).unwrap();
    let mut g = c.fk(&Joints::<f64, 6>::new(0.2, 0.3, -0.4, 0.5, 0.6, 0.7));
    g.translation = g.rotation * chasles_core::Vec3::new(0.0, 0.0, 0.0)
        + chasles_core::Vec3::new(0.0, 0.0, 0.5);
    let sols = ik.solve(&g).unwrap();
    assert!(sols
        .as_slice()
        .iter()
        .all(|s| s.iter().all(|x| x.is_finite())));
}

#[test]
fn unreachable_target_is_flagged_not_nan() {
    let c = ur5_unlimited::<f64>();
    let ik = AnalyticIk::new(&c).unwrap();
    let g = Pose::from_translation(chasles_core::Vec3::new(5.0, 0.0, 0.0));
    let sols = ik.solve(&g).unwrap();
    assert_eq!(sols.exact_count(), 0);
    assert!(sols
        .as_slice()
        .iter()
        .all(|s| s.iter().all(|x| x.is_finite())));
    let mut bad = g;
    bad.rotation[(0, 0)] = f64::NAN;
    assert_eq!(ik.solve(&bad), Err(IkError::NonFiniteTarget));
}

#[test]
fn general_chain_is_not_closed_form() {
    // Skewed axes: no three parallel, no spherical wrist.
    let c = dh(
        &[
            (0.1, 0.5, 0.2),
            (0.3, 0.7, 0.05),
            (0.2, -0.4, 0.1),
            (0.15, 1.1, 0.3),
            (0.1, -0.6, 0.07),
            (0.05, 0.3, 0.1),
        ],
        &Pose::identity(),
    );
    assert_eq!(AnalyticIk::new(&c), Err(IkError::NotClosedForm));
    // A prismatic joint is rejected too.
    let mut rows = [DhRow::revolute(0.0, H, 0.1, 0.0); 6];
    rows[2] = DhRow::prismatic(0.0, 0.0, 0.1, 0.0);
    let p = chain_from_dh(
        &rows,
        DhConvention::Standard,
        &Pose::identity(),
        [JointLimits::unlimited(); 6],
    )
    .unwrap();
    assert_eq!(AnalyticIk::new(&p), Err(IkError::NotRevolute));
}

#[test]
fn f32_solutions_reproduce_the_pose() {
    for c in [ur5_unlimited::<f32>(), puma::<f32>()] {
        let ik = AnalyticIk::new(&c).unwrap();
        let mut rng = Rng(77);
        let mut missing = 0;
        for _ in 0..1000 {
            let q = rng.joints::<6>(PI);
            let g = c.fk(&q.cast::<f32>());
            let sols = ik.solve(&g).unwrap();
            assert!(sols.exact_count() >= 1);
            let mut found = false;
            for s in sols.exact() {
                let err = c.fk(s).max_abs_diff(&g);
                assert!(err < 2e-3, "f32 error {err}");
                found |= s
                    .iter()
                    .zip(q.iter())
                    .all(|(a, b)| wrap_angle(f64::from(*a) - b).abs() < 1e-2);
            }
            if !found {
                missing += 1;
            }
        }
        // Within 0.01 rad in f32 except right next to a singularity.
        assert!(
            missing <= 10,
            "{missing} generating configurations not found in f32"
        );
    }
}

/// The PUMA-560 without its shoulder offset (d₃ = 0): the wrist centre can reach
/// axis 1 (the shoulder singularity, θ₁ free).
fn puma_no_offset() -> Chain<f64, 6> {
    let mut t = robots::PUMA560_DH;
    t[2].2 = 0.0;
    dh(&t, &Pose::identity())
}

/// A UR-like arm without the offset along axes 2–4 (d₄ = 0): `p₅₆` can reach axis 1.
fn ur_no_offset() -> Chain<f64, 6> {
    let mut t = robots::UR5_DH;
    t[3].2 = 0.0;
    dh(&t, &Pose::identity())
}

/// The point of two screw axes closest to both (their intersection).
fn meet(c: &Chain<f64, 6>, i: usize, j: usize) -> chasles_core::Vec3<f64> {
    let s = c.space_screws();
    let axis = |k: usize| {
        let w = s[k].angular();
        (w, w.cross(&s[k].linear()))
    };
    let ((u, a), (v, b)) = (axis(i), axis(j));
    let (cuv, d) = (u.dot(&v), b - a);
    let den = 1.0 - cuv * cuv;
    let s1 = (d.dot(&u) - cuv * d.dot(&v)) / den;
    let t1 = (cuv * d.dot(&u) - d.dot(&v)) / den;
    (a + u * s1 + b + v * t1) * 0.5
}

/// A configuration near `q` with the point `p0` (a point fixed by the wrist joints:
/// the wrist centre, or `p₅₆`) on axis 1, found by bisection on θ₂ (the arms have no
/// lateral offset, so that point moves in a plane through axis 1), and the target pose
/// with that point moved exactly onto the axis.
fn shoulder_singular(
    c: &Chain<f64, 6>,
    p0: &chasles_core::Vec3<f64>,
    q: Joints<f64, 6>,
) -> Option<(Joints<f64, 6>, Pose<f64>)> {
    let s0 = c.space_screws()[0];
    let w0 = s0.angular();
    let r0 = w0.cross(&s0.linear());
    let hi = c.home().inverse();
    let centre = |q: &Joints<f64, 6>| c.fk(q).compose(&hi).transform_point(p0);
    let off = |q: &Joints<f64, 6>| {
        let d = centre(q) - r0;
        d - w0 * w0.dot(&d)
    };
    let at = |t2: f64| {
        let mut x = q;
        x[1] = t2;
        x
    };
    // A fixed direction in the arm plane, then a sign change of the offset along it.
    let n = (0..64)
        .map(|k| off(&at(-3.0 + 0.1 * f64::from(k))))
        .max_by(|a, b| a.norm().total_cmp(&b.norm()))?
        .normalize();
    let f = |t2: f64| off(&at(t2)).dot(&n);
    let (mut a, mut b) = (0..64)
        .map(|k| (-3.1 + 0.1 * f64::from(k), -3.0 + 0.1 * f64::from(k)))
        .find(|(a, b)| f(*a) * f(*b) < 0.0)?;
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if f(a) * f(m) <= 0.0 {
            b = m;
        } else {
            a = m;
        }
    }
    let q = at(0.5 * (a + b));
    // Lateral offset zero: the point is on the axis to rounding.
    assert!(off(&q).norm() < 1e-12, "{}", off(&q).norm());
    let mut g = c.fk(&q);
    let d = centre(&q) - r0;
    g.translation -= d - w0 * w0.dot(&d);
    Some((q, g))
}

#[test]
fn shoulder_singular_targets_are_reproduced() {
    let cases = [
        ("PUMA without shoulder offset", puma_no_offset(), 3, 4),
        ("offset shoulder", offset_shoulder(), 3, 4),
        ("UR-like without d4", ur_no_offset(), 4, 5),
    ];
    for (name, c, i, j) in cases {
        let ik = AnalyticIk::new(&c).unwrap();
        let p0 = meet(&c, i, j);
        let mut rng = Rng(11);
        let mut checked = 0;
        for _ in 0..200 {
            let Some((q, g)) = shoulder_singular(&c, &p0, rng.joints::<6>(PI)) else {
                continue;
            };
            checked += 1;
            let sols = ik.solve(&g).unwrap();
            assert!(
                sols.exact_count() >= 1,
                "{name}: no exact solution for {q:?}"
            );
            let mut best = f64::INFINITY;
            for (k, s) in sols.as_slice().iter().enumerate() {
                let err = c.fk(s).max_abs_diff(&g);
                best = best.min(err);
                if sols.is_exact(k) {
                    assert!(err < 1e-9, "{name}: solution {s:?} of {q:?}: error {err:e}");
                }
            }
            assert!(best < 1e-9, "{name}: best error {best:e} for {q:?}");
        }
        assert!(checked >= 100, "{name}: only {checked} singular targets");
    }
}
