//! The three-parallel family (axes 2, 3, 4 parallel, 5 and 6 intersecting; UR-like):
//! θ₁ by subproblem 4 (the offset of `p₅₆` along ω₂), θ₅ by subproblem 4 (ω₆'s
//! component along ω₂), θ₆ by subproblem 1, θ₃ by subproblem 3 and θ₂ by subproblem 1
//! in the plane of axes 2–4, θ₄ from the sum θ₂ + θ₃ + θ₄.

use super::classify::Axes;
use super::common::{neg_sc, normal_to, Out, Slots, Theta1};
use crate::ik::subproblems::{rot_z, sp1_of, sp3, wrap, Harmonic, Sc, Solutions, Sp3, Split};
use crate::ik::trig::atan2;
use crate::pose::Pose;
use crate::scalar::{lit, sqrt_eps, Mat3, Real, Vec3};
use crate::spatial::Twist;
use crate::twist;

/// The three-parallel solver and its target-independent constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct ThreeParallel<T: Real> {
    /// Screws in solving order, their directions and points (for the wrist
    /// singularity's θ₆).
    s: [Twist<T>; 6],
    w: [Vec3<T>; 6],
    r: [Vec3<T>; 6],
    /// The axis-5/6 intersection at home.
    pw: Vec3<T>,
    /// The frame of axis 6, `W = [e₆ f₆ ω₆]` (right-handed, ω₆ its z): the
    /// wrist's vectors are kept in its coordinates, where a rotation about ω₆ is a
    /// plane rotation of x and y and a component along ω₆ is z.
    w6f: Mat3<T>,
    /// `(R_h⁻¹ W, h⁻¹ p₅₆)` for the chain's home `h` (see
    /// [`ThreeParallel::solve_target`]; unused for a chain solved in reversed order).
    home_inv_w: (Mat3<T>, Vec3<T>),
    /// The middle of the reachable range of `‖e₃ r₄ − r₂‖` (used to pick θ₆ when it
    /// is free at the wrist singularity θ₅ = 0).
    mid_reach: T,
    /// θ₁ by subproblem 4 (the offset of `p₅₆` along ω₂).
    theta1: Theta1<T>,
    /// θ₃ by subproblem 3 with fixed points: rotate `r₄` about axis 3 to a distance
    /// from the axis-2 point.
    sp3: Sp3<T>,
    /// θ₅: `A₅ cos θ₅ + B₅ sin θ₅ = ω₂ᵀ(R₁ᵀR ω₆) − k5`.
    h5: Harmonic<T>,
    k5: T,
    /// `K = 1 − k5² − A₅² − B₅²`, for the quadrature `Q² = ‖b⊥ω₆‖² − K + 2 k5 C`
    /// of the θ₅ equation (0 for the usual orthogonal wrist axes).
    kq5: T,
    /// `ω₂`, `r₄ − p₅₆` and `e` split about axis 5, in the frame of axis 6.
    wp5: Split<T>,
    v5: Split<T>,
    e5: Split<T>,
    /// A unit vector normal to `ω₂` (with `f = ω₂ × e`, the basis of the plane of
    /// axes 2–4).
    e: Vec3<T>,
    /// `θ₄ = σ4 (θ₂₃₄ − θ₂ − σ3 θ₃)` for the directions `ω₃ = σ3 ω₂`, `ω₄ = σ4 ω₂`.
    sigma3: T,
    sigma4: T,
    /// `e`, `f`, `ω₂` split about axis 1.
    e0: Split<T>,
    f0: Split<T>,
    wp0: Split<T>,
    /// In `(e, f, ω₂)` coordinates: `r₁ − r₂`; the planar `r₃ − r₂` and `r₄ − r₃`
    /// with `ω₂ × (r₄ − r₃)` (times σ3); `ω₂ᵀ(r₄ − r₂)`.
    y0: [T; 3],
    l2: [T; 2],
    l3: [T; 2],
    l3p: [T; 2],
    z4: T,
}

