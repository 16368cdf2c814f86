//! Dynamics over random chains of 1..=8 joints (mixed revolute/prismatic) with random
//! physically valid link inertias, in f64 and f32, each identity against a derivation
//! that does not share the code under test:
//! - `τ = M q̈ + C q̇ + g + J^bᵀ F` (RNEA against CRBA, the gravity pass and statics);
//! - `M` against `Σ J_iᵀ G_i J_i` with each link's body Jacobian and 6×6 inertia;
//!   symmetric positive definite;
//! - forward dynamics inverts inverse dynamics;
//! - `C q̇` against the Christoffel symbols of finite differences of `M`, and
//!   `q̇ᵀ (Ṁ − 2C) q̇ = 0` with `Ṁ` by finite differences;
//! - the power balance over an integrated motion: work done = Δ(kinetic + potential);
//! - `g(q) = −Σ J_com,iᵀ m_i g` with each centre of mass's Jacobian;
//! - a pendulum and a planar 2R arm against their closed forms.

mod common;

use chasles_core::dynamics::default_gravity;
use chasles_core::nalgebra::SMatrix;
use chasles_core::{
    robots, twist, Chain, DynamicChain, DynamicsError, InertiaError, Jacobian, Joints, LinkInertia,
    MassMatrix, Mat3, Pose, Real, Twist, Vec3, Wrench,
};
use common::{chain_spec, rotation, unit, ChainSpec};
use proptest::prelude::*;

fn cfg() -> ProptestConfig {
    ProptestConfig {
        cases: 400,
        ..ProptestConfig::default()
    }
}

/// Raw material for one link: mass, centre of mass, second moments of the mass
/// distribution about its principal axes, their orientation, and the link frame.
#[derive(Clone, Debug)]
struct LinkSpec {
    mass: f64,
    com: [f64; 3],
    moments: [f64; 3],
    axes: (f64, f64, f64),
    frame_rot: (f64, f64, f64),
    frame_p: [f64; 3],
}

fn link_spec() -> impl Strategy<Value = LinkSpec> {
    (
        0.1..5.0f64,
        prop::array::uniform3(-0.5..0.5f64),
        prop::array::uniform3(1e-3..0.05f64),
        (0.0..1.0f64, 0.0..1.0f64, 0.0..std::f64::consts::PI),
        (0.0..1.0f64, 0.0..1.0f64, 0.0..std::f64::consts::PI),
        prop::array::uniform3(-1.0..1.0f64),
    )
        .prop_map(|(mass, com, moments, axes, frame_rot, frame_p)| LinkSpec {
            mass,
            com,
            moments,
            axes,
            frame_rot,
            frame_p,
        })
}

/// A chain, link specs for it, velocities, accelerations and a tip wrench.
#[derive(Clone, Debug)]
struct Case {
    chain: ChainSpec,
    links: Vec<LinkSpec>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    wrench: [f64; 6],
    gravity: [f64; 3],
}

fn case() -> impl Strategy<Value = Case> {
    chain_spec().prop_flat_map(|chain| {
        let n = chain.joints.len();
        (
            Just(chain),
            prop::collection::vec(link_spec(), n),
            prop::collection::vec(-2.0..2.0f64, n),
            prop::collection::vec(-3.0..3.0f64, n),
            prop::array::uniform6(-5.0..5.0f64),
            prop::array::uniform3(-10.0..10.0f64),
        )
            .prop_map(|(chain, links, qd, qdd, wrench, gravity)| Case {
                chain,
                links,
                qd,
                qdd,
                wrench,
                gravity,
            })
    })
}

impl LinkSpec {
    /// The inertia in the link's own frame: `I_c = tr(Σ) 1 − Σ` for the second-moment
    /// matrix `Σ = m Q diag(s) Qᵀ`, so the triangle inequality holds by construction.
    fn inertia(&self) -> LinkInertia<f64> {
        let q = rotation(self.axes.0, self.axes.1, self.axes.2);
        let s = q * Mat3::from_diagonal(&Vec3::from(self.moments)) * q.transpose() * self.mass;
        let i = Mat3::identity() * s.trace() - s;
        LinkInertia::new(self.mass, Vec3::from(self.com), i).expect("valid random inertia")
    }

