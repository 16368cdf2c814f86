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

/// `atan2(y, x)` in `[−π, π]` (`π` for `y = ±0`, `x < 0`; `0` for `x = y = 0`); NaN
/// for a NaN or for two infinite arguments.
#[inline]
pub(crate) fn atan2<T: Real>(y: T, x: T) -> T {
    let zero = T::zero();
    let (ax, ay) = (x.abs(), y.abs());
    let swap = ay > ax;
    let (a, b) = if swap { (ax, ay) } else { (ay, ax) };
    // atan(a/b) ∈ [0, π/4] for 0 ≤ a ≤ b.
    let split = if T::default_epsilon() > lit::<T>(1e-10) {
        lit::<T>(0.414_213_562_373_095_03)
    } else {
        lit::<T>(0.66)
    };
    let mut r = if b == zero {
        zero
    } else if a <= split * b {
        atan_small(a / b)
    } else {
        // atan(a/b) = π/4 + atan((a − b)/(a + b))
        lit::<T>(core::f64::consts::FRAC_PI_4)
            + (atan_small((a - b) / (a + b)) + lit::<T>(0.5 * MOREBITS))
    };
    if swap {
        r = lit::<T>(core::f64::consts::FRAC_PI_2) - r + lit::<T>(MOREBITS);
    }
    if x < zero {
        r = T::pi() - r + lit::<T>(2.0 * MOREBITS);
    }
    if y < zero {
        -r
    } else {
        r
    }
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
            let err = (a - b).abs();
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
    fn f32_matches_the_library() {
        grid(|y, x| {
            let (y, x) = (y as f32, x as f32);
            let (a, b) = (atan2(y, x), y.atan2(x));
            assert!(
                (a - b).abs() <= 4.0 * f32::EPSILON * b.abs().max(1e-30),
                "{y} {x}: {a} {b}"
            );
        });
    }
}
