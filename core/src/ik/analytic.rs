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
//!   1 (θ₂), angle (θ₄)).
//!
//! The same families with the chain reversed (spherical joint at the base, or axes
//! 3, 4, 5 parallel with axes 1, 2 intersecting) are solved on the reversed chain
//! `e^{−ξ̂₆θ₆}⋯e^{−ξ̂₁θ₁} = (g_d g_st(0)⁻¹)⁻¹`.
//!
//! Everything works in the space form `e^{ξ̂₁θ₁}⋯e^{ξ̂₆θ₆} = G = g_d g_st(0)⁻¹`, so
//! any base and tool transform, link lengths and offsets are allowed. Each solution
//! carries whether every subproblem on its way was exact; for an unreachable target
//! the approximate (closest) branches are returned, flagged. At singular
//! configurations (e.g. wrist axes 4 and 6 aligned) the free angle is set to 0 and the
//! other compensates, so fewer than 8 distinct solutions come back; never a NaN.

use crate::chain::{Chain, JointKind};
use crate::ik::subproblems::Solutions;
use crate::ik::subproblems::{angle_about, sp1, sp1_vec, sp2, sp2_vec, sp3, sp4, sp4_vec, wrap};
use crate::ik::IkError;
use crate::pose::Pose;
use crate::scalar::{sqrt_eps, Joints, Mat3, Real, Twist, Vec3};
use crate::so3;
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

    fn push(&mut self, q: Joints<T, 6>, exact: bool) {
        if let (Some(s), Some(e)) = (self.q.get_mut(self.len), self.exact.get_mut(self.len)) {
            *s = q;
            *e = exact;
            self.len += 1;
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
            let pitch = twist::angular(xi).dot(&twist::linear(xi));
            if *k != JointKind::Revolute || pitch.abs() > tol {
                return Err(IkError::NotRevolute);
            }
        }
        let fwd = *chain.space_screws();
        let rev = [fwd[5], fwd[4], fwd[3], fwd[2], fwd[1], fwd[0]];
        let mut size = chain.home().translation.norm();
        for xi in fwd.iter() {
            size = size.max(twist::angular(xi).cross(&twist::linear(xi)).norm());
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
        let w = s.map(|x| twist::angular(&x));
        let r = s.map(|x| twist::angular(&x).cross(&twist::linear(&x)));
        let g = Geo { w, r, ang, len };
        let mid_reach = {
            let (u, v) = (r[3] - r[2], r[1] - r[2]);
            let (up, vp) = (u - w[2] * w[2].dot(&u), v - w[2] * w[2].dot(&v));
            let ax = w[2].dot(&(u - v));
            (up.norm_squared() + vp.norm_squared() + ax * ax).sqrt()
        };
        let mk = |family, pw, r12| Self {
            class: Classification { family, reversed },
            s: *s,
            w,
            r,
            pw,
            r12,
            mid_reach,
            home_inv: home.inverse(),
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

    fn rot(&self, i: usize, th: T) -> Mat3<T> {
        match self.w.get(i) {
            Some(w) => so3::exp_unit(w, th),
            None => Mat3::identity(),
        }
    }

    /// All solutions `θ` (at most 8) with `g_st(θ) = target`, angles in `(−π, π]`.
    ///
    /// # Errors
    /// [`IkError::NonFiniteTarget`] when `target` has a NaN or infinite entry.
    pub fn solve(&self, target: &Pose<T>) -> Result<AnalyticSolutions<T>, IkError> {
        if !target
            .rotation
            .iter()
            .chain(target.translation.iter())
            .all(|x| x.is_finite())
        {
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
        let mut out = AnalyticSolutions::new();
        match self.class.family {
            Family::SphericalWristIntersecting | Family::SphericalWristParallel => {
                self.spherical(&g, &mut out);
            }
            Family::ThreeParallel => self.three_parallel(&g, &mut out),
        }
        if self.class.reversed {
            for q in out.q.iter_mut() {
                *q = Joints::<T, 6>::new(-q[5], -q[4], -q[3], -q[2], -q[1], -q[0]);
            }
        }
        for q in out.q.iter_mut() {
            *q = q.map(wrap);
        }
        // Never hand out a non-finite solution (only possible for absurd inputs).
        let mut clean = AnalyticSolutions::new();
        for (q, e) in out.as_slice().iter().zip(out.exact.iter()) {
            if q.iter().all(|x| x.is_finite()) {
                clean.push(*q, *e);
            }
        }
        Ok(clean)
    }

    /// Wrist (axes 4, 5, 6) for given θ₁..θ₃: `R₄R₅R₆ = (R₁R₂R₃)ᵀ R_G`.
    fn wrist(&self, g: &Pose<T>, t: [T; 3], exact: bool, out: &mut AnalyticSolutions<T>) {
        let [w4, w5, w6] = [self.w[3], self.w[4], self.w[5]];
        let r123 = self.rot(0, t[0]) * self.rot(1, t[1]) * self.rot(2, t[2]);
        let rw = r123.transpose() * g.rotation;
        let s = sp2_vec(&w4, &w5, &w6, &(rw * w6));
        let ok = exact && s.is_exact();
        let (arr, n) = s.to_array();
        for &(t4, t5) in arr.iter().take(n) {
            let r6 = (self.rot(3, t4) * self.rot(4, t5)).transpose() * rw;
            let t6 = angle_about(&w6, &r6);
            out.push(Joints::<T, 6>::new(t[0], t[1], t[2], t4, t5, t6), ok);
        }
    }

    fn spherical(&self, g: &Pose<T>, out: &mut AnalyticSolutions<T>) {
        let (w, r) = (&self.w, &self.r);
        let pw = self.pw;
        let pwd = g.transform_point(&pw);
        match self.class.family {
            Family::SphericalWristIntersecting => {
                let s3 = sp3(&w[2], &r[2], &pw, &self.r12, (pwd - self.r12).norm());
                let (a3, n3) = s3.to_array();
                for &t3 in a3.iter().take(n3) {
                    let p3 = self.e(2, t3).transform_point(&pw);
                    let s12 = sp2(&w[0], &w[1], &self.r12, &p3, &pwd);
                    let (a12, n12) = s12.to_array();
                    for &(t1, t2) in a12.iter().take(n12) {
                        self.wrist(g, [t1, t2, t3], s3.is_exact() && s12.is_exact(), out);
                    }
                }
            }
            _ => {
                let s1 = sp4(&w[1], &w[0], &r[0], &pwd, w[1].dot(&(pw - r[0])));
                let (a1, n1) = s1.to_array();
                for &phi in a1.iter().take(n1) {
                    let t1 = -phi;
                    let y = self.e(0, phi).transform_point(&pwd);
                    let s3 = sp3(&w[2], &r[2], &pw, &r[1], (y - r[1]).norm());
                    let (a3, n3) = s3.to_array();
                    for &t3 in a3.iter().take(n3) {
                        let p3 = self.e(2, t3).transform_point(&pw);
                        let s2 = sp1(&w[1], &r[1], &p3, &y);
                        let ex = s1.is_exact() && s3.is_exact() && s2.is_exact();
                        self.wrist(g, [t1, s2.first(), t3], ex, out);
                    }
                }
            }
        }
    }

    fn three_parallel(&self, g: &Pose<T>, out: &mut AnalyticSolutions<T>) {
        let (w, r) = (&self.w, &self.r);
        let (wp, w5, w6) = (w[1], w[4], w[5]);
        let x = g.transform_point(&self.pw);
        let s1 = sp4(&wp, &w[0], &r[0], &x, wp.dot(&(self.pw - r[0])));
        let (a1, n1) = s1.to_array();
        for &phi in a1.iter().take(n1) {
            let t1 = -phi;
            let r1 = self.rot(0, t1);
            let rg = g.rotation;
            let s5 = sp4_vec(&wp, &w5, &w6, wp.dot(&(r1.transpose() * rg * w6)));
            let (a5, n5) = s5.to_array();
            for &t5 in a5.iter().take(n5) {
                let a = self.rot(4, t5).transpose() * wp;
                let b = rg.transpose() * (r1 * wp);
                let s6 = sp1_vec(&w6, &a, &b);
                let t6 = match s6 {
                    // θ₅ = 0: axes 2, 3, 4, 6 parallel and θ₆ free. Pick it so the
                    // planar 2R part (axes 2, 3) works mid-range: rotate r₄ about
                    // axis 6 (undone) to the middle reach from r₂.
                    Solutions::Infinite(_) => {
                        let a_inv = self.e(0, phi).compose(g).inverse();
                        let p = self.e(4, -t5).transform_point(&r[3]);
                        let q = a_inv.transform_point(&r[1]);
                        -sp3(&w6, &r[5], &p, &q, self.mid_reach).first()
                    }
                    _ => -s6.first(),
                };
                let h = self
                    .e(0, phi)
                    .compose(g)
                    .compose(&self.e(5, -t6))
                    .compose(&self.e(4, -t5));
                let y = h.transform_point(&r[3]);
                let s3 = sp3(&w[2], &r[2], &r[3], &r[1], (y - r[1]).norm());
                let (a3, n3) = s3.to_array();
                for &t3 in a3.iter().take(n3) {
                    let p3 = self.e(2, t3).transform_point(&r[3]);
                    let s2 = sp1(&wp, &r[1], &p3, &y);
                    let t2 = s2.first();
                    let r4 = (self.rot(1, t2) * self.rot(2, t3)).transpose() * h.rotation;
                    let t4 = angle_about(&w[3], &r4);
                    let ex = s1.is_exact()
                        && s5.is_exact()
                        && s6.is_exact()
                        && s3.is_exact()
                        && s2.is_exact();
                    out.push(Joints::<T, 6>::new(t1, t2, t3, t4, t5, t6), ex);
                }
            }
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
