//! `atan2` for the closed-form solvers, which call it once or twice per output angle:
//! a branch-light Cephes-style evaluation (one octant reduction, a rational
//! approximation) about three times cheaper than the C library's correctly rounded
//! one, within a few units in the last place (checked against the library in the
//! tests below). `f32` uses Cephes' shorter `atanf` polynomial.

use crate::scalar::{lit, Real};

/// `π/2 − fl(π/2)`: the bits `fl(π/2)` leaves out.
const MOREBITS: f64 = 6.123_233_995_736_766e-17;

/// `atan(t)` for `|t| ≤ 0.66` (`f64`) or `|t| ≤ tan(π/8)` (`f32`).
#[inline(always)]
fn atan_small<T: Real>(t: T) -> T {
    let z = t * t;
    if T::default_epsilon() > lit::<T>(1e-10) {
        // Cephes atanf: relative error ≈ 2e-7 on |t| ≤ tan(π/8).
        let p = ((lit::<T>(8.053_744_495_38e-2) * z - lit::<T>(1.387_768_560_32e-1)) * z
            + lit::<T>(1.997_771_064_78e-1))
            * z
            - lit::<T>(3.333_294_915_39e-1);
        return t + t * z * p;
    }
    // Cephes atan: relative error ≈ 2e-16 on |t| ≤ 0.66.
    let p = (((lit::<T>(-8.750_608_600_031_904e-1) * z - lit::<T>(1.615_753_718_733_365e1)) * z
        - lit::<T>(7.500_855_792_314_705e1))
        * z
        - lit::<T>(1.228_866_684_490_136_2e2))
        * z
        - lit::<T>(6.485_021_904_942_025e1);
    let q = ((((z + lit::<T>(2.485_846_490_142_306e1)) * z + lit::<T>(1.650_270_098_316_988_6e2))
        * z
        + lit::<T>(4.328_810_604_912_903e2))
        * z
        + lit::<T>(4.853_903_996_359_137e2))
        * z
        + lit::<T>(1.945_506_571_482_614e2);
    t + t * (z * p / q)
}

/// `acos c` from `c ∈ [−1, 1]` and `s = √(1 − c²) ≥ 0`.
#[inline]
pub(crate) fn acos_sc<T: Real>(c: T, s: T) -> T {
    let r = atan_oct(s, c.abs());
    if c < T::zero() {
        T::pi() - r + lit::<T>(2.0 * MOREBITS)
    } else {
        r
    }
}

/// `1` or `0` as `T`, through an integer conversion (a select of two floats would
/// be compiled into a branch).
#[inline(always)]
fn flag<T: Real>(b: bool) -> T {
    if b {
        T::one()
    } else {
        T::zero()
    }
}

/// `atan2(y, x)` for `x, y ≥ 0`, in `[0, π/2]`. Branch-free: the octant and range of
/// the arguments are data-dependent, so branches would be mispredicted about half the
/// time; the choices are made with `min`/`max` and 0/1 factors (exact: `x + 0·y = x`).
#[inline(always)]
fn atan_oct<T: Real>(ay: T, ax: T) -> T {
    let (zero, one) = (T::zero(), T::one());
    let swap = flag::<T>(ay > ax);
    // `minsd`/`maxsd` (NaN is propagated below).
    let (a, b) = (if ay < ax { ay } else { ax }, if ay < ax { ax } else { ay });
    // atan(a/b) ∈ [0, π/4] for 0 ≤ a ≤ b; above the split,
    // atan(a/b) = π/4 + atan((a − b)/(a + b)).
    let split = if T::default_epsilon() > lit::<T>(1e-10) {
        lit::<T>(0.414_213_562_373_095_03)
    } else {
        lit::<T>(0.66)
    };
    let big = flag::<T>(a > split * b);
    let num = a - big * b;
    let den = b + big * a;
    // a = b = 0 (only then den = 0): the angle 0.
    let den = den + flag::<T>(den == zero) * one;
    let r = big * lit::<T>(core::f64::consts::FRAC_PI_4 + 0.5 * MOREBITS) + atan_small(num / den);
    // swap: π/2 − r; `(x + y)·0` is NaN for a NaN or infinite argument (which `min`
    // and `max` would drop), else 0.
    r + swap * (lit::<T>(core::f64::consts::FRAC_PI_2 + MOREBITS) - (r + r)) + (ax + ay) * zero
}

