//! Damped least squares: the Gram-matrix solve with damping chosen from an estimated
//! `σ_min` (see the parent module's docs).

use nalgebra::{SMatrix, SVector};

use super::{all_finite, is_positive, ControlError, DlsConfig};
use crate::scalar::{lit, Jacobian, Joints, Real, Twist};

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

/// Cholesky factor `L` (lower) of an SPD matrix, or `None` when a pivot is not
/// positive. Returns the reciprocal diagonal as well (the solves multiply by it).
fn cholesky<T: Real, const K: usize>(
    a: &SMatrix<T, K, K>,
) -> Option<(SMatrix<T, K, K>, SVector<T, K>)> {
    let mut l = SMatrix::<T, K, K>::zeros();
    let mut dinv = SVector::<T, K>::zeros();
    for j in 0..K {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !is_positive(d) {
            return None;
        }
        let d = d.sqrt();
        let inv = T::one() / d;
        l[(j, j)] = d;
        dinv[j] = inv;
        for i in (j + 1)..K {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s * inv;
        }
    }
    Some((l, dinv))
}

/// Solves `L Lᵀ x = b`.
fn cholesky_solve<T: Real, const K: usize>(
    l: &SMatrix<T, K, K>,
    dinv: &SVector<T, K>,
    b: &SVector<T, K>,
) -> SVector<T, K> {
    let mut y = *b;
    for i in 0..K {
        let mut s = y[i];
        for k in 0..i {
            s -= l[(i, k)] * y[k];
        }
        y[i] = s * dinv[i];
    }
    for i in (0..K).rev() {
        let mut s = y[i];
        for k in (i + 1)..K {
            s -= l[(k, i)] * y[k];
        }
        y[i] = s * dinv[i];
    }
    y
}

/// `L⁻ᵀ y` with `L y = e`, `e_i = ±1` chosen greedily so that `|y_i|` grows (the
/// LINPACK `σ_min` estimator's start vector).
fn linpack_start<T: Real, const K: usize>(
    l: &SMatrix<T, K, K>,
    dinv: &SVector<T, K>,
) -> SVector<T, K> {
    let mut y = SVector::<T, K>::zeros();
    for i in 0..K {
        let mut s = T::zero();
        for k in 0..i {
            s += l[(i, k)] * y[k];
        }
        let e = if s > T::zero() { -T::one() } else { T::one() };
        y[i] = (e - s) * dinv[i];
    }
    for i in (0..K).rev() {
        let mut s = y[i];
        for k in (i + 1)..K {
            s -= l[(k, i)] * y[k];
        }
        y[i] = s * dinv[i];
    }
    y
}

/// Solves `(G + λ²I) y = b` for a symmetric positive semi-definite Gram matrix `G`,
/// choosing `λ` from the estimated `σ_min = √λ_min(G)`. Returns `(y, σ_min, λ)`.
fn damped_gram_solve<T: Real, const K: usize>(
    g: &SMatrix<T, K, K>,
    b: &SVector<T, K>,
    cfg: &DlsConfig<T>,
) -> Result<(SVector<T, K>, T, T), ControlError> {
    let zero = T::zero();
    let eps = T::default_epsilon();
    let trace = g.trace();
    if !trace.is_finite() {
        return Err(ControlError::NumericalFailure);
    }
    // A tiny shift keeps the factorisation defined at an exact singularity; it is far
    // below any useful damping and is subtracted from the eigenvalue estimate.
    let delta = lit::<T>(8.0) * eps * trace;
    let mut shifted = *g;
    for i in 0..K {
        shifted[(i, i)] += delta;
    }
    let (sigma, factor) = match cholesky(&shifted) {
        Some((l, dinv)) => {
            // Start vector: the LINPACK condition estimator's choice. Forward
            // substitution `L y = e` with each `e_i = ±1` picked to grow `|y_i|`, then
            // `x = L⁻ᵀ y`, already leans strongly towards the weakest direction. Then
            // inverse iteration, finished with the Rayleigh quotient
            // xᵀ(G+δI)x/xᵀx for x = (G+δI)⁻¹x₀, written as x₀ᵀx/xᵀx.
            let mut x = linpack_start(&l, &dinv);
            let n = x.norm();
            if !is_positive(n) || !n.is_finite() {
                return Err(ControlError::NumericalFailure);
            }
            x /= n;
            let mut lam = zero;
            for _ in 0..cfg.iterations.max(1) {
                let y = cholesky_solve(&l, &dinv, &x);
                let yy = y.norm_squared();
                if !is_positive(yy) || !yy.is_finite() {
                    break;
                }
                lam = x.dot(&y) / yy;
                x = y / yy.sqrt();
            }
            let s2 = (lam - delta).max(zero);
            (s2.sqrt(), Some((l, dinv)))
        }
        None => (zero, None),
    };
    let thr = cfg.sigma_threshold;
    let lmax = cfg.max_damping;
    let lambda2 = if sigma < thr && thr > zero {
        let r = sigma / thr;
        lmax * lmax * (T::one() - r * r)
    } else {
        zero
    };
    let y = match factor {
        Some((l, dinv)) if lambda2 <= delta => cholesky_solve(&l, &dinv, b),
        _ => {
            if !is_positive(lambda2) {
                return Err(ControlError::Singular);
            }
            let mut a = *g;
            for i in 0..K {
                a[(i, i)] += lambda2;
            }
            let (l, dinv) = cholesky(&a).ok_or(ControlError::Singular)?;
            cholesky_solve(&l, &dinv, b)
        }
    };
    Ok((y, sigma, lambda2.sqrt()))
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
    let (velocity, sigma_min, damping) = if N < 6 {
        let g: SMatrix<T, N, N> = j.tr_mul(j);
        let b: Joints<T, N> = j.tr_mul(v);
        damped_gram_solve(&g, &b, cfg)?
    } else {
        let g = gram6(j);
        let (y, s, l) = damped_gram_solve(&g, v, cfg)?;
        (j.tr_mul(&y), s, l)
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

/// `J Jᵀ` using its symmetry.
fn gram6<T: Real, const N: usize>(j: &Jacobian<T, N>) -> SMatrix<T, 6, 6> {
    let mut g = SMatrix::<T, 6, 6>::zeros();
    for r in 0..6 {
        for c in 0..=r {
            let mut s = T::zero();
            for k in 0..N {
                s += j[(r, k)] * j[(c, k)];
            }
            g[(r, c)] = s;
            g[(c, r)] = s;
        }
    }
    g
}

/// The estimated `σ_min` of a 6×N Jacobian (any frame) by the same Cholesky/inverse
/// iteration estimate the DLS uses: no SVD (see the module docs; for the accurate value
/// use [`crate::manipulability`]).
#[must_use]
pub fn sigma_min_estimate<T: Real, const N: usize>(j: &Jacobian<T, N>, iterations: u8) -> T {
    let cfg = DlsConfig {
        sigma_threshold: T::zero(),
        max_damping: T::zero(),
        iterations,
    };
    let r = if N < 6 {
        let g: SMatrix<T, N, N> = j.tr_mul(j);
        damped_gram_solve(&g, &SVector::<T, N>::zeros(), &cfg).map(|x| x.1)
    } else {
        damped_gram_solve(&gram6(j), &Twist::zeros(), &cfg).map(|x| x.1)
    };
    r.unwrap_or(T::zero())
}
