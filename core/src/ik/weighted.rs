//! Numeric IK for partial goals: per-axis weights on the 6-D error (position-only is
//! the weights `(1, 1, 1, 0, 0, 0)`), and a tool-axis goal for pointing tasks (the tool
//! point at a position, one tool-frame axis along a base-frame direction, the rotation
//! about that axis free). What an arm with fewer than six joints can meet exactly.
//!
//! The search is the full-pose solver's ([`super::numeric`]): box-constrained
//! Levenberg–Marquardt within the joint limits, from the seeds and then the same
//! deterministic restarts, the same budget and stopping rules; only the residual and
//! its Jacobian differ. Both are in base-aligned axes (base-frame directions, the tool
//! point as origin), from the body Jacobian `J_b = (v_b, ω_b)` of the same forward
//! pass: `ṗ = R v_b`, `ω = R ω_b`.
//!
//! - [`IkGoal::Weighted`]: `e = W (p_d − p, R log(Rᵀ R_d))` with `W = diag(w)`, the
//!   rotation error being the rotation vector of `R_d Rᵀ` (base axes), modelled by
//!   `J = W (R v_b, R ω_b)` (exact at the solution, as the full-pose solver's model).
//!   A weight 0 removes that axis from the residual and from the convergence test.
//! - [`IkGoal::Axis`]: `e = (p_d − p, d − a)` with `a = R a_tool` the tool axis in the
//!   base frame and `d` the wanted direction (both unit), modelled by the columns
//!   `(R v_b,i, ω_i × a)` (`ȧ = ω × a`). `‖d − a‖ = 2 sin(θ/2)` for the angle `θ`
//!   between them: zero only when the axes agree (the cross product `a × d` would also
//!   vanish when they are opposite).
//!
//! Converged when, over the axes with a non-zero weight, `‖p_d − p‖ ≤`
//! `position_tolerance` and the rotation error `≤ orientation_tolerance` (for the axis
//! goal, the angle between `a` and `d`). Those two norms are what
//! [`NumericSolution::position_error`] and [`NumericSolution::orientation_error`]
//! report: the errors of the goal, not of a full pose.

use crate::chain::Chain;
use crate::ik::numeric::{check_config, search, target_seed, IkModel, NumericSolution, Objective};
use crate::ik::{IkError, NumericConfig};
use crate::pose::Pose;
use crate::scalar::{Jacobian, Joints, Mat3, Real, Vec3};
use crate::so3;
use nalgebra::Vector6;

/// A partial IK goal for [`solve_weighted`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum IkGoal<T: Real> {
    /// The tool pose `target` with per-axis weights on the base-aligned error
    /// `(x, y, z, rx, ry, rz)`: each `≥ 0` and finite, not all zero.
    Weighted {
        /// The tool pose wanted (tool to base); its rotation is unused when the three
        /// rotation weights are 0.
        target: Pose<T>,
        /// Weights on `(p_d − p, R log(Rᵀ R_d))`, base axes.
        weights: [T; 6],
    },
    /// The tool point at `position`, the tool-frame axis `tool_axis` pointing along the
    /// base-frame `direction` (neither need be unit; both non-zero); rotation about
    /// the axis free.
    Axis {
        /// Where the tool frame's origin must be (base frame, metres).
        position: Vec3<T>,
        /// The tool-frame axis that must point along `direction` (the tool's z axis
        /// for an approach direction).
        tool_axis: Vec3<T>,
        /// The base-frame direction it must point along.
        direction: Vec3<T>,
    },
}

impl<T: Real> IkGoal<T> {
    /// The tool frame's origin at `p`, any orientation: weights `(1, 1, 1, 0, 0, 0)`.
    #[must_use]
    pub fn position(p: Vec3<T>) -> Self {
        let (o, z) = (T::one(), T::zero());
        Self::Weighted {
            target: Pose::from_translation(p),
            weights: [o, o, o, z, z, z],
        }
    }