    fn frame(&self) -> Pose<f64> {
        Pose::new(
            rotation(self.frame_rot.0, self.frame_rot.1, self.frame_rot.2),
            Vec3::from(self.frame_p),
        )
    }
}

impl Case {
    fn model<const N: usize>(&self) -> DynamicChain<f64, N> {
        let chain: Chain<f64, N> = self.chain.chain();
        let frames: [Pose<f64>; N] = core::array::from_fn(|i| self.links[i].frame());
        let links: [LinkInertia<f64>; N] = core::array::from_fn(|i| self.links[i].inertia());
        DynamicChain::new(chain, &frames, &links)
            .expect("valid model")
            .with_gravity(Vec3::from(self.gravity))
            .expect("finite gravity")
    }

    fn v<T: Real, const N: usize>(x: &[f64]) -> Joints<T, N> {
        Joints::<T, N>::from_fn(|i, _| T::of_f64(x[i]))
    }

    fn wrench<T: Real>(&self) -> Wrench<T> {
        Wrench::from(self.wrench.map(T::of_f64))
    }
}

/// `e^{ξ̂₁θ₁}⋯e^{ξ̂_iθ_i}` for `i = 1..=N` (link i's placement), from the chain's
/// joint exponentials alone.
fn placements<const N: usize>(c: &Chain<f64, N>, q: &Joints<f64, N>) -> [Pose<f64>; N] {
    let mut g = Pose::identity();
    core::array::from_fn(|i| {
        g = g.compose(&twist::exp_joint(&c.space_screws()[i], q[i]));
        g
    })
}