/// Subproblem 1 for unit vectors `a`, `b` given in the frame of axis 6 (rotate `a`
/// onto `b` about ω₆ = z): as [`sp1`](crate::ik::subproblems::sp1) with
/// `‖a‖ = ‖b‖ = 1`, and whether the angle is undetermined (`a` or `b` on the axis to
/// rounding; else, even within the tolerance of the axis, the angle returned is the
/// best one). The components normal to ω₆ are the x, y parts: their lengths and
/// products from `aᵀb`, `a_z` instead would cancel catastrophically when `a`, `b` are
/// close to ω₆ (next to the wrist singularity).
#[inline(always)]
fn sp1_unit<T: Real>(a: &Vec3<T>, b: &Vec3<T>) -> (Solutions<Sc<T>>, bool) {
    let (nu2, nv2) = (a.x * a.x + a.y * a.y, b.x * b.x + b.y * b.y);
    let t = lit::<T>(2.0) * sqrt_eps::<T>();
    let (s, c) = (a.x * b.y - a.y * b.x, a.x * b.x + a.y * b.y);
    let sol = sp1_of(nu2.sqrt(), nv2.sqrt(), s, c, t, (a.z - b.z).abs() <= t);
    // `a` or `b` on the axis to rounding: the angle is free.
    let noise = lit::<T>(64.0) * T::default_epsilon();
    let n2 = noise * noise;
    (sol, nu2 <= n2 || nv2 <= n2)
}

/// Subproblem 1 about an axis `ω` for `u = (q, zu)`, `v = (y, zv)` given in an
/// orthonormal frame `(e, f, ω)` (`ny = ‖y‖`), with the tolerance `t` (`√ε(1 + s)`,
/// `s` the larger of `‖u‖` and `‖v‖`) and the degenerate cases of
/// [`sp1`](crate::ik::subproblems::sp1) and `axial_ok = |zu − zv| ≤ t`: the angle, as
/// a multiple of its sine and cosine, and whether it is exact.
#[inline(always)]
fn planar_sp1<T: Real>(q: [T; 2], y: [T; 2], ny: T, axial_ok: bool, t: T) -> (T, T, bool) {
    let nq = (q[0] * q[0] + q[1] * q[1]).sqrt();
    let (zero, one) = (T::zero(), T::one());
    if nq <= t {
        return (zero, one, ny <= t && axial_ok);
    }
    if ny <= t {
        return (zero, one, false);
    }
    (
        q[0] * y[1] - q[1] * y[0],
        q[0] * y[0] + q[1] * y[1],
        axial_ok && (nq - ny).abs() <= t,
    )
}

/// `+1` for the first root of a pair (`φ + s`), `−1` for the second.
#[inline(always)]
fn sign<T: Real>(j: usize) -> T {
    if j == 0 {
        T::one()
    } else {
        -T::one()
    }
}

/// Three parallel, per θ₁ (see [`ThreeParallel::tp_theta1`]).
#[derive(Clone, Copy)]
struct TpTheta1<T: Real> {
    t1: Sc<T>,
    me: Vec3<T>,
    mf: Vec3<T>,
    b: Vec3<T>,
    y0: [T; 3],
    s5: Solutions<Sc<T>>,
}

/// Three parallel, per (θ₁, θ₅) (see [`ThreeParallel::tp_theta5`]): θ₆, `y − r₂` in
/// `(e, f, ω₂)` coordinates, its planar and full lengths.
#[derive(Clone, Copy)]
struct TpTheta5<T: Real> {
    s6: Solutions<Sc<T>>,
    t6: Sc<T>,
    y: [T; 3],
    ny: T,
    nyz: T,
}

