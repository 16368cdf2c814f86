//! Real roots of a small polynomial (degree ≤ 6) inside an interval: the quadratic in
//! closed form, higher degrees by isolating each root between the roots of the
//! derivative (found the same way, one degree down) and a bracketed Newton iteration
//! inside each monotone piece. Bounded work, no allocation.

use crate::scalar::{lit, Real};

/// Highest degree handled.
pub(crate) const MAX_DEG: usize = 6;
/// Coefficients, constant first: `Σ c[i]·wⁱ`.
pub(crate) type Coeffs<T> = [T; MAX_DEG + 1];
/// Newton steps per monotone piece (each keeps the bracket; quadratic convergence
/// from the secant start needs far fewer).
const MAX_ITER: usize = 40;

/// `(p(w), p'(w))` by Horner's rule. Over all `MAX_DEG + 1` coefficients, a fixed
/// trip count (unrolled, no bounds checks): the zeros above the degree `_n` leave
/// `p` and `p'` exactly `+0` until the leading coefficient, so the result is the
/// same as from the degree down.
#[inline]
fn eval_d<T: Real>(c: &Coeffs<T>, _n: usize, w: T) -> (T, T) {
    let z = T::zero();
    let (mut p, mut dp) = (z, z);
    for &ck in c.iter().rev() {
        dp = dp * w + p;
        p = p * w + ck;
    }
    (p, dp)
}

/// `(p(w), p'(w), Σ|cₖ|·|w|ᵏ)` by Horner's rule (the last bounds the rounding of the
/// first, in units of ε, to a small factor), as [`eval_d`].
#[inline]
fn eval_d_noise<T: Real>(c: &Coeffs<T>, _n: usize, w: T) -> (T, T, T) {
    let z = T::zero();
    let (mut p, mut dp, mut s) = (z, z, z);
    let aw = w.abs();
    for &ck in c.iter().rev() {
        dp = dp * w + p;
        p = p * w + ck;
        s = s * aw + ck.abs();
    }
    (p, dp, s)
}

/// `p(w)` for the first `n + 1` coefficients.
pub(crate) fn eval<T: Real>(c: &[T], w: T) -> T {
    c.iter().rev().fold(T::zero(), |p, &ck| p * w + ck)
}

