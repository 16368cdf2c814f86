//! The spherical-wrist families (axes 4, 5, 6 meet in the wrist centre): the position
//! of the wrist centre fixes θ₁, θ₂, θ₃, the orientation then fixes the wrist.
//!
//! - [`Intersecting`] (axes 1 and 2 intersect, PUMA-like): θ₃ by subproblem 3, θ₁, θ₂
//!   by subproblem 2;
//! - [`Parallel`] (axes 2 and 3 parallel, offset shoulder): θ₁ by subproblem 4, θ₃ by
//!   subproblem 3, θ₂ by subproblem 1.

use super::classify::Axes;
use super::common::{neg_sc, normal_to, Out, Slots, Theta1};
use crate::ik::subproblems::{rot_vec, rot_z, sp1_sc, sp2_sc, Sc, Solutions, Sp3, Split};
use crate::pose::Pose;
use crate::scalar::{lit, sqrt_eps, Mat3, Real, Vec3};

/// A spherical-wrist solver: the wrist (axes 4, 5, 6) with the wrist centre and its
/// targets, and the arm (axes 1, 2, 3) of one family ([`Intersecting`] or
/// [`Parallel`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Spherical<T: Real, A> {
    wrist: Wrist<T>,
    /// For a chain solved in its own order (see [`Wrist::homed`]).
    home: FromHome<T>,
    /// Wrist centre at home.
    pw: Vec3<T>,
    arm: A,
}

/// The arm (axes 1, 2, 3) of a spherical-wrist family.
pub(super) trait Arm<T: Real> {
    /// Every θ₁, θ₂, θ₃ that puts the wrist centre at `G p_w` (from `[G p_w, R_G ω₆,
    /// R_G e]`), each handed to the wrist with the orientation part.
    fn solve_in(&self, wrist: &Wrist<T>, targets: [Vec3<T>; 3], out: &mut Out<T>);
}

impl<T: Real, A: Arm<T>> Spherical<T, A> {
    fn with_arm(axes: &Axes<T>, pw: Vec3<T>, home_inv: &Pose<T>, arm: A) -> Self {
        let wrist = Wrist::new(axes);
        Self {
            wrist,
            home: wrist.homed(home_inv, &pw),
            pw,
            arm,
        }
    }

    /// The solutions for `G` (a chain solved in reversed order).
    #[inline(always)]
    pub(super) fn solve(&self, g: &Pose<T>, out: &mut Out<T>) {
        let targets = self.wrist.targets(g, &self.pw);
        self.arm.solve_in(&self.wrist, targets, out);
    }

    /// [`Spherical::solve`] for `G = target · h⁻¹` (a chain in its own order),
    /// without forming `G`.
    #[inline(always)]
    pub(super) fn solve_target(&self, target: &Pose<T>, out: &mut Out<T>) {
        let targets = self.home.targets(target);
        self.arm.solve_in(&self.wrist, targets, out);
    }
}

/// The wrist (axes 4, 5, 6), solved for given θ₁..θ₃.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Wrist<T: Real> {
    /// The axes (base coordinates, for the families' shoulders).
    w: [Vec3<T>; 6],
    /// A unit vector normal to `ω₆`.
    e: Vec3<T>,
    /// The wrist's frame `W = [e₄ f₄ ω₄]` (right-handed, ω₄ its z), and the axes in
    /// its coordinates (`l[3]` exactly z): the wrist is solved there, where the
    /// rotation by θ₄ is a plane rotation and subproblem 2's products with ω₄ are
    /// free (see [`AxisZ`]). Everything below is in these coordinates.
    frame: Mat3<T>,
    l: [Vec3<T>; 6],
    /// `e` and `ω₆ × e` split about `ω₅` (θ₆ from `R₅e` and `R₅(ω₆ × e)`).
    e5: Split<T>,
    f5: Split<T>,
    /// `σ` with `ω₃ = σω₂` to rounding (axes 2 and 3 parallel: `R₂R₃` one rotation
    /// about `ω₂` by `θ₂ + σθ₃`).
    sigma23: Option<T>,
    /// Subproblem 2 for θ₄, θ₅: the axes, and `ω₆` split about `ω₅`.
    sp2: FixedSp2<T>,
    w6: Sp2Point<T>,
}

