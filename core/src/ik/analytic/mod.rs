//! Closed-form inverse kinematics returning **all** solutions (at most 8) for the two
//! common families of 6R arms, classified automatically from the screw axes:
//!
//! - **spherical wrist**: axes 4, 5, 6 meet in one point (the wrist centre), and either
//!   axes 1 and 2 intersect ([`Family::SphericalWristIntersecting`], PUMA-like:
//!   subproblems 3 → 2 for the position, 2 → angle for the wrist) or axes 2 and 3 are
//!   parallel ([`Family::SphericalWristParallel`], offset shoulder as on most
//!   industrial arms: subproblems 4 → 3 → 1, then the wrist);
//! - **three parallel axes**: axes 2, 3, 4 parallel and axes 5, 6 intersecting
//!   ([`Family::ThreeParallel`], UR-like: subproblems 4 (θ₁), 4 (θ₅), 1 (θ₆), 3 (θ₃),
//!   1 (θ₂), θ₄ from θ₂ + θ₃ + θ₄).
//!
//! The same families with the chain reversed (spherical joint at the base, or axes
//! 3, 4, 5 parallel with axes 1, 2 intersecting) are solved on the reversed chain
//! `e^{−ξ̂₆θ₆}⋯e^{−ξ̂₁θ₁} = (g_d g_st(0)⁻¹)⁻¹`.
//!
//! Everything works in the space form `e^{ξ̂₁θ₁}⋯e^{ξ̂₆θ₆} = G = g_d g_st(0)⁻¹`, so
//! any base and tool transform, link lengths and offsets are allowed. Each solution
//! carries whether every subproblem on its way was exact; for an unreachable target
//! the approximate (closest) branches are returned, flagged. At singular
//! configurations fewer than 8 distinct solutions come back, never a NaN, and every
//! exact one reproduces the target:
//! - wrist singularity (axes 4 and 6 aligned): the free angle is set to 0 and the other
//!   compensates (three parallel: θ₆ is chosen so that the planar part works
//!   mid-range); next to it (θ₅ small but not zero to rounding) the angles are solved
//!   as usual, from formulations that stay accurate there;
//! - shoulder singularity (the wrist centre, or `p₅₆`, on axis 1; θ₁ free): spherical
//!   wrist, θ₁ = 0 (every θ₁ works and the rest is solved for it; within the tolerance
//!   but not exactly on the axis, the best-fitting θ₁); three parallel, θ₅, θ₆
//!   and the planar reach depend on θ₁, so θ₁ is chosen inside the range where the
//!   rest has exact solutions, as far from its ends as possible.
//!
//! Speed: target-independent geometry is precomputed in [`AnalyticIk::new`]; the
//! subproblems hand on cosines and sines, so no `sin`/`cos` is evaluated, and the
//! three-parallel solver evaluates all its angles (`atan2`) together at the end,
//! several per vector instruction.
//!
//! Layout: `classify.rs` finds the family from the screw axes; each family is one solver type with only its own constants, `spherical.rs`
//! (both spherical-wrist families) and `three_parallel.rs`; `common.rs` holds what
//! they share (θ₁ by subproblem 4, the output buffer).

mod classify;
mod common;
mod spherical;
mod three_parallel;

use crate::chain::{Chain, JointKind};
use crate::ik::IkError;
use crate::pose::Pose;
use crate::scalar::{sqrt_eps, Joints, Real};

use classify::Axes;
use common::Out;

/// Which closed-form family a 6R chain belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Family {
    /// Axes 4, 5, 6 meet in a point and axes 1, 2 intersect (PUMA-like).
    SphericalWristIntersecting,
    /// Axes 4, 5, 6 meet in a point and axes 2, 3 are parallel (offset shoulder).
    SphericalWristParallel,
    /// Axes 2, 3, 4 parallel and axes 5, 6 intersecting (UR-like).
    ThreeParallel,
}

/// A classification: the family, and whether it applies to the reversed chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Classification {
    /// The family.
    pub family: Family,
    /// True when the family's pattern holds with the joint order reversed (e.g. the
    /// spherical joint at the base).
    pub reversed: bool,
}

/// Up to eight joint vectors from [`AnalyticIk::solve`], each flagged exact or not.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalyticSolutions<T: Real> {
    q: [Joints<T, 6>; 8],
    exact: [bool; 8],
    len: usize,
}

impl<T: Real> AnalyticSolutions<T> {
    fn new() -> Self {
        Self {
            q: [Joints::zeros(); 8],
            exact: [false; 8],
            len: 0,
        }
    }

    /// How many solutions (exact and approximate).
    #[must_use]
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when there is none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// All solutions, angles in `(−π, π]`.
    #[must_use]
    pub fn as_slice(&self) -> &[Joints<T, 6>] {
        self.q.get(..self.len).unwrap_or(&[])
    }

    /// Whether solution `i` is exact (every subproblem on its branch had an exact
    /// solution); false also for `i ≥ len`.
    #[must_use]
    pub fn is_exact(&self, i: usize) -> bool {
        i < self.len && self.exact.get(i).copied().unwrap_or(false)
    }

    /// The exact solutions.
    pub fn exact(&self) -> impl Iterator<Item = &Joints<T, 6>> + '_ {
        self.as_slice()
            .iter()
            .zip(self.exact.iter())
            .filter(|(_, e)| **e)
            .map(|(q, _)| q)
    }

    /// The number of exact solutions (0 for an unreachable target).
    #[must_use]
    pub fn exact_count(&self) -> usize {
        self.exact().count()
    }
}

/// A closed-form solver for one 6R chain: classification and the geometry it needs,
/// computed once by [`AnalyticIk::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalyticIk<T: Real> {
    class: Classification,
    home_inv: Pose<T>,
    /// The family's solver with its target-independent constants.
    solver: Solver<T>,
}

