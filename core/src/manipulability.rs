//! Singular values of a 6×N Jacobian, manipulability measures and singularity tests.
//!
//! The singular values come from a one-sided (Hestenes) Jacobi SVD of `Jᵀ`: heap-free,
//! generic over `N`, and accurate to rounding *relative to each singular value*, so the
//! smallest one near a singularity is not swamped by squaring as `√eig(JJᵀ)` would be.

use crate::chain::Chain;
use crate::rng::XorShift32;
use crate::scalar::{lit, Joints, Real};
use nalgebra::SMatrix;

/// The (up to six) singular values of an R×N Jacobian (R ≤ 6), largest first. Only the
/// first `count = min(R, N)` are meaningful; the rest are zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingularValues<T> {
    values: [T; 6],
    count: usize,
}

impl<T: Real> SingularValues<T> {
    /// The meaningful singular values, largest first.
    #[must_use]
    pub fn as_slice(&self) -> &[T] {
        &self.values[..self.count]
    }
    /// `σ_max`.
    #[must_use]
    pub fn max(&self) -> T {
        self.values[0]
    }
    /// `σ_min` of the `min(R, N)` meaningful values.
    #[must_use]
    pub fn min(&self) -> T {
        self.values[self.count.max(1) - 1]
    }
    /// How many singular values exceed `rel_tol · σ_max`: the numerical rank.
    #[must_use]
    pub fn rank(&self, rel_tol: T) -> usize {
        let cut = rel_tol * self.max();
        self.as_slice().iter().filter(|s| **s > cut).count()
    }
}

/// Singular values of an R×N matrix (R ≤ 6, checked at compile time), largest first, by
/// one-sided Jacobi on its rows.
#[must_use]
pub fn singular_values<T: Real, const R: usize, const N: usize>(
    j: &SMatrix<T, R, N>,
) -> SingularValues<T> {
    const { assert!(R <= 6, "at most six rows") };
    // Columns of A = Jᵀ are the rows of J; orthogonalising them by plane rotations
    // leaves column norms equal to the singular values.
    let mut a: SMatrix<T, N, R> = j.transpose();
    let eps = T::default_epsilon();
    for _sweep in 0..40 {
        let mut rotated = false;
        for p in 0..R {
            for q in (p + 1)..R {
                let (mut alpha, mut beta, mut gamma) = (T::zero(), T::zero(), T::zero());
                for k in 0..N {
                    let (x, y) = (a[(k, p)], a[(k, q)]);
                    alpha += x * x;
                    beta += y * y;
                    gamma += x * y;
                }
                if gamma == T::zero() || gamma.abs() <= eps * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (gamma + gamma);
                let t = zeta.signum() / (zeta.abs() + (T::one() + zeta * zeta).sqrt());
                let c = T::one() / (T::one() + t * t).sqrt();
                let s = c * t;
                for k in 0..N {
                    let (x, y) = (a[(k, p)], a[(k, q)]);
                    a[(k, p)] = c * x - s * y;
                    a[(k, q)] = s * x + c * y;
                }
            }
        }
        if !rotated {
            break;
        }
    }
    let mut values = [T::zero(); 6];
    for (i, v) in values.iter_mut().enumerate().take(R) {
        *v = a.column(i).norm();
    }
    // Insertion sort, descending (six entries).
    for i in 1..6 {
        let mut k = i;
        while k > 0 && values[k - 1] < values[k] {
            values.swap(k - 1, k);
            k -= 1;
        }
    }
    let count = N.min(R);
    for v in values.iter_mut().skip(count) {
        *v = T::zero();
    }
    SingularValues { values, count }
}

/// Manipulability measures of one Jacobian.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Manipulability<T> {
    /// The singular values.
    pub singular_values: SingularValues<T>,
    /// `σ_min`: the smallest gain from joint speed to tool twist.
    pub sigma_min: T,
    /// `σ_min / σ_max` (0 at a singularity, 1 when isotropic).
    pub inverse_condition: T,
    /// Yoshikawa's `√det(J Jᵀ)` for N ≥ R (`√det(JᵀJ)` for N < R): the product of the
    /// `min(R, N)` singular values.
    pub yoshikawa: T,
}

impl<T: Real> Manipulability<T> {
    /// The manipulability of an R×N Jacobian, R ≤ 6 (any frame: singular values are
    /// invariant under rotations of the frame, though not under the point the linear
    /// rows refer to).
    #[must_use]
    pub fn of<const R: usize, const N: usize>(j: &SMatrix<T, R, N>) -> Self {
        let sv = singular_values(j);
        let (smin, smax) = (sv.min(), sv.max());
        let inverse_condition = if smax > T::zero() {
            smin / smax
        } else {
            T::zero()
        };
        let yoshikawa = sv.as_slice().iter().fold(T::one(), |p, s| p * *s);
        Self {
            singular_values: sv,
            sigma_min: smin,
            inverse_condition,
            yoshikawa,
        }
    }
}

/// The default relative rank tolerance: `σ < 1e-6 σ_max` (f64) or `1e-3 σ_max` (f32),
/// i.e. about `ε^{3/8}`.
#[must_use]
pub fn default_rank_tolerance<T: Real>() -> T {
    if T::default_epsilon() > lit(1e-10) {
        lit(1e-3)
    } else {
        lit(1e-6)
    }
}

/// Which task-space velocity a rank or singularity question is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Task {
    /// The full tool twist (6 rows; any frame, the rank is the same).
    Twist,
    /// The tool origin's linear velocity (the 3 linear rows of the base-frame Jacobian):
    /// e.g. a planar 2R arm is singular here when stretched out, never in [`Task::Twist`].
    Position,
}

impl<T: Real, const N: usize> Chain<T, N> {
    /// Singular values of the Jacobian of `task` at `q`.
    #[must_use]
    pub fn task_singular_values(&self, q: &Joints<T, N>, task: Task) -> SingularValues<T> {
        match task {
            Task::Twist => singular_values(&self.jacobian_space(q)),
            Task::Position => {
                let j = self.kinematics(q).jacobian_world_aligned();
                singular_values(&j.fixed_rows::<3>(0).into_owned())
            }
        }
    }

    /// The generic rank of the chain's `task` Jacobian: the largest numerical rank over
    /// a fixed set of pseudo-random configurations in `[−π, π]` (deterministic; at most
    /// 16 SVDs).
    #[must_use]
    pub fn generic_rank(&self, task: Task, rel_tol: T) -> usize {
        let full = N.min(match task {
            Task::Twist => 6,
            Task::Position => 3,
        });
        let mut rng = XorShift32::new(0x9E37_79B9);
        let mut best = 0;
        for _ in 0..16 {
            let mut q = Joints::<T, N>::zeros();
            for x in q.iter_mut() {
                let u: T = rng.unit();
                *x = (u + u - T::one()) * T::pi();
            }
            best = best.max(self.task_singular_values(&q, task).rank(rel_tol));
            if best == full {
                break;
            }
        }
        best
    }

    /// True when the `task` Jacobian's rank at `q` is below the chain's generic rank,
    /// singular values under `rel_tol · σ_max` counting as zero. Computes
    /// [`Chain::generic_rank`] on each call: in a loop, cache it and compare with
    /// [`SingularValues::rank`].
    #[must_use]
    pub fn is_singular(&self, q: &Joints<T, N>, task: Task, rel_tol: T) -> bool {
        self.task_singular_values(q, task).rank(rel_tol) < self.generic_rank(task, rel_tol)
    }
}