/// A unit axis `ω` as [`FixedSp2::solve`] uses its first one: any unit vector, or
/// [`AxisZ`], where the products with it cost nothing.
trait Axis<T: Real>: Copy {
    /// `ωᵀv`.
    fn along(self, v: &Vec3<T>) -> T;
    /// `v − ω d` for `d = ωᵀv`: the part of `v` normal to `ω`.
    fn normal(self, v: &Vec3<T>, d: T) -> Vec3<T>;
    /// `ω × v`.
    fn cross(self, v: &Vec3<T>) -> Vec3<T>;
    /// `v + ω a`.
    fn add_scaled(self, v: Vec3<T>, a: T) -> Vec3<T>;
}

impl<T: Real> Axis<T> for &Vec3<T> {
    #[inline(always)]
    fn along(self, v: &Vec3<T>) -> T {
        self.dot(v)
    }
    #[inline(always)]
    fn normal(self, v: &Vec3<T>, d: T) -> Vec3<T> {
        v - self * d
    }
    #[inline(always)]
    fn cross(self, v: &Vec3<T>) -> Vec3<T> {
        Vec3::cross(self, v)
    }
    #[inline(always)]
    fn add_scaled(self, v: Vec3<T>, a: T) -> Vec3<T> {
        self * a + v
    }
}

/// The axis `(0, 0, 1)` of a frame chosen so (the wrist's).
#[derive(Clone, Copy)]
struct AxisZ;

impl<T: Real> Axis<T> for AxisZ {
    #[inline(always)]
    fn along(self, v: &Vec3<T>) -> T {
        v.z
    }
    #[inline(always)]
    fn normal(self, v: &Vec3<T>, _: T) -> Vec3<T> {
        Vec3::new(v.x, v.y, T::zero())
    }
    #[inline(always)]
    fn cross(self, v: &Vec3<T>) -> Vec3<T> {
        Vec3::new(-v.y, v.x, T::zero())
    }
    #[inline(always)]
    fn add_scaled(self, v: Vec3<T>, a: T) -> Vec3<T> {
        Vec3::new(v.x, v.y, v.z + a)
    }
}

/// Subproblem 2, `exp(ω̂₁θ₁) exp(ω̂₂θ₂) u = v` (axes through the origin), for two fixed
/// axes, with everything that depends only on them computed once: as
/// [`sp2_sc`](crate::ik::subproblems::sp2_sc), whose general form the caller falls back
/// to wherever that takes a degenerate branch (a vector within the tolerance of an
/// axis: a wrist or shoulder singularity; collinear axes).
#[derive(Clone, Copy, Debug, PartialEq)]
struct FixedSp2<T: Real> {
    /// `ω₁ × ω₂`, `1/‖ω₁ × ω₂‖²`, `ω₁ᵀω₂`, `1/((ω₁ᵀω₂)² − 1)`.
    x: Vec3<T>,
    inv_x2: T,
    c12: T,
    inv_den: T,
    /// `64 ε/‖ω₁ × ω₂‖²`: the rounding of γ², per `1 + scale²`.
    g2tol: T,
    /// True when the axes are (nearly) collinear: the general form always.
    general: bool,
}

/// The vector `u` of [`FixedSp2`] split about `ω₂`: `ω₂ᵀu`, the normal part `u′`, its
/// squared length and length, and `ω₂ × u` (θ₂ has cosine and sine `u′ᵀc`,
/// `(ω₂ × u)ᵀc`, times `1/(‖u′‖ ‖c′‖)`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sp2Point<T: Real> {
    u: Vec3<T>,
    du: T,
    up: Vec3<T>,
    h2: T,
    nu: T,
    cr: Vec3<T>,
}

impl<T: Real> Sp2Point<T> {
    #[inline(always)]
    fn new(w2: &Vec3<T>, u: &Vec3<T>) -> Self {
        let du = w2.dot(u);
        let up = u - w2 * du;
        let h2 = up.norm_squared();
        Self {
            u: *u,
            du,
            up,
            h2,
            nu: h2.sqrt(),
            cr: w2.cross(u),
        }
    }
}