/// The real roots of `c` (degree ≤ 6) in `[lo, hi]`, ascending, into `out`; returns how
/// many. A root where the polynomial only touches zero (a double root) is found when
/// it is at a root of the derivative and the polynomial there is zero to rounding.
pub(crate) fn roots_in<T: Real>(c: &Coeffs<T>, lo: T, hi: T, out: &mut [T; MAX_DEG]) -> usize {
    let z = T::zero();
    let Some(n) = c.iter().rposition(|x| *x != z) else {
        return 0;
    };
    if n == 0
        || lo
            .partial_cmp(&hi)
            .is_none_or(|o| o == core::cmp::Ordering::Greater)
    {
        return 0;
    }
    if n <= 2 {
        // No derivative chain: the quadratic itself.
        return quadratic_in(c, n, lo, hi, out);
    }
    // The derivative chain: ders[k] is the k-th derivative (scaled by a constant).
    let mut ders = [[z; MAX_DEG + 1]; MAX_DEG + 1];
    if let Some(d0) = ders.first_mut() {
        *d0 = *c;
    }
    for k in 1..n {
        let (prev, rest) = ders.split_at_mut(k);
        if let (Some(p), Some(dst)) = (prev.last(), rest.first_mut()) {
            for i in 1..=(n - k + 1) {
                if let (Some(d), Some(&pi)) = (dst.get_mut(i - 1), p.get(i)) {
                    *d = pi * T::of_f64(i as f64);
                }
            }
        }
    }
    // Degree ≤ 2 at the bottom of the chain, in closed form.
    let bottom = n.saturating_sub(2);
    let mut count = match ders.get(bottom) {
        Some(q) => quadratic_in(q, (n - bottom).min(2), lo, hi, out),
        None => 0,
    };
    for k in (0..bottom).rev() {
        let Some(p) = ders.get(k) else { break };
        let deg = n - k;
        let crit = *out;
        let ncrit = count;
        count = 0;
        let mut a = lo;
        let (mut fa, _) = eval_d(p, deg, a);
        let scale = |w: T| {
            let mut s = z;
            let mut pw = T::one();
            for ci in p.iter().take(deg + 1) {
                s += ci.abs() * pw;
                pw *= w.abs();
            }
            s * T::default_epsilon() * lit(16.0)
        };
        let mut push = |r: T, count: &mut usize| {
            if let Some(slot) = out.get_mut(*count) {
                *slot = r;
                *count += 1;
            }
        };
        if fa == z {
            push(a, &mut count);
        }
        for i in 0..=ncrit {
            let b = if i < ncrit {
                crit.get(i).copied().unwrap_or(hi)
            } else {
                hi
            };
            if b <= a {
                continue;
            }
            let (fb, _) = eval_d(p, deg, b);
            if fb == z {
                push(b, &mut count);
            } else if fa != z && (fa < z) != (fb < z) {
                // A derivative's roots only bracket the next level's: a looser
                // tolerance there.
                let rel = if k == 0 {
                    T::default_epsilon() * lit(2.0)
                } else {
                    T::default_epsilon().sqrt_fast()
                };
                let r = bracketed_newton(p, deg, a, fa, b, fb, rel);
                push(r, &mut count);
            } else if i < ncrit && fb.abs() <= scale(b) {
                // Touches zero at a critical point: a double root.
                push(b, &mut count);
            }
            a = b;
            fa = fb;
        }
        // Drop repeats (a root at a piece end found from both sides).
        let mut m = 0;
        for i in 0..count {
            let r = out.get(i).copied().unwrap_or(z);
            if m == 0 || out.get(m - 1).is_none_or(|&q| q != r) {
                if let Some(s) = out.get_mut(m) {
                    *s = r;
                }
                m += 1;
            }
        }
        count = m;
    }
    count
}

/// The root in `[lo, hi]` of a polynomial known to be monotone there (none without a
/// sign change); returns 0 or 1.
pub(crate) fn single_in<T: Real>(c: &Coeffs<T>, lo: T, hi: T, out: &mut [T; MAX_DEG]) -> usize {
    let z = T::zero();
    let Some(n) = c.iter().rposition(|x| *x != z) else {
        return 0;
    };
    if n <= 2 {
        return roots_in(c, lo, hi, out);
    }
    let (fa, _) = eval_d(c, n, lo);
    let (fb, _) = eval_d(c, n, hi);
    // A zero at an end (a factor of the parametrisation, or a root shared with the
    // next piece): the general search, which also looks inside.
    let r = if fa == z || fb == z {
        return roots_in(c, lo, hi, out);
    } else if (fa < z) != (fb < z) {
        bracketed_newton(c, n, lo, fa, hi, fb, T::default_epsilon() * lit(2.0))
    } else {
        return 0;
    };
    match out.first_mut() {
        Some(o) => {
            *o = r;
            1
        }
        None => 0,
    }
}

