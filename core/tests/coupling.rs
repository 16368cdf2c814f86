//! Coupled (mimic) joints: the coupling's resolution and limits, FK and Jacobians in
//! the coordinates against the full chain and against finite differences (f64 and
//! f32), the mass matrix against the full chain's RNEA columns and kinetic energy,
//! `τ = M ẍ + h`, forward dynamics inverting inverse dynamics, and numeric IK in the
//! coordinates on seeded random reachable targets.

mod common;

use chasles_core::nalgebra::SMatrix;
use chasles_core::{
    Chain, ChainBuilder, CoupledChain, CoupledDynamics, Coupling, CouplingError, DynamicChain,
    IkGoal, Jacobian, JointKind, JointLimits, JointSource, Joints, LinkInertia, Mat3, Mat4,
    NumericConfig, Pose, Real, Vec3,
};
use common::Rng;

fn mimic<T: Real>(leader: u8, k: f64, b: f64) -> JointSource<T> {
    JointSource::Mimic {
        leader,
        multiplier: T::of_f64(k),
        offset: T::of_f64(b),
    }
}

/// A 4-joint arm (base yaw, shoulder, elbow, wrist) whose wrist mimics the elbow with
/// multiplier −1 and offset 0.1: a parallelogram-style coupling that keeps the tool's
/// pitch. The wrist's range ±1 narrows the elbow's to [−0.9, 1.1].
fn arm4<T: Real>() -> CoupledChain<T, 4, 3> {
    let l = |a: f64| JointLimits::new(T::of_f64(-a), T::of_f64(a), T::of_f64(2.0));
    let t = |x: f64, y: f64, z: f64| Pose::from_translation(Vec3::new(x, y, z).map(T::of_f64));
    let mut b = ChainBuilder::<T, 4>::new();
    b.joint(JointKind::Revolute, &Vec3::z(), l(2.5))
        .fixed(&t(0.0, 0.0, 0.2))
        .joint(JointKind::Revolute, &Vec3::y(), l(2.5))
        .fixed(&t(0.3, 0.0, 0.0))
        .joint(JointKind::Revolute, &Vec3::y(), l(2.5))
        .fixed(&t(0.25, 0.0, 0.0))
        .joint(JointKind::Revolute, &Vec3::y(), l(1.0))
        .fixed(&t(0.08, 0.0, 0.02));
    let coupling = Coupling::new(&[
        JointSource::Independent,
        JointSource::Independent,
        JointSource::Independent,
        mimic(2, -1.0, 0.1),
    ])
    .unwrap();
    CoupledChain::new(b.build().unwrap(), coupling).unwrap()
}

/// A 7-joint arm with a prismatic joint, whose fourth joint mimics the third
/// (multiplier 0.5, offset −0.2): six coordinates, so whole poses are reachable.
fn arm7<T: Real>() -> CoupledChain<T, 7, 6> {
    let l = |a: f64| JointLimits::new(T::of_f64(-a), T::of_f64(a), T::of_f64(2.0));
    let t = |x: f64, y: f64, z: f64| Pose::from_translation(Vec3::new(x, y, z).map(T::of_f64));
    let tilt = Pose::from_xyz_rpy([0.0, 0.05, 0.1], [0.3, 0.0, 0.2]);
    let tilt = Pose::new(
        tilt.rotation.map(T::of_f64),
        tilt.translation.map(T::of_f64),
    );
    let mut b = ChainBuilder::<T, 7>::new();
    b.joint(JointKind::Revolute, &Vec3::z(), l(3.0))
        .fixed(&t(0.0, 0.0, 0.15))
        .joint(JointKind::Revolute, &Vec3::y(), l(3.0))
        .fixed(&t(0.35, 0.0, 0.0))
        .joint(JointKind::Revolute, &Vec3::y(), l(3.0))
        .fixed(&t(0.05, 0.0, 0.0))
        .joint(JointKind::Revolute, &Vec3::y(), l(1.2))
        .fixed(&t(0.3, 0.0, 0.0))
        .joint(JointKind::Prismatic, &Vec3::x(), l(0.1))
        .fixed(&tilt)
        .joint(JointKind::Revolute, &Vec3::z(), l(3.0))
        .fixed(&t(0.0, 0.0, 0.08))
        .joint(JointKind::Revolute, &Vec3::x(), l(3.0))
        .fixed(&t(0.05, 0.0, 0.0));
    let coupling = Coupling::new(&[
        JointSource::Independent,
        JointSource::Independent,
        JointSource::Independent,
        mimic(2, 0.5, -0.2),
        JointSource::Independent,
        JointSource::Independent,
        JointSource::Independent,
    ])
    .unwrap();
    CoupledChain::new(b.build().unwrap(), coupling).unwrap()
}

