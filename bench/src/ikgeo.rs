//! The UR5 and the PUMA-560 for `ik-geo` (the closed-form peer of the IK benchmarks), built from the
//! same screws as chasles' chain, and targets in its convention.

use chasles_core::{Chain, Pose};
use ik_geo::nalgebra as ng;

/// The same UR5 for ik-geo, from our screws: `h` = axes, `p` = offsets between points
/// on consecutive axes at home (base frame). ik-geo has no tool rotation, so targets
/// are given as `R_d R_home⁻¹` ([`ikgeo_target`]).
#[must_use]
pub fn ikgeo_ur5(c: &Chain<f64, 6>) -> ik_geo::robot::Robot {
    let s = c.space_screws();
    let mut pts: Vec<_> = s.iter().map(|x| x.angular().cross(&x.linear())).collect();
    // ik-geo's 3-parallel-2-intersecting solver expects p₅₆ = 0: put the points of
    // axes 5 and 6 at their intersection.
    let (w5, w6) = (s[4].angular(), s[5].angular());
    let c56 = w5.dot(&w6);
    let d = pts[5] - pts[4];
    let t5 = (d.dot(&w5) - c56 * d.dot(&w6)) / (1.0 - c56 * c56);
    pts[4] += w5 * t5;
    pts[5] = pts[4];
    let (h, p) = axes_and_offsets(c, &pts);
    ik_geo::robot::three_parallel_two_intersecting(h, p)
}

/// The same spherical-wrist arm for ik-geo's `spherical_two_intersecting` solver:
/// points on the axes at home with axes 1, 2 meeting in one (`p₁ = 0`) and axes 4, 5,
/// 6 in the wrist centre (`p₄ = p₅ = 0`).
#[must_use]
pub fn ikgeo_puma(c: &Chain<f64, 6>) -> ik_geo::robot::Robot {
    let s = c.space_screws();
    let axis = |i: usize| {
        let w = s[i].angular();
        (w, w.cross(&s[i].linear()))
    };
    // The point midway between the closest points of axes i and j (their meeting point).
    let meet = |i: usize, j: usize| {
        let ((u, a), (v, b)) = (axis(i), axis(j));
        let (cuv, d) = (u.dot(&v), b - a);
        let den = 1.0 - cuv * cuv;
        let s1 = (d.dot(&u) - cuv * d.dot(&v)) / den;
        let t1 = (cuv * d.dot(&u) - d.dot(&v)) / den;
        (a + u * s1 + b + v * t1) * 0.5
    };
    let (r12, pw) = (meet(0, 1), meet(3, 4));
    let pts = [r12, r12, axis(2).1, pw, pw, pw];
    let (h, p) = axes_and_offsets(c, &pts);
    ik_geo::robot::spherical_two_intersecting(h, p)
}

/// ik-geo's `(h, p)` of the chain: its axes, and the offsets between the given points
/// on consecutive axes at home (base, then each axis, then the tool).
fn axes_and_offsets(
    c: &Chain<f64, 6>,
    pts: &[chasles_core::Vec3<f64>],
) -> (ng::Matrix3x6<f64>, ng::SMatrix<f64, 3, 7>) {
    let s = c.space_screws();
    let mut h = ng::Matrix3x6::<f64>::zeros();
    let mut p = ng::Matrix3x6::<f64>::zeros().insert_column(6, 0.0);
    for i in 0..6 {
        let w = s[i].angular();
        h.set_column(i, &ng::Vector3::new(w.x, w.y, w.z));
        let d = if i == 0 { pts[0] } else { pts[i] - pts[i - 1] };
        p.set_column(i, &ng::Vector3::new(d.x, d.y, d.z));
    }
    let t = c.home().translation - pts[5];
    p.set_column(6, &ng::Vector3::new(t.x, t.y, t.z));
    (h, p)
}

/// A target pose `g` of chasles' chain with home `home` as ik-geo's `(R, p)`.
#[must_use]
pub fn ikgeo_target(g: &Pose<f64>, home: &Pose<f64>) -> (ng::Matrix3<f64>, ng::Vector3<f64>) {
    let r = g.rotation * home.rotation.transpose();
    (
        ng::Matrix3::from_fn(|i, j| r[(i, j)]),
        ng::Vector3::new(g.translation.x, g.translation.y, g.translation.z),
    )
}
