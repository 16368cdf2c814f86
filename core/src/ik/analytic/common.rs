//! What the family solvers share: the output buffer, the angles awaiting evaluation,
//! angle negation, θ₁ by subproblem 4 and a normal to an axis.

use super::AnalyticSolutions;
use crate::ik::subproblems::{Harmonic, Sc, Solutions};
use crate::ik::trig::atan2x4;
use crate::scalar::{Joints, Real, Vec3};

/// Solutions as they are found: put back in joint order for a reversed chain and
/// non-finite ones dropped (only possible for absurd inputs).
pub(super) struct Out<T: Real> {
    sols: AnalyticSolutions<T>,
    reversed: bool,
}

impl<T: Real> Out<T> {
    /// An empty buffer; `reversed` for a chain solved in reversed order.
    pub(super) fn new(reversed: bool) -> Self {
        Self {
            sols: AnalyticSolutions::new(),
            reversed,
        }
    }

    /// The solutions found.
    pub(super) fn into_solutions(self) -> AnalyticSolutions<T> {
        self.sols
    }

    /// Adds `t` (angles in `(−π, π]`, or NaN).
    #[inline(always)]
    pub(super) fn push(&mut self, t: [T; 6], exact: bool) {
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

/// Angles awaiting evaluation, as `(y, x)` for `atan2(y, x)`, in `N` fixed slots (`N`
/// a multiple of 4; unused ones evaluate to 0): the solvers know every angle by its
/// cosine and sine first and evaluate the angles together at the end, several per
/// vector instruction.
pub(super) struct Slots<T: Real, const N: usize> {
    y: [T; N],
    x: [T; N],
}

impl<T: Real, const N: usize> Slots<T, N> {
    #[inline(always)]
    pub(super) fn new() -> Self {
        Self {
            y: [T::zero(); N],
            x: [T::one(); N],
        }
    }

    /// Sets slot `k` to the angle `atan2(y, x)`.
    #[inline(always)]
    pub(super) fn put_yx(&mut self, k: usize, y: T, x: T) {
        if let (Some(a), Some(b)) = (self.y.get_mut(k), self.x.get_mut(k)) {
            (*a, *b) = (y, x);
        }
    }

    /// Sets slot `k` to the angle with cosine and sine `a.c`, `a.s`.
    #[inline(always)]
    pub(super) fn put(&mut self, k: usize, a: Sc<T>) {
        self.put_yx(k, a.s, a.c);
    }

    /// The angles of the first `used` slots (rounded up to a multiple of 4; the rest
    /// are 0), in `(−π, π]`, four at a time (vector operations: one 4-lane pass for
    /// `f32`, two 2-lane passes for `f64`).
    #[inline(always)]
    pub(super) fn eval(&self, used: usize) -> [T; N] {
        let mut t = [T::zero(); N];
        for ((t, y), x) in t
            .chunks_exact_mut(4)
            .zip(self.y.chunks_exact(4))
            .zip(self.x.chunks_exact(4))
            .take(used.div_ceil(4))
        {
            let r = atan2x4([y[0], y[1], y[2], y[3]], [x[0], x[1], x[2], x[3]]);
            t.copy_from_slice(&r);
        }
        t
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
pub(super) fn neg_sc<T: Real>(a: Sc<T>) -> Sc<T> {
    Sc {
        t: neg(a.t),
        c: a.c,
        s: -a.s,
    }
}

/// θ₁ by subproblem 4 (three parallel, spherical-parallel): `hᵀ exp(ω̂₁φ) u = d` for
/// `h = ω₂`, `u = x − r₁`, φ = −θ₁: `A = aᵀu`, `B = bᵀu`, `C = d − c ω₁ᵀu` in
/// `A cos φ + B sin φ = C`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Theta1<T: Real> {
    w1: Vec3<T>,
    a: Vec3<T>,
    b: Vec3<T>,
    c: T,
    d: T,
}

impl<T: Real> Theta1<T> {
    /// For axis 1 `(w1, r1)`, axis 2's direction `h` and the point `p` (wrist centre
    /// or `p₅₆`) at home.
    pub(super) fn new(w1: &Vec3<T>, r1: &Vec3<T>, h: &Vec3<T>, p: &Vec3<T>) -> Self {
        Self {
            w1: *w1,
            a: h - w1 * w1.dot(h),
            b: h.cross(w1),
            c: h.dot(w1),
            d: h.dot(&(p - r1)),
        }
    }

    /// θ₁ for the point `x = G p`, `u = x − r₁`:
    /// `ω₂ᵀ exp(−ω̂₁θ₁)(x − r₁) = ω₂ᵀ(p − r₁)`, as φ = −θ₁ with cosine and sine.
    #[inline(always)]
    pub(super) fn solve(&self, u: &Vec3<T>) -> Solutions<Sc<T>> {
        let c = self.d - self.c * self.w1.dot(u);
        Harmonic::new(self.a.dot(u), self.b.dot(u)).solve(c, u.norm() + self.d.abs())
    }
}

/// A unit vector normal to the unit `w`.
pub(super) fn normal_to<T: Real>(w: &Vec3<T>) -> Vec3<T> {
    let n = w.cross(&crate::so3::least_aligned_axis(w));
    let l = n.norm();
    if l > T::zero() {
        n / l
    } else {
        Vec3::x()
    }
}
