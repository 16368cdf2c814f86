//! Property tests of the kinematics identities over random chains of 1..=8 joints,
//! mixed revolute/prismatic, at random configurations, in f64 and f32.

mod common;

use chasles_core::{so3, statics, twist, Chain, Joints, Mat3, Mat4, Pose, Twist, Vec3, Wrench};
use common::{chain_spec, rotation, unit, ChainSpec};
use proptest::prelude::*;

fn cfg() -> ProptestConfig {
    ProptestConfig {
        cases: 2000,
        ..ProptestConfig::default()
    }
}

fn hom(g: &Pose<f64>) -> Mat4<f64> {
    g.to_homogeneous()
}

/// `J^s = Ad_g J^b`, with J^b both from the one-pass `kinematics` and from the
/// independent backward pass over body screws; space and body FK agree.
fn identities<const N: usize>(spec: &ChainSpec) -> Result<(), TestCaseError> {
    let chain: Chain<f64, N> = spec.chain();
    let q = spec.q::<f64, N>();
    let k = chain.kinematics(&q);
    let jb_backward = chain.jacobian_body(&q);
    let js_alone = chain.jacobian_space(&q);
    let ad = k.pose.adjoint();
    prop_assert!((ad * jb_backward - k.jacobian_space).amax() < 1e-12);
    prop_assert!((k.jacobian_body - jb_backward).amax() < 1e-12);
    prop_assert!((js_alone - k.jacobian_space).amax() == 0.0);
    prop_assert!(chain.fk(&q).max_abs_diff(&chain.fk_body(&q)) < 1e-12);
    prop_assert!(chain.fk(&q).max_abs_diff(&k.pose) == 0.0);
    Ok(())
}

/// Every Jacobian column against central finite differences of FK:
/// `J^s_i = (∂g/∂θ_i g⁻¹)^∨`, `J^b_i = (g⁻¹ ∂g/∂θ_i)^∨`, and the base-frame Jacobian's
/// linear rows against the tool origin's velocity.
fn finite_differences<const N: usize>(spec: &ChainSpec) -> Result<(), TestCaseError> {
    let chain: Chain<f64, N> = spec.chain();
    let q = spec.q::<f64, N>();
    let k = chain.kinematics(&q);
    let jbase = k.jacobian_world_aligned();
    let g = hom(&k.pose);
    let ginv = hom(&k.pose.inverse());
    let h = 1e-6;
    for i in 0..N {
        let mut qp = q;
        let mut qm = q;
        qp[i] += h;
        qm[i] -= h;
        let dg = (hom(&chain.fk(&qp)) - hom(&chain.fk(&qm))) / (2.0 * h);
        let vs = twist::vee(&(dg * ginv));
        let vb = twist::vee(&(ginv * dg));
        let col_s = Twist::from_vector(k.jacobian_space.column(i).into_owned());
        let col_b = Twist::from_vector(k.jacobian_body.column(i).into_owned());
        prop_assert!((vs - col_s).amax() < 1e-7, "J^s col {i}: {vs} vs {col_s}");
        prop_assert!((vb - col_b).amax() < 1e-7, "J^b col {i}: {vb} vs {col_b}");
        let pdot = dg.fixed_view::<3, 1>(0, 3).into_owned();
        for r in 0..3 {
            prop_assert!((jbase[(r, i)] - pdot[r]).abs() < 1e-7);
            prop_assert!((jbase[(r + 3, i)] - col_s[r + 3]).abs() < 1e-12);
        }
        // blockdiag(R, R) J^b is the same matrix.
        let r = k.pose.rotation;
        let lin = r * Vec3::new(col_b[0], col_b[1], col_b[2]);
        prop_assert!((lin - Vec3::new(jbase[(0, i)], jbase[(1, i)], jbase[(2, i)])).amax() < 1e-12);
        let _ = g;
    }
    Ok(())
}

/// Statics: `τ · θ̇ = F · V` in body and spatial form, with `F^s = Ad_{g⁻¹}ᵀ F^b`.
fn virtual_work<const N: usize>(spec: &ChainSpec, f: &[f64; 6]) -> Result<(), TestCaseError> {
    let chain: Chain<f64, N> = spec.chain();
    let q = spec.q::<f64, N>();
    let qd = Joints::<f64, N>::from_fn(|i, _| (i as f64 * 0.37 + 0.1).sin());
    let k = chain.kinematics(&q);
    let fb = Wrench::from_vector(chasles_core::nalgebra::Vector6::from_column_slice(f));
    let tau_b = statics::joint_torques(&k.jacobian_body, &fb);
    let vb = Twist::from_vector(k.jacobian_body * qd);
    prop_assert!((tau_b.dot(&qd) - fb.power(&vb)).abs() < 1e-10);
    let fs = k.pose.act(&fb);
    let tau_s = statics::joint_torques(&k.jacobian_space, &fs);
    prop_assert!((tau_s - tau_b).amax() < 1e-10);
    let vs = Twist::from_vector(k.jacobian_space * qd);
    prop_assert!((fs.power(&vs) - fb.power(&vb)).abs() < 1e-10);
    Ok(())
}