impl<T: Real> FixedSp2<T> {
    fn new(w1: &Vec3<T>, w2: &Vec3<T>) -> Self {
        let one = T::one();
        let x = w1.cross(w2);
        let x2 = x.norm_squared();
        let c12 = w1.dot(w2);
        Self {
            x,
            inv_x2: one / x2,
            c12,
            inv_den: one / (c12 * c12 - one),
            g2tol: lit::<T>(64.0) * T::default_epsilon() / x2,
            general: x2.sqrt() <= sqrt_eps::<T>(),
        }
    }

    /// `(θ₁, θ₂)` with cosines and sines (angles left 0, to be evaluated from them), as
    /// `sp2_sc(ω₁, ω₂, u, v)` with the tolerance `t` for sizes up to `scale`, `norms_ok`
    /// whether `‖u‖ = ‖v‖` to it; `None` where the general form takes a degenerate
    /// branch.
    #[inline(always)]
    fn solve<A: Axis<T>>(
        &self,
        w1: A,
        w2: &Vec3<T>,
        u: &Sp2Point<T>,
        v: &Vec3<T>,
        scale: T,
        norms_ok: bool,
    ) -> Option<Solutions<(Sc<T>, Sc<T>)>> {
        let one = T::one();
        let t = sqrt_eps::<T>() * (one + scale);
        if self.general || u.nu <= t {
            return None;
        }
        let dv = w1.along(v);
        let a = (self.c12 * u.du - dv) * self.inv_den;
        let b = (self.c12 * dv - u.du) * self.inv_den;
        // v normal to ω₁ (its length is θ₁'s subproblem-1 `‖v′‖`).
        let p1 = w1.normal(v, dv);
        let h1 = p1.norm_squared();
        let nv1 = h1.sqrt();
        if nv1 <= t {
            return None;
        }
        // γ²‖x‖² from the smaller normal component (see `sp2_sc`).
        let g2 = if h1 <= u.h2 {
            h1 * self.inv_x2 - b * b
        } else {
            u.h2 * self.inv_x2 - a * a
        };
        let base = w1.add_scaled(w2 * b, a);
        let w1v = w1.cross(v);
        // θ₂ rotates u onto c about ω₂; θ₁ = −φ for φ rotating v onto c about ω₁, for
        // the one or two points c (a loop, not a closure called twice: the host's
        // AVX2 copy would not inline the closure).
        let (cs, n) = if g2 >= T::zero() {
            let g = g2.sqrt();
            ([base + self.x * g, base - self.x * g], 2)
        } else {
            ([base, base], 1)
        };
        let mut found = [(Sc::zero(), Sc::zero()); 2];
        let mut exact = norms_ok;
        for (c, slot) in cs.iter().zip(found.iter_mut()).take(n) {
            let (d2, d1) = (w2.dot(c), w1.along(c));
            let n2 = (c - w2 * d2).norm();
            let n1 = w1.normal(c, d1).norm();
            if n2 <= t || n1 <= t {
                return None;
            }
            let (c2, s2) = (u.up.dot(c), u.cr.dot(c));
            let k2 = one / (u.nu * n2);
            let (c1, s1) = (p1.dot(c), w1v.dot(c));
            let k1 = one / (nv1 * n1);
            exact = exact
                && (u.du - d2).abs() <= t
                && (u.nu - n2).abs() <= t
                && (dv - d1).abs() <= t
                && (nv1 - n1).abs() <= t;
            let z = T::zero();
            *slot = (
                Sc {
                    t: z,
                    c: c1 * k1,
                    s: -s1 * k1,
                },
                Sc {
                    t: z,
                    c: c2 * k2,
                    s: s2 * k2,
                },
            );
        }
        let [a, b] = found;
        Some(if !exact {
            Solutions::Approximate(a)
        } else if n == 2 {
            Solutions::Two(a, b)
        } else if g2 < -self.g2tol * (one + scale * scale) {
            Solutions::Approximate(a)
        } else {
            Solutions::One(a)
        })
    }
}

/// The solutions as they are found, each angle known by its cosine and sine in a
/// slot; [`Pending::finish`] evaluates them all together (34 slots at most: θ₁, θ₂,
/// θ₃ shared by the branches that share them, θ₄, θ₅, θ₆ per solution).
struct Pending<T: Real> {
    at: Slots<T, 36>,
    used: usize,
    sol: [([usize; 6], bool); 8],
    n: usize,
}