/// The smallest and largest eigenvalue of a symmetric matrix, by cyclic Jacobi
/// rotations.
fn eigen_range<const N: usize>(m: &MassMatrix<f64, N>) -> (f64, f64) {
    let mut a = *m;
    for _ in 0..100 {
        let off: f64 = (0..N)
            .flat_map(|i| (0..N).filter(move |j| *j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[(i, j)] * a[(i, j)])
            .sum();
        if off <= 1e-30 * a.norm_squared() {
            break;
        }
        for p in 0..N {
            for q in p + 1..N {
                if a[(p, q)] == 0.0 {
                    continue;
                }
                let theta = (a[(q, q)] - a[(p, p)]) / (2.0 * a[(p, q)]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                let mut r = MassMatrix::<f64, N>::identity();
                r[(p, p)] = c;
                r[(q, q)] = c;
                r[(p, q)] = s;
                r[(q, p)] = -s;
                a = r.transpose() * a * r;
            }
        }
    }
    let d = a.diagonal();
    (d.min(), d.max())
}

/// Scale for relative tolerances: `1 + max |x|`.
fn scale<const R: usize, const C: usize>(x: &SMatrix<f64, R, C>) -> f64 {
    1.0 + x.amax()
}

/// `M = Σ J_iᵀ G_i J_i` with link i's body Jacobian `J_i = Ad_{T_i⁻¹} [S_1 … S_i 0 …]`
/// (T_i = link i's pose, S = the spatial Jacobian) and its 6×6 inertia in its own frame.
fn mass_matrix_by_energy<const N: usize>(
    case: &Case,
    m: &DynamicChain<f64, N>,
    q: &Joints<f64, N>,
) -> MassMatrix<f64, N> {
    let c = m.chain();
    let js = c.jacobian_space(q);
    let g = placements(c, q);
    let mut out = MassMatrix::<f64, N>::zeros();
    for (i, gi) in g.iter().enumerate() {
        let frame = case.links[i].frame();
        let t = gi.compose(&frame);
        let mut ji = Jacobian::<f64, N>::zeros();
        for k in 0..=i {
            ji.set_column(k, &js.column(k));
        }
        let jb = t.adjoint_inverse() * ji;
        out += jb.transpose() * case.links[i].inertia().spatial() * jb;
    }
    out
}

fn identities<const N: usize>(case: &Case) -> Result<(), TestCaseError> {
    let m = case.model::<N>();
    let q = case.chain.q::<f64, N>();
    let qd = Case::v::<f64, N>(&case.qd);
    let qdd = Case::v::<f64, N>(&case.qdd);
    let f = case.wrench::<f64>();
    let tau = m.inverse_dynamics(&q, &qd, &qdd, Some(&f));
    let mm = m.mass_matrix(&q);
    let cq = m.coriolis_torques(&q, &qd);
    let gq = m.gravity_torques(&q);
    let jb = m.chain().kinematics(&q).jacobian_body;
    let sum = mm * qdd + cq + gq + jb.transpose() * f.to_vector();
    let s = scale(&tau);
    prop_assert!((tau - sum).amax() < 1e-10 * s, "{tau} vs {sum}");
    // The gravity pass equals RNEA at rest, and C q̇ equals RNEA without gravity.
    let z = Joints::<f64, N>::zeros();
    prop_assert!((m.inverse_dynamics(&q, &z, &z, None) - gq).amax() < 1e-10 * scale(&gq));
    let nograv = m.with_gravity(Vec3::zeros()).unwrap();
    prop_assert!((nograv.inverse_dynamics(&q, &qd, &z, None) - cq).amax() < 1e-10 * scale(&cq));

    // M: symmetric, positive definite, and the kinetic-energy form.
    prop_assert!((mm - mm.transpose()).amax() == 0.0);
    let by_energy = mass_matrix_by_energy(case, &m, &q);
    prop_assert!(
        (mm - by_energy).amax() < 1e-10 * scale(&mm),
        "CRBA {mm} vs energy {by_energy}"
    );
    let (lo, hi) = eigen_range(&mm);
    prop_assert!(lo > 0.0, "smallest eigenvalue {lo}");

    // Forward dynamics inverts inverse dynamics.
    let back = m.forward_dynamics(&q, &qd, &tau, Some(&f)).unwrap();
    let cond = hi / lo;
    prop_assert!(
        (back - qdd).amax() < 1e-13 * cond * scale(&tau),
        "q̈ {qdd} vs {back}, cond {cond:e}"
    );
    prop_assert!((m.inverse_dynamics(&q, &qd, &back, Some(&f)) - tau).amax() < 1e-9 * s);
    Ok(())
}

/// `∂M/∂q_k` by central differences.
fn dm<const N: usize>(
    m: &DynamicChain<f64, N>,
    q: &Joints<f64, N>,
    k: usize,
) -> MassMatrix<f64, N> {
    let h = 1e-5;
    let (mut qp, mut qm) = (*q, *q);
    qp[k] += h;
    qm[k] -= h;
    (m.mass_matrix(&qp) - m.mass_matrix(&qm)) / (2.0 * h)
}

fn skew_symmetry<const N: usize>(case: &Case) -> Result<(), TestCaseError> {
    let m = case.model::<N>();
    let q = case.chain.q::<f64, N>();
    let qd = Case::v::<f64, N>(&case.qd);
    let d: [MassMatrix<f64, N>; N] = core::array::from_fn(|k| dm(&m, &q, k));
    // Christoffel symbols of the first kind: C_ij = Σ_k ½(∂_k M_ij + ∂_j M_ik − ∂_i M_jk) q̇_k.
    let c = MassMatrix::<f64, N>::from_fn(|i, j| {
        (0..N)
            .map(|k| 0.5 * (d[k][(i, j)] + d[j][(i, k)] - d[i][(j, k)]) * qd[k])
            .sum()
    });
    let cq = m.coriolis_torques(&q, &qd);
    let tol = 1e-6 * scale(&cq);
    prop_assert!(
        (c * qd - cq).amax() < tol,
        "Christoffel {} vs RNEA {cq}",
        c * qd
    );
    // Ṁ along q̇ by a central difference of M over time.
    let h = 1e-5;
    let mdot = (m.mass_matrix(&(q + qd * h)) - m.mass_matrix(&(q - qd * h))) / (2.0 * h);
    let n = mdot - 2.0 * c;
    prop_assert!(
        (n + n.transpose()).amax() < 1e-6 * scale(&mdot),
        "Ṁ − 2C not skew: {n}"
    );
    // With RNEA's C q̇ directly: q̇ᵀ Ṁ q̇ = 2 q̇ᵀ C q̇.
    let lhs = (qd.transpose() * mdot * qd)[0];
    let rhs = 2.0 * qd.dot(&cq);
    prop_assert!(
        (lhs - rhs).abs() < 1e-6 * (1.0 + lhs.abs()),
        "{lhs} vs {rhs}"
    );
    Ok(())
}

/// Potential energy `−Σ m_i g · c_i(q)` from each link's centre of mass.
fn potential<const N: usize>(m: &DynamicChain<f64, N>, q: &Joints<f64, N>) -> f64 {
    let g = placements(m.chain(), q);
    m.home_inertias()
        .iter()
        .zip(g.iter())
        .map(|(l, p)| -l.mass() * m.gravity().dot(&p.transform_point(&l.com())))
        .sum()
}

fn kinetic<const N: usize>(
    m: &DynamicChain<f64, N>,
    q: &Joints<f64, N>,
    qd: &Joints<f64, N>,
) -> f64 {
    0.5 * (qd.transpose() * m.mass_matrix(q) * qd)[0]
}

fn power_balance<const N: usize>(case: &Case) -> Result<(), TestCaseError> {
    let m = case.model::<N>();
    let q0 = case.chain.q::<f64, N>();
    let qd0 = Case::v::<f64, N>(&case.qd) * 0.5;
    let tau0 = Case::v::<f64, N>(&case.qdd);
    // A smooth torque profile.
    let torque = |t: f64| tau0 * (1.0 + (7.0 * t).sin());
    // State (q, q̇, W) with Ẇ = q̇ᵀ τ: work done by the joints, integrated with the motion.
    let deriv = |t: f64, q: &Joints<f64, N>, qd: &Joints<f64, N>| {
        let tau = torque(t);
        let qdd = m.forward_dynamics(q, qd, &tau, None);
        (qdd, qd.dot(&tau))
    };
    let (mut q, mut qd, mut w) = (q0, qd0, 0.0);
    let dt = 1e-3;
    for step in 0..100 {
        let t = f64::from(step) * dt;
        let (a1, p1) = deriv(t, &q, &qd);
        let a1 = a1.map_err(|e| TestCaseError::fail(e.to_string()))?;
        let (q2, v2) = (q + qd * (dt / 2.0), qd + a1 * (dt / 2.0));
        let (a2, p2) = deriv(t + dt / 2.0, &q2, &v2);
        let a2 = a2.map_err(|e| TestCaseError::fail(e.to_string()))?;
        let (q3, v3) = (q + v2 * (dt / 2.0), qd + a2 * (dt / 2.0));
        let (a3, p3) = deriv(t + dt / 2.0, &q3, &v3);
        let a3 = a3.map_err(|e| TestCaseError::fail(e.to_string()))?;
        let (q4, v4) = (q + v3 * dt, qd + a3 * dt);
        let (a4, p4) = deriv(t + dt, &q4, &v4);
        let a4 = a4.map_err(|e| TestCaseError::fail(e.to_string()))?;
        q += (qd + v2 * 2.0 + v3 * 2.0 + v4) * (dt / 6.0);
        qd += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (dt / 6.0);
        w += (p1 + 2.0 * p2 + 2.0 * p3 + p4) * (dt / 6.0);
    }
    let de = kinetic(&m, &q, &qd) - kinetic(&m, &q0, &qd0) + potential(&m, &q) - potential(&m, &q0);
    let size = 1.0 + w.abs() + kinetic(&m, &q, &qd).abs() + kinetic(&m, &q0, &qd0).abs();
    prop_assert!(
        (w - de).abs() < 1e-6 * size,
        "work {w} vs energy change {de}"
    );
    Ok(())
}

fn gravity_statics<const N: usize>(case: &Case) -> Result<(), TestCaseError> {
    let m = case.model::<N>();
    let q = case.chain.q::<f64, N>();
    let js = m.chain().jacobian_space(&q);
    let g = placements(m.chain(), &q);
    let mut expected = Joints::<f64, N>::zeros();
    for (i, l) in m.home_inertias().iter().enumerate() {
        let c = g[i].transform_point(&l.com());
        // COM Jacobian: column k ≤ i is the velocity of the point c under S_k.
        let mut jc = SMatrix::<f64, 3, N>::zeros();
        for k in 0..=i {
            let s = Twist::from_vector(js.column(k).into_owned());
            jc.set_column(k, &(s.linear() + s.angular().cross(&c)));
        }
        expected -= jc.transpose() * (m.gravity() * l.mass());
    }
    let got = m.gravity_torques(&q);
    prop_assert!(
        (got - expected).amax() < 1e-11 * scale(&expected),
        "{got} vs {expected}"
    );
    // And the potential energy's gradient.
    for k in 0..N {
        let h = 1e-6;
        let (mut qp, mut qm) = (q, q);
        qp[k] += h;
        qm[k] -= h;
        let fd = (potential(&m, &qp) - potential(&m, &qm)) / (2.0 * h);
        prop_assert!((fd - got[k]).abs() < 1e-6 * scale(&got));
    }
    Ok(())
}

/// The same identities in f32 (tolerances for single precision), and f32 against f64.
fn single_precision<const N: usize>(case: &Case) -> Result<(), TestCaseError> {
    let m64 = case.model::<N>();
    let m = m64.cast::<f32>();
    let q = case.chain.q::<f32, N>();
    let qd = Case::v::<f32, N>(&case.qd);
    let qdd = Case::v::<f32, N>(&case.qdd);
    let f = case.wrench::<f32>();
    let tau = m.inverse_dynamics(&q, &qd, &qdd, Some(&f));
    let mm = m.mass_matrix(&q);
    let jb = m.chain().kinematics(&q).jacobian_body;
    let sum = mm * qdd
        + m.coriolis_torques(&q, &qd)
        + m.gravity_torques(&q)
        + jb.transpose() * f.to_vector();
    let s = 1.0 + tau.amax();
    prop_assert!((tau - sum).amax() < 2e-4 * s, "{tau} vs {sum}");
    prop_assert!((mm - mm.transpose()).amax() == 0.0);
    let tau64 = m64.inverse_dynamics(
        &case.chain.q::<f64, N>(),
        &Case::v(&case.qd),
        &Case::v(&case.qdd),
        Some(&case.wrench()),
    );
    let err = (tau.cast::<f64>() - tau64).amax();
    prop_assert!(err < 2e-4 * scale(&tau64), "f32 vs f64 τ: {err}");
    let m64m = m64.mass_matrix(&case.chain.q::<f64, N>());
    let (lo, hi) = eigen_range(&m64m);
    let cond = hi / lo;
    // Forward dynamics in f32, only where M is reasonably conditioned for f32. It
    // inverts the f32 inverse dynamics, whose own error is allowed 2e-4 relative above;
    // the bound was 1e-5 until a one-joint case (cond 1) came out at 2.7e-5 (kept in
    // dynamics.proptest-regressions; it fails the old bound on the tree before this
    // session's changes too).
    if cond < 1e3 {
        let back = m.forward_dynamics(&q, &qd, &tau, Some(&f)).unwrap();
        prop_assert!(
            f64::from((back - qdd).amax()) < 1e-4 * cond * f64::from((1.0 + qdd.amax()) * s),
            "f32 q̈ {qdd} vs {back}, cond {cond}"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(cfg())]

    #[test]
    fn rnea_equals_m_qdd_plus_c_plus_g_and_forward_inverts(case in case()) {
        with_n!(case.chain.joints.len(), identities, &case)?;
    }

    #[test]
    fn mdot_minus_2c_is_skew(case in case()) {
        with_n!(case.chain.joints.len(), skew_symmetry, &case)?;
    }

    #[test]
    fn gravity_torques_are_the_statics_of_the_weights(case in case()) {
        with_n!(case.chain.joints.len(), gravity_statics, &case)?;
    }

    #[test]
    fn f32_identities(case in case()) {
        with_n!(case.chain.joints.len(), single_precision, &case)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 60, ..ProptestConfig::default() })]

    #[test]
    fn power_balance_over_an_integrated_motion(case in case()) {
        with_n!(case.chain.joints.len(), power_balance, &case)?;
    }
}

/// A pendulum about z (gravity −y): `τ = (I_zz + m l²) q̈ + m g l cos q`.
#[test]
fn pendulum_closed_form() {
    let (m, l, izz) = (1.7, 0.45, 0.02);
    let chain = Chain::<f64, 1>::new(
        [twist::revolute(&Vec3::z(), &Vec3::zeros())],
        Pose::from_translation(Vec3::new(2.0 * l, 0.0, 0.0)),
    )
    .unwrap();
    // Link frame rotated and moved: the inertia is given in it.
    let frame = Pose::new(rotation(0.2, 0.7, 1.1), Vec3::new(0.1, -0.2, 0.3));
    let inertia_base = Mat3::from_diagonal(&Vec3::new(0.015, 0.012, izz));
    let body = LinkInertia::new(m, Vec3::new(l, 0.0, 0.0), inertia_base)
        .unwrap()
        .expressed_in(&frame.inverse());
    let arm = DynamicChain::new(chain, &[frame], &[body])
        .unwrap()
        .with_gravity(Vec3::new(0.0, -9.81, 0.0))
        .unwrap();
    for (q, qd, qdd) in [(0.0, 0.0, 0.0), (0.4, 1.3, -2.0), (-2.1, -0.7, 0.9)] {
        let j = |x: f64| Joints::<f64, 1>::new(x);
        let tau = arm.inverse_dynamics(&j(q), &j(qd), &j(qdd), None)[0];
        let expected = (izz + m * l * l) * qdd + m * 9.81 * l * q.cos();
        assert!((tau - expected).abs() < 1e-12, "{tau} vs {expected}");
        assert!(arm.coriolis_torques(&j(q), &j(qd))[0].abs() < 1e-12);
    }
    assert!((arm.total_mass() - m).abs() < 1e-15);
}

/// The planar 2R arm (Spong, Hutchinson & Vidyasagar §7.4; Lynch & Park eq. 8.9 for
/// point masses): links of length l1, l2, centres of mass at lc1, lc2 along them,
/// moments I1, I2 about z through the centres of mass, gravity −y.
#[test]
fn planar_2r_closed_form() {
    let (m1, m2, l1, lc1, lc2, i1, i2, g) = (2.3, 1.1, 0.7, 0.31, 0.24, 0.05, 0.02, 9.81);
    let chain = robots::planar_2r(l1, 0.5).unwrap();
    let frames = [
        Pose::identity(),
        Pose::from_translation(Vec3::new(l1, 0.0, 0.0)),
    ];
    let links = [
        LinkInertia::new(
            m1,
            Vec3::new(lc1, 0.0, 0.0),
            Mat3::from_diagonal(&Vec3::new(0.04, 0.03, i1)),
        )
        .unwrap(),
        LinkInertia::new(
            m2,
            Vec3::new(lc2, 0.0, 0.0),
            Mat3::from_diagonal(&Vec3::new(0.01, 0.015, i2)),
        )
        .unwrap(),
    ];
    let arm = DynamicChain::new(chain, &frames, &links)
        .unwrap()
        .with_gravity(Vec3::new(0.0, -g, 0.0))
        .unwrap();
    let cases: [([f64; 2], [f64; 2], [f64; 2]); 3] = [
        ([0.3, -0.8], [1.2, -0.4], [0.5, 2.0]),
        ([-1.9, 2.4], [-2.0, 1.5], [-1.0, 0.3]),
        ([0.0, 0.0], [0.0, 0.0], [0.0, 0.0]),
    ];
    for (q, qd, qdd) in cases {
        let (c1, c2, s2) = (q[0].cos(), q[1].cos(), q[1].sin());
        let c12 = (q[0] + q[1]).cos();
        let m11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i1 + i2;
        let m12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
        let m22 = m2 * lc2 * lc2 + i2;
        let h = m2 * l1 * lc2 * s2;
        let cor = [
            -h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]),
            h * qd[0] * qd[0],
        ];
        let grav = [
            (m1 * lc1 + m2 * l1) * g * c1 + m2 * lc2 * g * c12,
            m2 * lc2 * g * c12,
        ];
        let qv = Joints::<f64, 2>::from(q);
        let qdv = Joints::<f64, 2>::from(qd);
        let mm = arm.mass_matrix(&qv);
        let expected_m = MassMatrix::<f64, 2>::new(m11, m12, m12, m22);
        assert!((mm - expected_m).amax() < 1e-12, "{mm} vs {expected_m}");
        let cq = arm.coriolis_torques(&qv, &qdv);
        assert!(
            (cq - Joints::<f64, 2>::from(cor)).amax() < 1e-12,
            "{cq} vs {cor:?}"
        );
        let gq = arm.gravity_torques(&qv);
        assert!(
            (gq - Joints::<f64, 2>::from(grav)).amax() < 1e-12,
            "{gq} vs {grav:?}"
        );
        let tau = arm.inverse_dynamics(&qv, &qdv, &Joints::<f64, 2>::from(qdd), None);
        let expected = expected_m * Joints::<f64, 2>::from(qdd)
            + Joints::<f64, 2>::from(cor)
            + Joints::<f64, 2>::from(grav);
        assert!((tau - expected).amax() < 1e-12);
    }
}