impl<T: Real> ThreeParallel<T> {
    /// The constants for the axes `axes` with axes 5 and 6 meeting in `pw`, for the
    /// chain with home pose `home_inv⁻¹`.
    pub(super) fn new(axes: &Axes<T>, pw: Vec3<T>, home_inv: &Pose<T>) -> Self {
        let (w, r) = (&axes.w, &axes.r);
        let mid_reach = {
            let (u, v) = (r[3] - r[2], r[1] - r[2]);
            let (up, vp) = (u - w[2] * w[2].dot(&u), v - w[2] * w[2].dot(&v));
            let ax = w[2].dot(&(u - v));
            (up.norm_squared() + vp.norm_squared() + ax * ax).sqrt()
        };
        let (wp, w5, w6) = (w[1], w[4], w[5]);
        let e6 = normal_to(&w6);
        let w6f = Mat3::from_columns(&[e6, w6.cross(&e6), w6]);
        // In the frame of axis 6.
        let in6 = |x: &Vec3<T>| w6f.tr_mul(x);
        let up = w6 - w5 * w5.dot(&w6);
        let h5 = Harmonic::new(wp.dot(&up), wp.dot(&w5.cross(&w6)));
        let k5 = wp.dot(&w5) * w5.dot(&w6);
        let e = normal_to(&wp);
        let f = wp.cross(&e);
        let sign = |x: T| if x < T::zero() { -T::one() } else { T::one() };
        let sigma3 = sign(w[2].dot(&wp));
        let r01 = r[0] - r[1];
        let (d2, d3) = (r[2] - r[1], r[3] - r[2]);
        let l3 = [e.dot(&d3), f.dot(&d3)];
        Self {
            s: axes.s,
            w: *w,
            r: *r,
            pw,
            w6f,
            home_inv_w: (home_inv.rotation * w6f, home_inv.transform_point(&pw)),
            mid_reach,
            theta1: Theta1::new(&w[0], &r[0], &w[1], &pw),
            sp3: Sp3::new(&w[2], &(r[3] - r[2]), &(r[1] - r[2])),
            h5,
            k5,
            kq5: T::one() - k5 * k5 - h5.rho2(),
            wp5: Split::new(&in6(&w5), &in6(&wp)),
            v5: Split::new(&in6(&w5), &in6(&(r[3] - pw))),
            e5: Split::new(&in6(&w5), &in6(&e)),
            e,
            sigma3,
            sigma4: sign(w[3].dot(&wp)),
            e0: Split::new(&w[0], &e),
            f0: Split::new(&w[0], &f),
            wp0: Split::new(&w[0], &wp),
            y0: [e.dot(&r01), f.dot(&r01), wp.dot(&r01)],
            l2: [e.dot(&d2), f.dot(&d2)],
            l3,
            l3p: [-sigma3 * l3[1], sigma3 * l3[0]],
            z4: wp.dot(&(r[3] - r[1])),
        }
    }

    fn e(&self, i: usize, th: T) -> Pose<T> {
        match self.s.get(i) {
            Some(x) => twist::exp_joint(x, th),
            None => Pose::identity(),
        }
    }

    /// Axes 2, 3, 4 parallel, 5 and 6 intersecting (UR-like): θ₁ by subproblem 4 (the
    /// offset of `p₅₆` along ω₂), θ₅ by subproblem 4 (ω₆'s component along ω₂), θ₆ by
    /// subproblem 1, θ₃ by subproblem 3 and θ₂ by subproblem 1 in the plane of axes
    /// 2–4, θ₄ from the sum θ₂ + θ₃ + θ₄. Sines and cosines come from the
    /// subproblems, never from `sin`/`cos`.
    pub(super) fn solve(&self, g: &Pose<T>, out: &mut Out<T>) {
        // R_G W: Mᵀ of the basis below comes out in the frame of axis 6.
        self.solve_in(&(g.rotation * self.w6f), &g.transform_point(&self.pw), out);
    }

    /// [`ThreeParallel::solve`] for `G = target · h⁻¹` (a chain solved in its own
    /// order) without forming `G`: `R_G W = R_t (R_h⁻¹ W)`, `G p₅₆ = target (h⁻¹ p₅₆)`.
    #[inline(always)]
    pub(super) fn solve_target(&self, target: &Pose<T>, out: &mut Out<T>) {
        let (hw, hp) = &self.home_inv_w;
        self.solve_in(&(target.rotation * hw), &target.transform_point(hp), out);
    }

    /// [`ThreeParallel::solve`] from `rgw = R_G W` and `x = G p₅₆`.
    #[inline(always)]
    fn solve_in(&self, rgw: &Mat3<T>, x: &Vec3<T>, out: &mut Out<T>) {
        let u = x - self.r[0];
        let s1 = self.theta1.solve(&u);
        if let Solutions::Infinite(_) = s1 {
            self.solve_free(rgw, x, &u, out);
        } else {
            self.solve_from(rgw, x, &u, s1, out);
        }
    }

    /// `G` from `rgw = R_G W` and `x = G p₅₆`, for the singular cases' searches.
    fn goal(&self, rgw: &Mat3<T>, x: &Vec3<T>) -> Pose<T> {
        let r = rgw * self.w6f.transpose();
        Pose::new(r, x - r * self.pw)
    }