impl<T: Real> Pending<T> {
    #[inline(always)]
    fn new() -> Self {
        Self {
            at: Slots::new(),
            used: 0,
            sol: [([0; 6], false); 8],
            n: 0,
        }
    }

    /// A slot for the angle `atan2(y, x)`.
    #[inline(always)]
    fn put_yx(&mut self, y: T, x: T) -> usize {
        let k = self.used;
        self.at.put_yx(k, y, x);
        self.used = k + 1;
        k
    }

    /// A slot for the angle with cosine and sine `a.c`, `a.s`.
    #[inline(always)]
    fn put(&mut self, a: Sc<T>) -> usize {
        self.put_yx(a.s, a.c)
    }

    /// A solution with its angles in slots `k`.
    #[inline(always)]
    fn push(&mut self, k: [usize; 6], exact: bool) {
        if let Some(s) = self.sol.get_mut(self.n) {
            *s = (k, exact);
            self.n += 1;
        }
    }

    /// Evaluates the angles and hands the solutions to `out`, in the order found.
    #[inline(always)]
    fn finish(&self, out: &mut Out<T>) {
        let t = self.at.eval(self.used);
        // A slot past the end (none is) would give NaN, and `out` drops the solution.
        let t = |k: usize| t.get(k).copied().unwrap_or(T::zero() / T::zero());
        for (k, exact) in self.sol.iter().take(self.n) {
            out.push(k.map(t), *exact);
        }
    }
}

impl<T: Real> Wrist<T> {
    fn new(axes: &Axes<T>) -> Self {
        let w = &axes.w;
        let e = normal_to(&w[5]);
        let tol = lit::<T>(16.0) * T::default_epsilon();
        let sigma23 = [T::one(), -T::one()]
            .into_iter()
            .find(|&sg| (w[2] - w[1] * sg).amax() <= tol);
        let e4 = normal_to(&w[3]);
        let frame = Mat3::from_columns(&[e4, w[3].cross(&e4), w[3]]);
        let mut l = w.map(|x| frame.tr_mul(&x));
        if let Some(z) = l.get_mut(3) {
            *z = Vec3::z();
        }
        let le = frame.tr_mul(&e);
        Self {
            w: *w,
            e,
            frame,
            l,
            e5: Split::new(&l[4], &le),
            f5: Split::new(&l[4], &l[5].cross(&le)),
            sigma23,
            sp2: FixedSp2::new(&l[3], &l[4]),
            w6: Sp2Point::new(&l[4], &l[5]),
        }
    }

    /// `G p_w` for the wrist centre `p_w` at home, and `R_G ω₆`, `R_G e` in the
    /// wrist's frame.
    #[inline(always)]
    fn targets(&self, g: &Pose<T>, pw: &Vec3<T>) -> [Vec3<T>; 3] {
        let local = |v: &Vec3<T>| self.frame.tr_mul(&(g.rotation * v));
        [g.transform_point(pw), local(&self.w[5]), local(&self.e)]
    }

    /// `h⁻¹ p_w`, `R_h⁻¹ ω₆`, `R_h⁻¹ e` for the home `h`: with them, [`Wrist::targets`]
    /// of `G = target · h⁻¹` without forming `G` (see [`FromHome::targets`]).
    fn homed(&self, home_inv: &Pose<T>, pw: &Vec3<T>) -> FromHome<T> {
        FromHome {
            at: [
                home_inv.transform_point(pw),
                home_inv.rotation * self.w[5],
                home_inv.rotation * self.e,
            ],
            frame: self.frame,
        }
    }
}

/// The wrist's fixed points and vectors mapped by the inverse home pose (see
/// [`Wrist::homed`]).
#[derive(Clone, Copy, Debug, PartialEq)]
struct FromHome<T: Real> {
    at: [Vec3<T>; 3],
    /// The wrist's frame.
    frame: Mat3<T>,
}

impl<T: Real> FromHome<T> {
    /// [`Wrist::targets`] of `G = target · h⁻¹`.
    #[inline(always)]
    fn targets(&self, target: &Pose<T>) -> [Vec3<T>; 3] {
        let [p, w6, e] = &self.at;
        let local = |v: &Vec3<T>| self.frame.tr_mul(&(target.rotation * v));
        [target.transform_point(p), local(w6), local(e)]
    }
}