/// The roots in `[lo, hi]` of a polynomial with at most one extremum there (0, 1 or
/// 2): one Newton solve across a sign change, else the extremum (a root of the
/// derivative, found the same way) and one on each side of it.
pub(crate) fn unimodal_in<T: Real>(c: &Coeffs<T>, lo: T, hi: T, out: &mut [T; MAX_DEG]) -> usize {
    let z = T::zero();
    let Some(n) = c.iter().rposition(|x| *x != z) else {
        return 0;
    };
    if n <= 2 {
        return roots_in(c, lo, hi, out);
    }
    let (fa, da) = eval_d(c, n, lo);
    let (fb, db) = eval_d(c, n, hi);
    let eps2 = T::default_epsilon() * lit(2.0);
    if fa == z || fb == z {
        return roots_in(c, lo, hi, out);
    }
    if (fa < z) != (fb < z) {
        return single_in(c, lo, hi, out);
    }
    if da == z || db == z || (da < z) == (db < z) {
        return 0;
    }
    let mut d = [z; MAX_DEG + 1];
    for (i, x) in d.iter_mut().enumerate() {
        *x = c.get(i + 1).copied().unwrap_or(z) * T::of_f64((i + 1) as f64);
    }
    let m = bracketed_newton(&d, n - 1, lo, da, hi, db, T::default_epsilon().sqrt_fast());
    let (fm, _) = eval_d(c, n, m);
    let mut k = 0;
    let mut push = |r: T| {
        if let Some(o) = out.get_mut(k) {
            *o = r;
            k += 1;
        }
    };
    if fm == z {
        push(m);
    } else if (fm < z) != (fa < z) {
        push(bracketed_newton(c, n, lo, fa, m, fm, eps2));
        push(bracketed_newton(c, n, m, fm, hi, fb, eps2));
    }
    k
}

/// Roots in `[lo, hi]` of `q[0] + q[1]·w + q[2]·w²` (degree `deg` ≤ 2), ascending.
fn quadratic_in<T: Real>(q: &Coeffs<T>, deg: usize, lo: T, hi: T, out: &mut [T; MAX_DEG]) -> usize {
    let z = T::zero();
    let c0 = q.first().copied().unwrap_or(z);
    let c1 = q.get(1).copied().unwrap_or(z);
    let c2 = if deg >= 2 {
        q.get(2).copied().unwrap_or(z)
    } else {
        z
    };
    let mut r = [z; 2];
    let mut n = 0;
    if c2 == z {
        if c1 != z {
            r[0] = -c0 / c1;
            n = 1;
        }
    } else {
        let disc = c1 * c1 - lit::<T>(4.0) * c2 * c0;
        if disc >= z {
            let s = disc.sqrt();
            let qq = -(c1 + if c1 < z { -s } else { s }) * lit(0.5);
            if qq == z {
                r[0] = z;
                n = 1;
            } else {
                let (x1, x2) = (qq / c2, c0 / qq);
                r = if x1 <= x2 { [x1, x2] } else { [x2, x1] };
                n = 2;
            }
        }
    }
    let mut count = 0;
    for x in r.iter().take(n) {
        if *x >= lo && *x <= hi {
            if let Some(s) = out.get_mut(count) {
                *s = *x;
                count += 1;
            }
        }
    }
    count
}

/// The root in `(a, b)` of a polynomial monotone there with `f(a)·f(b) < 0`: Newton
/// from the secant point, falling back to bisection whenever a step leaves the bracket.
fn bracketed_newton<T: Real>(
    p: &Coeffs<T>,
    deg: usize,
    mut a: T,
    fa: T,
    mut b: T,
    fb: T,
    rel: T,
) -> T {
    let z = T::zero();
    let half = lit::<T>(0.5);
    let eps = T::default_epsilon();
    let neg_a = fa < z;
    let mut x = a - fa * (b - a) / (fb - fa);
    if !(x > a && x < b) {
        x = (a + b) * half;
    }
    for _ in 0..MAX_ITER {
        let (f, df, noise) = eval_d_noise(p, deg, x);
        // At the rounding noise of the evaluation: no step can do better.
        if f.abs() <= noise * eps * lit(4.0) {
            return x;
        }
        if (f < z) == neg_a {
            a = x;
        } else {
            b = x;
        }
        let step = if df != z { f / df } else { z };
        let mut nx = x - step;
        if df == z || !(nx > a && nx < b) {
            nx = (a + b) * half;
        }
        let tol = rel * nx.abs() + (b - a).abs() * eps * eps;
        if (nx - x).abs() <= tol || (b - a) <= tol {
            return nx;
        }
        x = nx;
    }
    x
}
