//! The numeric solver's step: damped least squares inside a box,
//! `min ‖J Δθ − e‖² + μ‖Δθ‖²` subject to `lo ≤ Δθ ≤ hi`, by a primal active-set method
//! on the normal equations `H = JᵀJ + μI`, `b = Jᵀe`.
//!
//! Why a true bounded solve: a joint pinned at a limit must be able to leave it again
//! when the error pulls it inward. The check is the sign of its Lagrange multiplier
//! (the gradient component `(HΔθ − b)_i`): at a lower bound it must be `≥ 0`, at an
//! upper bound `≤ 0`, otherwise the joint is freed. Clamping an unconstrained step, or
//! pinning joints greedily without that check, stalls Newton's method in the corners of
//! the limit box. `H` is positive definite for `μ > 0`, so the method ends at the exact
//! box minimiser after finitely many changes of the active set; a cap of `3N + 3`
//! rounds keeps the cost bounded (the iterate is feasible and no worse than `Δθ = 0`
//! at every round).

use crate::control::{ldl, ldl_solve, Sq};
use crate::scalar::Real;

/// Where a variable of the box problem stands.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Bound {
    Free,
    Lower,
    Upper,
}

/// The box minimiser `Δθ` of `½ΔθᵀHΔθ − bᵀΔθ` with `H = g + μI` (`g = JᵀJ`, only
/// its lower triangle read) for `lo ≤ Δθ ≤ hi`, where `lo ≤ 0 ≤ hi` (so `Δθ = 0` is
/// feasible). `None` when a factorisation fails (`H` not positive definite in the free
/// variables, or a non-finite entry).
#[allow(clippy::needless_range_loop)] // the index form: x, z, w, lo, hi side by side
pub(crate) fn box_lsq<T: Real, const N: usize>(
    g: &Sq<T, N>,
    b: &[T; N],
    mu: T,
    lo: &[T; N],
    hi: &[T; N],
) -> Option<[T; N]> {
    let h = |i: usize, j: usize| {
        let (r, c) = if i >= j { (i, j) } else { (j, i) };
        let d = if i == j { mu } else { T::zero() };
        g.get(r)
            .and_then(|row| row.get(c))
            .map_or(T::zero(), |v| *v + d)
    };
    let mut x = [T::zero(); N];
    let mut w = [Bound::Free; N];
    // Start with the joints whose range ends here and whose gradient `−b_i` points out.
    for i in 0..N {
        if hi[i] <= T::zero() && b[i] > T::zero() {
            w[i] = Bound::Upper;
        } else if lo[i] >= T::zero() && b[i] < T::zero() {
            w[i] = Bound::Lower;
        }
    }
    for _ in 0..(3 * N + 3) {
        // The minimiser `z` over the free variables with the bound ones held.
        let mut m: Sq<T, N> = [[T::zero(); N]; N];
        let mut rhs = [T::zero(); N];
        for i in 0..N {
            if w[i] == Bound::Free {
                let mut s = b[i];
                for j in 0..N {
                    if w[j] == Bound::Free {
                        m[i][j] = h(i, j);
                    } else {
                        s -= h(i, j) * x[j];
                    }
                }
                rhs[i] = s;
            } else {
                m[i][i] = T::one();
                rhs[i] = x[i];
            }
        }
        let dinv = ldl(&mut m)?;
        let z = ldl_solve(&m, &dinv, &rhs);
        if !z.iter().all(|v| v.is_finite()) {
            return None;
        }
        // Walk from x towards z as far as the box allows.
        let mut alpha = T::one();
        let mut block = None;
        for i in 0..N {
            if w[i] != Bound::Free {
                continue;
            }
            let (to, side) = if z[i] > hi[i] {
                (hi[i], Bound::Upper)
            } else if z[i] < lo[i] {
                (lo[i], Bound::Lower)
            } else {
                continue;
            };
            let d = z[i] - x[i];
            let a = if d == T::zero() {
                T::zero()
            } else {
                (to - x[i]) / d
            };
            let a = a.max(T::zero());
            if a < alpha {
                alpha = a;
                block = Some((i, side));
            }
        }
        if let Some((i, side)) = block {
            for k in 0..N {
                if w[k] == Bound::Free {
                    x[k] += alpha * (z[k] - x[k]);
                    x[k] = x[k].max(lo[k]).min(hi[k]);
                }
            }
            x[i] = if side == Bound::Upper { hi[i] } else { lo[i] };
            w[i] = side;
            continue;
        }
        x = z;
        // Optimal for this active set: free the bound variable whose multiplier has
        // the wrong sign by the most, or stop.
        let mut worst = T::zero();
        let mut release = None;
        for i in 0..N {
            if w[i] == Bound::Free {
                continue;
            }
            let mut grad = -b[i];
            for j in 0..N {
                grad += h(i, j) * x[j];
            }
            let wrong = match w[i] {
                Bound::Lower => -grad,
                _ => grad,
            };
            if wrong > worst {
                worst = wrong;
                release = Some(i);
            }
        }
        match release {
            Some(i) => w[i] = Bound::Free,
            None => return Some(x),
        }
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn objective(g: &Sq<f64, 3>, b: &[f64; 3], mu: f64, x: &[f64; 3]) -> f64 {
        let mut v = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                let gij = if i >= j { g[i][j] } else { g[j][i] };
                v += 0.5 * x[i] * (gij + if i == j { mu } else { 0.0 }) * x[j];
            }
            v -= b[i] * x[i];
        }
        v
    }

    /// The lowest objective on a 61³ grid over the box (an upper bound on the true
    /// minimum, within the grid's resolution of it).
    fn grid_min(g: &Sq<f64, 3>, b: &[f64; 3], mu: f64, lo: &[f64; 3], hi: &[f64; 3]) -> f64 {
        let n = 60;
        let t = |k: usize, i: usize| lo[i] + (hi[i] - lo[i]) * k as f64 / n as f64;
        let mut best = f64::INFINITY;
        for a in 0..=n {
            for c in 0..=n {
                for d in 0..=n {
                    best = best.min(objective(g, b, mu, &[t(a, 0), t(c, 1), t(d, 2)]));
                }
            }
        }
        best
    }

    #[test]
    fn no_grid_point_of_the_box_does_better() {
        let mut s: u64 = 0x1234_5678_9ABC_DEF1;
        let mut r = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut bound = 0;
        for _ in 0..60 {
            let a: [[f64; 3]; 3] = core::array::from_fn(|_| core::array::from_fn(|_| r()));
            let mut g = [[0.0; 3]; 3];
            for i in 0..3 {
                for j in 0..3 {
                    g[i][j] = (0..3).map(|k| a[k][i] * a[k][j]).sum();
                }
            }
            let b = [r(), r(), r()];
            // Joint 1 starts at its upper bound, joint 2 at its lower one.
            let lo = [-0.3 * r().abs(), -0.5 * r().abs(), 0.0];
            let hi = [0.4 * r().abs(), 0.0, 0.6 * r().abs()];
            let x = box_lsq(&g, &b, 1e-2, &lo, &hi).unwrap();
            for i in 0..3 {
                assert!(x[i] >= lo[i] && x[i] <= hi[i], "{x:?} outside the box");
                bound += usize::from(x[i] == lo[i] || x[i] == hi[i]);
            }
            let best = grid_min(&g, &b, 1e-2, &lo, &hi);
            assert!(
                objective(&g, &b, 1e-2, &x) <= best + 1e-12,
                "{x:?} is not the minimiser"
            );
        }
        // The cases exercise the active set (some answers lie on the box's faces).
        assert!(bound > 20, "{bound}");
    }

    #[test]
    fn a_joint_at_its_bound_leaves_it_when_pulled_inward() {
        // Joint 0 at its upper bound (hi = 0), the error pulls it down: it must move.
        let g: Sq<f64, 2> = [[1.0, 0.0], [0.0, 1.0]];
        let x = box_lsq(&g, &[-1.0, 1.0], 0.0, &[-2.0, -2.0], &[0.0, 2.0]).unwrap();
        assert!((x[0] + 1.0).abs() < 1e-12 && (x[1] - 1.0).abs() < 1e-12);
        // ...and stays when pushed outward.
        let x = box_lsq(&g, &[1.0, 1.0], 0.0, &[-2.0, -2.0], &[0.0, 2.0]).unwrap();
        assert!(x[0] == 0.0 && (x[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_joint_pinned_at_the_start_is_freed_by_the_coupling() {
        // Joint 0 sits at its upper bound and its own gradient pushes it outward
        // (b₀ > 0), so it starts pinned; once joint 1 moves, the coupling pulls joint 0
        // inward: its multiplier changes sign and it must leave the bound. The answer
        // must meet the KKT conditions.
        let g: Sq<f64, 2> = [[1.0, 0.0], [0.9, 1.0]];
        let b = [0.1, 2.0];
        let (lo, hi) = ([-1.0, -5.0], [0.0, 5.0]);
        let x = box_lsq(&g, &b, 0.0, &lo, &hi).unwrap();
        assert!(x[0] < -0.5, "joint 0 stayed at its bound: {x:?}");
        let h = [[1.0, 0.9], [0.9, 1.0]];
        for i in 0..2 {
            let grad: f64 = h[i][0] * x[0] + h[i][1] * x[1] - b[i];
            assert!(x[i] >= lo[i] && x[i] <= hi[i], "{x:?}");
            if x[i] > lo[i] && x[i] < hi[i] {
                assert!(grad.abs() < 1e-12, "{x:?} {grad}");
            } else if x[i] == hi[i] {
                assert!(grad <= 1e-12, "{x:?} {grad}");
            } else {
                assert!(grad >= -1e-12, "{x:?} {grad}");
            }
        }
    }
}