    /// [`ThreeParallel::solve`] at the shoulder singularity: `p₅₆` on axis 1, θ₁
    /// free, but θ₅, θ₆ and the planar reach depend on it.
    #[cold]
    #[inline(never)]
    fn solve_free(&self, rgw: &Mat3<T>, x: &Vec3<T>, u: &Vec3<T>, out: &mut Out<T>) {
        let phi = neg_sc(self.free_theta1(rgw, x, u));
        self.solve_from(rgw, x, u, Solutions::Infinite(phi), out);
    }

    /// [`ThreeParallel::solve`] for the θ₁ solutions `s1` (as φ = −θ₁), with
    /// `rgw = R_G W`, `x = G p₅₆`.
    #[inline(always)]
    fn solve_from(
        &self,
        rgw: &Mat3<T>,
        x: &Vec3<T>,
        u: &Vec3<T>,
        s1: Solutions<Sc<T>>,
        out: &mut Out<T>,
    ) {
        let p = self;
        let u = *u;
        // Every angle is known by its sine and cosine first; the angles themselves
        // (all atan2) are evaluated together at the end, several per vector operation.
        // Slots by branch (θ₁ branch i, θ₅ branch j, θ₃ branch k; b5 = 2i + j,
        // b3 = 2b5 + k): θ₁ at i; θ₆ at 4 + b5, θ₂₃₄ at 8 + b5, θ₂ at 16 + b3. A pair of
        // roots φ ± s around a phase φ known in advance (θ₅, θ₃) needs only s: at
        // 2 + i for θ₅, 12 + b5 for θ₃; other cases know their angle already.
        let mut at = Slots::<T, 24>::new();
        let mut sol = [None; 8];
        // θ = base + sign·slot for θ₅ (per b5) and θ₃ (per b3).
        let (mut b5s, mut b3s) = ([(T::zero(), T::zero()); 4], [(T::zero(), T::zero()); 8]);
        let (ph5, th0) = (p.h5.phase(), p.sp3.phase());
        let (a1, n1) = s1.to_array();
        for (i, &phi) in a1.iter().take(n1).enumerate() {
            let st = self.tp_theta1(rgw, &u, neg_sc(phi));
            at.put(i, st.t1);
            let two5 = matches!(st.s5, Solutions::Two(..));
            if two5 {
                at.put_yx(2 + i, st.s5.first().rel(ph5).s, st.s5.first().rel(ph5).c);
            }
            let (a5, n5) = st.s5.to_array();
            for (j, &t5) in a5.iter().take(n5).enumerate() {
                let b5 = 2 * i + j;
                let s5t = self.tp_theta5(rgw, x, &st, t5);
                let (t6, y, ny, nyz) = (s5t.t6, s5t.y, s5t.ny, s5t.nyz);
                if let Some(x) = b5s.get_mut(b5) {
                    *x = if two5 {
                        (ph5.t, sign(j))
                    } else {
                        (t5.t, T::zero())
                    };
                }
                at.put(4 + b5, t6);
                // θ₂ + θ₃ + θ₄ from R₂R₃R₄ e = M R₆ᵀR₅ᵀ e.
                let h = rot_z(t6.c, -t6.s, &p.e5.rot(t5.c, -t5.s));
                at.put_yx(8 + b5, st.mf.dot(&h), st.me.dot(&h));
                let s3 = p.sp3.solve_lazy(nyz);
                let two3 = matches!(s3, Solutions::Two(..));
                if two3 {
                    let r = s3.first().rel(th0);
                    at.put_yx(12 + b5, r.s, r.c);
                }
                // Subproblem 1's tolerance for θ₂, from ‖e₃r₄ − r₂‖ ≈ ‖y − r₂‖ (a
                // larger ‖e₃r₄ − r₂‖ fails the length test whatever the tolerance).
                let t2tol = sqrt_eps::<T>() * (T::one() + nyz.max(ny + p.z4.abs()));
                let axial_ok = (p.z4 - y[2]).abs() <= t2tol;
                let ex = s1.is_exact() && st.s5.is_exact() && s5t.s6.is_exact() && s3.is_exact();
                let (a3, n3) = s3.to_array();
                for (k, &t3) in a3.iter().take(n3).enumerate() {
                    let b3 = 2 * b5 + k;
                    // θ₂ by subproblem 1 in the plane: rotate e₃ r₄ − r₂ onto y − r₂.
                    let q = [
                        p.l2[0] + t3.c * p.l3[0] + t3.s * p.l3p[0],
                        p.l2[1] + t3.c * p.l3[1] + t3.s * p.l3p[1],
                    ];
                    let (s2, c2, ex2) = planar_sp1(q, [y[0], y[1]], ny, axial_ok, t2tol);
                    at.put_yx(16 + b3, s2, c2);
                    if let (Some(e), Some(x)) = (sol.get_mut(b3), b3s.get_mut(b3)) {
                        *e = Some(ex && ex2);
                        *x = if two3 {
                            (th0.t, sign(k))
                        } else {
                            (t3.t, T::zero())
                        };
                    }
                }
            }
        }
        let t = at.eval(24);
        let t = |k: usize| t.get(k).copied().unwrap_or(T::zero());
        for (b3, e) in sol.iter().enumerate() {
            if let Some(exact) = *e {
                let (i, b5) = (b3 / 4, b3 / 2);
                let ((c5, k5), (c3, k3)) = (b5s[b5 % 4], b3s[b3 % 8]);
                let t5 = wrap(c5 + k5 * t(2 + i));
                let t3 = wrap(c3 + k3 * t(12 + b5));
                let t2 = t(16 + b3);
                let t4 = wrap(p.sigma4 * (t(8 + b5) - t2 - p.sigma3 * t3));
                out.push([t(i), t2, t3, t4, t5, t(4 + b5)], exact);
            }
        }
    }