/// Coordinates drawn within `arm`'s coordinate limits, 5 % in from each bound.
fn random_x<T: Real, const M: usize, const N: usize>(
    rng: &mut Rng,
    arm: &CoupledChain<T, M, N>,
) -> Joints<T, N> {
    Joints::from_fn(|i, _| {
        let l = &arm.limits()[i];
        let (lo, hi) = (l.lower.as_f64(), l.upper.as_f64());
        let m = 0.05 * (hi - lo);
        T::of_f64(rng.range(lo + m, hi - m))
    })
}

fn homogeneous<T: Real>(g: &Pose<T>) -> Mat4<f64> {
    g.to_homogeneous().map(Real::as_f64)
}

/// The twist `(v, ω)` of a 4×4 matrix `[ω̂ v; 0 0]`.
fn vee(a: &Mat4<f64>) -> [f64; 6] {
    [
        a[(0, 3)],
        a[(1, 3)],
        a[(2, 3)],
        a[(2, 1)],
        a[(0, 2)],
        a[(1, 0)],
    ]
}

#[test]
fn mimics_of_mimics_resolve_to_their_root_coordinate() {
    // Joint 1 follows joint 2, which follows the later joint 3 (independent).
    let c = Coupling::<f64, 4, 2>::new(&[
        JointSource::Independent,
        mimic(2, 2.0, 0.1),
        mimic(3, -1.0, 0.3),
        JointSource::Independent,
    ])
    .unwrap();
    assert_eq!(c.coordinate_joints(), &[0, 3]);
    let q = c.joint_positions(&Joints::<f64, 2>::new(0.7, 0.4));
    // q2 = −0.4 + 0.3 = −0.1; q1 = 2 q2 + 0.1 = −0.1.
    let want = [0.7, -0.1, -0.1, 0.4];
    for (a, b) in q.iter().zip(want) {
        assert!((a - b).abs() < 1e-15, "{q}");
    }
    let d = c.drives()[1];
    assert_eq!((d.coordinate, d.multiplier), (1, -2.0));
    assert!((d.offset - 0.7).abs() < 1e-15);
    // C: the multipliers at (joint, coordinate).
    let m = c.matrix();
    assert_eq!(
        m,
        SMatrix::<f64, 4, 2>::new(1.0, 0.0, 0.0, -2.0, 0.0, -1.0, 0.0, 1.0)
    );
}

#[test]
fn invalid_couplings_are_refused_naming_the_joint() {
    let ind = JointSource::<f64>::Independent;
    assert_eq!(
        Coupling::<f64, 3, 1>::new(&[ind, mimic(2, 1.0, 0.0), mimic(1, 1.0, 0.0)]),
        Err(CouplingError::Cycle { joint: 1 })
    );
    assert_eq!(
        Coupling::<f64, 2, 1>::new(&[ind, mimic(1, 1.0, 0.0)]),
        Err(CouplingError::Cycle { joint: 1 })
    );
    assert_eq!(
        Coupling::<f64, 2, 1>::new(&[ind, mimic(5, 1.0, 0.0)]),
        Err(CouplingError::LeaderOutOfRange { joint: 1 })
    );
    assert_eq!(
        Coupling::<f64, 2, 1>::new(&[ind, mimic(0, 0.0, 0.0)]),
        Err(CouplingError::ZeroMultiplier { joint: 1 })
    );
    assert_eq!(
        Coupling::<f64, 2, 1>::new(&[ind, mimic(0, f64::NAN, 0.0)]),
        Err(CouplingError::NonFinite { joint: 1 })
    );
    assert_eq!(
        Coupling::<f64, 2, 2>::new(&[ind, mimic(0, 1.0, 0.0)]),
        Err(CouplingError::CoordinateCount { found: 1 })
    );
}