/// Point velocity on the tool against a finite difference of `g(θ + θ̇ t) p`.
fn point_velocity<const N: usize>(spec: &ChainSpec) -> Result<(), TestCaseError> {
    let chain: Chain<f64, N> = spec.chain();
    let q = spec.q::<f64, N>();
    let qd = Joints::<f64, N>::from_fn(|i, _| (i as f64 * 1.3 + 0.4).cos());
    let p = Vec3::new(0.1, -0.2, 0.3);
    let v = chain.point_velocity(&q, &qd, &p);
    let h = 1e-6;
    let fd = (chain.fk(&(q + qd * h)).transform_point(&p)
        - chain.fk(&(q - qd * h)).transform_point(&p))
        / (2.0 * h);
    prop_assert!((v - fd).amax() < 1e-7);
    Ok(())
}

/// The same identities hold in f32 to f32 precision, and f32 FK tracks f64 FK.
fn single_precision<const N: usize>(spec: &ChainSpec) -> Result<(), TestCaseError> {
    let c32: Chain<f32, N> = spec.chain();
    let c64: Chain<f64, N> = spec.chain();
    let q32 = spec.q::<f32, N>();
    let k = c32.kinematics(&q32);
    let scale = 1.0 + k.jacobian_space.amax();
    prop_assert!(
        (k.pose.adjoint() * c32.jacobian_body(&q32) - k.jacobian_space).amax() < 2e-5 * scale
    );
    prop_assert!(c32.fk(&q32).max_abs_diff(&c32.fk_body(&q32)) < 2e-5 * scale);
    let p64 = c64.fk(&spec.q::<f64, N>());
    let p32: Pose<f64> = k.pose.cast();
    prop_assert!(p32.max_abs_diff(&p64) < 2e-5 * f64::from(scale));
    Ok(())
}

/// Singular values: σ² are the eigenvalues of J Jᵀ; Yoshikawa is their product.
fn singular_values<const N: usize>(spec: &ChainSpec) -> Result<(), TestCaseError> {
    let chain: Chain<f64, N> = spec.chain();
    let j = chain.jacobian_space(&spec.q::<f64, N>());
    let m = chasles_core::Manipulability::of(&j);
    let sv = m.singular_values.as_slice();
    prop_assert_eq!(sv.len(), N.min(6));
    prop_assert!(sv.windows(2).all(|w| w[0] >= w[1]));
    let jjt = j * j.transpose();
    let mut eig: Vec<f64> = jjt.symmetric_eigenvalues().iter().copied().collect();
    eig.sort_by(|a, b| b.partial_cmp(a).unwrap());
    let top = eig[0].max(1e-300);
    for (s, e) in sv.iter().zip(eig.iter()) {
        prop_assert!((s * s - e).abs() < 1e-10 * top, "σ² {} vs λ {}", s * s, e);
    }
    if N >= 6 {
        prop_assert!((m.yoshikawa - jjt.determinant().max(0.0).sqrt()).abs() < 1e-8 * top.powi(3));
    }
    prop_assert!((m.inverse_condition - sv[sv.len() - 1] / sv[0]).abs() < 1e-15);
    Ok(())
}