    /// The pose `target` with per-axis `weights` on `(x, y, z, rx, ry, rz)`.
    #[must_use]
    pub fn weighted(target: Pose<T>, weights: [T; 6]) -> Self {
        Self::Weighted { target, weights }
    }

    /// The tool frame's origin at `position`, its z axis along `direction`.
    #[must_use]
    pub fn approach(position: Vec3<T>, direction: Vec3<T>) -> Self {
        Self::Axis {
            position,
            tool_axis: Vec3::z(),
            direction,
        }
    }
}

/// The unit vector along `v`, or `None` for a zero or non-finite one.
fn unit<T: Real>(v: &Vec3<T>) -> Option<Vec3<T>> {
    let m = v.amax();
    if !(m.is_finite() && m > T::zero()) {
        return None;
    }
    let s = v / m;
    Some(s / s.norm())
}

/// The world-aligned Jacobian columns `(R v_b, R ω_b)`.
#[inline(always)]
fn aligned<T: Real, const N: usize>(r: &Mat3<T>, jb: &Jacobian<T, N>) -> Jacobian<T, N> {
    let mut j = Jacobian::<T, N>::zeros();
    for i in 0..N {
        let c = jb.column(i);
        let v = r * Vec3::new(c[0], c[1], c[2]);
        let w = r * Vec3::new(c[3], c[4], c[5]);
        for k in 0..3 {
            j[(k, i)] = v[k];
            j[(k + 3, i)] = w[k];
        }
    }
    j
}

struct Weighted<T: Real> {
    target: Pose<T>,
    w: [T; 6],
}

impl<T: Real> Weighted<T> {
    /// The unweighted base-aligned error `(p_d − p, R log(Rᵀ R_d))` (the rotation part
    /// zero when no rotation axis is weighted).
    fn raw(&self, pose: &Pose<T>) -> Vector6<T> {
        let dp = self.target.translation - pose.translation;
        let dr = if self.w[3..].iter().any(|w| *w > T::zero()) {
            pose.rotation * so3::log(&(pose.rotation.transpose() * self.target.rotation))
        } else {
            Vec3::zeros()
        };
        Vector6::new(dp[0], dp[1], dp[2], dr[0], dr[1], dr[2])
    }
}

impl<T: Real, const N: usize> Objective<T, N> for Weighted<T> {
    fn residual<K: IkModel<T, N> + ?Sized>(
        &self,
        chain: &K,
        q: &Joints<T, N>,
    ) -> (Pose<T>, Vector6<T>, Jacobian<T, N>) {
        let (pose, jb) = chain.pose_jacobian_body(q);
        let mut j = aligned(&pose.rotation, &jb);
        let mut e = self.raw(&pose);
        for (k, w) in self.w.iter().enumerate() {
            e[k] *= *w;
            for i in 0..N {
                j[(k, i)] *= *w;
            }
        }
        (pose, e, j)
    }

    fn errors(&self, pose: &Pose<T>, cfg: &NumericConfig<T>) -> (T, T, bool) {
        let e = self.raw(pose);
        let part = |r: core::ops::Range<usize>| {
            r.filter(|k| self.w[*k] > T::zero())
                .fold(T::zero(), |s, k| s + e[k] * e[k])
                .sqrt()
        };
        let (p, o) = (part(0..3), part(3..6));
        (
            p,
            o,
            p <= cfg.position_tolerance && o <= cfg.orientation_tolerance,
        )
    }
}

struct Axis<T: Real> {
    position: Vec3<T>,
    tool: Vec3<T>,
    dir: Vec3<T>,
}

impl<T: Real, const N: usize> Objective<T, N> for Axis<T> {
    fn residual<K: IkModel<T, N> + ?Sized>(
        &self,
        chain: &K,
        q: &Joints<T, N>,
    ) -> (Pose<T>, Vector6<T>, Jacobian<T, N>) {
        let (pose, jb) = chain.pose_jacobian_body(q);
        let mut j = aligned(&pose.rotation, &jb);
        let a = pose.rotation * self.tool;
        for i in 0..N {
            let w = Vec3::new(j[(3, i)], j[(4, i)], j[(5, i)]);
            let c = w.cross(&a);
            for k in 0..3 {
                j[(k + 3, i)] = c[k];
            }
        }
        let dp = self.position - pose.translation;
        let da = self.dir - a;
        let e = Vector6::new(dp[0], dp[1], dp[2], da[0], da[1], da[2]);
        (pose, e, j)
    }