    /// Three parallel, for one θ₁: with M = R₁ᵀ R_G = R₂R₃R₄R₅R₆, everything needs
    /// only Mᵀ applied to the basis (e, f, ω₂) of the plane of axes 2–4
    /// (Mᵀx = R_Gᵀ(R₁x)), here in the frame of axis 6 (`rgw = R_G W`, so
    /// `rgwᵀ x = Wᵀ Mᵀ R₁ᵀ x`); θ₅ from ω₂ᵀ R₅ ω₆ = ω₂ᵀ M ω₆ (R₂R₃R₄ keeps ω₂).
    #[inline(always)]
    fn tp_theta1(&self, rgw: &Mat3<T>, u: &Vec3<T>, t1: Sc<T>) -> TpTheta1<T> {
        let p = self;
        let (r1e, r1f, r1w) = (
            p.e0.rot(t1.c, t1.s),
            p.f0.rot(t1.c, t1.s),
            p.wp0.rot(t1.c, t1.s),
        );
        let (me, mf) = (rgw.tr_mul(&r1e), rgw.tr_mul(&r1f));
        // (e, f, ω₂) is right-handed orthonormal, and so is its image.
        let b = me.cross(&mf);
        // ω₆ᵀb is b's z.
        let d5 = b.z;
        // The quadrature of the θ₅ equation from ‖b − ω₆ωᵀ₆b‖ = ‖(R₅ᵀω₂)⊥ω₆‖,
        // accurate next to θ₅ = 0 where the equation has a double root (its cosine
        // form alone would give θ₅ to √ε only).
        let c5 = d5 - p.k5;
        let q5 = b.x * b.x + b.y * b.y - p.kq5 + (c5 + c5) * p.k5;
        let s5 = p.h5.solve_q_lazy(c5, q5, T::one() + d5.abs());
        // y − r₂ = r₁ − r₂ + R₁ᵀ(x − r₁) + M R₆ᵀR₅ᵀ(r₄ − p₅₆) for y = e₂e₃ r₄, in
        // (e, f, ω₂) coordinates: here the part without θ₅, θ₆.
        let y0 = [
            p.y0[0] + r1e.dot(u),
            p.y0[1] + r1f.dot(u),
            p.y0[2] + r1w.dot(u),
        ];
        TpTheta1 {
            t1,
            me,
            mf,
            b,
            y0,
            s5,
        }
    }