impl<T: Real> Wrist<T> {
    /// Wrist (axes 4, 5, 6) for given θ₁..θ₃ (`t`, in slots `k`): `R₄R₅R₆ = R_w =
    /// (R₁R₂R₃)ᵀ R_G`, from `m6 = R_G ω₆` and `me = R_G e` (`e ⟂ ω₆`) in the wrist's
    /// frame: subproblem 2 rotates `ω₆` onto `R_w ω₆`, then θ₆ is the angle from `e`
    /// to `R₅ᵀR₄ᵀR_w e` about ω₆.
    #[inline(always)]
    fn solve(
        &self,
        m6: &Vec3<T>,
        me: &Vec3<T>,
        t: [Sc<T>; 3],
        k: [usize; 3],
        exact: bool,
        at: &mut Pending<T>,
    ) {
        let w = &self.l;
        // (R₁R₂R₃)ᵀ v; with axes 2 and 3 parallel, R₃ᵀR₂ᵀ is one rotation about ω₂.
        let t23 = self.sigma23.map(|sg| {
            let (c, s) = (t[1].c, t[1].s);
            let (c3, s3) = (t[2].c, sg * t[2].s);
            (c * c3 - s * s3, s * c3 + c * s3)
        });
        let back = |v: &Vec3<T>| {
            let v = rot_vec(&w[0], t[0].c, -t[0].s, v);
            match t23 {
                Some((c, s)) => rot_vec(&w[1], c, -s, &v),
                None => {
                    let v = rot_vec(&w[1], t[1].c, -t[1].s, &v);
                    rot_vec(&w[2], t[2].c, -t[2].s, &v)
                }
            }
        };
        let (rw6, rwe) = (back(m6), back(me));
        // ‖u‖ = ‖ω₆‖ = 1 and ‖v‖ = 1 to rounding: the scale of the tolerances is 1.
        let norms_ok = (rw6.norm_squared() - T::one()).abs() <= lit::<T>(2.0) * sqrt_eps::<T>();
        let s = self
            .sp2
            .solve(AxisZ, &w[4], &self.w6, &rw6, T::one(), norms_ok)
            .unwrap_or_else(|| sp2_sc(&w[3], &w[4], &w[5], &rw6));
        let ok = exact && s.is_exact();
        let (arr, n) = s.to_array();
        for &(t4, t5) in arr.iter().take(n) {
            // θ₆ is the angle from e to f = R₅ᵀR₄ᵀ R_w e about ω₆: cosine eᵀf =
            // (R₅e)ᵀ(R₄ᵀR_w e), sine ω₆ᵀ(e × f) = (R₅(ω₆ × e))ᵀ(R₄ᵀR_w e).
            let f = rot_z(t4.c, -t4.s, &rwe);
            let (k4, k5) = (at.put(t4), at.put(t5));
            let k6 = at.put_yx(
                self.f5.rot(t5.c, t5.s).dot(&f),
                self.e5.rot(t5.c, t5.s).dot(&f),
            );
            at.push([k[0], k[1], k[2], k4, k5, k6], ok);
        }
    }
}

/// Spherical wrist, axes 1 and 2 intersecting (PUMA-like).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Intersecting<T: Real> {
    /// Intersection of axes 1 and 2.
    r12: Vec3<T>,
    /// θ₃: rotate the wrist centre about axis 3 to a distance from `r12`.
    sp3: Sp3<T>,
    /// The wrist centre minus `r₃`, split about axis 3.
    l3s: Split<T>,
    /// `r₃ − r₁₂`.
    r32: Vec3<T>,
    /// Subproblem 2 for θ₁, θ₂.
    shoulder: FixedSp2<T>,
}

impl<T: Real> Spherical<T, Intersecting<T>> {
    pub(super) fn intersecting(
        axes: &Axes<T>,
        pw: Vec3<T>,
        r12: Vec3<T>,
        home_inv: &Pose<T>,
    ) -> Self {
        let (w, r) = (&axes.w, &axes.r);
        let arm = Intersecting {
            r12,
            sp3: Sp3::new(&w[2], &(pw - r[2]), &(r12 - r[2])),
            l3s: Split::new(&w[2], &(pw - r[2])),
            r32: r[2] - r12,
            shoulder: FixedSp2::new(&w[0], &w[1]),
        };
        Self::with_arm(axes, pw, home_inv, arm)
    }
}

