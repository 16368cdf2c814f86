//! The scalar abstraction: `f32` on the MCU, `f64` on the host.
//!
//! Everything in the core is generic over [`Real`], nalgebra's `RealField` plus `Copy`,
//! so one implementation serves both precisions. Tolerances derive from the type's
//! machine epsilon, never from a hard-coded `f64` literal.

use nalgebra::{Matrix3, Matrix4, Matrix6, RealField, SMatrix, SVector, Vector3};

/// A real scalar the core computes in: `f32` or `f64`.
pub trait Real: RealField + Copy {
    /// The value as `f64` (exact).
    fn as_f64(self) -> f64;
    /// The nearest value to `x`.
    fn of_f64(x: f64) -> Self;
    /// `(sin x, cos x)` for the joint exponentials. The default is the `RealField`
    /// one; `f32` overrides it with [`sin_cos_f32`], which stays in single precision
    /// (libm's `sincosf` computes in `f64`, which a Cortex-M4F emulates in software;
    /// `docs/performance.md` has both costs, measured by the on-target bench).
    #[inline(always)]
    fn sin_cos_fast(self) -> (Self, Self) {
        self.sin_cos()
    }
    /// The cube root. The default is the `RealField` one; `f32` overrides it with
    /// [`cbrt_f32`], which stays in single precision (libm's `cbrtf` computes in `f64`,
    /// which the Cortex-M4F emulates in software, and links that emulation in).
    #[inline(always)]
    fn cbrt_fast(self) -> Self {
        self.cbrt()
    }
    /// The square root, for the control step's norms. The default is the `RealField`
    /// one (correctly rounded); `f32` overrides it with [`sqrt_f32`] (within 1 ulp and
    /// cheaper than libm's `sqrtf` on the M4F, whose `vsqrt` is out of reach from
    /// stable `no_std` Rust; the costs are in `docs/performance.md`).
    #[inline(always)]
    fn sqrt_fast(self) -> Self {
        self.sqrt()
    }
    /// Whether the forward pass computes all joints' sines and cosines at once with
    /// [`Real::sin_cos_array`] (`f64`: several per SIMD instruction) or each as the
    /// pass reaches its joint (`f32`: no SIMD on the MCU, and no array to store and
    /// reload).
    const BATCH_SIN_COS: bool = false;
    /// [`Real::sin_cos_fast`] of each of `N` angles (the forward pass computes all
    /// joints' at once; `f64` does several per SIMD instruction).
    #[inline(always)]
    fn sin_cos_array<const N: usize>(x: &[Self; N]) -> ([Self; N], [Self; N]) {
        sin_cos_each(x, Self::sin_cos_fast)
    }
}

