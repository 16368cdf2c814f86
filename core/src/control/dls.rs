//! Damped least squares: the Gram-matrix solve with damping chosen from an estimated
//! `σ_min` (see the parent module's docs).

use super::dls6::{gram6, ldl6, ldl_solve6, linpack_start6};
use super::{all_finite, is_positive, ControlError, DlsConfig};
use crate::scalar::{lit, Jacobian, Joints, Real};
use crate::spatial::Twist;

/// A damped-least-squares solution `θ̇ = J⁺ V`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DlsSolution<T: Real, const N: usize> {
    /// `J⁺ V`.
    pub velocity: Joints<T, N>,
    /// Estimated `σ_min(J)` (see the module docs).
    pub sigma_min: T,
    /// The damping `λ` used.
    pub damping: T,
}

/// A K×K matrix as rows of plain arrays: the solver's loops have constant bounds, so
/// the compiler unrolls them and drops every index check (this is the MCU control
/// step's largest part).
pub(crate) type Sq<T, const K: usize> = [[T; K]; K];

/// `A = L D Lᵀ` in place (unit lower `L` below the diagonal of `a`; only the lower
/// triangle of `a` is read): returns `D⁻¹`, or `None` when a pivot is not positive. No
/// square roots (the MCU has no `f32` square root instruction reachable from `no_std`
/// Rust: each one is a ~60-instruction software routine).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // the textbook index form, rows i > j of column j
pub(crate) fn ldl<T: Real, const K: usize>(a: &mut Sq<T, K>) -> Option<[T; K]> {
    let mut dinv = [T::zero(); K];
    let mut d = [T::zero(); K];
    for j in 0..K {
        // w_k = L_jk d_k, so that the updates below cost one product each.
        let mut w = [T::zero(); K];
        let mut dj = a[j][j];
        for k in 0..j {
            w[k] = a[j][k] * d[k];
            dj -= a[j][k] * w[k];
        }
        if !is_positive(dj) {
            return None;
        }
        let inv = T::one() / dj;
        d[j] = dj;
        dinv[j] = inv;
        for i in (j + 1)..K {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * w[k];
            }
            a[i][j] = s * inv;
        }
    }
    Some(dinv)
}

/// `y ← D⁻¹ y`, then `y ← L⁻ᵀ y`.
#[inline(always)]
fn scale_back<T: Real, const K: usize>(l: &Sq<T, K>, dinv: &[T; K], y: &mut [T; K]) {
    for i in 0..K {
        y[i] *= dinv[i];
    }
    for i in (0..K).rev() {
        let mut s = y[i];
        for k in (i + 1)..K {
            s -= l[k][i] * y[k];
        }
        y[i] = s;
    }
}