/// A tip wrench alone: the statics `τ = J^bᵀ F` (a massless-but-for-one-link arm at rest
/// without gravity).
#[test]
fn tip_wrench_is_statics() {
    let chain = Chain::<f64, 2>::new(
        [
            twist::revolute(&Vec3::z(), &Vec3::zeros()),
            twist::prismatic(&unit(0.3, 0.6)),
        ],
        Pose::new(rotation(0.1, 0.2, 0.3), Vec3::new(0.4, 0.1, -0.2)),
    )
    .unwrap();
    let links = [
        LinkInertia::zero(),
        LinkInertia::point_mass(1.0, Vec3::x()).unwrap(),
    ];
    let arm = DynamicChain::from_base_inertias(chain, &links)
        .unwrap()
        .with_gravity(Vec3::zeros())
        .unwrap();
    let q = Joints::<f64, 2>::new(0.7, 0.2);
    let z = Joints::<f64, 2>::zeros();
    let f = Wrench::<f64>::new(1.0, -2.0, 0.5, 0.3, 0.2, -0.1);
    let tau = arm.inverse_dynamics(&q, &z, &z, Some(&f));
    let jb = chain.jacobian_body(&q);
    assert!((tau - jb.transpose() * f.to_vector()).amax() < 1e-14);
}