    fn errors(&self, pose: &Pose<T>, cfg: &NumericConfig<T>) -> (T, T, bool) {
        let p = (self.position - pose.translation).norm();
        let a = pose.rotation * self.tool;
        let o = a.cross(&self.dir).norm().atan2(a.dot(&self.dir));
        (
            p,
            o,
            p <= cfg.position_tolerance && o <= cfg.orientation_tolerance,
        )
    }
}

/// Numeric IK for a partial goal (see the module docs): the joint positions within the
/// limits that meet `goal`, from each of `seeds` and then the full-pose solver's
/// restarts, with its budget and settings (`position_tolerance`,
/// `orientation_tolerance`, `restarts`, …). When no start converges, the best
/// configuration found is returned with `converged = false`; `position_error` and
/// `orientation_error` are the goal's errors (over the weighted axes; the angle
/// between the axes for [`IkGoal::Axis`]).
///
/// # Errors
/// [`IkError::NonFiniteTarget`] (a non-finite target, position or axis entry),
/// [`IkError::InvalidWeights`] (a weight negative or not finite, or all zero),
/// [`IkError::ZeroAxis`] (a zero tool axis or direction), [`IkError::NonFiniteSeed`],
/// [`IkError::InvalidConfig`].
pub fn solve_weighted<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    goal: &IkGoal<T>,
    seeds: &[Joints<T, N>],
    cfg: &NumericConfig<T>,
) -> Result<NumericSolution<T, N>, IkError> {
    solve_weighted_on(chain, goal, seeds, cfg)
}