#[test]
fn coordinate_limits_intersect_the_mapped_ranges() {
    let arm = arm4::<f64>();
    // Elbow [−2.5, 2.5] ∩ (wrist [−1, 1] − 0.1)/(−1) = [−0.9, 1.1].
    let l = arm.limits()[2];
    assert!(
        (l.lower + 0.9).abs() < 1e-15 && (l.upper - 1.1).abs() < 1e-15,
        "{l:?}"
    );
    assert_eq!(arm.limits()[0].lower, -2.5);
    // k = 0.5: the mimic's rate limit 2 allows 4 on the coordinate; the leader's 2 wins.
    assert_eq!(arm7::<f64>().limits()[2].velocity, 2.0);
    let c = Coupling::<f64, 2, 1>::new(&[JointSource::Independent, mimic(0, -4.0, 0.0)]).unwrap();
    let lim = c
        .coordinate_limits(&[JointLimits::new(-1.0, 1.0, 2.0); 2])
        .unwrap();
    assert_eq!(
        (lim[0].lower, lim[0].upper, lim[0].velocity),
        (-0.25, 0.25, 0.5)
    );
    // A mimic range that misses the leader's entirely.
    let far = Coupling::<f64, 2, 1>::new(&[JointSource::Independent, mimic(0, 1.0, 5.0)]).unwrap();
    assert_eq!(
        far.coordinate_limits(&[JointLimits::new(-1.0, 1.0, 2.0); 2]),
        Err(CouplingError::EmptyRange { joint: 1 })
    );
}

#[test]
fn fk_in_coordinates_is_the_full_chain_at_the_expanded_joints() {
    let arm = arm7::<f64>();
    let mut rng = Rng(0x5EED_0001);
    for _ in 0..200 {
        let x = random_x(&mut rng, &arm);
        let q = arm.joint_positions(&x);
        // The mimic joint by hand: 0.5 x2 − 0.2; the others are the coordinates.
        let by_hand = [x[0], x[1], x[2], 0.5 * x[2] - 0.2, x[3], x[4], x[5]];
        assert!(q.iter().zip(by_hand).all(|(a, b)| (a - b).abs() < 1e-15));
        // Against the body form of the product of exponentials at those joints.
        let g = arm.fk(&x);
        let want = arm.chain().fk_body(&Joints::from_column_slice(&by_hand));
        let err = (g.to_homogeneous() - want.to_homogeneous()).amax();
        assert!(err < 1e-12, "{err}");
        assert_eq!(arm.kinematics(&x).pose, g);
    }
}

/// Central differences of the pose in each coordinate: `(g⁻¹ ∂g)^∨` and `(∂g g⁻¹)^∨`.
fn fd_jacobians<T: Real, const M: usize, const N: usize>(
    arm: &CoupledChain<T, M, N>,
    x: &Joints<T, N>,
    h: f64,
) -> (SMatrix<f64, 6, N>, SMatrix<f64, 6, N>) {
    let g = homogeneous(&arm.fk(x));
    let gi = g.try_inverse().unwrap();
    let mut jb = SMatrix::<f64, 6, N>::zeros();
    let mut js = SMatrix::<f64, 6, N>::zeros();
    for i in 0..N {
        let (mut xp, mut xm) = (*x, *x);
        xp[i] += T::of_f64(h);
        xm[i] -= T::of_f64(h);
        let d = (homogeneous(&arm.fk(&xp)) - homogeneous(&arm.fk(&xm))) / (2.0 * h);
        for (r, v) in vee(&(gi * d)).into_iter().enumerate() {
            jb[(r, i)] = v;
        }
        for (r, v) in vee(&(d * gi)).into_iter().enumerate() {
            js[(r, i)] = v;
        }
    }
    (jb, js)
}

fn check_jacobians<T: Real, const M: usize, const N: usize>(
    arm: &CoupledChain<T, M, N>,
    seed: u64,
    h: f64,
    tol: f64,
) {
    let mut rng = Rng(seed);
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        let x = random_x(&mut rng, arm);
        let k = arm.kinematics(&x);
        let (jb, js) = fd_jacobians(arm, &x, h);
        let eb = (k.jacobian_body.map(Real::as_f64) - jb).amax();
        let es = (k.jacobian_space.map(Real::as_f64) - js).amax();
        worst = worst.max(eb).max(es);
        assert!(eb < tol && es < tol, "body {eb:e}, space {es:e} at {x}");
        // The separate passes agree with the combined one.
        let jb2: Jacobian<T, N> = arm.jacobian_body(&x);
        let js2: Jacobian<T, N> = arm.jacobian_space(&x);
        assert!((jb2 - k.jacobian_body).map(Real::as_f64).amax() < tol);
        assert!((js2 - k.jacobian_space).map(Real::as_f64).amax() < tol);
    }
    assert!(worst > 0.0);
}

