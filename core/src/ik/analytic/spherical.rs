//! The spherical-wrist families (axes 4, 5, 6 meet in the wrist centre): the position
//! of the wrist centre fixes θ₁, θ₂, θ₃, the orientation then fixes the wrist.
//!
//! - [`Intersecting`] (axes 1 and 2 intersect, PUMA-like): θ₃ by subproblem 3, θ₁, θ₂
//!   by subproblem 2;
//! - [`Parallel`] (axes 2 and 3 parallel, offset shoulder): θ₁ by subproblem 4, θ₃ by
//!   subproblem 3, θ₂ by subproblem 1.

use super::classify::Axes;
use super::common::{neg_sc, normal_to, Out, Theta1};
use crate::ik::subproblems::{rot_vec, sp1_sc, sp2_sc, Sc, Sp3, Split};
use crate::ik::trig::atan2;
use crate::pose::Pose;
use crate::scalar::{Real, Vec3};

/// The wrist (axes 4, 5, 6), solved for given θ₁..θ₃.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Wrist<T: Real> {
    w: [Vec3<T>; 6],
    /// A unit vector normal to `ω₆`.
    e: Vec3<T>,
}

impl<T: Real> Wrist<T> {
    fn new(axes: &Axes<T>) -> Self {
        Self {
            w: axes.w,
            e: normal_to(&axes.w[5]),
        }
    }

    /// `R_G ω₆` and `R_G e`.
    #[inline(always)]
    fn targets(&self, g: &Pose<T>) -> (Vec3<T>, Vec3<T>) {
        (g.rotation * self.w[5], g.rotation * self.e)
    }

    /// Wrist (axes 4, 5, 6) for given θ₁..θ₃: `R₄R₅R₆ = R_w = (R₁R₂R₃)ᵀ R_G`, from
    /// `m6 = R_G ω₆` and `me = R_G e` (`e ⟂ ω₆`): subproblem 2 rotates `ω₆` onto
    /// `R_w ω₆`, then θ₆ is the angle from `e` to `R₅ᵀR₄ᵀR_w e` about ω₆.
    fn solve(&self, m6: &Vec3<T>, me: &Vec3<T>, t: [Sc<T>; 3], exact: bool, out: &mut Out<T>) {
        let w = &self.w;
        let back = |v: &Vec3<T>| {
            let v = rot_vec(&w[0], t[0].c, -t[0].s, v);
            let v = rot_vec(&w[1], t[1].c, -t[1].s, &v);
            rot_vec(&w[2], t[2].c, -t[2].s, &v)
        };
        let (rw6, rwe) = (back(m6), back(me));
        let s = sp2_sc(&w[3], &w[4], &w[5], &rw6);
        let ok = exact && s.is_exact();
        let (arr, n) = s.to_array();
        let e = &self.e;
        for &(t4, t5) in arr.iter().take(n) {
            let f = rot_vec(&w[3], t4.c, -t4.s, &rwe);
            let f = rot_vec(&w[4], t5.c, -t5.s, &f);
            let t6 = atan2(w[5].dot(&e.cross(&f)), e.dot(&f));
            out.push([t[0].t, t[1].t, t[2].t, t4.t, t5.t, t6], ok);
        }
    }
}

/// Spherical wrist, axes 1 and 2 intersecting (PUMA-like).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Intersecting<T: Real> {
    wrist: Wrist<T>,
    /// Wrist centre at home.
    pw: Vec3<T>,
    /// Intersection of axes 1 and 2.
    r12: Vec3<T>,
    /// θ₃: rotate the wrist centre about axis 3 to a distance from `r12`.
    sp3: Sp3<T>,
    /// The wrist centre minus `r₃`, split about axis 3.
    l3s: Split<T>,
    /// `r₃ − r₁₂`.
    r32: Vec3<T>,
}

