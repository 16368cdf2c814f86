//! The control laws: to a pose (resolved rate or Jacobian transpose), jog, joint-space P.

use super::limits::{apply_limits_blocked, blocked};
use super::{
    all_finite, apply_limits, body_twist_error, dls, joint_index, nonneg, sigma_min_estimate,
    ControlError, Diagnostics, DlsConfig, DlsSolution, JogConfig, JointPConfig, LimitConfig,
    LimitReport, PoseLawConfig, ReferenceFrame, VelocityCommand,
};
use crate::chain::Chain;
use crate::pose::Pose;
use crate::scalar::{Jacobian, Joints, Real};
use crate::spatial::Twist;

#[inline]
fn check_q<T: Real, const N: usize>(q: &Joints<T, N>) -> Result<(), ControlError> {
    if all_finite(q.iter()) {
        Ok(())
    } else {
        Err(ControlError::NonFiniteJoints)
    }
}

fn check_pose<T: Real>(g: &Pose<T>) -> Result<(), ControlError> {
    if all_finite(g.rotation.iter().chain(g.translation.iter())) {
        Ok(())
    } else {
        Err(ControlError::NonFiniteTarget)
    }
}

/// The inputs of a law to a target pose: finite joints and target, valid gains.
fn check_pose_law<T: Real, const N: usize>(
    q: &Joints<T, N>,
    target: &Pose<T>,
    cfg: &PoseLawConfig<T>,
) -> Result<(), ControlError> {
    check_q(q)?;
    check_pose(target)?;
    if cfg.gains_valid() {
        Ok(())
    } else {
        Err(ControlError::InvalidConfig)
    }
}

/// DLS solve, then the limit handling, with an optional second solve without the
/// blocked joints' columns.
fn solve_limited<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    q: &Joints<T, N>,
    j: &Jacobian<T, N>,
    v: &Twist<T>,
    dcfg: &DlsConfig<T>,
    lcfg: &LimitConfig<T>,
) -> Result<(Joints<T, N>, T, T, LimitReport<T>), ControlError> {
    let mut sol = dls(j, v, dcfg)?;
    let b = blocked(chain.limits(), q, &sol.velocity);
    if lcfg.resolve_blocked && b.iter().any(|x| *x) {
        let mut jr = *j;
        for (mut col, bi) in jr.column_iter_mut().zip(b.iter()) {
            if *bi {
                col.fill(T::zero());
            }
        }
        let second = dls(&jr, v, dcfg)?;
        // Keep the first solution's σ_min: it describes the arm, not the reduced
        // problem; report the damping actually used.
        sol = DlsSolution {
            velocity: second.velocity,
            sigma_min: sol.sigma_min,
            damping: second.damping,
        };
        // Joints blocked first stay blocked (their component is exactly 0 now).
        for (v, bi) in sol.velocity.iter_mut().zip(b.iter()) {
            if *bi {
                *v = T::zero();
            }
        }
        let mut rep = apply_limits(chain.limits(), q, &mut sol.velocity, lcfg.lookahead);
        let n = b.iter().filter(|x| **x).count();
        rep.position_limited_count = rep
            .position_limited_count
            .saturating_add(u8::try_from(n).unwrap_or(u8::MAX));
        if let Some(first) = b.iter().position(|x| *x) {
            let first = joint_index(first);
            rep.position_limited_joint = Some(match rep.position_limited_joint {
                Some(j) if j < first => j,
                _ => first,
            });
        }
        return Ok((sol.velocity, sol.sigma_min, sol.damping, rep));
    }
    let rep = apply_limits_blocked(chain.limits(), q, &mut sol.velocity, lcfg.lookahead, &b);
    Ok((sol.velocity, sol.sigma_min, sol.damping, rep))
}

impl<T: Real> Diagnostics<T> {
    /// A velocity solve's diagnostics: `σ_min`, the damping and the limit report, no
    /// task error.
    fn solved(sigma: T, damping: T, limits: LimitReport<T>) -> Self {
        Self {
            sigma_min: Some(sigma),
            damping,
            limits,
            position_error: None,
            orientation_error: None,
            joint_error: None,
        }
    }
}

#[inline]
fn finish<T: Real, const N: usize>(
    velocity: Joints<T, N>,
    diagnostics: Diagnostics<T>,
) -> Result<VelocityCommand<T, N>, ControlError> {
    if all_finite(velocity.iter()) {
        Ok(VelocityCommand {
            velocity,
            diagnostics,
        })
    } else {
        Err(ControlError::NumericalFailure)
    }
}

fn gained<T: Real>(e: &Twist<T>, kv: T, kw: T) -> Twist<T> {
    Twist::from_parts(&(e.linear() * kv), &(e.angular() * kw))
}

/// Which law drives the tool to a target pose: how the gained body twist error
/// `K V_b` becomes joint velocities, with `V_b = log(g_st(θ)⁻¹ g_d)^∨` (tool frame,
/// `(v, ω)`) and `K = diag(k_v I, k_ω I)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseLaw {
    /// Resolved rate, `θ̇ = J_b⁺ K V_b`: the DLS pseudo-inverse of the body Jacobian,
    /// then the limit handling of [`apply_limits`] (blocked joints re-solved if
    /// [`LimitConfig::resolve_blocked`]). Cost: one or two 6×6 Cholesky factorisations
    /// and a few triangular solves. The diagnostics carry the `σ_min` estimate and the
    /// damping used.
    ResolvedRate,
    /// Jacobian transpose, `θ̇ = J_bᵀ K V_b`: the gradient of `½ V_bᵀ K V_b`'s
    /// first-order model; no inverse, so it is well defined at singularities (where it
    /// stalls in the lost directions). Then the limit handling. The diagnostics carry
    /// the estimated `σ_min` of `J_b` (damping 0).
    JacobianTranspose,
}