/// `atan2(y, x)` in `(−π, π]` (`π` for `y = ±0`, `x < 0`; `0` for `x = y = 0`); NaN
/// for a NaN or infinite argument (the solvers drop such solutions).
#[inline]
pub(crate) fn atan2<T: Real>(y: T, x: T) -> T {
    let zero = T::zero();
    let mut r = atan_oct(y.abs(), x.abs());
    if x < zero {
        r = T::pi() - r + lit::<T>(2.0 * MOREBITS);
    }
    // r ≤ fl(π); keep π (not −π) for y < 0 when r rounds to π.
    if y < zero && r < T::pi() {
        -r
    } else {
        r
    }
}

/// Four [`atan2`]s, written so that the compiler evaluates them with vector
/// operations (one 4-lane pass for `f32`, two 2-lane passes for `f64`).
#[inline(always)]
pub(crate) fn atan2x4<T: Real>(y: [T; 4], x: [T; 4]) -> [T; 4] {
    [
        atan2(y[0], x[0]),
        atan2(y[1], x[1]),
        atan2(y[2], x[2]),
        atan2(y[3], x[3]),
    ]
}

#[cfg(test)]
mod tests {
    use super::atan2;

    fn grid(mut f: impl FnMut(f64, f64)) {
        let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200_000 {
            let (u, v) = (next(), next());
            let scale = 10f64.powf(8.0 * next() - 4.0);
            f((2.0 * u - 1.0) * scale, 2.0 * v - 1.0);
        }
        for (y, x) in [
            (0.0, 1.0),
            (0.0, -1.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (0.0, 0.0),
            (1.0, 1.0),
            (-1.0, -1.0),
            (1e-300, -1.0),
            (1.0, 1e-300),
            (0.66, 1.0),
            (0.414_213_562_373_095, 1.0),
        ] {
            f(y, x);
        }
    }

    #[test]
    fn f64_matches_the_library() {
        let mut worst = 0.0f64;
        grid(|y, x| {
            let (a, b) = (atan2(y, x), y.atan2(x));
            let d = a - b;
            // As angles: the library gives −π where y < 0 rounds the angle to π.
            let err = if d > 6.0 {
                d - core::f64::consts::TAU
            } else {
                d
            }
            .abs();
            // π for y = +0, x < 0 either way.
            worst = worst.max(err / b.abs().clamp(1e-300, 1.0));
            assert!(
                err <= 4.0 * f64::EPSILON * b.abs().max(1e-300),
                "{y} {x}: {a} {b}"
            );
        });
        assert!(worst < 1e-15, "{worst}");
        assert!(atan2(f64::NAN, 1.0).is_nan() && atan2(1.0, f64::NAN).is_nan());
    }

    #[test]
    fn acos_matches_the_library() {
        for i in 0..=20_000 {
            let c = -1.0 + f64::from(i) / 10_000.0;
            let s = ((1.0 - c) * (1.0 + c)).sqrt();
            let (a, b) = (super::acos_sc(c, s), c.acos());
            assert!(
                (a - b).abs() <= 4.0 * f64::EPSILON * b.max(1e-300),
                "{c}: {a} {b}"
            );
            let c = c as f32;
            let s = ((1.0 - c) * (1.0 + c)).sqrt();
            let (a, b) = (super::acos_sc(c, s), c.acos());
            assert!(
                (a - b).abs() <= 8.0 * f32::EPSILON * b.max(1e-30),
                "{c}: {a} {b}"
            );
        }
    }

    #[test]
    fn f32_matches_the_library() {
        grid(|y, x| {
            let (y, x) = (y as f32, x as f32);
            let (a, b) = (atan2(y, x), y.atan2(x));
            // As angles: the library gives −π where y < 0 rounds the angle to π.
            let d = a - b;
            let d = if d > 6.0 {
                d - core::f32::consts::TAU
            } else {
                d
            };
            assert!(
                d.abs() <= 4.0 * f32::EPSILON * b.abs().max(1e-30),
                "{y} {x}: {a} {b}"
            );
        });
    }
}
