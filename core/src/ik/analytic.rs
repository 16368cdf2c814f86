//! Closed-form inverse kinematics returning **all** solutions (at most 8) for the two
//! common families of 6R arms, classified automatically from the screw axes:
//!
//! - **spherical wrist**: axes 4, 5, 6 meet in one point (the wrist centre), and either
//!   axes 1 and 2 intersect ([`Family::SphericalWristIntersecting`], PUMA-like:
//!   subproblems 3 → 2 for the position, 2 → angle for the wrist) or axes 2 and 3 are
//!   parallel ([`Family::SphericalWristParallel`], offset shoulder as on most
//!   industrial arms: subproblems 4 → 3 → 1, then the wrist);
//! - **three parallel axes**: axes 2, 3, 4 parallel and axes 5, 6 intersecting
//!   ([`Family::ThreeParallel`], UR-like: subproblems 4 (θ₁), 4 (θ₅), 1 (θ₆), 3 (θ₃),
//!   1 (θ₂), θ₄ from θ₂ + θ₃ + θ₄).
//!
//! The same families with the chain reversed (spherical joint at the base, or axes
//! 3, 4, 5 parallel with axes 1, 2 intersecting) are solved on the reversed chain
//! `e^{−ξ̂₆θ₆}⋯e^{−ξ̂₁θ₁} = (g_d g_st(0)⁻¹)⁻¹`.
//!
//! Everything works in the space form `e^{ξ̂₁θ₁}⋯e^{ξ̂₆θ₆} = G = g_d g_st(0)⁻¹`, so
//! any base and tool transform, link lengths and offsets are allowed. Each solution
//! carries whether every subproblem on its way was exact; for an unreachable target
//! the approximate (closest) branches are returned, flagged. At singular
//! configurations fewer than 8 distinct solutions come back, never a NaN, and every
//! exact one reproduces the target:
//! - wrist singularity (axes 4 and 6 aligned): the free angle is set to 0 and the other
//!   compensates (three parallel: θ₆ is chosen so that the planar part works
//!   mid-range); next to it (θ₅ small but not zero to rounding) the angles are solved
//!   as usual, from formulations that stay accurate there;
//! - shoulder singularity (the wrist centre, or `p₅₆`, on axis 1; θ₁ free): spherical
//!   wrist, θ₁ = 0 (every θ₁ works and the rest is solved for it; within the tolerance
//!   but not exactly on the axis, the best-fitting θ₁); three parallel, θ₅, θ₆
//!   and the planar reach depend on θ₁, so θ₁ is chosen inside the range where the
//!   rest has exact solutions, as far from its ends as possible.
//!
//! Speed: target-independent geometry is precomputed in [`AnalyticIk::new`]; the
//! subproblems hand on cosines and sines, so no `sin`/`cos` is evaluated, and the
//! three-parallel solver evaluates all its angles (`atan2`) together at the end,
//! several per vector instruction.

use crate::chain::{Chain, JointKind};
use crate::ik::subproblems::{
    rot_vec, sp1_sc, sp2_sc, sp3, wrap, Harmonic, Sc, Solutions, Sp3, Split,
};
use crate::ik::trig::{atan2, atan2x4};
use crate::ik::IkError;
use crate::pose::Pose;
use crate::scalar::{lit, sqrt_eps, Joints, Mat3, Real, Vec3};
use crate::spatial::Twist;
use crate::twist;

/// Which closed-form family a 6R chain belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Family {
    /// Axes 4, 5, 6 meet in a point and axes 1, 2 intersect (PUMA-like).
    SphericalWristIntersecting,
    /// Axes 4, 5, 6 meet in a point and axes 2, 3 are parallel (offset shoulder).
    SphericalWristParallel,
    /// Axes 2, 3, 4 parallel and axes 5, 6 intersecting (UR-like).
    ThreeParallel,
}

/// A classification: the family, and whether it applies to the reversed chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Classification {
    /// The family.
    pub family: Family,
    /// True when the family's pattern holds with the joint order reversed (e.g. the
    /// spherical joint at the base).
    pub reversed: bool,
}

/// Up to eight joint vectors from [`AnalyticIk::solve`], each flagged exact or not.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalyticSolutions<T: Real> {
    q: [Joints<T, 6>; 8],
    exact: [bool; 8],
    len: usize,
}

impl<T: Real> AnalyticSolutions<T> {
    fn new() -> Self {
        Self {
            q: [Joints::zeros(); 8],
            exact: [false; 8],
            len: 0,
        }
    }

    /// How many solutions (exact and approximate).
    #[must_use]
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when there is none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// All solutions, angles in `(−π, π]`.
    #[must_use]
    pub fn as_slice(&self) -> &[Joints<T, 6>] {
        self.q.get(..self.len).unwrap_or(&[])
    }