/// Solves `L D Lᵀ x = b`.
#[inline(always)]
pub(crate) fn ldl_solve<T: Real, const K: usize>(
    l: &Sq<T, K>,
    dinv: &[T; K],
    b: &[T; K],
) -> [T; K] {
    let mut y = *b;
    for i in 0..K {
        let mut s = y[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s;
    }
    scale_back(l, dinv, &mut y);
    y
}

/// The LINPACK `σ_min` estimator's start vector for the Cholesky factor `L √D`:
/// `L z = e` with `e_i = ±1` chosen greedily so that `|z_i|` grows, then
/// `x = L⁻ᵀ D⁻¹ z` (the same vector as with the square-root factor).
#[inline(always)]
fn linpack_start<T: Real, const K: usize>(l: &Sq<T, K>, dinv: &[T; K]) -> [T; K] {
    let mut y = [T::zero(); K];
    for i in 0..K {
        let mut s = T::zero();
        for k in 0..i {
            s += l[i][k] * y[k];
        }
        let e = if s > T::zero() { -T::one() } else { T::one() };
        y[i] = e - s;
    }
    scale_back(l, dinv, &mut y);
    y
}

#[inline(always)]
fn dot<T: Real, const K: usize>(a: &[T; K], b: &[T; K]) -> T {
    let mut s = T::zero();
    for i in 0..K {
        s += a[i] * b[i];
    }
    s
}

/// `x / max|x_i|` (the inverse iteration needs a direction only: no square root), or
/// `None` for a zero or non-finite `x`.
#[inline(always)]
fn normalized<T: Real, const K: usize>(x: &[T; K]) -> Option<[T; K]> {
    let mut m = T::zero();
    for v in x {
        let a = v.abs();
        m = if a > m { a } else { m };
    }
    if !is_positive(m) || !m.is_finite() {
        return None;
    }
    let inv = T::one() / m;
    Some(x.map(|e| e * inv))
}

/// A symmetric K×K Gram matrix as the damped solve needs it: its trace, a diagonal
/// shift, the `L D Lᵀ` factorisation in place and the solves with the factor.
trait Gram<T: Real, const K: usize>: Copy {
    fn trace(&self) -> T;
    fn add_diagonal(&mut self, d: T);
    /// Factorises in place; `D⁻¹`, or `None` when a pivot is not positive.
    fn factor(&mut self) -> Option<[T; K]>;
    /// Solves `L D Lᵀ x = b` with the factor.
    fn solve(&self, dinv: &[T; K], b: &[T; K]) -> [T; K];
    /// The LINPACK start vector of the `σ_min` estimate.
    fn start(&self, dinv: &[T; K]) -> [T; K];
}

/// Any size, rows of plain arrays (the `N < 6` Gram matrix `JᵀJ`).
impl<T: Real, const K: usize> Gram<T, K> for Sq<T, K> {
    #[inline(always)]
    fn trace(&self) -> T {
        let mut trace = T::zero();
        for (i, row) in self.iter().enumerate() {
            trace += row[i];
        }
        trace
    }
    #[inline(always)]
    fn add_diagonal(&mut self, d: T) {
        for (i, row) in self.iter_mut().enumerate() {
            row[i] += d;
        }
    }
    #[inline(always)]
    fn factor(&mut self) -> Option<[T; K]> {
        ldl(self)
    }
    #[inline(always)]
    fn solve(&self, dinv: &[T; K], b: &[T; K]) -> [T; K] {
        ldl_solve(self, dinv, b)
    }
    #[inline(always)]
    fn start(&self, dinv: &[T; K]) -> [T; K] {
        linpack_start(self, dinv)
    }
}

/// The 6×6 Gram matrix `J Jᵀ` (arms with six or more joints), packed and written out
/// (see `dls6`).
#[derive(Clone, Copy)]
struct Packed6<T>([T; 21]);

/// Packed index of the diagonal entry `(i, i)`.
const DIAG6: [usize; 6] = [0, 2, 5, 9, 14, 20];

impl<T: Real> Gram<T, 6> for Packed6<T> {
    #[inline(always)]
    fn trace(&self) -> T {
        let mut trace = T::zero();
        for i in DIAG6 {
            trace += self.0[i];
        }
        trace
    }
    #[inline(always)]
    fn add_diagonal(&mut self, d: T) {
        for i in DIAG6 {
            self.0[i] += d;
        }
    }
    // Out of line in an MCU image: the damped retry's factorisation shares the copy.
    #[cfg_attr(target_os = "none", inline(never))]
    fn factor(&mut self) -> Option<[T; 6]> {
        ldl6(&mut self.0)
    }
    #[inline(always)]
    fn solve(&self, dinv: &[T; 6], b: &[T; 6]) -> [T; 6] {
        ldl_solve6(&self.0, dinv, b)
    }
    #[inline(always)]
    fn start(&self, dinv: &[T; 6]) -> [T; 6] {
        linpack_start6(&self.0, dinv)
    }
}

/// Solves `(G + λ²I) y = b` for a symmetric positive semi-definite Gram matrix `G`,
/// choosing `λ` from the estimated `σ_min = √λ_min(G)`. Returns `(y, σ_min, λ)`.
fn damped_gram_solve<T: Real, const K: usize, G: Gram<T, K>>(
    g: &G,
    b: &[T; K],
    cfg: &DlsConfig<T>,
) -> Result<([T; K], T, T), ControlError> {
    let zero = T::zero();
    let eps = T::default_epsilon();
    let trace = g.trace();
    if !trace.is_finite() {
        return Err(ControlError::NumericalFailure);
    }
    // A tiny shift keeps the factorisation defined at an exact singularity; it is far
    // below any useful damping and is subtracted from the eigenvalue estimate.
    let delta = lit::<T>(8.0) * eps * trace;
    let mut l = *g;
    l.add_diagonal(delta);
    let factor = l.factor();
    let sigma = match &factor {
        Some(dinv) => {
            // Start vector: the LINPACK condition estimator's choice, which already
            // leans strongly towards the weakest direction. Then inverse iteration,
            // finished with the Rayleigh quotient xᵀ(G+δI)x/xᵀx for x = (G+δI)⁻¹x₀,
            // written as x₀ᵀx/xᵀx (independent of x₀'s scale).
            let mut x = normalized(&l.start(dinv)).ok_or(ControlError::NumericalFailure)?;
            let mut lam = zero;
            for _ in 0..cfg.iterations.max(1) {
                let y = l.solve(dinv, &x);
                let yy = dot(&y, &y);
                if !is_positive(yy) || !yy.is_finite() {
                    break;
                }
                lam = dot(&x, &y) / yy;
                match normalized(&y) {
                    Some(n) => x = n,
                    None => break,
                }
            }
            (lam - delta).max(zero).sqrt_fast()
        }
        None => zero,
    };
    let thr = cfg.sigma_threshold;
    let lmax = cfg.max_damping;
    let lambda2 = if sigma < thr && thr > zero {
        let r = sigma / thr;
        lmax * lmax * (T::one() - r * r)
    } else {
        zero
    };
    // One solve at the end for either factorisation (one copy of it in the image).
    let dinv = match factor {
        Some(dinv) if lambda2 <= delta => dinv,
        _ => {
            if !is_positive(lambda2) {
                return Err(ControlError::Singular);
            }
            l = *g;
            l.add_diagonal(lambda2);
            l.factor().ok_or(ControlError::Singular)?
        }
    };
    let y = l.solve(&dinv, b);
    Ok((y, sigma, lambda2.sqrt_fast()))
}

/// `(G, b)` of the Gram system: `(J Jᵀ, V)` (6×6, `N ≥ 6`, [`Packed6`]) or
/// `(JᵀJ, JᵀV)` (N×N). `J`'s columns are `j.data.0[k]`.
#[inline(always)]
fn gram_cols<T: Real, const N: usize>(j: &Jacobian<T, N>) -> Sq<T, N> {
    let cols = &j.data.0;
    let mut g = [[T::zero(); N]; N];
    for a in 0..N {
        for b in 0..=a {
            let s = dot(&cols[a], &cols[b]);
            g[a][b] = s;
            g[b][a] = s;
        }
    }
    g
}

/// The damped-least-squares solution `θ̇ = J⁺ V` of `J θ̇ = V` for a 6×N Jacobian with
/// `(v, ω)` rows (any frame; `V` in the same frame and order), damping chosen from the
/// estimated `σ_min` as described in the module docs. Uses the 6×6 Gram matrix `JJᵀ`
/// for `N ≥ 6` and the N×N matrix `JᵀJ` for `N < 6`.
///
/// # Errors
/// [`ControlError::InvalidConfig`] for a negative/non-finite threshold or damping,
/// [`ControlError::Singular`] when `J` is rank deficient and `max_damping = 0`,
/// [`ControlError::NumericalFailure`] when the result is not finite.
pub fn dls<T: Real, const N: usize>(
    j: &Jacobian<T, N>,
    v: &Twist<T>,
    cfg: &DlsConfig<T>,
) -> Result<DlsSolution<T, N>, ControlError> {
    if !cfg.valid() {
        return Err(ControlError::InvalidConfig);
    }
    let cols = &j.data.0;
    let vv: [T; 6] = v.to_array();
    let (velocity, sigma_min, damping) = if N < 6 {
        let b: [T; N] = core::array::from_fn(|k| dot(&cols[k], &vv));
        let (y, s, l) = damped_gram_solve(&gram_cols(j), &b, cfg)?;
        (Joints::from(y), s, l)
    } else {
        let (y, s, l) = damped_gram_solve(&Packed6(gram6(cols)), &vv, cfg)?;
        (Joints::from(cols.map(|c| dot(&c, &y))), s, l)
    };
    if !all_finite(velocity.iter()) {
        return Err(ControlError::NumericalFailure);
    }
    Ok(DlsSolution {
        velocity,
        sigma_min,
        damping,
    })
}

/// The estimated `σ_min` of a 6×N Jacobian (any frame) by the same Cholesky/inverse
/// iteration estimate the DLS uses: no SVD (see the module docs; for the accurate value
/// use [`Manipulability::of`](crate::Manipulability::of)).
#[must_use]
pub fn sigma_min_estimate<T: Real, const N: usize>(j: &Jacobian<T, N>, iterations: u8) -> T {
    let cfg = DlsConfig {
        sigma_threshold: T::zero(),
        max_damping: T::zero(),
        iterations,
    };
    let r = if N < 6 {
        damped_gram_solve(&gram_cols(j), &[T::zero(); N], &cfg).map(|x| x.1)
    } else {
        damped_gram_solve(&Packed6(gram6(&j.data.0)), &[T::zero(); 6], &cfg).map(|x| x.1)
    };
    r.unwrap_or(T::zero())
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::{damped_gram_solve, gram6, DlsConfig, Packed6, Sq};
    use proptest::prelude::*;

    /// The packed triangle as full rows.
    fn unpacked<T: crate::scalar::Real>(p: &[T; 21]) -> Sq<T, 6> {
        let mut g = [[T::zero(); 6]; 6];
        for i in 0..6 {
            for j in 0..=i {
                g[i][j] = p[i * (i + 1) / 2 + j];
                g[j][i] = g[i][j];
            }
        }
        g
    }

    fn check<T: crate::scalar::Real>(cols: &[[T; 6]; 7], b: &[T; 6], thr: T) {
        let cfg = DlsConfig {
            sigma_threshold: thr,
            max_damping: thr,
            iterations: 3,
        };
        let p = gram6(cols);
        let packed = damped_gram_solve(&Packed6(p), b, &cfg);
        let rows = damped_gram_solve(&unpacked(&p), b, &cfg);
        // Bit for bit: the written-out 6×6 form does the loops' operations in order.
        assert_eq!(
            packed.map(|(y, s, l)| (y.map(|x| x.as_f64().to_bits()), s.as_f64(), l.as_f64())),
            rows.map(|(y, s, l)| (y.map(|x| x.as_f64().to_bits()), s.as_f64(), l.as_f64()))
        );
    }

    proptest! {
        /// Also near rank deficiency (a column repeated, damping on), in both precisions.
        #[test]
        fn packed_6x6_solve_equals_the_loop_form(
            c in proptest::array::uniform7(proptest::array::uniform6(-2.0f64..2.0)),
            b in proptest::array::uniform6(-1.0f64..1.0),
            repeat in any::<bool>(),
        ) {
            let mut c = c;
            if repeat {
                c[1] = c[0];
                for col in c.iter_mut().skip(2) {
                    *col = [0.0; 6];
                }
            }
            check(&c, &b, 0.05);
            check(&c, &b, 0.0);
            let c32 = c.map(|col| col.map(|x| x as f32));
            let b32 = b.map(|x| x as f32);
            check(&c32, &b32, 0.05);
            check(&c32, &b32, 0.0);
        }
    }
}
