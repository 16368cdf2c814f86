//! The 6×6 Gram matrix `J Jᵀ` of the damped least squares (every arm with six or more
//! joints), on its packed lower triangle (entry `(i, j)`, `j ≤ i`, at
//! `i(i+1)/2 + j`) with the factorisation and solves written out: the same operations
//! in the same order as the generic `K×K` forms in `dls.rs` (so the same results, bit
//! for bit), but without loops, so the compiler keeps the entries in registers. On the
//! Cortex-M4F this is most of the control step's DLS cost; the loop forms, whose
//! nested bounds the compiler does not unroll, spend it on addressing and spills.
//!
//! Every index is a constant inside a fixed-size array: no check can fail.

use super::is_positive;
use crate::scalar::Real;

/// `A = L D Lᵀ` in place on the packed lower triangle (unit `L` below the diagonal):
/// `D⁻¹`, or `None` when a pivot is not positive. `dls.rs`'s `ldl` for K = 6.
#[inline(always)]
#[allow(clippy::many_single_char_names)]
pub(super) fn ldl6<T: Real>(a: &mut [T; 21]) -> Option<[T; 6]> {
    let one = T::one();
    let d0 = a[0];
    if !is_positive(d0) {
        return None;
    }
    let i0 = one / d0;
    a[1] *= i0;
    a[3] *= i0;
    a[6] *= i0;
    a[10] *= i0;
    a[15] *= i0;
    let w0 = a[1] * d0;
    let mut d1 = a[2];
    d1 -= a[1] * w0;
    if !is_positive(d1) {
        return None;
    }
    let i1 = one / d1;
    let mut s = a[4];
    s -= a[3] * w0;
    a[4] = s * i1;
    let mut s = a[7];
    s -= a[6] * w0;
    a[7] = s * i1;
    let mut s = a[11];
    s -= a[10] * w0;
    a[11] = s * i1;
    let mut s = a[16];
    s -= a[15] * w0;
    a[16] = s * i1;
    let w0 = a[3] * d0;
    let w1 = a[4] * d1;
    let mut d2 = a[5];
    d2 -= a[3] * w0;
    d2 -= a[4] * w1;
    if !is_positive(d2) {
        return None;
    }
    let i2 = one / d2;
    let mut s = a[8];
    s -= a[6] * w0;
    s -= a[7] * w1;
    a[8] = s * i2;
    let mut s = a[12];
    s -= a[10] * w0;
    s -= a[11] * w1;
    a[12] = s * i2;
    let mut s = a[17];
    s -= a[15] * w0;
    s -= a[16] * w1;
    a[17] = s * i2;
    let w0 = a[6] * d0;
    let w1 = a[7] * d1;
    let w2 = a[8] * d2;
    let mut d3 = a[9];
    d3 -= a[6] * w0;
    d3 -= a[7] * w1;
    d3 -= a[8] * w2;
    if !is_positive(d3) {
        return None;
    }
    let i3 = one / d3;
    let mut s = a[13];
    s -= a[10] * w0;
    s -= a[11] * w1;
    s -= a[12] * w2;
    a[13] = s * i3;
    let mut s = a[18];
    s -= a[15] * w0;
    s -= a[16] * w1;
    s -= a[17] * w2;
    a[18] = s * i3;
    let w0 = a[10] * d0;
    let w1 = a[11] * d1;
    let w2 = a[12] * d2;
    let w3 = a[13] * d3;
    let mut d4 = a[14];
    d4 -= a[10] * w0;
    d4 -= a[11] * w1;
    d4 -= a[12] * w2;
    d4 -= a[13] * w3;
    if !is_positive(d4) {
        return None;
    }
    let i4 = one / d4;
    let mut s = a[19];
    s -= a[15] * w0;
    s -= a[16] * w1;
    s -= a[17] * w2;
    s -= a[18] * w3;
    a[19] = s * i4;
    let w0 = a[15] * d0;
    let w1 = a[16] * d1;
    let w2 = a[17] * d2;
    let w3 = a[18] * d3;
    let w4 = a[19] * d4;
    let mut d5 = a[20];
    d5 -= a[15] * w0;
    d5 -= a[16] * w1;
    d5 -= a[17] * w2;
    d5 -= a[18] * w3;
    d5 -= a[19] * w4;
    if !is_positive(d5) {
        return None;
    }
    let i5 = one / d5;
    Some([i0, i1, i2, i3, i4, i5])
}