    /// Whether solution `i` is exact (every subproblem on its branch had an exact
    /// solution); false also for `i ≥ len`.
    #[must_use]
    pub fn is_exact(&self, i: usize) -> bool {
        i < self.len && self.exact.get(i).copied().unwrap_or(false)
    }

    /// The exact solutions.
    pub fn exact(&self) -> impl Iterator<Item = &Joints<T, 6>> + '_ {
        self.as_slice()
            .iter()
            .zip(self.exact.iter())
            .filter(|(_, e)| **e)
            .map(|(q, _)| q)
    }

    /// The number of exact solutions (0 for an unreachable target).
    #[must_use]
    pub fn exact_count(&self) -> usize {
        self.exact().count()
    }
}

/// A closed-form solver for one 6R chain: classification and the geometry it needs,
/// computed once by [`AnalyticIk::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalyticIk<T: Real> {
    class: Classification,
    /// Screws in solving order (reversed when `class.reversed`), `(v, ω)`, base frame.
    s: [Twist<T>; 6],
    w: [Vec3<T>; 6],
    r: [Vec3<T>; 6],
    /// Wrist centre (spherical) or the axis-5/6 intersection (three parallel).
    pw: Vec3<T>,
    /// Intersection of axes 1 and 2 (spherical-intersecting family).
    r12: Vec3<T>,
    /// Three parallel: the middle of the reachable range of `‖e₃ r₄ − r₂‖` (used to
    /// pick θ₆ when it is free at the wrist singularity θ₅ = 0).
    mid_reach: T,
    home_inv: Pose<T>,
    /// Everything about the geometry that does not depend on the target.
    pre: Pre<T>,
}

/// Target-independent constants of the solvers (see [`AnalyticIk::precompute`]); the
/// fields a family does not use are zero.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Pre<T: Real> {
    /// θ₁ by subproblem 4 (three parallel, spherical-parallel): with `u = x − r₁`,
    /// `A = a1ᵀu`, `B = b1ᵀu`, `C = d1 − c1 ω₁ᵀu` in `A cos φ + B sin φ = C`, φ = −θ₁.
    a1: Vec3<T>,
    b1: Vec3<T>,
    c1: T,
    d1: T,
    /// θ₃ by subproblem 3 with fixed points: rotate `p3` about axis 3 to a distance
    /// from the axis-2 point (or the 1–2 intersection).
    sp3: Sp3<T>,
    /// Spherical wrist: the wrist centre minus `r₃`, split about axis 3.
    l3s: Split<T>,
    /// `r₃ − r₂` (or `r₃ − r₁₂`): from the base of subproblem 3 to axis 3.
    r32: Vec3<T>,
    /// `r₁ − r₂`.
    r12: Vec3<T>,
    /// Three parallel, θ₅: `A₅ cos θ₅ + B₅ sin θ₅ = ω₂ᵀ(R₁ᵀR ω₆) − k5`.
    h5: Harmonic<T>,
    k5: T,
    /// `K = 1 − k5² − A₅² − B₅²`, for the quadrature `Q² = ‖b⊥ω₆‖² − K + 2 k5 C`
    /// of the θ₅ equation (0 for the usual orthogonal wrist axes).
    kq5: T,
    /// `ω₂`, `r₄ − p₅₆` and `e` split about axis 5.
    wp5: Split<T>,
    v5: Split<T>,
    e5: Split<T>,
    /// An orthonormal pair normal to `ω₂`, `f = ω₂ × e` (θ₂₃₄), or normal to `ω₆`
    /// (spherical wrist, θ₆).
    e: Vec3<T>,
    f: Vec3<T>,
    /// Three parallel: `θ₄ = σ4 (θ₂₃₄ − θ₂ − σ3 θ₃)` for the directions `ω₃ = σ3 ω₂`,
    /// `ω₄ = σ4 ω₂`.
    sigma3: T,
    sigma4: T,
    /// Three parallel: `e`, `f`, `ω₂` split about axis 1.
    e0: Split<T>,
    f0: Split<T>,
    wp0: Split<T>,
    /// Three parallel, in `(e, f, ω₂)` coordinates: `r₁ − r₂`; the planar
    /// `r₃ − r₂` and `r₄ − r₃` with `ω₂ × (r₄ − r₃)` (times σ3); `ω₂ᵀ(r₄ − r₂)`.
    y0: [T; 3],
    l2: [T; 2],
    l3: [T; 2],
    l3p: [T; 2],
    z4: T,
}

/// Solutions as they are found: put back in joint order for a reversed chain and
/// non-finite ones dropped (only possible for absurd inputs).
struct Out<T: Real> {
    sols: AnalyticSolutions<T>,
    reversed: bool,
}