#[test]
fn coordinate_jacobians_match_finite_differences_f64() {
    check_jacobians(&arm4::<f64>(), 0x5EED_0002, 1e-6, 1e-8);
    check_jacobians(&arm7::<f64>(), 0x5EED_0003, 1e-6, 1e-8);
}

#[test]
fn coordinate_jacobians_match_finite_differences_f32() {
    check_jacobians(&arm4::<f32>(), 0x5EED_0004, 1e-2, 2e-3);
    check_jacobians(&arm7::<f32>(), 0x5EED_0005, 1e-2, 2e-3);
}

#[test]
fn the_coupled_wrist_keeps_the_tool_pitch() {
    // Parallelogram: shoulder + elbow + wrist pitch = shoulder + 0.1, whatever the elbow.
    let arm = arm4::<f64>();
    let pitch = |x: Joints<f64, 3>| {
        let r = arm.fk(&x).rotation;
        // The tool's x axis in the arm's vertical plane (yaw 0).
        (-r[(2, 0)]).atan2(r[(0, 0)])
    };
    let a = pitch(Joints::<f64, 3>::new(0.0, 0.3, -0.5));
    let b = pitch(Joints::<f64, 3>::new(0.0, 0.3, 0.8));
    assert!((a - b).abs() < 1e-12, "{a} {b}");
    assert!((a - 0.4).abs() < 1e-12, "{a}");
}

/// `arm7` with random physical link inertias, no gravity or standard gravity.
fn dynamics(rng: &mut Rng, gravity: bool) -> CoupledDynamics<f64, 7, 6> {
    let arm = arm7::<f64>();
    let links: [LinkInertia<f64>; 7] = core::array::from_fn(|_| {
        let m = rng.range(0.2, 3.0);
        let (a, b) = (rng.range(0.03, 0.05), rng.range(0.03, 0.05));
        let i = Mat3::from_diagonal(&Vec3::new(a, b, rng.range(0.6, 1.0) * (a + b)));
        LinkInertia::new(m, rng.vec3(0.3), i).unwrap()
    });
    let mut d = DynamicChain::from_base_inertias(*arm.chain(), &links).unwrap();
    if !gravity {
        d = d.with_gravity(Vec3::zeros()).unwrap();
    }
    CoupledDynamics::new(d, *arm.coupling())
}

#[test]
fn the_coordinate_mass_matrix_is_ct_m_c_and_positive_definite() {
    let mut rng = Rng(0x5EED_0006);
    let arm = arm7::<f64>();
    for _ in 0..50 {
        let d = dynamics(&mut rng, false);
        let x = random_x(&mut rng, &arm);
        let m = d.mass_matrix(&x);
        assert!((m - m.transpose()).amax() < 1e-12);
        assert!(m.symmetric_eigenvalues().min() > 0.0);
        // Independently: Cᵀ M_q C with C as a matrix, M_q from the full chain's RNEA
        // columns (q̈ = e_j, no velocity, no gravity).
        let q = arm.joint_positions(&x);
        let full = d.dynamics();
        let mq = SMatrix::<f64, 7, 7>::from_fn(|i, j| {
            let mut e = Joints::<f64, 7>::zeros();
            e[j] = 1.0;
            full.inverse_dynamics(&q, &Joints::zeros(), &e, None)[i]
        });
        let c = d.coupling().matrix();
        let want = c.transpose() * mq * c;
        assert!((m - want).amax() < 1e-10 * (1.0 + want.amax()));
        // And the kinetic energy: ½ ẋᵀ M_x ẋ = ½ (C ẋ)ᵀ M_q (C ẋ).
        let xd = rng.joints::<6>(2.0);
        let qd = d.coupling().joint_rates(&xd);
        let (ex, eq) = ((xd.transpose() * m * xd)[0], (qd.transpose() * mq * qd)[0]);
        assert!((ex - eq).abs() < 1e-10 * (1.0 + eq.abs()), "{ex} {eq}");
    }
}