impl<T: Real> Arm<T> for Intersecting<T> {
    /// θ₃ by subproblem 3 (the wrist centre's distance from the intersection), θ₁, θ₂
    /// by subproblem 2, then the wrist.
    #[inline(always)]
    fn solve_in(&self, wrist: &Wrist<T>, [pwd, m6, me]: [Vec3<T>; 3], out: &mut Out<T>) {
        let w = &wrist.w;
        let v = pwd - self.r12;
        let nv = v.norm();
        let s3 = self.sp3.solve_lazy(nv);
        let (a3, n3) = s3.to_array();
        let mut at = Pending::new();
        for &t3 in a3.iter().take(n3) {
            let k3 = at.put(t3);
            // e₃ p_w − r₁₂
            let u = self.r32 + self.l3s.rot(t3.c, t3.s);
            let nu = u.norm();
            let scale = nu.max(nv);
            let norms_ok = (nu - nv).abs() <= sqrt_eps::<T>() * (T::one() + scale);
            let s12 = self
                .shoulder
                .solve(&w[0], &w[1], &Sp2Point::new(&w[1], &u), &v, scale, norms_ok)
                .unwrap_or_else(|| sp2_sc(&w[0], &w[1], &u, &v));
            let (a12, n12) = s12.to_array();
            for &(t1, t2) in a12.iter().take(n12) {
                let ex = s3.is_exact() && s12.is_exact();
                let k = [at.put(t1), at.put(t2), k3];
                wrist.solve(&m6, &me, [t1, t2, t3], k, ex, &mut at);
            }
        }
        at.finish(out);
    }
}

/// Spherical wrist, axes 2 and 3 parallel (offset shoulder).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Parallel<T: Real> {
    /// The point `r₁` on axis 1.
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

impl<T: Real> Spherical<T, Parallel<T>> {
    pub(super) fn parallel(axes: &Axes<T>, pw: Vec3<T>, home_inv: &Pose<T>) -> Self {
        let (w, r) = (&axes.w, &axes.r);
        let arm = Parallel {
            r1: r[0],
            theta1: Theta1::new(&w[0], &r[0], &w[1], &pw),
            sp3: Sp3::new(&w[2], &(pw - r[2]), &(r[1] - r[2])),
            l3s: Split::new(&w[2], &(pw - r[2])),
            r32: r[2] - r[1],
            r12: r[0] - r[1],
        };
        Self::with_arm(axes, pw, home_inv, arm)
    }
}

impl<T: Real> Arm<T> for Parallel<T> {
    /// θ₁ by subproblem 4 (the wrist centre's offset along ω₂), θ₃ by subproblem 3,
    /// θ₂ by subproblem 1, then the wrist.
    #[inline(always)]
    fn solve_in(&self, wrist: &Wrist<T>, [pwd, m6, me]: [Vec3<T>; 3], out: &mut Out<T>) {
        let w = &wrist.w;
        let u = pwd - self.r1;
        let s1 = self.theta1.solve(&u);
        let (a1, n1) = s1.to_array();
        let mut at = Pending::new();
        for &phi in a1.iter().take(n1) {
            // y − r₂ for y = e^{ξ̂₁φ} p_wd
            let y = self.r12 + rot_vec(&w[0], phi.c, phi.s, &u);
            let t1 = neg_sc(phi);
            let k1 = at.put(t1);
            let s3 = self.sp3.solve_lazy(y.norm());
            let (a3, n3) = s3.to_array();
            for &t3 in a3.iter().take(n3) {
                let p3 = self.r32 + self.l3s.rot(t3.c, t3.s);
                let s2 = sp1_sc(&w[1], &p3, &y);
                let ex = s1.is_exact() && s3.is_exact() && s2.is_exact();
                let t2 = s2.first();
                let k = [k1, at.put(t2), at.put(t3)];
                wrist.solve(&m6, &me, [t1, t2, t3], k, ex, &mut at);
            }
        }
        at.finish(out);
    }
}