/// One solver per family, each with only the constants it uses.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Solver<T: Real> {
    SphericalIntersecting(spherical::Spherical<T, spherical::Intersecting<T>>),
    SphericalParallel(spherical::Spherical<T, spherical::Parallel<T>>),
    ThreeParallel(three_parallel::ThreeParallel<T>),
}

impl<T: Real> AnalyticIk<T> {
    /// Classifies `chain` (all joints revolute with zero pitch) with the default
    /// tolerance: `√ε` for angles between axes and `√ε (1 + L)` for distances, `L` the
    /// arm's size.
    ///
    /// # Errors
    /// [`IkError::NotClosedForm`] when the chain fits no supported family (use the
    /// numeric solver), [`IkError::NotRevolute`] for a prismatic or helical joint.
    pub fn new(chain: &Chain<T, 6>) -> Result<Self, IkError> {
        Self::with_tolerance(chain, sqrt_eps::<T>())
    }

    /// As [`AnalyticIk::new`] with angle tolerance `tol` (radians) and distance
    /// tolerance `tol (1 + L)`.
    ///
    /// # Errors
    /// As [`AnalyticIk::new`]; [`IkError::InvalidConfig`] for a negative or
    /// non-finite `tol`.
    pub fn with_tolerance(chain: &Chain<T, 6>, tol: T) -> Result<Self, IkError> {
        if !(tol.is_finite() && tol >= T::zero()) {
            return Err(IkError::InvalidConfig);
        }
        for (k, xi) in chain.kinds().iter().zip(chain.space_screws().iter()) {
            let pitch = xi.angular().dot(&xi.linear());
            if *k != JointKind::Revolute || pitch.abs() > tol {
                return Err(IkError::NotRevolute);
            }
        }
        let fwd = *chain.space_screws();
        let rev = [fwd[5], fwd[4], fwd[3], fwd[2], fwd[1], fwd[0]];
        let mut size = chain.home().translation.norm();
        for xi in fwd.iter() {
            size = size.max(xi.angular().cross(&xi.linear()).norm());
        }
        let len = tol * (T::one() + size);
        let home_inv = chain.home().inverse();
        for (screws, reversed) in [(fwd, false), (rev, true)] {
            let axes = Axes::new(&screws);
            if let Some(family) = axes.classify(tol, len) {
                let solver = match family {
                    classify::Found::SphericalIntersecting { pw, r12 } => {
                        Solver::SphericalIntersecting(spherical::Spherical::intersecting(
                            &axes, pw, r12, &home_inv,
                        ))
                    }
                    classify::Found::SphericalParallel { pw } => Solver::SphericalParallel(
                        spherical::Spherical::parallel(&axes, pw, &home_inv),
                    ),
                    classify::Found::ThreeParallel { p56 } => Solver::ThreeParallel(
                        three_parallel::ThreeParallel::new(&axes, p56, &home_inv),
                    ),
                };
                return Ok(Self {
                    class: Classification {
                        family: family.family(),
                        reversed,
                    },
                    home_inv,
                    solver,
                });
            }
        }
        Err(IkError::NotClosedForm)
    }

    /// The chain's family.
    #[must_use]
    pub fn classification(&self) -> Classification {
        self.class
    }

    /// All solutions `θ` (at most 8) with `g_st(θ) = target`, angles in `(−π, π]`.
    ///
    /// # Errors
    /// [`IkError::NonFiniteTarget`] when `target` has a NaN or infinite entry.
    // Inlined into its caller, so that a caller compiled with other target features
    // (the host's AVX2 copy, `chasles_host::accel`) runs it compiled with them.
    #[inline(always)]
    pub fn solve(&self, target: &Pose<T>) -> Result<AnalyticSolutions<T>, IkError> {
        // x·0 is 0 for finite x and NaN otherwise.
        let z = T::zero();
        let probe = target
            .rotation
            .iter()
            .chain(target.translation.iter())
            .fold(z, |acc, x| acc + *x * z);
        if probe != z {
            return Err(IkError::NonFiniteTarget);
        }
        // A target rotation that is orthonormal only to a lower precision (e.g. from
        // f32) would flag every branch approximate: project it first.
        let target = Pose::new(
            crate::pose::orthonormalize(&target.rotation),
            target.translation,
        );
        let reversed = self.class.reversed;
        let mut out = Out::new(reversed);
        // G = target · h⁻¹, or its inverse for a chain solved in reversed order; in
        // its own order, each family takes the target as it is (no G formed).
        if !reversed {
            match &self.solver {
                Solver::SphericalIntersecting(s) => s.solve_target(&target, &mut out),
                Solver::SphericalParallel(s) => s.solve_target(&target, &mut out),
                Solver::ThreeParallel(s) => s.solve_target(&target, &mut out),
            }
        } else {
            let g = target.compose(&self.home_inv).inverse();
            match &self.solver {
                Solver::SphericalIntersecting(s) => s.solve(&g, &mut out),
                Solver::SphericalParallel(s) => s.solve(&g, &mut out),
                Solver::ThreeParallel(s) => s.solve(&g, &mut out),
            }
        }
        Ok(out.into_solutions())
    }
}

/// Classifies `chain` and returns all closed-form solutions for `target` (see
/// [`AnalyticIk`]; build that once instead when solving repeatedly).
///
/// # Errors
/// As [`AnalyticIk::new`] and [`AnalyticIk::solve`].
pub fn solve_analytic<T: Real>(
    chain: &Chain<T, 6>,
    target: &Pose<T>,
) -> Result<AnalyticSolutions<T>, IkError> {
    AnalyticIk::new(chain)?.solve(target)
}