#[test]
fn inverse_dynamics_is_m_xdd_plus_h_and_forward_dynamics_inverts_it() {
    let mut rng = Rng(0x5EED_0007);
    let arm = arm7::<f64>();
    for _ in 0..50 {
        let d = dynamics(&mut rng, true);
        let x = random_x(&mut rng, &arm);
        let (xd, xdd) = (rng.joints::<6>(2.0), rng.joints::<6>(5.0));
        let tau = d.inverse_dynamics(&x, &xd, &xdd, None);
        let h = d.inverse_dynamics(&x, &xd, &Joints::zeros(), None);
        let want = d.mass_matrix(&x) * xdd + h;
        assert!((tau - want).amax() < 1e-9 * (1.0 + tau.amax()));
        // h = C(x, ẋ) ẋ + g(x).
        let h2 = d.coriolis_torques(&x, &xd) + d.gravity_torques(&x);
        assert!((h - h2).amax() < 1e-9 * (1.0 + h.amax()));
        let back = d.forward_dynamics(&x, &xd, &tau, None).unwrap();
        assert!(
            (back - xdd).amax() < 1e-8 * (1.0 + xdd.amax()),
            "{back} {xdd}"
        );
        // Virtual work: the coordinates' torques do the work of the joints' torques.
        let q = arm.joint_positions(&x);
        let full = d.dynamics().inverse_dynamics(
            &q,
            &d.coupling().joint_rates(&xd),
            &d.coupling().joint_rates(&xdd),
            None,
        );
        let (px, pq) = (tau.dot(&xd), full.dot(&d.coupling().joint_rates(&xd)));
        assert!((px - pq).abs() < 1e-9 * (1.0 + pq.abs()));
    }
}

fn ik_cfg() -> NumericConfig<f64> {
    let mut cfg = NumericConfig::default();
    cfg.restarts = 40;
    cfg
}

fn within_joint_limits<const M: usize>(chain: &Chain<f64, M>, q: &Joints<f64, M>) -> bool {
    q.iter()
        .zip(chain.limits())
        .all(|(x, l)| *x >= l.lower - 1e-12 && *x <= l.upper + 1e-12)
}

#[test]
fn ik_in_coordinates_converges_on_every_reachable_pose() {
    let arm = arm7::<f64>();
    let mut rng = Rng(0x5EED_0008);
    let cfg = ik_cfg();
    for case in 0..120 {
        let x = random_x(&mut rng, &arm);
        let target = arm.fk(&x);
        let s = arm.solve_numeric(&target, &[], &cfg).unwrap();
        assert!(s.converged, "case {case}: {s:?}");
        // The joints the solution stands for meet the pose and their own limits.
        let q = arm.joint_positions(&s.q);
        let (p, o) = arm.chain().fk(&q).error_to(&target);
        assert!(p < 1e-8 && o < 1e-8, "case {case}: {p:e} {o:e}");
        assert!(within_joint_limits(arm.chain(), &q), "case {case}: {q}");
        assert!((q[3] - (0.5 * q[2] - 0.2)).abs() < 1e-15);
    }
}

#[test]
fn position_ik_in_coordinates_converges_on_every_reachable_point() {
    let arm = arm4::<f64>();
    let mut rng = Rng(0x5EED_0009);
    let cfg = ik_cfg();
    for case in 0..120 {
        let x = random_x(&mut rng, &arm);
        let p = arm.fk(&x).translation;
        let s = arm.solve_weighted(&IkGoal::position(p), &[], &cfg).unwrap();
        assert!(s.converged, "case {case}: {s:?}");
        let q = arm.joint_positions(&s.q);
        assert!((arm.chain().fk(&q).translation - p).norm() < 1e-8);
        assert!(within_joint_limits(arm.chain(), &q), "case {case}: {q}");
        assert!((q[3] - (0.1 - q[2])).abs() < 1e-15);
    }
}

#[test]
fn a_coordinate_wraps_by_whole_turns_only_with_whole_multipliers() {
    use chasles_core::IkModel;
    // arm4: the elbow drives the wrist with k = −1 (a turn of the elbow turns the wrist
    // back by one: the same pose); arm7: the third joint drives the fourth with k = 0.5.
    let a4 = arm4::<f64>();
    assert!((0..3).all(|i| a4.turns_modulo_2pi(i)));
    let a7 = arm7::<f64>();
    assert!(!a7.turns_modulo_2pi(2));
    assert!(a7.turns_modulo_2pi(1));
    // The prismatic coordinate never wraps.
    assert!(!a7.turns_modulo_2pi(3));
    assert!(!a7.turns_modulo_2pi(6));
    let x = Joints::<f64, 3>::new(0.2, 0.3, 0.4);
    let mut turned = x;
    turned[2] += core::f64::consts::TAU;
    let err = (a4.fk(&x).to_homogeneous() - a4.fk(&turned).to_homogeneous()).amax();
    assert!(err < 1e-12);
}