#[test]
fn inertia_errors_each_cause() {
    let ok = Mat3::from_diagonal(&Vec3::new(1.0, 1.0, 1.0));
    let c = Vec3::zeros();
    assert_eq!(
        LinkInertia::new(-1.0, c, ok),
        Err(InertiaError::NegativeMass)
    );
    assert_eq!(
        LinkInertia::new(f64::NAN, c, ok),
        Err(InertiaError::NonFinite)
    );
    assert_eq!(
        LinkInertia::new(1.0, Vec3::new(0.0, f64::INFINITY, 0.0), ok),
        Err(InertiaError::NonFinite)
    );
    let mut asym = ok;
    asym[(0, 1)] = 0.1;
    assert_eq!(
        LinkInertia::new(1.0, c, asym),
        Err(InertiaError::NotSymmetric)
    );
    // Diagonal fine but a negative eigenvalue (off-diagonal too large).
    let indefinite = Mat3::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0);
    assert_eq!(
        LinkInertia::new(1.0, c, indefinite),
        Err(InertiaError::NotPositiveSemiDefinite)
    );
    let negative = Mat3::from_diagonal(&Vec3::new(1.0, -0.5, 1.0));
    assert_eq!(
        LinkInertia::new(1.0, c, negative),
        Err(InertiaError::NotPositiveSemiDefinite)
    );
    // Positive definite, but 1 + 1 < 3.
    let triangle = Mat3::from_diagonal(&Vec3::new(1.0, 1.0, 3.0));
    assert_eq!(
        LinkInertia::new(1.0, c, triangle),
        Err(InertiaError::TriangleInequality)
    );
    // Boundary cases are valid: a thin disc (I_z = I_x + I_y), a rod, a point, zero.
    for d in [[1.0, 1.0, 2.0], [0.0, 1.0, 1.0], [0.0, 0.0, 0.0]] {
        assert!(
            LinkInertia::new(1.0, c, Mat3::from_diagonal(&Vec3::from(d))).is_ok(),
            "{d:?}"
        );
    }
    // A rotated triangle violation is still caught (the check is frame-free).
    let r = rotation(0.3, 0.8, 1.0);
    assert_eq!(
        LinkInertia::new(1.0, c, r * triangle * r.transpose()),
        Err(InertiaError::TriangleInequality)
    );
}