/// `y ← D⁻¹ y`, then `y ← L⁻ᵀ y` (packed, written out).
#[inline(always)]
fn scale_back6<T: Real>(l: &[T; 21], dinv: &[T; 6], y: &mut [T; 6]) {
    y[0] *= dinv[0];
    y[1] *= dinv[1];
    y[2] *= dinv[2];
    y[3] *= dinv[3];
    y[4] *= dinv[4];
    y[5] *= dinv[5];
    let mut s = y[4];
    s -= l[19] * y[5];
    y[4] = s;
    let mut s = y[3];
    s -= l[13] * y[4];
    s -= l[18] * y[5];
    y[3] = s;
    let mut s = y[2];
    s -= l[8] * y[3];
    s -= l[12] * y[4];
    s -= l[17] * y[5];
    y[2] = s;
    let mut s = y[1];
    s -= l[4] * y[2];
    s -= l[7] * y[3];
    s -= l[11] * y[4];
    s -= l[16] * y[5];
    y[1] = s;
    let mut s = y[0];
    s -= l[1] * y[1];
    s -= l[3] * y[2];
    s -= l[6] * y[3];
    s -= l[10] * y[4];
    s -= l[15] * y[5];
    y[0] = s;
}

/// Solves `L D Lᵀ x = b` (packed, written out).
#[inline(always)]
pub(super) fn ldl_solve6<T: Real>(l: &[T; 21], dinv: &[T; 6], b: &[T; 6]) -> [T; 6] {
    let mut y = *b;
    let mut s = y[1];
    s -= l[1] * y[0];
    y[1] = s;
    let mut s = y[2];
    s -= l[3] * y[0];
    s -= l[4] * y[1];
    y[2] = s;
    let mut s = y[3];
    s -= l[6] * y[0];
    s -= l[7] * y[1];
    s -= l[8] * y[2];
    y[3] = s;
    let mut s = y[4];
    s -= l[10] * y[0];
    s -= l[11] * y[1];
    s -= l[12] * y[2];
    s -= l[13] * y[3];
    y[4] = s;
    let mut s = y[5];
    s -= l[15] * y[0];
    s -= l[16] * y[1];
    s -= l[17] * y[2];
    s -= l[18] * y[3];
    s -= l[19] * y[4];
    y[5] = s;
    scale_back6(l, dinv, &mut y);
    y
}

/// The LINPACK start vector (see `linpack_start`), packed and written out.
#[inline(always)]
pub(super) fn linpack_start6<T: Real>(l: &[T; 21], dinv: &[T; 6]) -> [T; 6] {
    let mut y = [T::zero(); 6];
    let s = T::zero();
    let e = if s > T::zero() { -T::one() } else { T::one() };
    y[0] = e - s;
    let mut s = T::zero();
    s += l[1] * y[0];
    let e = if s > T::zero() { -T::one() } else { T::one() };
    y[1] = e - s;
    let mut s = T::zero();
    s += l[3] * y[0];
    s += l[4] * y[1];
    let e = if s > T::zero() { -T::one() } else { T::one() };
    y[2] = e - s;
    let mut s = T::zero();
    s += l[6] * y[0];
    s += l[7] * y[1];
    s += l[8] * y[2];
    let e = if s > T::zero() { -T::one() } else { T::one() };
    y[3] = e - s;
    let mut s = T::zero();
    s += l[10] * y[0];
    s += l[11] * y[1];
    s += l[12] * y[2];
    s += l[13] * y[3];
    let e = if s > T::zero() { -T::one() } else { T::one() };
    y[4] = e - s;
    let mut s = T::zero();
    s += l[15] * y[0];
    s += l[16] * y[1];
    s += l[17] * y[2];
    s += l[18] * y[3];
    s += l[19] * y[4];
    let e = if s > T::zero() { -T::one() } else { T::one() };
    y[5] = e - s;
    scale_back6(l, dinv, &mut y);
    y
}

/// The packed lower triangle of `J Jᵀ` (6×6) from `J`'s columns, summed over the
/// columns in order (as `gram_rows` does).
#[inline(always)]
pub(super) fn gram6<T: Real, const N: usize>(cols: &[[T; 6]; N]) -> [T; 21] {
    let mut g = [T::zero(); 21];
    for c in cols {
        g[0] += c[0] * c[0];
        g[1] += c[1] * c[0];
        g[2] += c[1] * c[1];
        g[3] += c[2] * c[0];
        g[4] += c[2] * c[1];
        g[5] += c[2] * c[2];
        g[6] += c[3] * c[0];
        g[7] += c[3] * c[1];
        g[8] += c[3] * c[2];
        g[9] += c[3] * c[3];
        g[10] += c[4] * c[0];
        g[11] += c[4] * c[1];
        g[12] += c[4] * c[2];
        g[13] += c[4] * c[3];
        g[14] += c[4] * c[4];
        g[15] += c[5] * c[0];
        g[16] += c[5] * c[1];
        g[17] += c[5] * c[2];
        g[18] += c[5] * c[3];
        g[19] += c[5] * c[4];
        g[20] += c[5] * c[5];
    }
    g
}