impl<T: Real> Out<T> {
    /// Adds `t` (angles in `(−π, π]`, or NaN).
    #[inline(always)]
    fn push(&mut self, t: [T; 6], exact: bool) {
        let len = self.sols.len;
        let (Some(slot), Some(flag)) = (self.sols.q.get_mut(len), self.sols.exact.get_mut(len))
        else {
            return;
        };
        let [a, b, c, d, e, f] = if self.reversed {
            [t[5], t[4], t[3], t[2], t[1], t[0]].map(neg)
        } else {
            t
        };
        // The angles are in (−π, π] or NaN: the sum is finite unless one is NaN.
        if !(a + b + c + d + e + f).is_finite() {
            return;
        }
        *slot = Joints::<T, 6>::new(a, b, c, d, e, f);
        *flag = exact;
        self.sols.len = len + 1;
    }
}

/// `−a` for `a ∈ (−π, π]`, kept in `(−π, π]`.
#[inline(always)]
fn neg<T: Real>(a: T) -> T {
    if a >= T::pi() {
        a
    } else {
        -a
    }
}

/// The negated angle `−θ` with its cosine and sine.
#[inline(always)]
fn neg_sc<T: Real>(a: Sc<T>) -> Sc<T> {
    Sc {
        t: neg(a.t),
        c: a.c,
        s: -a.s,
    }
}

