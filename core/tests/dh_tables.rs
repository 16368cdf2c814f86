//! DH and modified-DH tables against independent oracles: the SCARA (RRRP, modified DH)
//! worked example of the course notes (closed-form T0_4 and 6×4 base-frame Jacobian,
//! plus link-to-link velocity propagation), random DH tables against the direct
//! product of link transforms, and a planar 2R arm.

mod common;

use chasles_core::{
    chain_from_dh, robots, so3, twist, Chain, DhConvention, DhRow, JointKind, JointLimits, Joints,
    Mat3, Mat4, Pose, Task, Vec3,
};
use proptest::prelude::*;
use std::f64::consts::PI;

const L1: f64 = 0.3;
const L2: f64 = 0.25;

fn scara() -> Chain<f64, 4> {
    robots::scara(L1, L2).expect("SCARA")
}

/// T0_4 of the notes: [[c123, s123, 0, l2 c12 + l1 c1], [s123, −c123, 0, l2 s12 + l1 s1],
/// [0, 0, −1, −d4], [0, 0, 0, 1]].
fn scara_t04(q: &[f64; 4]) -> Mat4<f64> {
    let (t1, t2, t3, d4) = (q[0], q[1], q[2], q[3]);
    let (c123, s123) = ((t1 + t2 + t3).cos(), (t1 + t2 + t3).sin());
    let x = L2 * (t1 + t2).cos() + L1 * t1.cos();
    let y = L2 * (t1 + t2).sin() + L1 * t1.sin();
    Mat4::new(
        c123, s123, 0.0, x, s123, -c123, 0.0, y, 0.0, 0.0, -1.0, -d4, 0.0, 0.0, 0.0, 1.0,
    )
}

/// The 6×4 base-frame Jacobian of the notes, rows (v, ω).
fn scara_j0(q: &[f64; 4]) -> [[f64; 4]; 6] {
    let (t1, t2) = (q[0], q[1]);
    let (s1, c1) = t1.sin_cos();
    let (s12, c12) = (t1 + t2).sin_cos();
    [
        [-L2 * s12 - L1 * s1, -L2 * s12, 0.0, 0.0],
        [L2 * c12 + L1 * c1, L2 * c12, 0.0, 0.0],
        [0.0, 0.0, 0.0, -1.0],
        [0.0; 4],
        [0.0; 4],
        [1.0, 1.0, 1.0, 0.0],
    ]
}