/// [`solve_weighted`] on any [`IkModel`] (a [`CoupledChain`](crate::CoupledChain)'s
/// independent coordinates, for one).
///
/// # Errors
/// As [`solve_weighted`].
pub fn solve_weighted_on<T: Real, const N: usize, K: IkModel<T, N> + ?Sized>(
    chain: &K,
    goal: &IkGoal<T>,
    seeds: &[Joints<T, N>],
    cfg: &NumericConfig<T>,
) -> Result<NumericSolution<T, N>, IkError> {
    check_config(seeds, cfg)?;
    match goal {
        IkGoal::Weighted { target, weights } => {
            let numbers = || target.rotation.iter().chain(target.translation.iter());
            if !numbers().all(|x| x.is_finite()) {
                return Err(IkError::NonFiniteTarget);
            }
            if weights.iter().any(|w| !(w.is_finite() && *w >= T::zero()))
                || weights.iter().all(|w| *w == T::zero())
            {
                return Err(IkError::InvalidWeights);
            }
            let seed = target_seed(cfg.rng_seed, numbers().chain(weights.iter()));
            let obj = Weighted {
                target: *target,
                w: *weights,
            };
            Ok(search(chain, &obj, seeds, cfg, seed))
        }
        IkGoal::Axis {
            position,
            tool_axis,
            direction,
        } => {
            let numbers = || {
                position
                    .iter()
                    .chain(tool_axis.iter())
                    .chain(direction.iter())
            };
            if !numbers().all(|x| x.is_finite()) {
                return Err(IkError::NonFiniteTarget);
            }
            let (Some(tool), Some(dir)) = (unit(tool_axis), unit(direction)) else {
                return Err(IkError::ZeroAxis);
            };
            let seed = target_seed(cfg.rng_seed, numbers());
            let obj = Axis {
                position: *position,
                tool,
                dir,
            };
            Ok(search(chain, &obj, seeds, cfg, seed))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::{ChainBuilder, JointKind, JointLimits};
    use crate::rng::XorShift32;

    /// A 5R arm with a roll wrist (SO-101-like), limits ±2.5 rad.
    fn arm() -> Chain<f64, 5> {
        let l = JointLimits::new(-2.5, 2.5, 3.0);
        let mut b = ChainBuilder::<f64, 5>::new();
        b.joint(JointKind::Revolute, &Vec3::z(), l)
            .fixed(&Pose::from_translation(Vec3::new(0.0, 0.0, 0.1)))
            .joint(JointKind::Revolute, &Vec3::y(), l)
            .fixed(&Pose::from_translation(Vec3::new(0.1, 0.0, 0.0)))
            .joint(JointKind::Revolute, &Vec3::y(), l)
            .fixed(&Pose::from_translation(Vec3::new(0.1, 0.0, 0.0)))
            .joint(JointKind::Revolute, &Vec3::y(), l)
            .fixed(&Pose::from_translation(Vec3::new(0.05, 0.0, 0.0)))
            .joint(JointKind::Revolute, &Vec3::x(), l)
            .fixed(&Pose::from_xyz_rpy([0.03, 0.0, 0.0], [0.0, 1.2, 0.0]));
        b.build().unwrap()
    }

    fn random_q(rng: &mut XorShift32) -> Joints<f64, 5> {
        Joints::from_fn(|_, _| -2.4 + 4.8 * rng.unit::<f64>())
    }

    fn residual_of<O: Objective<f64, 5>>(
        o: &O,
        c: &Chain<f64, 5>,
        q: &Joints<f64, 5>,
    ) -> Vector6<f64> {
        o.residual(c, q).1
    }

    /// The model `e(q + h δ) ≈ e(q) − J h δ` holds to second order in `h`.
    fn check_gradient<O: Objective<f64, 5>>(o: &O, c: &Chain<f64, 5>, q: &Joints<f64, 5>) {
        let (_, e, j) = o.residual(c, q);
        for i in 0..5 {
            let h = 1e-6;
            let mut qp = *q;
            qp[i] += h;
            let mut qm = *q;
            qm[i] -= h;
            let d = (residual_of(o, c, &qm) - residual_of(o, c, &qp)) / (2.0 * h);
            let col = j.column(i).into_owned();
            assert!(
                (d - col).amax() < 1e-6 * (1.0 + e.amax()),
                "column {i}: {d} vs {col}"
            );
        }
    }

    #[test]
    fn residual_is_zero_at_the_solution_and_its_jacobian_matches_differences() {
        let c = arm();
        let mut rng = XorShift32::new(7);
        for _ in 0..50 {
            let q = random_q(&mut rng);
            let g = c.fk(&q);
            let w = [1.0, 2.0, 0.5, 0.3, 0.0, 1.5];
            let obj = Weighted { target: g, w };
            assert!(residual_of(&obj, &c, &q).amax() < 1e-12);
            let axis = Axis {
                position: g.translation,
                tool: Vec3::new(0.0, 0.6, 0.8),
                dir: g.rotation * Vec3::new(0.0, 0.6, 0.8),
            };
            assert!(residual_of(&axis, &c, &q).amax() < 1e-12);
            // At the solution the residual is zero, so the model is exact to first
            // order there: the Jacobian is the derivative of −e.
            check_gradient(&obj, &c, &q);
            check_gradient(&axis, &c, &q);
        }
    }

    #[test]
    fn the_axis_jacobian_matches_differences_away_from_the_solution() {
        // `d − a` is linear in `a`, so its model is exact anywhere (the position part
        // too): the Jacobian matches central differences at any configuration.
        let c = arm();
        let mut rng = XorShift32::new(11);
        for _ in 0..50 {
            let axis = Axis {
                position: Vec3::new(0.1, 0.2, 0.05),
                tool: Vec3::z(),
                dir: Vec3::new(0.0, 0.0, -1.0),
            };
            check_gradient(&axis, &c, &random_q(&mut rng));
        }
    }

    #[test]
    fn a_zero_weight_ignores_that_axis() {
        let c = arm();
        let mut rng = XorShift32::new(3);
        for _ in 0..30 {
            let q = random_q(&mut rng);
            let g = c.fk(&q);
            // Move the target along x and rotate it: with x and all rotation axes
            // weighted 0, the residual and the errors do not change.
            let moved = Pose::new(
                so3::rot_z(0.7) * so3::rot_x(-0.4),
                g.translation + Vec3::new(0.3, 0.0, 0.0),
            );
            let w = [0.0, 1.0, 1.0, 0.0, 0.0, 0.0];
            let a = Weighted { target: g, w };
            let b = Weighted { target: moved, w };
            let q2 = random_q(&mut rng);
            let (ra, rb) = (residual_of(&a, &c, &q2), residual_of(&b, &c, &q2));
            assert!((ra - rb).amax() < 1e-12, "{ra} vs {rb}");
            assert_eq!(ra[0], 0.0);
            let cfg = NumericConfig::default();
            let (pa, oa, _) = Objective::<f64, 5>::errors(&a, &c.fk(&q2), &cfg);
            let (pb, ob, _) = Objective::<f64, 5>::errors(&b, &c.fk(&q2), &cfg);
            assert!((pa - pb).abs() < 1e-12 && oa == 0.0 && ob == 0.0);
            // ...and the moved target is met at `q` exactly.
            let (p, _, ok) = Objective::<f64, 5>::errors(&b, &g, &cfg);
            assert!(p < 1e-12 && ok);
        }
    }

    #[test]
    fn bad_goals_are_refused() {
        let c = arm();
        let cfg = NumericConfig::default();
        let p = Pose::identity();
        for w in [[0.0; 6], [1.0, -1.0, 0.0, 0.0, 0.0, 0.0], [f64::NAN; 6]] {
            assert_eq!(
                solve_weighted(&c, &IkGoal::weighted(p, w), &[], &cfg),
                Err(IkError::InvalidWeights)
            );
        }
        let zero = IkGoal::Axis {
            position: Vec3::zeros(),
            tool_axis: Vec3::zeros(),
            direction: Vec3::z(),
        };
        assert_eq!(solve_weighted(&c, &zero, &[], &cfg), Err(IkError::ZeroAxis));
        let nan = IkGoal::approach(Vec3::new(f64::NAN, 0.0, 0.0), Vec3::z());
        assert_eq!(
            solve_weighted(&c, &nan, &[], &cfg),
            Err(IkError::NonFiniteTarget)
        );
    }

    #[test]
    fn position_only_and_approach_goals_converge_on_a_five_joint_arm() {
        let c = arm();
        let mut rng = XorShift32::new(19);
        let cfg = NumericConfig {
            restarts: 24,
            ..NumericConfig::default()
        };
        for _ in 0..200 {
            let q = random_q(&mut rng);
            let g = c.fk(&q);
            let pos = solve_weighted(&c, &IkGoal::position(g.translation), &[], &cfg).unwrap();
            assert!(pos.converged, "{q}: {pos:?}");
            assert!((c.fk(&pos.q).translation - g.translation).norm() < 1e-9);
            let dir = g.rotation * Vec3::z();
            let ax = solve_weighted(&c, &IkGoal::approach(g.translation, dir), &[], &cfg).unwrap();
            assert!(ax.converged, "{q}: {ax:?}");
            let h = c.fk(&ax.q);
            assert!((h.translation - g.translation).norm() < 1e-9);
            assert!((h.rotation * Vec3::z() - dir).norm() < 1e-8);
            for (x, l) in ax.q.iter().zip(c.limits()) {
                assert!(l.contains(*x));
            }
        }
    }

    #[test]
    fn f32_position_only_converges() {
        let c = arm().cast::<f32>();
        let mut rng = XorShift32::new(5);
        let cfg = NumericConfig::<f32> {
            position_tolerance: 1e-4,
            orientation_tolerance: 1e-3,
            restarts: 8,
            ..NumericConfig::default()
        };
        for _ in 0..50 {
            let q = random_q(&mut rng).cast::<f32>();
            let g = c.fk(&q);
            let s = solve_weighted(&c, &IkGoal::position(g.translation), &[], &cfg).unwrap();
            assert!(s.converged, "{s:?}");
        }
    }
}