impl Real for f64 {
    const BATCH_SIN_COS: bool = true;
    #[inline(always)]
    fn as_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn of_f64(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sin_cos_fast(self) -> (Self, Self) {
        sin_cos_f64(self)
    }
    #[inline(always)]
    fn sin_cos_array<const N: usize>(x: &[Self; N]) -> ([Self; N], [Self; N]) {
        sin_cos_f64_array(x)
    }
}

/// `(sin x, cos x)` in `f64` for the kinematics hot path: Cody–Waite reduction by `π/2`
/// with a three-part constant, then Cephes' double-precision minimax polynomials on
/// `[−π/4, π/4]`, in fewer instructions than the platform's `sincos`.
/// Within 2 ulp of the correctly rounded result (absolute error < 5e-16) for
/// `|x| ≤ 1e5` (joint angles); beyond, and for NaN/±∞, the platform routine is used.
#[must_use]
pub fn sin_cos_f64(x: f64) -> (f64, f64) {
    if !in_fast_range(x) {
        return <f64 as nalgebra::ComplexField>::sin_cos(x);
    }
    sin_cos_f64_kernel(x)
}

/// `(sin x, cos x)` of the `f32` and `f64` kernels from the sine `s` and cosine `c` of
/// the reduced argument and the quadrant `j` (the integer nearest `x / (π/2)`, in the
/// low bits of the float's bit pattern): quadrant `j mod 4` gives (s, c), (c, −s),
/// (−s, −c), (−c, s), as selects and flips of the sign bit (bit 1 of `j` shifted there).
macro_rules! quadrant {
    ($float:ty, $j:expr, $s:expr, $c:expr) => {{
        const SIGN_SHIFT: u32 = 8 * core::mem::size_of::<$float>() as u32 - 2;
        let (j, s, c) = ($j, $s, $c);
        let swap = j & 1 != 0;
        let (a, b) = if swap { (c, s) } else { (s, c) };
        let sin_sign = (j & 2) << SIGN_SHIFT;
        let cos_sign = (j.wrapping_add(1) & 2) << SIGN_SHIFT;
        (
            <$float>::from_bits(a.to_bits() ^ sin_sign),
            <$float>::from_bits(b.to_bits() ^ cos_sign),
        )
    }};
}

/// `(sin, cos)` of each of `N` angles, as [`sin_cos_f64`] computes them (bit for bit),
/// written without branches so that the compiler runs several angles per SIMD
/// instruction. Used by the forward pass for all joints at once.
#[must_use]
pub fn sin_cos_f64_array<const N: usize>(x: &[f64; N]) -> ([f64; N], [f64; N]) {
    if !x.iter().all(|&v| in_fast_range(v)) {
        let sc = x.map(sin_cos_f64);
        return (sc.map(|v| v.0), sc.map(|v| v.1));
    }
    sin_cos_each(x, sin_cos_f64_kernel)
}

/// `f` of each of `N` angles, in a plain loop into two arrays: a `map` of pairs becomes
/// an out-of-line function and a copy on the MCU, and a loop over a branch-free `f`
/// runs several angles per SIMD instruction.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // indices shared by the three arrays
fn sin_cos_each<T: Real, const N: usize>(x: &[T; N], f: impl Fn(T) -> (T, T)) -> ([T; N], [T; N]) {
    let mut s = [T::zero(); N];
    let mut c = [T::zero(); N];
    for i in 0..N {
        (s[i], c[i]) = f(x[i]);
    }
    (s, c)
}

#[inline(always)]
fn in_fast_range(x: f64) -> bool {
    // False for NaN too.
    x.abs() <= 1e5
}

/// The reduction and polynomials of [`sin_cos_f64`] for `|x| ≤ 1e5`, branch-free.
#[inline(always)]
#[allow(clippy::excessive_precision)] // Cephes' coefficients as published
fn sin_cos_f64_kernel(x: f64) -> (f64, f64) {
    // π/2 = P1 + P2 + P3 (to 1e-37); P1 and P2 have 32 significant bits, so j·P1 and
    // j·P2 are exact for |j| < 2^21.
    const P1: f64 = 1.570_796_326_734_125_6;
    const P2: f64 = 6.077_100_506_303_966e-11;
    const P3: f64 = 2.022_266_248_795_950_6e-21;
    // Adding 1.5·2^52 rounds |y| < 2^51 to the nearest integer (ties to even), which
    // then sits in the low bits of the sum's representation.
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    let y = x * core::f64::consts::FRAC_2_PI;
    let big = y + MAGIC;
    let jf = big - MAGIC;
    let j = big.to_bits();
    let r = ((x - jf * P1) - jf * P2) - jf * P3;
    let z = r * r;
    let s = r + r
        * z
        * ((((((1.589_623_015_765_465_680_60e-10 * z - 2.505_074_776_285_780_728_66e-8) * z
            + 2.755_731_362_138_572_452_13e-6)
            * z
            - 1.984_126_982_958_953_859_96e-4)
            * z
            + 8.333_333_333_322_118_588_78e-3)
            * z)
            - 1.666_666_666_666_663_072_95e-1);
    let c = 1.0 - 0.5 * z
        + z * z
            * (((((-1.135_853_652_138_768_173_00e-11 * z + 2.087_570_084_197_473_167_78e-9) * z
                - 2.755_731_417_929_673_881_12e-7)
                * z
                + 2.480_158_728_885_170_453_48e-5)
                * z
                - 1.388_888_888_887_305_641_16e-3)
                * z
                + 4.166_666_666_666_659_292_18e-2);
    quadrant!(f64, j, s, c)
}

impl Real for f32 {
    #[inline(always)]
    fn as_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    #[allow(clippy::cast_possible_truncation)]
    fn of_f64(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn sin_cos_fast(self) -> (Self, Self) {
        sin_cos_f32(self)
    }
    #[inline(always)]
    fn cbrt_fast(self) -> Self {
        cbrt_f32(self)
    }
    #[inline(always)]
    fn sqrt_fast(self) -> Self {
        sqrt_f32(self)
    }
}

/// `(sin x, cos x)` in `f32` arithmetic only: Cody–Waite reduction by `π/2` with a
/// three-part constant, then Cephes' single-precision minimax polynomials on
/// `[−π/4, π/4]`. Within 1.5 ulp (absolute error < 8e-8) for `|x| ≤ 8192`. Beyond,
/// `x` is first reduced modulo `2π` in `f32` (exact `fmod` by the `f32` nearest `2π`),
/// so the error grows like `|x|·3e-8` — where consecutive `f32` values are already
/// more than 1e-3 rad apart. NaN and ±∞ give NaN.
#[inline(always)]
#[must_use]
pub fn sin_cos_f32(x: f32) -> (f32, f32) {
    // One comparison, false for NaN too, which then takes the wide path (`a > 8192 ||
    // a.is_nan()` costs two on the M4F, three instructions per joint in the FK).
    let a = f32::from_bits(x.to_bits() & 0x7FFF_FFFF);
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if !(a <= 8192.0) {
        return sin_cos_f32_wide(x);
    }
    sin_cos_f32_kernel(x)
}

/// [`sin_cos_f32`] beyond `|x| = 8192` and for NaN/±∞. Out of line and cold: the
/// `fmod` must not be computed (speculatively, then discarded) for joint angles.
#[cold]
#[inline(never)]
fn sin_cos_f32_wide(x: f32) -> (f32, f32) {
    if !x.is_finite() {
        return (f32::NAN, f32::NAN);
    }
    sin_cos_f32_kernel(fmod_tau_f32(x))
}

/// `x mod 2π` as `fmod` computes it (exact: `x − n·τ` with `n = trunc(x/τ)`, the sign
/// of `x`; τ the `f32` nearest 2π; NaN for ±∞ and NaN), by binary long division: each
/// subtraction `r − τ·2ᵉ` with `τ·2ᵉ ≤ r < τ·2ᵉ⁺¹` is exact (Sterbenz). No integer
/// division, so the image links no 64-bit division routine for it.
fn fmod_tau_f32(x: f32) -> f32 {
    const TAU: f32 = core::f32::consts::TAU;
    let sign = x.to_bits() & 0x8000_0000;
    let mut r = f32::from_bits(x.to_bits() & 0x7FFF_FFFF);
    if !r.is_finite() {
        // ±∞ or NaN, as `fmod`.
        return f32::NAN;
    }
    if r >= TAU {
        let mut t = TAU;
        // Powers of two scale exactly (`r/2` too: no overflow).
        while t <= r * 0.5 {
            t *= 2.0;
        }
        loop {
            if r >= t {
                r -= t;
            }
            if t <= TAU {
                break;
            }
            t *= 0.5;
        }
    }
    f32::from_bits(r.to_bits() | sign)
}

/// The reduction and polynomials of [`sin_cos_f32`] for `|x| ≤ 8192`, branch-free.
#[inline(always)]
fn sin_cos_f32_kernel(x: f32) -> (f32, f32) {
    const FRAC_2_PI: f32 = core::f32::consts::FRAC_2_PI;
    // π/2 = P1 + P2 + P3, P1 and P2 with few significant bits so j·P1, j·P2 are exact.
    const P1: f32 = 1.570_312_5;
    const P2: f32 = 4.837_513e-4;
    const P3: f32 = 7.549_79e-8;
    // Adding 1.5·2²³ rounds |y| < 2²² to the nearest integer, which then sits in the
    // low bits of the sum's representation (j mod 4 included, for negative j too).
    const MAGIC: f32 = 12_582_912.0;
    let y = x * FRAC_2_PI;
    let big = y + MAGIC;
    let jf = big - MAGIC;
    let j = big.to_bits();
    let r = ((x - jf * P1) - jf * P2) - jf * P3;
    let z = r * r;
    let s = ((-1.951_529_6e-4 * z + 8.332_161e-3) * z - 1.666_665_5e-1) * z * r + r;
    let c = ((2.443_315_7e-5 * z - 1.388_731_6e-3) * z + 4.166_664_6e-2) * z * z - 0.5 * z + 1.0;
    quadrant!(f32, j, s, c)
}

/// The square root in `f32` arithmetic only, within 1 ulp: a halved-exponent first
/// guess (within 4 %) refined by three Newton steps `y ← (y + x/y)/2` (the correctly rounded value for
/// about three arguments in four, the next one otherwise). Zero, subnormal,
/// negative, infinite and NaN arguments go to libm's `sqrtf` (exact there).
#[inline(always)]
#[must_use]
pub fn sqrt_f32(x: f32) -> f32 {
    if !(f32::MIN_POSITIVE..=f32::MAX).contains(&x) {
        return sqrt_f32_special(x);
    }
    let mut y = f32::from_bits((x.to_bits() >> 1) + 0x1FBD_1DF5);
    for _ in 0..3 {
        y = (y + x / y) * 0.5;
    }
    y
}

#[cold]
#[inline(never)]
fn sqrt_f32_special(x: f32) -> f32 {
    <f32 as nalgebra::ComplexField>::sqrt(x)
}

/// The cube root in `f32` arithmetic only: an exponent-thirds first guess (within 4 %)
/// refined by three Newton steps `y ← (2y + x/y²)/3`; within 2 ulp of the correctly
/// rounded result. Subnormals are scaled by 2²⁴ first; ±0, ±∞ and NaN give themselves.
#[must_use]
pub fn cbrt_f32(x: f32) -> f32 {
    let a = f32::from_bits(x.to_bits() & 0x7FFF_FFFF);
    let sign = x.to_bits() & 0x8000_0000;
    if !(f32::MIN_POSITIVE..=f32::MAX).contains(&a) {
        if a == 0.0 || !a.is_finite() {
            // ±0, ±∞, NaN.
            return x;
        }
        // Subnormal: ∛(a·2²⁴) = ∛a · 2⁸.
        return f32::from_bits(cbrt_f32(a * 16_777_216.0).to_bits() | sign) * (1.0 / 256.0);
    }
    let third = 1.0 / 3.0;
    let mut y = f32::from_bits(a.to_bits() / 3 + 0x2A51_37A0);
    for _ in 0..3 {
        y = (y + y + a / (y * y)) * third;
    }
    f32::from_bits(y.to_bits() | sign)
}

/// Converts between precisions (through `f64`).
#[inline(always)]
#[must_use]
pub fn cast<T: Real, U: Real>(x: T) -> U {
    U::of_f64(x.as_f64())
}

/// A 3-vector.
pub type Vec3<T> = Vector3<T>;
/// A 3×3 matrix (rotations, skew matrices).
pub type Mat3<T> = Matrix3<T>;
/// A 4×4 matrix (homogeneous transforms, twist matrices).
pub type Mat4<T> = Matrix4<T>;
/// A 6×6 matrix (adjoints), acting on `(v, ω)`-ordered twists.
pub type Mat6<T> = Matrix6<T>;
/// A 6×N Jacobian whose rows are ordered `(v, ω)`.
pub type Jacobian<T, const N: usize> = SMatrix<T, 6, N>;
/// A joint-space vector (positions, velocities or torques).
pub type Joints<T, const N: usize> = SVector<T, N>;

/// Converts an `f64` constant into `T` (exact for `f64`, rounded for `f32`).
#[inline(always)]
#[must_use]
pub fn lit<T: Real>(x: f64) -> T {
    T::of_f64(x)
}

/// The square root of the type's machine epsilon: the default tolerance for "unit"
/// and "orthonormal" checks (≈1.5e-8 in `f64`, ≈3.5e-4 in `f32`).
#[inline]
#[must_use]
pub fn sqrt_eps<T: Real>() -> T {
    T::default_epsilon().sqrt()
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::sin_cos_f32;

    #[test]
    fn sin_cos_f64_matches_the_platform() {
        use super::sin_cos_f64;
        let n = 1_000_000;
        let mut worst = 0.0f64;
        for i in 0..=n {
            let x = -40.0 + 80.0 * f64::from(i) / f64::from(n);
            let (s, c) = sin_cos_f64(x);
            worst = worst.max((s - x.sin()).abs()).max((c - x.cos()).abs());
        }
        assert!(worst < 5e-16, "worst {worst:e}");
        for x in [
            0.0,
            -0.0,
            1e-300,
            -1e-20,
            1e-8,
            core::f64::consts::FRAC_PI_4,
            99_999.9,
            -1e5,
        ] {
            let (s, c) = sin_cos_f64(x);
            assert!(
                (s - x.sin()).abs() < 5e-16 && (c - x.cos()).abs() < 5e-16,
                "{x}"
            );
        }
        for x in [1e5 + 1.0, 3e9, -1e300] {
            assert_eq!(sin_cos_f64(x), (x.sin(), x.cos()));
        }
        assert_eq!(sin_cos_f64(0.0), (0.0, 1.0));
        // The array form is the same function, bit for bit, including the fallback.
        let xs = [
            0.3,
            -2.9,
            1e-9,
            7.0,
            -0.0,
            40.1,
            core::f64::consts::FRAC_PI_2,
        ];
        let (s, c) = super::sin_cos_f64_array(&xs);
        for i in 0..xs.len() {
            assert_eq!((s[i], c[i]), sin_cos_f64(xs[i]));
        }
        let xs = [0.3, 3e9, f64::NAN];
        let (s, c) = super::sin_cos_f64_array(&xs);
        assert_eq!((s[0], c[0]), sin_cos_f64(0.3));
        assert_eq!((s[1], c[1]), (3e9f64.sin(), 3e9f64.cos()));
        assert!(s[2].is_nan() && c[2].is_nan());
        assert!(sin_cos_f64(f64::NAN).0.is_nan());
        assert!(sin_cos_f64(f64::NEG_INFINITY).1.is_nan());
    }

    #[test]
    fn fmod_tau_f32_equals_fmod() {
        use super::fmod_tau_f32;
        let tau = core::f32::consts::TAU;
        let mut x = 1e-3f32;
        while x < f32::MAX / 1.01 {
            for v in [x, -x, x * 1.000_1, tau * x.round(), tau] {
                if v.is_finite() {
                    assert_eq!(fmod_tau_f32(v).to_bits(), (v % tau).to_bits(), "{v}");
                } else {
                    assert!(fmod_tau_f32(v).is_nan(), "{v}");
                }
            }
            x *= 1.013;
        }
        for v in [0.0f32, -0.0, f32::MAX, -f32::MAX, 8192.5, -1e5, 3e6] {
            assert_eq!(fmod_tau_f32(v).to_bits(), (v % tau).to_bits(), "{v}");
        }
        for v in [f32::INFINITY, f32::NEG_INFINITY, f32::NAN] {
            assert!(fmod_tau_f32(v).is_nan() && (v % tau).is_nan());
        }
    }

    #[test]
    fn sqrt_f32_is_within_one_ulp() {
        use super::sqrt_f32;
        let ulp = |y: f64| f64::from(f32::EPSILON) * y.abs();
        let n = 400_000;
        let mut exact = 0u32;
        for i in 0..=n {
            let e = -126.0 + 253.9 * f64::from(i) / f64::from(n);
            #[allow(clippy::cast_possible_truncation)]
            let x = 2f64.powf(e) as f32;
            let want = f64::from(x).sqrt();
            let got = sqrt_f32(x);
            assert!(
                (f64::from(got) - want).abs() <= ulp(want),
                "sqrt {x}: {got} vs {want}"
            );
            #[allow(clippy::cast_possible_truncation)]
            let rounded = want as f32;
            exact += u32::from(got == rounded);
        }
        // Mostly the correctly rounded value (about 3 in 4), else the neighbour.
        assert!(exact >= n / 10 * 7, "{exact} of {n} correctly rounded");
        for (x, r) in [
            (1.0f32, 1.0f32),
            (4.0, 2.0),
            (0.25, 0.5),
            (9.0, 3.0),
            (1e-30, 1e-15),
        ] {
            assert!((sqrt_f32(x) - r).abs() <= f32::EPSILON * r, "{x}");
        }
        assert_eq!(sqrt_f32(0.0), 0.0);
        assert_eq!(sqrt_f32(f32::INFINITY), f32::INFINITY);
        assert!(sqrt_f32(-1.0).is_nan() && sqrt_f32(f32::NAN).is_nan());
        let sub = 1e-40f32;
        let want = f64::from(sub).sqrt();
        assert!((f64::from(sqrt_f32(sub)) - want).abs() <= ulp(want));
    }

    #[test]
    fn cbrt_f32_is_within_two_ulp_of_f64() {
        use super::cbrt_f32;
        let ulp = |y: f64| f64::from(f32::EPSILON) * y.abs();
        // Log-spaced over the whole normal range, both signs.
        let n = 200_000;
        for i in 0..=n {
            let e = -125.0 + 252.0 * f64::from(i) / f64::from(n);
            #[allow(clippy::cast_possible_truncation)]
            let x = 2f64.powf(e) as f32;
            for x in [x, -x] {
                let want = f64::from(x).cbrt();
                let got = f64::from(cbrt_f32(x));
                assert!(
                    (got - want).abs() <= 2.0 * ulp(want),
                    "cbrt {x}: {got} vs {want}"
                );
            }
        }
        // Subnormals, and values where a trajectory's braking speed lands.
        for x in [
            1e-40f32,
            -3e-42,
            f32::MIN_POSITIVE / 2.0,
            1e-6,
            0.125,
            8.0,
            27.0,
            1e30,
        ] {
            let want = f64::from(x).cbrt();
            let got = f64::from(cbrt_f32(x));
            assert!(
                (got - want).abs() <= 2.0 * ulp(want),
                "cbrt {x}: {got} vs {want}"
            );
        }
        assert_eq!(cbrt_f32(8.0), 2.0);
        assert_eq!(cbrt_f32(0.0).to_bits(), 0.0f32.to_bits());
        assert_eq!(cbrt_f32(-0.0).to_bits(), (-0.0f32).to_bits());
        assert_eq!(cbrt_f32(f32::INFINITY), f32::INFINITY);
        assert_eq!(cbrt_f32(f32::NEG_INFINITY), f32::NEG_INFINITY);
        assert!(cbrt_f32(f32::NAN).is_nan());
    }

    #[test]
    fn sin_cos_f32_is_within_two_ulp_of_f64() {
        let n = 400_000;
        for i in 0..=n {
            let x = -40.0f32 + 80.0 * (i as f32) / (n as f32);
            let (s, c) = sin_cos_f32(x);
            let xd = f64::from(x);
            assert!((f64::from(s) - xd.sin()).abs() < 1.2e-7, "sin {x}");
            assert!((f64::from(c) - xd.cos()).abs() < 1.2e-7, "cos {x}");
        }
        for x in [0.0f32, -0.0, 1e-30, -1e-20, 1e-6, 8192.0, -8191.9] {
            let (s, c) = sin_cos_f32(x);
            let xd = f64::from(x);
            assert!((f64::from(s) - xd.sin()).abs() < 1.2e-7, "sin {x}");
            assert!((f64::from(c) - xd.cos()).abs() < 1.2e-7, "cos {x}");
        }
        // Past 8192: the documented |x|·3e-8 bound.
        for x in [9000.5f32, -12345.25, 1e5, 3e6] {
            let (s, c) = sin_cos_f32(x);
            let xd = f64::from(x);
            let tol = f64::from(x.abs()) * 3e-8 + 1.2e-7;
            assert!((f64::from(s) - xd.sin()).abs() < tol, "sin {x}");
            assert!((f64::from(c) - xd.cos()).abs() < tol, "cos {x}");
        }
        assert_eq!(sin_cos_f32(0.0), (0.0, 1.0));
        assert!(sin_cos_f32(f32::NAN).0.is_nan());
        assert!(sin_cos_f32(f32::INFINITY).1.is_nan());
    }
}