/// Control to a target pose `target = g_d` (the desired tool frame in the base frame)
/// by `law`, from one forward pass (the pose and body Jacobian) and one SE(3) log.
///
/// # Errors
/// [`ControlError::NonFiniteJoints`], [`ControlError::NonFiniteTarget`],
/// [`ControlError::InvalidConfig`] (negative or non-finite gain),
/// [`ControlError::NumericalFailure`], and for [`PoseLaw::ResolvedRate`] the errors of
/// [`dls`].
pub fn pose_law<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    q: &Joints<T, N>,
    target: &Pose<T>,
    law: PoseLaw,
    cfg: &PoseLawConfig<T>,
) -> Result<VelocityCommand<T, N>, ControlError> {
    check_pose_law(q, target, cfg)?;
    let (pose, jb) = chain.pose_jacobian_body(q);
    let e = body_twist_error(&pose, target);
    if !e.is_finite() {
        return Err(ControlError::NumericalFailure);
    }
    let v = gained(&e, cfg.linear_gain, cfg.angular_gain);
    let (qd, sigma, lambda, rep) = match law {
        PoseLaw::ResolvedRate => solve_limited(chain, q, &jb, &v, &cfg.dls, &cfg.limits)?,
        PoseLaw::JacobianTranspose => {
            let mut qd: Joints<T, N> = jb.tr_mul(v.as_vector());
            if !all_finite(qd.iter()) {
                return Err(ControlError::NumericalFailure);
            }
            let rep = apply_limits(chain.limits(), q, &mut qd, cfg.limits.lookahead);
            let sigma = sigma_min_estimate(&jb, cfg.dls.iterations);
            (qd, sigma, T::zero(), rep)
        }
    };
    finish(
        qd,
        Diagnostics {
            position_error: Some(
                (target.translation - pose.translation)
                    .norm_squared()
                    .sqrt_fast(),
            ),
            orientation_error: Some(e.angular().norm_squared().sqrt_fast()),
            ..Diagnostics::solved(sigma, lambda, rep)
        },
    )
}

/// Jog: joint velocities that move the tool with the commanded twist `v`, `θ̇ = J⁺ v`
/// (DLS), then the limit handling. In [`ReferenceFrame::WorldAligned`], `v = (ṗ, ω)`
/// is the tool origin's velocity and the angular velocity in base coordinates
/// ([`crate::Kinematics::jacobian_world_aligned`]); in [`ReferenceFrame::Body`],
/// `v = V^b` is the body twist (`J^b`); in [`ReferenceFrame::Space`], `v = V^s` is the
/// spatial twist (`J^s`).
///
/// # Errors
/// [`ControlError::NonFiniteJoints`], [`ControlError::NonFiniteTwist`], and the errors
/// of [`dls`].
pub fn jog<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    q: &Joints<T, N>,
    v: &Twist<T>,
    frame: ReferenceFrame,
    cfg: &JogConfig<T>,
) -> Result<VelocityCommand<T, N>, ControlError> {
    check_q(q)?;
    if !v.is_finite() {
        return Err(ControlError::NonFiniteTwist);
    }
    let k = chain.kinematics(q);
    let j = k.jacobian(frame);
    let (qd, sigma, lambda, rep) = solve_limited(chain, q, &j, v, &cfg.dls, &cfg.limits)?;
    finish(qd, Diagnostics::solved(sigma, lambda, rep))
}

/// Joint-space P control: `θ̇ = K (θ_d − θ)` with the target clamped into the position
/// limits, then the limit handling (so a far target is approached at the limited speed
/// with all joints arriving together).
///
/// A joint already outside its limits (a limit narrowed past it, an arm that rests
/// below its range at power-up) has its range widened to where it is: a target between
/// the joint and the range is followed, a target at or beyond the joint holds it where
/// it is. The law never drives a joint toward a limit it was not asked to reach, so a
/// hold where the arm stopped outside its range keeps it there instead of pulling it
/// back at the full gain.
///
/// # Errors
/// [`ControlError::NonFiniteJoints`], [`ControlError::NonFiniteTarget`],
/// [`ControlError::InvalidConfig`], [`ControlError::NumericalFailure`].
pub fn joint_p<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    q: &Joints<T, N>,
    target: &Joints<T, N>,
    cfg: &JointPConfig<T>,
) -> Result<VelocityCommand<T, N>, ControlError> {
    check_q(q)?;
    if !all_finite(target.iter()) {
        return Err(ControlError::NonFiniteTarget);
    }
    if !nonneg(cfg.gain) {
        return Err(ControlError::InvalidConfig);
    }
    let mut err = Joints::<T, N>::zeros();
    for (((e, t), p), l) in err
        .iter_mut()
        .zip(target.iter())
        .zip(q.iter())
        .zip(chain.limits().iter())
    {
        *e = (*t).max(l.lower.min(*p)).min(l.upper.max(*p)) - *p;
    }
    let mut qd = err * cfg.gain;
    if !all_finite(qd.iter()) {
        return Err(ControlError::NumericalFailure);
    }
    let rep = apply_limits(chain.limits(), q, &mut qd, cfg.limits.lookahead);
    finish(
        qd,
        Diagnostics {
            sigma_min: None,
            damping: T::zero(),
            limits: rep,
            position_error: None,
            orientation_error: None,
            joint_error: Some(err.norm()),
        },
    )
}