/// Craig's modified-DH link transform ⁱ⁻¹Tᵢ = Rx(α) Tx(a) Rz(θ) Tz(d), written out.
fn mdh_link(a: f64, alpha: f64, d: f64, theta: f64) -> Mat4<f64> {
    let (sa, ca) = alpha.sin_cos();
    let (st, ct) = theta.sin_cos();
    Mat4::new(
        ct,
        -st,
        0.0,
        a,
        st * ca,
        ct * ca,
        -sa,
        -sa * d,
        st * sa,
        ct * sa,
        ca,
        ca * d,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// Standard DH link transform ⁱ⁻¹Tᵢ = Rz(θ) Tz(d) Tx(a) Rx(α), written out.
fn dh_link(a: f64, alpha: f64, d: f64, theta: f64) -> Mat4<f64> {
    let (sa, ca) = alpha.sin_cos();
    let (st, ct) = theta.sin_cos();
    Mat4::new(
        ct,
        -st * ca,
        st * sa,
        a * ct,
        st,
        ct * ca,
        -ct * sa,
        a * st,
        0.0,
        sa,
        ca,
        d,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// Link transforms of a DH table at `q`.
fn links(rows: &[DhRow<f64>], conv: DhConvention, q: &[f64]) -> Vec<Mat4<f64>> {
    rows.iter()
        .zip(q)
        .map(|(r, &qi)| {
            let (d, th) = match r.kind {
                JointKind::Revolute => (r.d, r.theta + qi),
                JointKind::Prismatic => (r.d + qi, r.theta),
            };
            match conv {
                DhConvention::Modified => mdh_link(r.a, r.alpha, d, th),
                DhConvention::Standard => dh_link(r.a, r.alpha, d, th),
            }
        })
        .collect()
}

/// The Jacobian by link-to-link velocity propagation (the method of the notes, for the
/// modified convention): ⁱ⁺¹ω = R ⁱω + θ̇ ẑ, ⁱ⁺¹v = R(ⁱv + ⁱω × ⁱP) + ḋ ẑ, giving ⁴J,
/// then ⁰J = blockdiag(⁰R₄, ⁰R₄) ⁴J. Returns rows (v, ω).
fn velocity_propagation(rows: &[DhRow<f64>], q: &[f64]) -> Vec<[f64; 6]> {
    let ts = links(rows, DhConvention::Modified, q);
    let n = rows.len();
    let mut r0n = Mat3::identity();
    for t in &ts {
        r0n *= t.fixed_view::<3, 3>(0, 0);
    }
    // Propagate one unit joint rate at a time (velocities are linear in q̇).
    (0..n)
        .map(|k| {
            let mut w = Vec3::zeros();
            let mut v = Vec3::zeros();
            for (i, t) in ts.iter().enumerate() {
                let r = t.fixed_view::<3, 3>(0, 0).into_owned(); // ⁱ⁻¹Rᵢ
                let p = t.fixed_view::<3, 1>(0, 3).into_owned(); // ⁱ⁻¹Pᵢ
                let rt = r.transpose();
                let rate = if i == k { 1.0 } else { 0.0 };
                v = rt * (v + w.cross(&p));
                w = rt * w;
                match rows[i].kind {
                    JointKind::Revolute => w += Vec3::z() * rate,
                    JointKind::Prismatic => v += Vec3::z() * rate,
                }
            }
            let v0 = r0n * v;
            let w0 = r0n * w;
            [v0.x, v0.y, v0.z, w0.x, w0.y, w0.z]
        })
        .collect()
}

#[test]
fn scara_matches_the_worked_example() {
    let chain = scara();
    let rows = [
        DhRow::revolute(0.0, 0.0, 0.0, 0.0),
        DhRow::revolute(L1, 0.0, 0.0, 0.0),
        DhRow::revolute(L2, 0.0, 0.0, 0.0),
        DhRow::prismatic(0.0, PI, 0.0, 0.0),
    ];
    let configs = [
        [0.0, 0.0, 0.0, 0.0],
        [0.3, -0.7, 1.1, 0.05],
        [PI / 2.0, PI / 2.0, -PI / 3.0, 0.2],
        [-2.5, 2.9, 0.4, -0.1],
        [1.0, 0.0, 3.0, 0.12], // θ₂ = 0: arm stretched out
    ];
    for q in configs {
        let qv = Joints::<f64, 4>::from_column_slice(&q);
        let k = chain.kinematics(&qv);
        let t = k.pose.to_homogeneous();
        assert!((t - scara_t04(&q)).amax() < 1e-14, "T0_4 at {q:?}:\n{t}");
        let j = k.jacobian_world_aligned();
        let expected = scara_j0(&q);
        let prop = velocity_propagation(&rows, &q);
        for c in 0..4 {
            for r in 0..6 {
                assert!(
                    (j[(r, c)] - expected[r][c]).abs() < 1e-14,
                    "J0[{r},{c}] at {q:?}"
                );
                assert!(
                    (j[(r, c)] - prop[c][r]).abs() < 1e-14,
                    "propagation J0[{r},{c}]"
                );
            }
        }
    }
    // Stretched out (θ₂ = 0) the planar position Jacobian loses rank; elsewhere not.
    let sing = Joints::<f64, 4>::new(1.0, 0.0, 3.0, 0.12);
    let generic = Joints::<f64, 4>::new(0.3, -0.7, 1.1, 0.05);
    assert!(chain.is_singular(&sing, Task::Position, 1e-9));
    assert!(!chain.is_singular(&generic, Task::Position, 1e-9));
}

fn dh_row() -> impl Strategy<Value = DhRow<f64>> {
    (
        -1.0..1.0f64,
        -PI..PI,
        -1.0..1.0f64,
        -PI..PI,
        prop::bool::weighted(0.2),
    )
        .prop_map(|(a, alpha, d, theta, p)| DhRow {
            a,
            alpha,
            d,
            theta,
            kind: if p {
                JointKind::Prismatic
            } else {
                JointKind::Revolute
            },
        })
}

fn check_table<const N: usize>(
    rows: &[DhRow<f64>],
    q: &[f64],
    conv: DhConvention,
) -> Result<(), TestCaseError> {
    let table: [DhRow<f64>; N] = core::array::from_fn(|i| rows[i]);
    let tool = Pose::new(so3::from_rpy(0.1, -0.2, 0.3), Vec3::new(0.01, 0.02, 0.03));
    let chain = chain_from_dh(&table, conv, &tool, [JointLimits::unlimited(); N]).unwrap();
    let mut t = Mat4::identity();
    for l in links(rows, conv, q) {
        t *= l;
    }
    t *= tool.to_homogeneous();
    let qv = Joints::<f64, N>::from_column_slice(q);
    prop_assert!((chain.fk(&qv).to_homogeneous() - t).amax() < 1e-12);
    if conv == DhConvention::Modified {
        // Propagation gives the Jacobian of the last DH frame; the tool is rigidly
        // attached, so compare angular rows and the last frame's origin velocity.
        let prop = velocity_propagation(rows, q);
        let last = chain_from_dh(
            &table,
            conv,
            &Pose::identity(),
            [JointLimits::unlimited(); N],
        )
        .unwrap();
        let j = last.kinematics(&qv).jacobian_world_aligned();
        for (c, col) in prop.iter().enumerate() {
            for r in 0..6 {
                prop_assert!((j[(r, c)] - col[r]).abs() < 1e-12);
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, ..ProptestConfig::default() })]

    #[test]
    fn dh_tables_match_direct_products(
        rows in prop::collection::vec(dh_row(), 1..=8),
        qs in prop::collection::vec(-PI..PI, 8),
        modified in any::<bool>(),
    ) {
        let conv = if modified { DhConvention::Modified } else { DhConvention::Standard };
        let q = &qs[..rows.len()];
        with_n!(rows.len(), check_table, &rows, q, conv)?;
    }
}

#[test]
fn planar_2r_closed_form_and_singularity() {
    let (l1, l2) = (0.7, 0.4);
    let chain = robots::planar_2r(l1, l2).unwrap();
    for (t1, t2) in [(0.2, 0.9), (-1.3, 2.2), (3.0, -0.4)] {
        let k = chain.kinematics(&Joints::<f64, 2>::new(t1, t2));
        let p = k.pose.translation;
        assert!((p.x - (l1 * t1.cos() + l2 * (t1 + t2).cos())).abs() < 1e-15);
        assert!((p.y - (l1 * t1.sin() + l2 * (t1 + t2).sin())).abs() < 1e-15);
        assert!((so3::log(&k.pose.rotation).z - chasles_core::wrap_angle(t1 + t2)).abs() < 1e-14);
        let j = k.jacobian_world_aligned();
        let expected = [
            [-l1 * t1.sin() - l2 * (t1 + t2).sin(), -l2 * (t1 + t2).sin()],
            [l1 * t1.cos() + l2 * (t1 + t2).cos(), l2 * (t1 + t2).cos()],
        ];
        for r in 0..2 {
            for c in 0..2 {
                assert!((j[(r, c)] - expected[r][c]).abs() < 1e-15);
            }
        }
        // det of the 2×2 positional Jacobian is l1 l2 sin θ₂ = the Yoshikawa measure.
        let jp = j.fixed_rows::<3>(0).into_owned();
        let m = chasles_core::Manipulability::of(&jp);
        assert!((m.yoshikawa - (l1 * l2 * t2.sin()).abs()).abs() < 1e-14);
        assert!(!chain.is_singular(&Joints::<f64, 2>::new(t1, t2), Task::Position, 1e-9));
    }
    for t2 in [0.0, PI, -PI] {
        let q = Joints::<f64, 2>::new(0.4, t2);
        assert!(chain.is_singular(&q, Task::Position, 1e-9), "θ₂ = {t2}");
        // Full twist space: a 2R arm has generic rank 2 and keeps it.
        assert!(!chain.is_singular(&q, Task::Twist, 1e-9));
    }
    assert_eq!(chain.generic_rank(Task::Position, 1e-9), 2);
}

#[test]
fn analytic_jacobian_matches_zyz_rates() {
    // A 6R arm with generic geometry (random DH table).
    let rows = [
        DhRow::revolute(0.1, 1.2, 0.3, 0.0),
        DhRow::revolute(0.4, -0.3, 0.0, 0.5),
        DhRow::revolute(0.2, 0.9, 0.1, 0.0),
        DhRow::revolute(0.0, 1.5, 0.4, -0.2),
        DhRow::revolute(0.05, -1.4, 0.0, 0.0),
        DhRow::revolute(0.0, 0.7, 0.1, 0.3),
    ];
    let chain = chain_from_dh(
        &rows,
        DhConvention::Standard,
        &Pose::identity(),
        [JointLimits::unlimited(); 6],
    )
    .unwrap();
    let q = Joints::<f64, 6>::from_column_slice(&[0.3, -0.5, 0.8, 0.2, -1.0, 0.6]);
    let k = chain.kinematics(&q);
    let (ja, phi) = k.jacobian_analytic_zyz().unwrap();
    let h = 1e-6;
    for i in 0..6 {
        let mut qp = q;
        let mut qm = q;
        qp[i] += h;
        qm[i] -= h;
        let (ap, bp, gp) = so3::to_zyz(&chain.fk(&qp).rotation);
        let (am, bm, gm) = so3::to_zyz(&chain.fk(&qm).rotation);
        let d = [
            (ap - am) / (2.0 * h),
            (bp - bm) / (2.0 * h),
            (gp - gm) / (2.0 * h),
        ];
        for r in 0..3 {
            assert!((ja[(r + 3, i)] - d[r]).abs() < 1e-6, "φ̇ row {r} col {i}");
        }
    }
    let r = so3::from_zyz(phi[0], phi[1], phi[2]);
    assert!((r - k.pose.rotation).amax() < 1e-12);
    // At the home pose of an arm whose tool z is the base z, β = 0: singular representation.
    let z = Vec3::z();
    let yaw =
        Chain::<f64, 1>::new([twist::revolute(&z, &Vec3::zeros())], Pose::identity()).unwrap();
    assert_eq!(
        yaw.kinematics(&Joints::<f64, 1>::new(0.3))
            .jacobian_analytic_zyz()
            .unwrap_err(),
        chasles_core::AnalyticJacobianError::EulerSingular
    );
}
