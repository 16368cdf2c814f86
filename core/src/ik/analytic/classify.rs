//! Which closed-form family a chain's screw axes fit: parallel and intersecting axes
//! within the tolerances, and the points (wrist centre, axis intersections) the
//! family's solver is built on.

use super::Family;
use crate::scalar::{lit, Real, Vec3};
use crate::spatial::Twist;

/// The joint axes in solving order: screws `(v, ω)`, directions `ω` and the points
/// `r = ω × v` on them (base frame).
pub(super) struct Axes<T: Real> {
    pub s: [Twist<T>; 6],
    pub w: [Vec3<T>; 6],
    pub r: [Vec3<T>; 6],
}

/// A family found, with the point its solver needs.
#[derive(Clone, Copy, Debug)]
pub(super) enum Found<T: Real> {
    /// Wrist centre `pw`, intersection `r12` of axes 1 and 2.
    SphericalIntersecting { pw: Vec3<T>, r12: Vec3<T> },
    /// Wrist centre `pw`.
    SphericalParallel { pw: Vec3<T> },
    /// Intersection `p56` of axes 5 and 6.
    ThreeParallel { p56: Vec3<T> },
}

impl<T: Real> Found<T> {
    /// The public family name.
    pub(super) fn family(&self) -> Family {
        match self {
            Self::SphericalIntersecting { .. } => Family::SphericalWristIntersecting,
            Self::SphericalParallel { .. } => Family::SphericalWristParallel,
            Self::ThreeParallel { .. } => Family::ThreeParallel,
        }
    }
}

impl<T: Real> Axes<T> {
    pub(super) fn new(s: &[Twist<T>; 6]) -> Self {
        Self {
            s: *s,
            w: s.map(|x| x.angular()),
            r: s.map(|x| x.angular().cross(&x.linear())),
        }
    }

    /// The family, trying the spherical wrist first, with angle tolerance `ang` and
    /// distance tolerance `len`.
    pub(super) fn classify(&self, ang: T, len: T) -> Option<Found<T>> {
        let g = Geo {
            w: &self.w,
            r: &self.r,
            ang,
            len,
        };
        // Spherical wrist: 4, 5, 6 through one point, 4 ∦ 5, 5 ∦ 6.
        if let Some(pw) = g.intersect(3, 4) {
            if g.through(5, &pw) && !g.parallel(4, 5) {
                if let Some(r12) = g.intersect(0, 1) {
                    if !g.through(2, &r12) {
                        return Some(Found::SphericalIntersecting { pw, r12 });
                    }
                }
                if g.parallel(1, 2) && !g.parallel(0, 1) {
                    return Some(Found::SphericalParallel { pw });
                }
            }
        }
        // Three parallel: 2 ∥ 3 ∥ 4, 5 ∩ 6, 1 ∦ 2, 5 ∦ 2.
        if g.parallel(1, 2) && g.parallel(2, 3) && !g.parallel(0, 1) && !g.parallel(4, 1) {
            if let Some(p56) = g.intersect(4, 5) {
                return Some(Found::ThreeParallel { p56 });
            }
        }
        None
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
    Some(((pa + pb) * lit::<T>(0.5), (pa - pb).norm()))
}

fn dist_point_line<T: Real>(p: &Vec3<T>, a: &Vec3<T>, u: &Vec3<T>) -> T {
    let d = p - a;
    (d - u * u.dot(&d)).norm()
}

/// The axis tests with their tolerances.
struct Geo<'a, T: Real> {
    w: &'a [Vec3<T>; 6],
    r: &'a [Vec3<T>; 6],
    ang: T,
    len: T,
}

impl<T: Real> Geo<'_, T> {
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