proptest! {
    #![proptest_config(cfg())]

    #[test]
    fn jacobian_identities_and_fk_forms(spec in chain_spec()) {
        with_n!(spec.joints.len(), identities, &spec)?;
    }

    #[test]
    fn jacobians_match_finite_differences(spec in chain_spec()) {
        with_n!(spec.joints.len(), finite_differences, &spec)?;
    }

    #[test]
    fn statics_match_virtual_work(spec in chain_spec(), f in prop::array::uniform6(-5.0..5.0f64)) {
        with_n!(spec.joints.len(), virtual_work, &spec, &f)?;
    }

    #[test]
    fn point_velocity_matches_finite_difference(spec in chain_spec()) {
        with_n!(spec.joints.len(), point_velocity, &spec)?;
    }

    #[test]
    fn f32_tracks_f64(spec in chain_spec()) {
        with_n!(spec.joints.len(), single_precision, &spec)?;
    }

    #[test]
    fn singular_values_match_eigenvalues(spec in chain_spec()) {
        with_n!(spec.joints.len(), singular_values, &spec)?;
    }

    #[test]
    fn adjoint_is_a_homomorphism(
        a in (0.0..1.0f64, 0.0..1.0f64, 0.0..3.2f64), pa in prop::array::uniform3(-2.0..2.0f64),
        b in (0.0..1.0f64, 0.0..1.0f64, 0.0..3.2f64), pb in prop::array::uniform3(-2.0..2.0f64),
        xi in prop::array::uniform6(-1.0..1.0f64),
    ) {
        let g = Pose::new(rotation(a.0, a.1, a.2), Vec3::from(pa));
        let h = Pose::new(rotation(b.0, b.1, b.2), Vec3::from(pb));
        prop_assert!(((g * h).adjoint() - g.adjoint() * h.adjoint()).amax() < 1e-12);
        prop_assert!((g.adjoint_inverse() * g.adjoint() - chasles_core::Mat6::identity()).amax() < 1e-12);
        let x = Twist::from_vector(chasles_core::nalgebra::Vector6::from_column_slice(&xi));
        prop_assert!((g.act(&x).to_vector() - g.adjoint() * x.to_vector()).amax() < 1e-12);
        prop_assert!((g.act_inv(&x).to_vector() - g.adjoint_inverse() * x.to_vector()).amax() < 1e-12);
        // Ad_g ξ̂ = g ξ̂ g⁻¹.
        let lhs = twist::hat(&g.act(&x));
        let rhs = g.to_homogeneous() * twist::hat(&x) * g.inverse().to_homogeneous();
        prop_assert!((lhs - rhs).amax() < 1e-12);
    }

    #[test]
    fn exp_log_round_trip(
        u in 0.0..1.0f64, v in 0.0..1.0f64, angle in 0.0..std::f64::consts::PI,
        p in prop::array::uniform3(-3.0..3.0f64),
    ) {
        let g = Pose::new(rotation(u, v, angle), Vec3::from(p));
        let xi = twist::log(&g);
        prop_assert!(twist::exp(&xi).max_abs_diff(&g) < 1e-12);
        // log ∘ exp on the principal branch.
        prop_assert!((twist::log(&twist::exp(&xi)) - xi).amax() < 1e-9 * (1.0 + xi.amax()));
        // The screw of the twist gives back the twist.
        let s = chasles_core::ScrewMotion::from_twist(&xi);
        prop_assert!((s.to_twist() - xi).amax() < 1e-12 * (1.0 + xi.amax()));
    }

    #[test]
    fn exp_log_near_pi(u in 0.0..1.0f64, v in 0.0..1.0f64, e in 0.0..1e-5f64, p in prop::array::uniform3(-3.0..3.0f64)) {
        for angle in [std::f64::consts::PI - e, std::f64::consts::PI, std::f64::consts::PI - e * e] {
            let r = rotation(u, v, angle);
            let g = Pose::new(r, Vec3::from(p));
            prop_assert!(twist::exp(&twist::log(&g)).max_abs_diff(&g) < 1e-12);
            let phi = so3::log(&r);
            prop_assert!((phi.norm() - angle).abs() < 1e-12);
            prop_assert!((so3::exp(&phi) - r).amax() < 1e-12);
        }
    }

    #[test]
    fn exp_log_near_zero(u in 0.0..1.0f64, v in 0.0..1.0f64, angle in 0.0..1e-3f64, p in prop::array::uniform3(-3.0..3.0f64)) {
        let g = Pose::new(rotation(u, v, angle), Vec3::from(p));
        let xi = twist::log(&g);
        let err = twist::exp(&xi).max_abs_diff(&g);
    prop_assert!(err < 1e-14, "err {err:e}");
        prop_assert!((so3::log(&g.rotation).norm() - angle).abs() < 1e-15);
    }

    #[test]
    fn joint_exp_matches_general_exp(u in 0.0..1.0f64, v in 0.0..1.0f64, q in prop::array::uniform3(-1.0..1.0f64),
                                    pitch in -0.5..0.5f64, theta in -6.0..6.0f64) {
        let w = unit(u, v);
        let xi = Twist::from_parts(&(-w.cross(&Vec3::from(q)) + w * pitch), &w);
        prop_assert!(twist::exp_joint(&xi, theta).max_abs_diff(&twist::exp(&(xi * theta))) < 1e-12);
        // Matrix exponential by its series as an independent oracle.
        let m = twist::hat(&(xi * theta));
        let mut term = Mat4::<f64>::identity();
        let mut sum = Mat4::<f64>::identity();
        for k in 1..60 {
            term = term * m / k as f64;
            sum += term;
        }
        prop_assert!((sum - twist::exp_joint(&xi, theta).to_homogeneous()).amax() < 1e-9);
    }

    #[test]
    fn rpy_and_zyz_round_trip(u in 0.0..1.0f64, v in 0.0..1.0f64, angle in 0.0..std::f64::consts::PI) {
        let r: Mat3<f64> = rotation(u, v, angle);
        let (ro, pi, ya) = so3::to_rpy(&r);
        prop_assert!((so3::from_rpy(ro, pi, ya) - r).amax() < 1e-12);
        let (a, b, c) = so3::to_zyz(&r);
        prop_assert!((so3::from_zyz(a, b, c) - r).amax() < 1e-12);
    }
}

#[test]
fn log_at_exactly_pi_about_each_axis() {
    for axis in [
        Vec3::x(),
        Vec3::y(),
        Vec3::z(),
        Vec3::new(1.0, 1.0, 0.0).normalize(),
    ] {
        let r = so3::exp(&(axis * std::f64::consts::PI));
        let phi = so3::log(&r);
        assert!((phi.norm() - std::f64::consts::PI).abs() < 1e-15);
        assert!((so3::exp(&phi) - r).amax() < 1e-15);
    }
    assert_eq!(so3::log(&Mat3::<f64>::identity()), Vec3::zeros());
}