/// Subproblem 1 for unit vectors `a`, `b` (rotate `a` onto `b` about `ω`): as
/// [`sp1`](crate::ik::subproblems::sp1) with `‖a‖ = ‖b‖ = 1`, and whether the angle
/// is undetermined (`a` or `b` on the axis to rounding; else, even within the
/// tolerance of the axis, the angle returned is the best one). The components normal
/// to `ω` are formed as vectors: their lengths and products from `aᵀb`, `ωᵀa`
/// instead would cancel catastrophically when `a`, `b` are close to `ω` (next to the
/// wrist singularity).
#[inline(always)]
fn sp1_unit<T: Real>(w: &Vec3<T>, a: &Vec3<T>, b: &Vec3<T>) -> (Solutions<Sc<T>>, bool) {
    let (aa, bb) = (w.dot(a), w.dot(b));
    let (up, vp) = (a - w * aa, b - w * bb);
    let (nu, nv) = (up.norm(), vp.norm());
    let t = lit::<T>(2.0) * sqrt_eps::<T>();
    let axial_ok = (aa - bb).abs() <= t;
    let (s, c) = (w.dot(&up.cross(&vp)), up.dot(&vp));
    if nu <= t || nv <= t {
        let noise = lit::<T>(64.0) * T::default_epsilon();
        let free = nu <= noise || nv <= noise;
        let th = Sc::of(c, s);
        return if nu <= t && nv <= t && axial_ok {
            (Solutions::Infinite(th), free)
        } else {
            (Solutions::Approximate(th), free)
        };
    }
    let n = T::one() / (nu * nv);
    let th = Sc {
        t: atan2(s, c),
        c: c * n,
        s: s * n,
    };
    if axial_ok && (nu - nv).abs() <= t {
        (Solutions::One(th), false)
    } else {
        (Solutions::Approximate(th), false)
    }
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

/// Angles awaiting evaluation, as `(y, x)` for `atan2(y, x)`, in fixed slots (24 are
/// used by the three-parallel family; unused ones evaluate to 0).
struct Slots<T: Real> {
    y: [T; 24],
    x: [T; 24],
}

impl<T: Real> Slots<T> {
    #[inline(always)]
    fn new() -> Self {
        Self {
            y: [T::zero(); 24],
            x: [T::one(); 24],
        }
    }

    /// Sets slot `k` to the angle `atan2(y, x)`.
    #[inline(always)]
    fn put_yx(&mut self, k: usize, y: T, x: T) {
        if let (Some(a), Some(b)) = (self.y.get_mut(k), self.x.get_mut(k)) {
            (*a, *b) = (y, x);
        }
    }

    /// Sets slot `k` to the angle with cosine and sine `a.c`, `a.s`.
    #[inline(always)]
    fn put(&mut self, k: usize, a: Sc<T>) {
        self.put_yx(k, a.s, a.c);
    }

    /// All angles, in `(−π, π]`, four at a time (vector operations: one 4-lane pass
    /// for `f32`, two 2-lane passes for `f64`).
    #[inline(always)]
    fn eval(&self) -> [T; 24] {
        let mut t = [T::zero(); 24];
        for ((t, y), x) in t
            .chunks_exact_mut(4)
            .zip(self.y.chunks_exact(4))
            .zip(self.x.chunks_exact(4))
        {
            let r = atan2x4([y[0], y[1], y[2], y[3]], [x[0], x[1], x[2], x[3]]);
            t.copy_from_slice(&r);
        }
        t
    }
}

/// Three parallel, per θ₁ (see [`AnalyticIk::tp_theta1`]).
#[derive(Clone, Copy)]
struct TpTheta1<T: Real> {
    t1: Sc<T>,
    me: Vec3<T>,
    mf: Vec3<T>,
    b: Vec3<T>,
    y0: [T; 3],
    s5: Solutions<Sc<T>>,
}

/// Three parallel, per (θ₁, θ₅) (see [`AnalyticIk::tp_theta5`]): θ₆, `y − r₂` in
/// `(e, f, ω₂)` coordinates, its planar and full lengths.
#[derive(Clone, Copy)]
struct TpTheta5<T: Real> {
    s6: Solutions<Sc<T>>,
    t6: Sc<T>,
    y: [T; 3],
    ny: T,
    nyz: T,
}

/// A unit vector normal to the unit `w`.
fn normal_to<T: Real>(w: &Vec3<T>) -> Vec3<T> {
    let a = if w.x.abs() <= w.y.abs() && w.x.abs() <= w.z.abs() {
        Vec3::x()
    } else if w.y.abs() <= w.z.abs() {
        Vec3::y()
    } else {
        Vec3::z()
    };
    let n = w.cross(&a);
    let l = n.norm();
    if l > T::zero() {
        n / l
    } else {
        Vec3::x()
    }
}

/// The closest points of two lines `a + s u`, `b + t v` (unit directions), their
/// midpoint and distance; `None` for parallel lines.
fn line_intersection<T: Real>(
    a: &Vec3<T>,
    u: &Vec3<T>,
    b: &Vec3<T>,
    v: &Vec3<T>,
    ang_tol: T,
) -> Option<(Vec3<T>, T)> {
    let c = u.dot(v);
    let den = T::one() - c * c;
    if u.cross(v).norm() <= ang_tol {
        return None;
    }
    let d = b - a;
    let s = (d.dot(u) - c * d.dot(v)) / den;
    let t = (c * d.dot(u) - d.dot(v)) / den;
    let pa = a + u * s;
    let pb = b + v * t;
    Some(((pa + pb) * crate::scalar::lit::<T>(0.5), (pa - pb).norm()))
}

fn dist_point_line<T: Real>(p: &Vec3<T>, a: &Vec3<T>, u: &Vec3<T>) -> T {
    let d = p - a;
    (d - u * u.dot(&d)).norm()
}

struct Geo<T: Real> {
    w: [Vec3<T>; 6],
    r: [Vec3<T>; 6],
    ang: T,
    len: T,
}

impl<T: Real> Geo<T> {
    fn parallel(&self, i: usize, j: usize) -> bool {
        match (self.w.get(i), self.w.get(j)) {
            (Some(a), Some(b)) => a.cross(b).norm() <= self.ang,
            _ => false,
        }
    }
    fn intersect(&self, i: usize, j: usize) -> Option<Vec3<T>> {
        let (wi, wj, ri, rj) = (
            self.w.get(i)?,
            self.w.get(j)?,
            self.r.get(i)?,
            self.r.get(j)?,
        );
        let (p, d) = line_intersection(ri, wi, rj, wj, self.ang)?;
        (d <= self.len).then_some(p)
    }
    fn through(&self, i: usize, p: &Vec3<T>) -> bool {
        match (self.w.get(i), self.r.get(i)) {
            (Some(w), Some(r)) => dist_point_line(p, r, w) <= self.len,
            _ => false,
        }
    }
}

impl<T: Real> AnalyticIk<T> {
    /// Classifies `chain` (all joints revolute with zero pitch) with the default
    /// tolerance: `√ε` for angles between axes and `√ε (1 + L)` for distances, `L` the
    /// arm's size.
    ///
    /// # Errors
    /// [`IkError::NotClosedForm`] when the chain fits no supported family (use the
    /// numeric solver), [`IkError::NotRevolute`] for a prismatic or helical joint.
    pub fn new(chain: &Chain<T, 6>) -> Result<Self, IkError> {
        Self::with_tolerance(chain, sqrt_eps::<T>())
    }

    /// As [`AnalyticIk::new`] with angle tolerance `tol` (radians) and distance
    /// tolerance `tol (1 + L)`.
    ///
    /// # Errors
    /// As [`AnalyticIk::new`]; [`IkError::InvalidConfig`] for a negative or
    /// non-finite `tol`.
    pub fn with_tolerance(chain: &Chain<T, 6>, tol: T) -> Result<Self, IkError> {
        if !(tol.is_finite() && tol >= T::zero()) {
            return Err(IkError::InvalidConfig);
        }
        for (k, xi) in chain.kinds().iter().zip(chain.space_screws().iter()) {
            let pitch = xi.angular().dot(&xi.linear());
            if *k != JointKind::Revolute || pitch.abs() > tol {
                return Err(IkError::NotRevolute);
            }
        }
        let fwd = *chain.space_screws();
        let rev = [fwd[5], fwd[4], fwd[3], fwd[2], fwd[1], fwd[0]];
        let mut size = chain.home().translation.norm();
        for xi in fwd.iter() {
            size = size.max(xi.angular().cross(&xi.linear()).norm());
        }
        let len = tol * (T::one() + size);
        for (screws, reversed) in [(fwd, false), (rev, true)] {
            if let Some(s) = Self::classify(&screws, reversed, tol, len, chain.home()) {
                return Ok(s);
            }
        }
        Err(IkError::NotClosedForm)
    }

    fn classify(s: &[Twist<T>; 6], reversed: bool, ang: T, len: T, home: &Pose<T>) -> Option<Self> {
        let w = s.map(|x| x.angular());
        let r = s.map(|x| x.angular().cross(&x.linear()));
        let g = Geo { w, r, ang, len };
        let mid_reach = {
            let (u, v) = (r[3] - r[2], r[1] - r[2]);
            let (up, vp) = (u - w[2] * w[2].dot(&u), v - w[2] * w[2].dot(&v));
            let ax = w[2].dot(&(u - v));
            (up.norm_squared() + vp.norm_squared() + ax * ax).sqrt()
        };
        let mk = |family, pw, r12| {
            let mut ik = Self {
                class: Classification { family, reversed },
                s: *s,
                w,
                r,
                pw,
                r12,
                mid_reach,
                home_inv: home.inverse(),
                pre: Pre::zero(),
            };
            ik.pre = ik.precompute();
            ik
        };
        // Spherical wrist: 4, 5, 6 through one point, 4 ∦ 5, 5 ∦ 6.
        if let Some(pw) = g.intersect(3, 4) {
            if g.through(5, &pw) && !g.parallel(4, 5) {
                if let Some(r12) = g.intersect(0, 1) {
                    if !g.through(2, &r12) {
                        return Some(mk(Family::SphericalWristIntersecting, pw, r12));
                    }
                }
                if g.parallel(1, 2) && !g.parallel(0, 1) {
                    return Some(mk(Family::SphericalWristParallel, pw, Vec3::zeros()));
                }
            }
        }
        // Three parallel: 2 ∥ 3 ∥ 4, 5 ∩ 6, 1 ∦ 2, 5 ∦ 2.
        if g.parallel(1, 2) && g.parallel(2, 3) && !g.parallel(0, 1) && !g.parallel(4, 1) {
            if let Some(p56) = g.intersect(4, 5) {
                return Some(mk(Family::ThreeParallel, p56, Vec3::zeros()));
            }
        }
        None
    }

    /// The chain's family.
    #[must_use]
    pub fn classification(&self) -> Classification {
        self.class
    }

    fn e(&self, i: usize, th: T) -> Pose<T> {
        match self.s.get(i) {
            Some(x) => twist::exp_joint(x, th),
            None => Pose::identity(),
        }
    }

    /// The target-independent constants of the family's solver.
    fn precompute(&self) -> Pre<T> {
        let (w, r, pw) = (&self.w, &self.r, &self.pw);
        let mut p = Pre::zero();
        let theta1_by_sp4 = |p: &mut Pre<T>| {
            // hᵀ exp(ω̂₁φ) u = d for h = ω₂ (subproblem 4, the θ₁ of both the offset
            // shoulder and the three-parallel family; φ = −θ₁).
            let (h, w1) = (w[1], w[0]);
            p.a1 = h - w1 * w1.dot(&h);
            p.b1 = h.cross(&w1);
            p.c1 = h.dot(&w1);
            p.d1 = h.dot(&(pw - r[0]));
        };
        match self.class.family {
            Family::ThreeParallel => {
                theta1_by_sp4(&mut p);
                let (wp, w5, w6) = (w[1], w[4], w[5]);
                p.sp3 = Sp3::new(&w[2], &(r[3] - r[2]), &(r[1] - r[2]));
                let up = w6 - w5 * w5.dot(&w6);
                p.h5 = Harmonic::new(wp.dot(&up), wp.dot(&w5.cross(&w6)));
                p.k5 = wp.dot(&w5) * w5.dot(&w6);
                p.kq5 = T::one() - p.k5 * p.k5 - p.h5.rho2();
                p.e = normal_to(&wp);
                p.f = wp.cross(&p.e);
                p.wp5 = Split::new(&w5, &wp);
                p.v5 = Split::new(&w5, &(r[3] - pw));
                p.e5 = Split::new(&w5, &p.e);
                let sign = |x: T| if x < T::zero() { -T::one() } else { T::one() };
                p.sigma3 = sign(w[2].dot(&wp));
                p.sigma4 = sign(w[3].dot(&wp));
                let (e, f) = (p.e, p.f);
                p.e0 = Split::new(&w[0], &e);
                p.f0 = Split::new(&w[0], &f);
                p.wp0 = Split::new(&w[0], &wp);
                let r01 = r[0] - r[1];
                p.y0 = [e.dot(&r01), f.dot(&r01), wp.dot(&r01)];
                let (d2, d3) = (r[2] - r[1], r[3] - r[2]);
                p.l2 = [e.dot(&d2), f.dot(&d2)];
                p.l3 = [e.dot(&d3), f.dot(&d3)];
                p.l3p = [-p.sigma3 * p.l3[1], p.sigma3 * p.l3[0]];
                p.z4 = wp.dot(&(r[3] - r[1]));
            }
            Family::SphericalWristIntersecting => {
                p.sp3 = Sp3::new(&w[2], &(pw - r[2]), &(self.r12 - r[2]));
                p.l3s = Split::new(&w[2], &(pw - r[2]));
                p.r32 = r[2] - self.r12;
                p.e = normal_to(&w[5]);
            }
            Family::SphericalWristParallel => {
                theta1_by_sp4(&mut p);
                p.sp3 = Sp3::new(&w[2], &(pw - r[2]), &(r[1] - r[2]));
                p.l3s = Split::new(&w[2], &(pw - r[2]));
                p.r32 = r[2] - r[1];
                p.r12 = r[0] - r[1];
                p.e = normal_to(&w[5]);
            }
        }
        p
    }

    /// θ₁ by subproblem 4 for the point `x = G p` (`p` the wrist centre or `p₅₆`):
    /// `ω₂ᵀ exp(−ω̂₁θ₁)(x − r₁) = ω₂ᵀ(p − r₁)`, as φ = −θ₁ with cosine and sine.
    #[inline(always)]
    fn theta1(&self, u: &Vec3<T>) -> Solutions<Sc<T>> {
        let p = &self.pre;
        let c = p.d1 - p.c1 * self.w[0].dot(u);
        Harmonic::new(p.a1.dot(u), p.b1.dot(u)).solve(c, u.norm() + p.d1.abs())
    }

    /// All solutions `θ` (at most 8) with `g_st(θ) = target`, angles in `(−π, π]`.
    ///
    /// # Errors
    /// [`IkError::NonFiniteTarget`] when `target` has a NaN or infinite entry.
    pub fn solve(&self, target: &Pose<T>) -> Result<AnalyticSolutions<T>, IkError> {
        // x·0 is 0 for finite x and NaN otherwise.
        let z = T::zero();
        let probe = target
            .rotation
            .iter()
            .chain(target.translation.iter())
            .fold(z, |acc, x| acc + *x * z);
        if probe != z {
            return Err(IkError::NonFiniteTarget);
        }
        // A target rotation that is orthonormal only to a lower precision (e.g. from
        // f32) would flag every branch approximate: project it first.
        let target = Pose::new(
            crate::pose::orthonormalize(&target.rotation),
            target.translation,
        );
        let mut g = target.compose(&self.home_inv);
        if self.class.reversed {
            g = g.inverse();
        }
        let mut out = Out {
            sols: AnalyticSolutions::new(),
            reversed: self.class.reversed,
        };
        match self.class.family {
            Family::SphericalWristIntersecting => self.spherical_intersecting(&g, &mut out),
            Family::SphericalWristParallel => self.spherical_parallel(&g, &mut out),
            Family::ThreeParallel => self.three_parallel(&g, &mut out),
        }
        Ok(out.sols)
    }

    /// Wrist (axes 4, 5, 6) for given θ₁..θ₃: `R₄R₅R₆ = R_w = (R₁R₂R₃)ᵀ R_G`, from
    /// `m6 = R_G ω₆` and `me = R_G e` (`e ⟂ ω₆`): subproblem 2 rotates `ω₆` onto
    /// `R_w ω₆`, then θ₆ is the angle from `e` to `R₅ᵀR₄ᵀR_w e` about ω₆.
    #[allow(clippy::too_many_arguments)]
    fn wrist(&self, m6: &Vec3<T>, me: &Vec3<T>, t: [Sc<T>; 3], exact: bool, out: &mut Out<T>) {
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
        let e = &self.pre.e;
        for &(t4, t5) in arr.iter().take(n) {
            let f = rot_vec(&w[3], t4.c, -t4.s, &rwe);
            let f = rot_vec(&w[4], t5.c, -t5.s, &f);
            let t6 = atan2(w[5].dot(&e.cross(&f)), e.dot(&f));
            out.push([t[0].t, t[1].t, t[2].t, t4.t, t5.t, t6], ok);
        }
    }

    /// Axes 1 and 2 intersect (PUMA-like): θ₃ by subproblem 3 (the wrist centre's
    /// distance from the intersection), θ₁, θ₂ by subproblem 2, then the wrist.
    fn spherical_intersecting(&self, g: &Pose<T>, out: &mut Out<T>) {
        let (w, p) = (&self.w, &self.pre);
        let pwd = g.transform_point(&self.pw);
        let v = pwd - self.r12;
        let (m6, me) = (g.rotation * w[5], g.rotation * p.e);
        let s3 = p.sp3.solve(v.norm());
        let (a3, n3) = s3.to_array();
        for &t3 in a3.iter().take(n3) {
            // e₃ p_w − r₁₂
            let u = p.r32 + p.l3s.rot(t3.c, t3.s);
            let s12 = sp2_sc(&w[0], &w[1], &u, &v);
            let (a12, n12) = s12.to_array();
            for &(t1, t2) in a12.iter().take(n12) {
                let ex = s3.is_exact() && s12.is_exact();
                self.wrist(&m6, &me, [t1, t2, t3], ex, out);
            }
        }
    }

    /// Axes 2 and 3 parallel (offset shoulder): θ₁ by subproblem 4 (the wrist centre's
    /// offset along ω₂), θ₃ by subproblem 3, θ₂ by subproblem 1, then the wrist.
    fn spherical_parallel(&self, g: &Pose<T>, out: &mut Out<T>) {
        let (w, p) = (&self.w, &self.pre);
        let u = g.transform_point(&self.pw) - self.r[0];
        let (m6, me) = (g.rotation * w[5], g.rotation * p.e);
        let s1 = self.theta1(&u);
        let (a1, n1) = s1.to_array();
        for &phi in a1.iter().take(n1) {
            // y − r₂ for y = e^{ξ̂₁φ} p_wd
            let y = p.r12 + rot_vec(&w[0], phi.c, phi.s, &u);
            let t1 = neg_sc(phi);
            let s3 = p.sp3.solve(y.norm());
            let (a3, n3) = s3.to_array();
            for &t3 in a3.iter().take(n3) {
                let p3 = p.r32 + p.l3s.rot(t3.c, t3.s);
                let s2 = sp1_sc(&w[1], &p3, &y);
                let ex = s1.is_exact() && s3.is_exact() && s2.is_exact();
                self.wrist(&m6, &me, [t1, s2.first(), t3], ex, out);
            }
        }
    }

    /// Axes 2, 3, 4 parallel, 5 and 6 intersecting (UR-like): θ₁ by subproblem 4 (the
    /// offset of `p₅₆` along ω₂), θ₅ by subproblem 4 (ω₆'s component along ω₂), θ₆ by
    /// subproblem 1, θ₃ by subproblem 3 and θ₂ by subproblem 1 in the plane of axes
    /// 2–4, θ₄ from the sum θ₂ + θ₃ + θ₄. Sines and cosines come from the
    /// subproblems, never from `sin`/`cos`.
    fn three_parallel(&self, g: &Pose<T>, out: &mut Out<T>) {
        let u = g.transform_point(&self.pw) - self.r[0];
        let s1 = self.theta1(&u);
        if let Solutions::Infinite(_) = s1 {
            self.three_parallel_free(g, &u, out);
        } else {
            self.three_parallel_from(g, &u, s1, out);
        }
    }

    /// [`AnalyticIk::three_parallel`] at the shoulder singularity: `p₅₆` on axis 1, θ₁
    /// free, but θ₅, θ₆ and the planar reach depend on it.
    #[cold]
    #[inline(never)]
    fn three_parallel_free(&self, g: &Pose<T>, u: &Vec3<T>, out: &mut Out<T>) {
        let phi = neg_sc(self.free_theta1(g, u));
        self.three_parallel_from(g, u, Solutions::Infinite(phi), out);
    }

    /// [`AnalyticIk::three_parallel`] for the θ₁ solutions `s1` (as φ = −θ₁).
    #[inline(always)]
    fn three_parallel_from(
        &self,
        g: &Pose<T>,
        u: &Vec3<T>,
        s1: Solutions<Sc<T>>,
        out: &mut Out<T>,
    ) {
        let p = &self.pre;
        let u = *u;
        // Every angle is known by its sine and cosine first; the angles themselves
        // (all atan2) are evaluated together at the end, several per vector operation.
        // Slots by branch (θ₁ branch i, θ₅ branch j, θ₃ branch k; b5 = 2i + j,
        // b3 = 2b5 + k): θ₁ at i; θ₆ at 4 + b5, θ₂₃₄ at 8 + b5, θ₂ at 16 + b3. A pair of
        // roots φ ± s around a phase φ known in advance (θ₅, θ₃) needs only s: at
        // 2 + i for θ₅, 12 + b5 for θ₃; other cases know their angle already.
        let mut at = Slots::new();
        let mut sol = [None; 8];
        // θ = base + sign·slot for θ₅ (per b5) and θ₃ (per b3).
        let (mut b5s, mut b3s) = ([(T::zero(), T::zero()); 4], [(T::zero(), T::zero()); 8]);
        let (ph5, th0) = (p.h5.phase(), p.sp3.phase());
        let (a1, n1) = s1.to_array();
        for (i, &phi) in a1.iter().take(n1).enumerate() {
            let st = self.tp_theta1(&g.rotation, &u, neg_sc(phi));
            at.put(i, st.t1);
            let two5 = matches!(st.s5, Solutions::Two(..));
            if two5 {
                at.put_yx(2 + i, st.s5.first().rel(ph5).s, st.s5.first().rel(ph5).c);
            }
            let (a5, n5) = st.s5.to_array();
            for (j, &t5) in a5.iter().take(n5).enumerate() {
                let b5 = 2 * i + j;
                let s5t = self.tp_theta5(g, &st, t5);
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
                let h = rot_vec(&self.w[5], t6.c, -t6.s, &p.e5.rot(t5.c, -t5.s));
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
        let t = at.eval();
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
    /// (Mᵀx = R_Gᵀ(R₁x)); θ₅ from ω₂ᵀ R₅ ω₆ = ω₂ᵀ M ω₆ (R₂R₃R₄ keeps ω₂).
    #[inline(always)]
    fn tp_theta1(&self, rg: &Mat3<T>, u: &Vec3<T>, t1: Sc<T>) -> TpTheta1<T> {
        let p = &self.pre;
        let (r1e, r1f, r1w) = (
            p.e0.rot(t1.c, t1.s),
            p.f0.rot(t1.c, t1.s),
            p.wp0.rot(t1.c, t1.s),
        );
        let (me, mf) = (rg.tr_mul(&r1e), rg.tr_mul(&r1f));
        // (e, f, ω₂) is right-handed orthonormal, and so is its image.
        let b = me.cross(&mf);
        let w6 = &self.w[5];
        let d5 = b.dot(w6);
        // The quadrature of the θ₅ equation from ‖b − ω₆ωᵀ₆b‖ = ‖(R₅ᵀω₂)⊥ω₆‖,
        // accurate next to θ₅ = 0 where the equation has a double root (its cosine
        // form alone would give θ₅ to √ε only).
        let (c5, bp) = (d5 - p.k5, b - w6 * d5);
        let q5 = bp.norm_squared() - p.kq5 + (c5 + c5) * p.k5;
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
    fn tp_theta5(&self, g: &Pose<T>, st: &TpTheta1<T>, t5: Sc<T>) -> TpTheta5<T> {
        let (p, w6) = (&self.pre, &self.w[5]);
        let a = p.wp5.rot(t5.c, -t5.s);
        let (s6, free) = sp1_unit(w6, &a, &st.b);
        let t6 = match s6 {
            // θ₅ = 0: axes 2, 3, 4, 6 parallel and θ₆ free.
            Solutions::Infinite(_) if free => {
                // (θ₅ may have come unevaluated: from its sine and cosine)
                let t6 = self.free_theta6(g, -st.t1.t, atan2(t5.s, t5.c));
                let (s, c) = t6.sin_cos();
                Sc { t: t6, c, s }
            }
            _ => neg_sc(s6.first()),
        };
        let v = rot_vec(w6, t6.c, -t6.s, &p.v5.rot(t5.c, -t5.s));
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
    fn free_theta1(&self, g: &Pose<T>, u: &Vec3<T>) -> Sc<T> {
        let p = &self.pre;
        let (lo, hi, axial) = p.sp3.reach();
        let margin = |th: T| -> T {
            let (s, c) = th.sin_cos();
            let st = self.tp_theta1(&g.rotation, u, Sc { t: th, c, s });
            let x5 = p.h5.ratio(st.b.dot(&self.w[5]) - p.k5);
            let real = x5.abs() <= T::one(); // false for NaN
            if !real {
                // No real θ₅: how far off, in the units of the reach.
                return (T::one() - x5.abs()) * (T::one() + hi);
            }
            let (a5, n5) = st.s5.to_array();
            a5.iter()
                .take(n5)
                .fold(-T::max_value().unwrap_or(T::one()), |m, t5| {
                    let nyz = self.tp_theta5(g, &st, *t5).nyz;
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

impl<T: Real> Pre<T> {
    fn zero() -> Self {
        let z = Vec3::zeros();
        let zs = Split::new(&z, &z);
        Self {
            a1: z,
            b1: z,
            c1: T::zero(),
            d1: T::zero(),
            sp3: Sp3::new(&z, &z, &z),
            l3s: zs,
            r32: z,
            r12: z,
            h5: Harmonic::new(T::zero(), T::zero()),
            k5: T::zero(),
            kq5: T::zero(),
            wp5: zs,
            v5: zs,
            e5: zs,
            e: z,
            f: z,
            sigma3: T::one(),
            sigma4: T::one(),
            e0: zs,
            f0: zs,
            wp0: zs,
            y0: [T::zero(); 3],
            l2: [T::zero(); 2],
            l3: [T::zero(); 2],
            l3p: [T::zero(); 2],
            z4: T::zero(),
        }
    }
}

/// Classifies `chain` and returns all closed-form solutions for `target` (see
/// [`AnalyticIk`]; build that once instead when solving repeatedly).
///
/// # Errors
/// As [`AnalyticIk::new`] and [`AnalyticIk::solve`].
pub fn solve_analytic<T: Real>(
    chain: &Chain<T, 6>,
    target: &Pose<T>,
) -> Result<AnalyticSolutions<T>, IkError> {
    AnalyticIk::new(chain)?.solve(target)
}
