//! The spherical-wrist families (axes 4, 5, 6 meet in the wrist centre): the position
//! of the wrist centre fixes θ₁, θ₂, θ₃, the orientation then fixes the wrist.
//!
//! - [`Intersecting`] (axes 1 and 2 intersect, PUMA-like): θ₃ by subproblem 3, θ₁, θ₂
//!   by subproblem 2;
//! - [`Parallel`] (axes 2 and 3 parallel, offset shoulder): θ₁ by subproblem 4, θ₃ by
//!   subproblem 3, θ₂ by subproblem 1.

use super::classify::Axes;
use super::common::{neg_sc, normal_to, Out, Theta1};
use crate::ik::subproblems::{rot_vec, sp1_sc, sp2_sc, Sc, Solutions, Sp3, Split};
use crate::ik::trig::atan2;
use crate::pose::Pose;
use crate::scalar::{lit, sqrt_eps, Real, Vec3};

/// The wrist (axes 4, 5, 6), solved for given θ₁..θ₃.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Wrist<T: Real> {
    w: [Vec3<T>; 6],
    /// A unit vector normal to `ω₆`.
    e: Vec3<T>,
    /// Subproblem 2 for θ₄, θ₅ with the axes fixed.
    sp2: WristSp2<T>,
}

/// Subproblem 2 of the wrist, `exp(ω̂₄θ₄) exp(ω̂₅θ₅) ω₆ = v` for a unit `v`, with
/// everything that depends only on the axes computed once: as
/// [`sp2_sc`](crate::ik::subproblems::sp2_sc) on `(ω₄, ω₅, ω₆, v)`, whose general
/// form it falls back to wherever that takes a degenerate branch (a vector within the
/// tolerance of an axis: the wrist singularity).
#[derive(Clone, Copy, Debug, PartialEq)]
struct WristSp2<T: Real> {
    /// `ω₄ × ω₅`, `1/‖ω₄ × ω₅‖²`, `ω₄ᵀω₅`, `1/((ω₄ᵀω₅)² − 1)`, `ω₅ᵀω₆`.
    x: Vec3<T>,
    inv_x2: T,
    c45: T,
    inv_den: T,
    w56: T,
    /// `ω₆` normal to `ω₅` (`up`, its squared length `h2` and length `nu`) and
    /// `ω₅ × ω₆`: θ₅ has cosine and sine `upᵀc`, `(ω₅ × ω₆)ᵀc`, times `1/(nu ‖c′‖)`.
    up: Vec3<T>,
    h2: T,
    nu: T,
    cr: Vec3<T>,
    /// `64 ε · 2/‖ω₄ × ω₅‖²`: the rounding of γ².
    g2tol: T,
    /// True when the axes themselves are degenerate (the general form always).
    general: bool,
}

impl<T: Real> WristSp2<T> {
    fn new(w4: &Vec3<T>, w5: &Vec3<T>, w6: &Vec3<T>) -> Self {
        let one = T::one();
        let x = w4.cross(w5);
        let x2 = x.norm_squared();
        let c45 = w4.dot(w5);
        let up = w6 - w5 * w5.dot(w6);
        let h2 = up.norm_squared();
        let nu = h2.sqrt();
        let t = sqrt_eps::<T>() * lit::<T>(2.0);
        Self {
            x,
            inv_x2: one / x2,
            c45,
            inv_den: one / (c45 * c45 - one),
            w56: w5.dot(w6),
            up,
            h2,
            nu,
            cr: w5.cross(w6),
            g2tol: lit::<T>(128.0) * T::default_epsilon() / x2,
            general: x2.sqrt() <= sqrt_eps::<T>() || nu <= t,
        }
    }

    /// θ₄, θ₅ with cosines and sines, as `sp2_sc(ω₄, ω₅, ω₆, v)`.
    #[inline(always)]
    fn solve(&self, w: &[Vec3<T>; 6], v: &Vec3<T>) -> Solutions<(Sc<T>, Sc<T>)> {
        let (w4, w5) = (&w[3], &w[4]);
        let general = || sp2_sc(w4, w5, &w[5], v);
        if self.general {
            return general();
        }
        let one = T::one();
        // ‖u‖ = ‖ω₆‖ = 1 and ‖v‖ = 1 to rounding: the scale of the tolerances is 1.
        let t = sqrt_eps::<T>() * lit::<T>(2.0);
        let norms_ok = (v.norm_squared() - one).abs() <= t;
        let dv = w4.dot(v);
        let a = (self.c45 * self.w56 - dv) * self.inv_den;
        let b = (self.c45 * dv - self.w56) * self.inv_den;
        // v normal to ω₄ (its length is θ₄'s subproblem-1 `‖v′‖`).
        let p1 = v - w4 * dv;
        let h1 = p1.norm_squared();
        let nv4 = h1.sqrt();
        if nv4 <= t {
            return general();
        }
        let g2 = if h1 <= self.h2 {
            h1 * self.inv_x2 - b * b
        } else {
            self.h2 * self.inv_x2 - a * a
        };
        let base = w4 * a + w5 * b;
        let w4v = w4.cross(v);
        // θ₅ rotates ω₆ onto c about ω₅; θ₄ = −φ for φ rotating v onto c about ω₄.
        let finish = |c: Vec3<T>| -> Option<(Sc<T>, Sc<T>, bool)> {
            let (d5, d4) = (w5.dot(&c), w4.dot(&c));
            let n5 = (c - w5 * d5).norm();
            let n4 = (c - w4 * d4).norm();
            if n5 <= t || n4 <= t {
                return None;
            }
            let (c5, s5) = (self.up.dot(&c), self.cr.dot(&c));
            let k5 = one / (self.nu * n5);
            let (c4, s4) = (p1.dot(&c), w4v.dot(&c));
            let k4 = one / (nv4 * n4);
            let phi = atan2(s4, c4);
            let exact = (self.w56 - d5).abs() <= t
                && (self.nu - n5).abs() <= t
                && (dv - d4).abs() <= t
                && (nv4 - n4).abs() <= t;
            Some((
                Sc {
                    t: if phi >= T::pi() { phi } else { -phi },
                    c: c4 * k4,
                    s: -s4 * k4,
                },
                Sc {
                    t: atan2(s5, c5),
                    c: c5 * k5,
                    s: s5 * k5,
                },
                exact,
            ))
        };
        if g2 >= T::zero() {
            let g = g2.sqrt();
            let (Some((a4, a5, e1)), Some((b4, b5, e2))) =
                (finish(base + self.x * g), finish(base - self.x * g))
            else {
                return general();
            };
            if !(norms_ok && e1 && e2) {
                return Solutions::Approximate((a4, a5));
            }
            Solutions::Two((a4, a5), (b4, b5))
        } else {
            let Some((a4, a5, e)) = finish(base) else {
                return general();
            };
            if !(norms_ok && e) || g2 < -self.g2tol {
                Solutions::Approximate((a4, a5))
            } else {
                Solutions::One((a4, a5))
            }
        }
    }
}

impl<T: Real> Wrist<T> {
    fn new(axes: &Axes<T>) -> Self {
        let w = &axes.w;
        Self {
            w: *w,
            e: normal_to(&w[5]),
            sp2: WristSp2::new(&w[3], &w[4], &w[5]),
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
        let s = self.sp2.solve(w, &rw6);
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