    /// Three parallel, for one (θ₁, θ₅): θ₆ from R₆ᵀR₅ᵀ ω₂ = Mᵀ ω₂, then y − r₂.
    #[inline(always)]
    fn tp_theta5(&self, rgw: &Mat3<T>, x: &Vec3<T>, st: &TpTheta1<T>, t5: Sc<T>) -> TpTheta5<T> {
        let p = self;
        let a = p.wp5.rot(t5.c, -t5.s);
        let (s6, free) = sp1_unit(&a, &st.b);
        let t6 = match s6 {
            // θ₅ = 0: axes 2, 3, 4, 6 parallel and θ₆ free.
            Solutions::Infinite(_) if free => {
                // (θ₅ may have come unevaluated: from its sine and cosine)
                let t6 = self.free_theta6(&self.goal(rgw, x), -st.t1.t, atan2(t5.s, t5.c));
                let (s, c) = t6.sin_cos();
                Sc { t: t6, c, s }
            }
            _ => neg_sc(s6.first()),
        };
        let v = rot_z(t6.c, -t6.s, &p.v5.rot(t5.c, -t5.s));
        let y = [
            st.y0[0] + st.me.dot(&v),
            st.y0[1] + st.mf.dot(&v),
            st.y0[2] + st.b.dot(&v),
        ];
        let ny2 = y[0] * y[0] + y[1] * y[1];
        TpTheta5 {
            s6,
            t6,
            y,
            ny: ny2.sqrt(),
            nyz: (ny2 + y[2] * y[2]).sqrt(),
        }
    }

    /// θ₁ at the shoulder singularity of the three-parallel family (`p₅₆` on axis 1,
    /// so the θ₁ equation holds for every θ₁): any θ₁ for which the rest can be solved
    /// exactly is a solution, and those form intervals. Picks the one with the largest
    /// margin — θ₅ real and the distance for the planar 2R part (axes 2, 3) as far
    /// inside its reachable range as possible — by a grid and golden-section search.
    #[cold]
    #[inline(never)]
    fn free_theta1(&self, rgw: &Mat3<T>, x: &Vec3<T>, u: &Vec3<T>) -> Sc<T> {
        let p = self;
        let (lo, hi, axial) = p.sp3.reach();
        let margin = |th: T| -> T {
            let (s, c) = th.sin_cos();
            let st = self.tp_theta1(rgw, u, Sc { t: th, c, s });
            let x5 = p.h5.ratio(st.b.z - p.k5);
            let real = x5.abs() <= T::one(); // false for NaN
            if !real {
                // No real θ₅: how far off, in the units of the reach.
                return (T::one() - x5.abs()) * (T::one() + hi);
            }
            let (a5, n5) = st.s5.to_array();
            a5.iter()
                .take(n5)
                .fold(-T::max_value().unwrap_or(T::one()), |m, t5| {
                    let nyz = self.tp_theta5(rgw, x, &st, *t5).nyz;
                    let d = (nyz * nyz - axial * axial).max(T::zero()).sqrt();
                    m.max((d - lo).min(hi - d))
                })
        };
        let n = 32;
        let step = T::two_pi() / lit::<T>(f64::from(n));
        let (mut best, mut bm) = (T::zero(), margin(T::zero()));
        for k in 1..n {
            let th = -T::pi() + step * lit::<T>(f64::from(k));
            let m = margin(th);
            if m > bm {
                (best, bm) = (th, m);
            }
        }
        // Golden section on the neighbourhood of the best grid point.
        let r = lit::<T>(0.618_033_988_749_894_8);
        let (mut a, mut b) = (best - step, best + step);
        let (mut x1, mut x2) = (b - r * (b - a), a + r * (b - a));
        let (mut f1, mut f2) = (margin(x1), margin(x2));
        for _ in 0..60 {
            if f1 >= f2 {
                b = x2;
                (x2, f2) = (x1, f1);
                x1 = b - r * (b - a);
                f1 = margin(x1);
            } else {
                a = x1;
                (x1, f1) = (x2, f2);
                x2 = a + r * (b - a);
                f2 = margin(x2);
            }
        }
        if f1.max(f2) > bm {
            best = if f1 >= f2 { x1 } else { x2 };
        }
        let t = wrap(best);
        let (s, c) = t.sin_cos();
        Sc { t, c, s }
    }

    /// θ₆ at the wrist singularity of the three-parallel family (axes 2, 3, 4, 6
    /// parallel, θ₆ free): chosen so that the planar 2R part (axes 2, 3) works
    /// mid-range — rotate `r₄` about axis 6 (undone) to the middle reach from `r₂`.
    #[cold]
    #[inline(never)]
    fn free_theta6(&self, g: &Pose<T>, phi: T, t5: T) -> T {
        let (w, r) = (&self.w, &self.r);
        let a_inv = self.e(0, phi).compose(g).inverse();
        let p = self.e(4, -t5).transform_point(&r[3]);
        let q = a_inv.transform_point(&r[1]);
        -sp3(&w[5], &r[5], &p, &q, self.mid_reach).first()
    }
}