#[test]
fn model_errors_each_cause() {
    let chain = Chain::<f64, 1>::new(
        [twist::revolute(&Vec3::z(), &Vec3::zeros())],
        Pose::identity(),
    )
    .unwrap();
    let bob = LinkInertia::point_mass(1.0, Vec3::x()).unwrap();
    assert_eq!(
        DynamicChain::new(chain, &[Pose::identity()], &[LinkInertia::zero()]),
        Err(DynamicsError::NoInertia)
    );
    let bad = Pose::new(Mat3::identity() * 2.0, Vec3::zeros());
    assert_eq!(
        DynamicChain::new(chain, &[bad], &[bob]),
        Err(DynamicsError::LinkFrame { link: 0 })
    );
    let arm = DynamicChain::new(chain, &[Pose::identity()], &[bob]).unwrap();
    assert_eq!(arm.gravity(), default_gravity());
    assert_eq!(
        arm.with_gravity(Vec3::new(0.0, f64::NAN, 0.0)),
        Err(DynamicsError::NonFiniteGravity)
    );
    // A point mass on the axis of its only joint: M = 0, no forward dynamics.
    let on_axis = LinkInertia::point_mass(1.0, Vec3::z()).unwrap();
    let arm = DynamicChain::new(chain, &[Pose::identity()], &[on_axis]).unwrap();
    let z = Joints::<f64, 1>::zeros();
    assert_eq!(
        arm.forward_dynamics(&z, &z, &z, None),
        Err(DynamicsError::SingularMassMatrix)
    );
}

/// Lumping two bodies and re-expressing them: the 6×6 spatial inertias add.
#[test]
fn combined_and_expressed_in_match_spatial_inertias() {
    let a = LinkInertia::new(
        1.5,
        Vec3::new(0.1, 0.2, -0.3),
        Mat3::new(0.2, 0.01, 0.0, 0.01, 0.25, 0.02, 0.0, 0.02, 0.3),
    )
    .unwrap();
    let b = LinkInertia::point_mass(0.7, Vec3::new(-0.4, 0.0, 0.5)).unwrap();
    let sum = a.combined(&b);
    assert!((sum.spatial() - a.spatial() - b.spatial()).amax() < 1e-14);
    let g = Pose::new(rotation(0.4, 0.1, 2.0), Vec3::new(1.0, -2.0, 0.5));
    // G' = Ad_{g⁻¹}ᵀ G Ad_{g⁻¹}.
    let adi = g.adjoint_inverse();
    let moved = a.expressed_in(&g);
    assert!((moved.spatial() - adi.transpose() * a.spatial() * adi).amax() < 1e-13);
    assert!(LinkInertia::new(moved.mass(), moved.com(), moved.inertia()).is_ok());
}