impl<T: Real> Intersecting<T> {
    pub(super) fn new(axes: &Axes<T>, pw: Vec3<T>, r12: Vec3<T>) -> Self {
        let (w, r) = (&axes.w, &axes.r);
        Self {
            wrist: Wrist::new(axes),
            pw,
            r12,
            sp3: Sp3::new(&w[2], &(pw - r[2]), &(r12 - r[2])),
            l3s: Split::new(&w[2], &(pw - r[2])),
            r32: r[2] - r12,
        }
    }

    /// θ₃ by subproblem 3 (the wrist centre's distance from the intersection), θ₁, θ₂
    /// by subproblem 2, then the wrist.
    pub(super) fn solve(&self, g: &Pose<T>, out: &mut Out<T>) {
        let w = &self.wrist.w;
        let pwd = g.transform_point(&self.pw);
        let v = pwd - self.r12;
        let (m6, me) = self.wrist.targets(g);
        let s3 = self.sp3.solve(v.norm());
        let (a3, n3) = s3.to_array();
        for &t3 in a3.iter().take(n3) {
            // e₃ p_w − r₁₂
            let u = self.r32 + self.l3s.rot(t3.c, t3.s);
            let s12 = sp2_sc(&w[0], &w[1], &u, &v);
            let (a12, n12) = s12.to_array();
            for &(t1, t2) in a12.iter().take(n12) {
                let ex = s3.is_exact() && s12.is_exact();
                self.wrist.solve(&m6, &me, [t1, t2, t3], ex, out);
            }
        }
    }
}

/// Spherical wrist, axes 2 and 3 parallel (offset shoulder).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Parallel<T: Real> {
    wrist: Wrist<T>,
    /// Wrist centre at home, the point `r₁` on axis 1.
    pw: Vec3<T>,
    r1: Vec3<T>,
    theta1: Theta1<T>,
    /// θ₃: rotate the wrist centre about axis 3 to a distance from `r₂`.
    sp3: Sp3<T>,
    /// The wrist centre minus `r₃`, split about axis 3.
    l3s: Split<T>,
    /// `r₃ − r₂`, `r₁ − r₂`.
    r32: Vec3<T>,
    r12: Vec3<T>,
}

impl<T: Real> Parallel<T> {
    pub(super) fn new(axes: &Axes<T>, pw: Vec3<T>) -> Self {
        let (w, r) = (&axes.w, &axes.r);
        Self {
            wrist: Wrist::new(axes),
            pw,
            r1: r[0],
            theta1: Theta1::new(&w[0], &r[0], &w[1], &pw),
            sp3: Sp3::new(&w[2], &(pw - r[2]), &(r[1] - r[2])),
            l3s: Split::new(&w[2], &(pw - r[2])),
            r32: r[2] - r[1],
            r12: r[0] - r[1],
        }
    }

    /// θ₁ by subproblem 4 (the wrist centre's offset along ω₂), θ₃ by subproblem 3,
    /// θ₂ by subproblem 1, then the wrist.
    pub(super) fn solve(&self, g: &Pose<T>, out: &mut Out<T>) {
        let w = &self.wrist.w;
        let u = g.transform_point(&self.pw) - self.r1;
        let (m6, me) = self.wrist.targets(g);
        let s1 = self.theta1.solve(&u);
        let (a1, n1) = s1.to_array();
        for &phi in a1.iter().take(n1) {
            // y − r₂ for y = e^{ξ̂₁φ} p_wd
            let y = self.r12 + rot_vec(&w[0], phi.c, phi.s, &u);
            let t1 = neg_sc(phi);
            let s3 = self.sp3.solve(y.norm());
            let (a3, n3) = s3.to_array();
            for &t3 in a3.iter().take(n3) {
                let p3 = self.r32 + self.l3s.rot(t3.c, t3.s);
                let s2 = sp1_sc(&w[1], &p3, &y);
                let ex = s1.is_exact() && s3.is_exact() && s2.is_exact();
                self.wrist.solve(&m6, &me, [t1, s2.first(), t3], ex, out);
            }
        }
    }
}
