//! The forward pass in local joint frames against the previous implementation (the
//! space-screw pass it replaced, kept here verbatim as an oracle): pose, J^s and J^b
//! within a few ulp on random chains of 1..=8 mixed joints (with parallel, intersecting
//! and coincident axes mixed in), in f64, and within f32 rounding in f32.

mod common;

use chasles_core::{so3, twist, Chain, JointKind, Joints, Pose, Real, Twist, Vec3};
use common::{rotation, unit};
use proptest::prelude::*;

/// The previous `Chain::kinematics`: `g ← g e^{ξ̂_iθ_i}` through each screw's axis point
/// and pitch, column `i` = `Ad_g ξ_i` before the step, then `J^b = Ad_{g⁻¹} J^s`.
fn old_kinematics<T: Real, const N: usize>(
    c: &Chain<T, N>,
    q: &Joints<T, N>,
) -> (
    Pose<T>,
    chasles_core::Jacobian<T, N>,
    chasles_core::Jacobian<T, N>,
) {
    let mut js = chasles_core::Jacobian::<T, N>::zeros();
    let mut g = Pose::<T>::identity();
    for i in 0..N {
        let xi = c.space_screws()[i];
        let (v, w) = (xi.linear(), xi.angular());
        let prismatic = c.kinds()[i] == JointKind::Prismatic;
        let (axis, point, h) = if prismatic {
            (v, Vec3::zeros(), T::zero())
        } else {
            (w, w.cross(&v), w.dot(&v))
        };
        let a = g.rotation * axis;
        let col = if prismatic {
            g.translation += a * q[i];
            Twist::from_parts(&a, &Vec3::zeros())
        } else {
            let qw = g.transform_point(&point);
            let col = Twist::from_parts(&(qw.cross(&a) + a * h), &a);
            g.rotation *= so3::exp_unit(&axis, q[i]);
            g.translation = qw - g.rotation * point + a * (h * q[i]);
            col
        };
        js.fixed_view_mut::<6, 1>(0, i).copy_from(col.as_vector());
    }
    let pose = g.compose(c.home());
    let rt = pose.rotation.transpose();
    let jw = js.fixed_rows::<3>(3);
    let jv = js.fixed_rows::<3>(0) - so3::hat(&pose.translation) * jw;
    let mut jb = chasles_core::Jacobian::<T, N>::zeros();
    jb.fixed_rows_mut::<3>(0).copy_from(&(rt * jv));
    jb.fixed_rows_mut::<3>(3).copy_from(&(rt * jw));
    (pose, js, jb)
}

/// One joint: 0 revolute, 1 prismatic, 2 helical; axis either random or copied from
/// the previous joint (parallel), point either random or the previous point
/// (intersecting), so degenerate neighbours are common.
#[derive(Clone, Debug)]
struct J {
    kind: u8,
    axis: (f64, f64),
    same_axis: bool,
    flip: bool,
    point: [f64; 3],
    same_point: bool,
    pitch: f64,
}

fn joint() -> impl Strategy<Value = J> {
    (
        0u8..3,
        (0.0..1.0f64, 0.0..1.0f64),
        prop::bool::weighted(0.3),
        any::<bool>(),
        prop::array::uniform3(-1.0..1.0f64),
        prop::bool::weighted(0.3),
        -0.2..0.2f64,
    )
        .prop_map(
            |(kind, axis, same_axis, flip, point, same_point, pitch)| J {
                kind: if kind == 2 && pitch.abs() < 0.05 {
                    0
                } else {
                    kind
                },
                axis,
                same_axis,
                flip,
                point,
                same_point,
                pitch,
            },
        )
}

fn build<const N: usize>(js: &[J], home: (f64, f64, f64), hp: [f64; 3]) -> Chain<f64, N> {
    let mut prev_a = Vec3::z();
    let mut prev_p = Vec3::zeros();
    let screws: [Twist<f64>; N] = core::array::from_fn(|i| {
        let j = &js[i];
        let mut a = if j.same_axis && i > 0 {
            prev_a
        } else {
            unit(j.axis.0, j.axis.1)
        };
        if j.flip && j.same_axis {
            a = -a;
        }
        let p = if j.same_point && i > 0 {
            prev_p
        } else {
            Vec3::from(j.point)
        };
        prev_a = a;
        prev_p = p;
        match j.kind {
            1 => twist::prismatic(&a),
            2 => twist::revolute(&a, &p) + Twist::from_parts(&(a * j.pitch), &Vec3::zeros()),
            _ => twist::revolute(&a, &p),
        }
    });
    let home = Pose::new(rotation(home.0, home.1, home.2), Vec3::from(hp));
    Chain::new(screws, home).expect("valid chain")
}

fn check<const N: usize>(
    js: &[J],
    home: (f64, f64, f64),
    hp: [f64; 3],
    q: &[f64],
) -> Result<(), TestCaseError> {
    let c = build::<N>(js, home, hp);
    let q64 = Joints::<f64, N>::from_fn(|i, _| q[i]);
    let (pose, jsp, jbd) = old_kinematics(&c, &q64);
    let k = c.kinematics(&q64);
    // The two passes round differently, by a few ulp of the largest entries per joint:
    // 2e-15·N relative to the size of what is compared (entries grow with the distances
    // of the axes from the frames, up to a few units here).
    let tol = |scale: f64| 2e-15 * N as f64 * (1.0 + scale);
    let pose_scale = pose.translation.amax();
    prop_assert!(
        k.pose.max_abs_diff(&pose) < tol(pose_scale),
        "pose {:e}",
        k.pose.max_abs_diff(&pose)
    );
    prop_assert!(
        (k.jacobian_space - jsp).amax() < tol(jsp.amax()),
        "J^s {:e}",
        (k.jacobian_space - jsp).amax()
    );
    prop_assert!(
        (k.jacobian_body - jbd).amax() < tol(jbd.amax()),
        "J^b {:e} (largest entry {:e})",
        (k.jacobian_body - jbd).amax(),
        jbd.amax()
    );
    prop_assert!(c.fk(&q64) == k.pose);
    // f32: the chain cast from f64, against the f64 oracle.
    let c32: Chain<f32, N> = c.cast();
    let q32: Joints<f32, N> = q64.cast();
    let k32 = c32.kinematics(&q32);
    let tol32 = 4e-6 * N as f64;
    prop_assert!(k32.pose.cast::<f64>().max_abs_diff(&pose) < tol32);
    prop_assert!((k32.jacobian_space.cast::<f64>() - jsp).amax() < tol32);
    prop_assert!((k32.jacobian_body.cast::<f64>() - jbd).amax() < tol32);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]
    #[test]
    fn local_pass_matches_the_screw_pass(
        n in 1usize..=8,
        joints in prop::collection::vec(joint(), 8),
        home in (0.0..1.0f64, 0.0..1.0f64, 0.0..std::f64::consts::PI),
        hp in prop::array::uniform3(-1.0..1.0f64),
        q in prop::collection::vec(-std::f64::consts::PI..std::f64::consts::PI, 8),
    ) {
        match n {
            1 => check::<1>(&joints, home, hp, &q)?,
            2 => check::<2>(&joints, home, hp, &q)?,
            3 => check::<3>(&joints, home, hp, &q)?,
            4 => check::<4>(&joints, home, hp, &q)?,
            5 => check::<5>(&joints, home, hp, &q)?,
            6 => check::<6>(&joints, home, hp, &q)?,
            7 => check::<7>(&joints, home, hp, &q)?,
            _ => check::<8>(&joints, home, hp, &q)?,
        }
    }
}
