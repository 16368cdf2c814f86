//! Control laws as pure functions: the chain, the measured joint positions and a goal
//! in, a joint-velocity command and diagnostics out. No state, no heap, no panics.
//!
//! The laws:
//! - [`resolved_rate`]: `θ̇ = J_b⁺ K V_b` with the body twist error
//!   `V_b = log(g_st(θ)⁻¹ g_d)^∨` (tool frame, `(v, ω)`). With equal linear and
//!   angular gains and no active limit or damping the error decays along a straight line
//!   in twist coordinates, `V_b(t) = e^{−Kt} V_b(0)`: the tool follows the screw from the
//!   current pose to the goal.
//! - [`jog`]: `θ̇ = J⁺ V` for a commanded twist `V`, in the base frame (tool-origin
//!   velocity and angular velocity in base coordinates, Pinocchio's
//!   LOCAL_WORLD_ALIGNED, [`Kinematics::jacobian_base`]) or in the tool frame (body
//!   twist, `J^b`); see [`Frame`].
//! - [`jacobian_transpose`]: `θ̇ = J_bᵀ K V_b`, the gradient law (no inverse).
//! - [`joint_p`]: `θ̇ = K (θ_d − θ)` in joint space.
//!
//! ## Damped least squares
//! `J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹` for `N ≥ 6` and `(JᵀJ + λ²I)⁻¹Jᵀ` for `N < 6` (the smaller
//! Gram matrix). The damping rises smoothly as `σ_min` falls below a threshold `ε`:
//! `λ² = λ_max² (1 − (σ_min/ε)²)` for `σ_min < ε`, else 0 (Nakamura–Hanafusa /
//! Chiaverini). No SVD is computed per step: `σ_min²` is estimated as the smallest
//! eigenvalue of the Gram matrix `G` from its Cholesky factor, starting from the LINPACK
//! condition estimator's vector (a forward substitution with `±1` right-hand sides
//! chosen to grow the solution) and refined by a few steps of inverse iteration
//! finished with a Rayleigh quotient. The estimate is an upper bound on `σ_min`; it is
//! tight near a singularity, where `σ_min ≪ σ_{min+1}` and inverse iteration converges
//! fastest, and otherwise lies between `σ_min` and the next singular value (within 2×
//! of `σ_min` on a UR5 with the default three iterations). Squaring limits its
//! resolution to about `√(ε_mach · tr G)` (≈ 3e-4 in `f32` for a metre-sized arm),
//! ample for choosing a damping. Cost: one or two 6×6 Cholesky factorisations and a
//! handful of triangular solves.
//!
//! ## Limits
//! After solving, every law applies the same limit handling ([`apply_limits`]):
//! 1. a joint at or past a position limit is never commanded further out: its component
//!    is zeroed and the joint is reported (for the Jacobian laws, optionally after a
//!    second solve with that joint's column removed, so the other joints make up for it);
//! 2. the *whole* vector is scaled by one factor `s ≤ 1` so every joint respects its
//!    velocity limit (and, with a look-ahead time, will not cross a position limit
//!    within it): the direction in joint space, hence of the tool twist, is kept.
//!
//! Non-finite inputs are rejected with a [`ControlError`], and a command that is not
//! finite is never returned.

use core::fmt;

use nalgebra::{SMatrix, SVector};

use crate::chain::{Chain, Limits};
use crate::kinematics::Kinematics;
use crate::pose::Pose;
use crate::scalar::{lit, Jacobian, Joints, Real, Twist};
use crate::twist;

/// Why a control law produced no command. The caller should command zero velocity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ControlError {
    /// A measured joint position is NaN or infinite.
    NonFiniteJoints,
    /// The target pose or target joint vector has a NaN or infinite entry.
    NonFiniteTarget,
    /// The commanded jog twist has a NaN or infinite entry.
    NonFiniteTwist,
    /// A gain, threshold or damping in the configuration is negative or not finite.
    InvalidConfig,
    /// The Jacobian is rank deficient and the configuration allows no damping
    /// (`max_damping = 0`), so there is no least-squares solution to return.
    Singular,
    /// The computation produced a non-finite value (e.g. overflow from huge inputs).
    NumericalFailure,
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFiniteJoints => "joint positions are not finite",
            Self::NonFiniteTarget => "target is not finite",
            Self::NonFiniteTwist => "commanded twist is not finite",
            Self::InvalidConfig => "control configuration has a negative or non-finite value",
            Self::Singular => "Jacobian is singular and no damping is allowed",
            Self::NumericalFailure => "control law produced a non-finite value",
        })
    }
}

impl core::error::Error for ControlError {}

/// The frame a jog twist is given in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Frame {
    /// Base-aligned at the tool: `(ṗ, ω)`, the tool origin's linear velocity and the
    /// angular velocity, both in base coordinates (LOCAL_WORLD_ALIGNED). A pure `ω`
    /// rotates the tool about its own origin.
    #[default]
    Base,
    /// Tool frame: the body twist `V^b = (v, ω)` in tool coordinates.
    Tool,
}

/// Damped-least-squares settings. Units of the thresholds are those of the Jacobian's
/// singular values (metres per radian for the linear rows of a revolute arm).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct DlsConfig<T> {
    /// `ε`: damping starts when the estimated `σ_min` falls below this.
    pub sigma_threshold: T,
    /// `λ_max`: the damping at `σ_min = 0`. Zero disables damping (plain
    /// pseudo-inverse; a singular Jacobian then gives [`ControlError::Singular`]).
    pub max_damping: T,
    /// Inverse-iteration steps for the `σ_min` estimate (1–8 are useful; default 3).
    pub iterations: u8,
}

impl<T: Real> Default for DlsConfig<T> {
    fn default() -> Self {
        Self {
            sigma_threshold: lit(0.05),
            max_damping: lit(0.05),
            iterations: 3,
        }
    }
}

impl<T: Real> DlsConfig<T> {
    fn valid(&self) -> bool {
        nonneg(self.sigma_threshold) && nonneg(self.max_damping)
    }
}

/// Settings shared by all laws for the limit handling of [`apply_limits`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct LimitConfig<T> {
    /// Look-ahead time `h` in seconds (0 = off): speeds are also bounded so that
    /// `θ + h θ̇` stays within the position limits (typically one control period). This
    /// bound joins the velocity limits in the common scale factor.
    pub lookahead: T,
    /// For the Jacobian-based laws: when a joint is blocked at a position limit, solve
    /// once more with its column removed so the remaining joints compensate.
    pub resolve_blocked: bool,
}

impl<T: Real> Default for LimitConfig<T> {
    fn default() -> Self {
        Self {
            lookahead: T::zero(),
            resolve_blocked: true,
        }
    }
}

/// Settings of [`resolved_rate`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct ResolvedRateConfig<T> {
    /// Gain on the linear part of the body twist error (1/s). Keep equal to
    /// `angular_gain` for straight-line (screw) convergence.
    pub linear_gain: T,
    /// Gain on the angular part of the body twist error (1/s).
    pub angular_gain: T,
    /// Damped least squares.
    pub dls: DlsConfig<T>,
    /// Limit handling.
    pub limits: LimitConfig<T>,
}

impl<T: Real> Default for ResolvedRateConfig<T> {
    fn default() -> Self {
        Self {
            linear_gain: T::one(),
            angular_gain: T::one(),
            dls: DlsConfig::default(),
            limits: LimitConfig::default(),
        }
    }
}

/// Settings of [`jog`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct JogConfig<T> {
    /// Damped least squares.
    pub dls: DlsConfig<T>,
    /// Limit handling.
    pub limits: LimitConfig<T>,
}

impl<T: Real> Default for JogConfig<T> {
    fn default() -> Self {
        Self {
            dls: DlsConfig::default(),
            limits: LimitConfig::default(),
        }
    }
}

/// Settings of [`jacobian_transpose`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct TransposeConfig<T> {
    /// Gain on the linear part of the body twist error.
    pub linear_gain: T,
    /// Gain on the angular part of the body twist error.
    pub angular_gain: T,
    /// Settings of the `σ_min` estimate reported in the diagnostics (`max_damping` is
    /// not used: the transpose law needs no inverse).
    pub dls: DlsConfig<T>,
    /// Limit handling (`resolve_blocked` is not used).
    pub limits: LimitConfig<T>,
}

impl<T: Real> Default for TransposeConfig<T> {
    fn default() -> Self {
        Self {
            linear_gain: T::one(),
            angular_gain: T::one(),
            dls: DlsConfig::default(),
            limits: LimitConfig::default(),
        }
    }
}

/// Settings of [`joint_p`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct JointConfig<T> {
    /// Proportional gain (1/s).
    pub gain: T,
    /// Limit handling (`resolve_blocked` is not used).
    pub limits: LimitConfig<T>,
}

impl<T: Real> Default for JointConfig<T> {
    fn default() -> Self {
        Self {
            gain: T::one(),
            limits: LimitConfig::default(),
        }
    }
}

/// What the limit handling did (see [`apply_limits`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimitReport<T> {
    /// The factor `s ∈ [0, 1]` the whole velocity vector was multiplied by.
    pub scale: T,
    /// The joint whose velocity (or look-ahead) limit set `s`, when `s < 1`.
    pub velocity_limited_joint: Option<u8>,
    /// The first joint whose component was zeroed at a position limit.
    pub position_limited_joint: Option<u8>,
    /// How many joints were zeroed at a position limit.
    pub position_limited_count: u8,
}

/// Diagnostics of one control step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diagnostics<T> {
    /// Estimated smallest singular value of the Jacobian used (`None` for [`joint_p`]).
    pub sigma_min: Option<T>,
    /// The damping `λ` used (0 when undamped or for laws without an inverse).
    pub damping: T,
    /// The limit handling's report (scale factor, limiting joints).
    pub limits: LimitReport<T>,
    /// `‖p_d − p‖` in metres (pose laws).
    pub position_error: Option<T>,
    /// Rotation angle of `R⁻¹ R_d` in radians (pose laws).
    pub orientation_error: Option<T>,
    /// `‖θ_d − θ‖` (joint law; target clamped into the limits).
    pub joint_error: Option<T>,
}

/// A joint-velocity command with its diagnostics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command<T: Real, const N: usize> {
    /// Joint velocities θ̇ (rad/s or m/s), within every limit.
    pub velocity: Joints<T, N>,
    /// What the law saw and did.
    pub diagnostics: Diagnostics<T>,
}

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

/// The body twist error `V_b = log(g⁻¹ g_d)^∨` from `current = g` to `target = g_d`:
/// the twist, in the current tool frame and `(v, ω)` order, whose exponential carries
/// the tool onto the target (`g_d = g e^{V̂_b}`).
#[must_use]
pub fn body_twist_error<T: Real>(current: &Pose<T>, target: &Pose<T>) -> Twist<T> {
    twist::log(&current.inverse().compose(target))
}

/// `x > 0`, false for NaN.
fn is_positive<T: Real>(x: T) -> bool {
    x.partial_cmp(&T::zero()) == Some(core::cmp::Ordering::Greater)
}

fn nonneg<T: Real>(x: T) -> bool {
    x.is_finite() && x >= T::zero()
}

fn all_finite<'a, T: Real + 'a>(mut it: impl Iterator<Item = &'a T>) -> bool {
    it.all(|x| x.is_finite())
}

fn joint_index(i: usize) -> u8 {
    u8::try_from(i).unwrap_or(u8::MAX)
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

/// Marks joints at or past a position limit whose command points further out.
fn blocked<T: Real, const N: usize>(
    limits: &[Limits<T>; N],
    q: &Joints<T, N>,
    qd: &Joints<T, N>,
) -> [bool; N] {
    let mut out = [false; N];
    for ((o, l), (p, v)) in out
        .iter_mut()
        .zip(limits.iter())
        .zip(q.iter().zip(qd.iter()))
    {
        *o = (*p >= l.upper && *v > T::zero()) || (*p <= l.lower && *v < T::zero());
    }
    out
}

/// Limit handling shared by all laws, in place on `qd` at positions `q`:
/// 1. each joint at or past a position limit (`q ≥ upper` or `q ≤ lower`) whose
///    command points further out gets a zero component, and is reported;
/// 2. the whole vector is multiplied by the largest `s ∈ [0, 1]` with
///    `s |θ̇_i| ≤ v_max,i` for every joint and, when `lookahead = h > 0`,
///    `θ_i + h s θ̇_i ∈ [lower_i, upper_i]` for every joint inside its limits — so the
///    direction of the command is kept.
///
/// A NaN component (which the laws never produce) is set to zero.
pub fn apply_limits<T: Real, const N: usize>(
    limits: &[Limits<T>; N],
    q: &Joints<T, N>,
    qd: &mut Joints<T, N>,
    lookahead: T,
) -> LimitReport<T> {
    let zero = T::zero();
    let mut report = LimitReport {
        scale: T::one(),
        velocity_limited_joint: None,
        position_limited_joint: None,
        position_limited_count: 0,
    };
    let block = blocked(limits, q, qd);
    for (i, (v, b)) in qd.iter_mut().zip(block.iter()).enumerate() {
        if !v.is_finite() {
            *v = zero;
        }
        if *b {
            *v = zero;
            report.position_limited_count = report.position_limited_count.saturating_add(1);
            if report.position_limited_joint.is_none() {
                report.position_limited_joint = Some(joint_index(i));
            }
        }
    }
    // The common scale: the largest ratio of demanded to allowed speed.
    let mut worst = T::one();
    for (i, ((v, l), p)) in qd.iter().zip(limits.iter()).zip(q.iter()).enumerate() {
        let speed = v.abs();
        if speed == zero {
            continue;
        }
        let mut allowed = l.velocity;
        if lookahead > zero {
            let room = if *v > zero {
                l.upper - *p
            } else {
                *p - l.lower
            };
            allowed = allowed.min(room.max(zero) / lookahead);
        }
        // speed / allowed > worst, without dividing by a zero `allowed`.
        if speed > worst * allowed {
            worst = if allowed > zero {
                speed / allowed
            } else {
                lit(f64::INFINITY)
            };
            report.velocity_limited_joint = Some(joint_index(i));
        }
    }
    if report.velocity_limited_joint.is_some() {
        let s = if worst.is_finite() {
            T::one() / worst
        } else {
            zero
        };
        *qd *= s;
        report.scale = s;
    }
    report
}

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
    if lcfg.resolve_blocked {
        let b = blocked(chain.limits(), q, &sol.velocity);
        if b.iter().any(|x| *x) {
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
    }
    let rep = apply_limits(chain.limits(), q, &mut sol.velocity, lcfg.lookahead);
    Ok((sol.velocity, sol.sigma_min, sol.damping, rep))
}

fn finish<T: Real, const N: usize>(
    velocity: Joints<T, N>,
    diagnostics: Diagnostics<T>,
) -> Result<Command<T, N>, ControlError> {
    if all_finite(velocity.iter()) {
        Ok(Command {
            velocity,
            diagnostics,
        })
    } else {
        Err(ControlError::NumericalFailure)
    }
}

fn gained<T: Real>(e: &Twist<T>, kv: T, kw: T) -> Twist<T> {
    Twist::new(
        e[0] * kv,
        e[1] * kv,
        e[2] * kv,
        e[3] * kw,
        e[4] * kw,
        e[5] * kw,
    )
}

/// Resolved-rate control to a target pose: `θ̇ = J_b⁺ K V_b` with the body twist error
/// `V_b = log(g_st(θ)⁻¹ g_d)^∨` (tool frame, `(v, ω)`), `K = diag(k_v I, k_ω I)`, the
/// DLS pseudo-inverse of the body Jacobian, then the limit handling of
/// [`apply_limits`]. `target = g_d` maps the desired tool frame to the base frame.
///
/// Cost: one forward pass ([`Chain::kinematics`]), one SE(3) log, one or two 6×6
/// Cholesky factorisations and a few triangular solves.
///
/// # Errors
/// [`ControlError::NonFiniteJoints`], [`ControlError::NonFiniteTarget`],
/// [`ControlError::InvalidConfig`] (negative or non-finite gain), and the errors of
/// [`dls`].
pub fn resolved_rate<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    q: &Joints<T, N>,
    target: &Pose<T>,
    cfg: &ResolvedRateConfig<T>,
) -> Result<Command<T, N>, ControlError> {
    check_q(q)?;
    check_pose(target)?;
    if !nonneg(cfg.linear_gain) || !nonneg(cfg.angular_gain) {
        return Err(ControlError::InvalidConfig);
    }
    let k = chain.kinematics(q);
    resolved_rate_from(chain, q, &k, target, cfg)
}

/// [`resolved_rate`] with the kinematics at `q` already computed (e.g. for telemetry):
/// `kin` must be `chain.kinematics(q)`.
///
/// # Errors
/// As [`resolved_rate`].
pub fn resolved_rate_from<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    q: &Joints<T, N>,
    kin: &Kinematics<T, N>,
    target: &Pose<T>,
    cfg: &ResolvedRateConfig<T>,
) -> Result<Command<T, N>, ControlError> {
    check_q(q)?;
    check_pose(target)?;
    if !nonneg(cfg.linear_gain) || !nonneg(cfg.angular_gain) {
        return Err(ControlError::InvalidConfig);
    }
    let e = body_twist_error(&kin.pose, target);
    if !all_finite(e.iter()) {
        return Err(ControlError::NumericalFailure);
    }
    let v = gained(&e, cfg.linear_gain, cfg.angular_gain);
    let (qd, sigma, lambda, rep) =
        solve_limited(chain, q, &kin.jacobian_body, &v, &cfg.dls, &cfg.limits)?;
    finish(
        qd,
        Diagnostics {
            sigma_min: Some(sigma),
            damping: lambda,
            limits: rep,
            position_error: Some((target.translation - kin.pose.translation).norm()),
            orientation_error: Some(twist::angular(&e).norm()),
            joint_error: None,
        },
    )
}

/// Jog: joint velocities that move the tool with the commanded twist `v`, `θ̇ = J⁺ v`
/// (DLS), then the limit handling. In [`Frame::Base`], `v = (ṗ, ω)` is the tool
/// origin's velocity and the angular velocity in base coordinates
/// ([`Kinematics::jacobian_base`]); in [`Frame::Tool`], `v = V^b = (v, ω)` is the body
/// twist (`J^b`).
///
/// # Errors
/// [`ControlError::NonFiniteJoints`], [`ControlError::NonFiniteTwist`], and the errors
/// of [`dls`].
pub fn jog<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    q: &Joints<T, N>,
    v: &Twist<T>,
    frame: Frame,
    cfg: &JogConfig<T>,
) -> Result<Command<T, N>, ControlError> {
    check_q(q)?;
    if !all_finite(v.iter()) {
        return Err(ControlError::NonFiniteTwist);
    }
    let k = chain.kinematics(q);
    let j = match frame {
        Frame::Base => k.jacobian_base(),
        Frame::Tool => k.jacobian_body,
    };
    let (qd, sigma, lambda, rep) = solve_limited(chain, q, &j, v, &cfg.dls, &cfg.limits)?;
    finish(
        qd,
        Diagnostics {
            sigma_min: Some(sigma),
            damping: lambda,
            limits: rep,
            position_error: None,
            orientation_error: None,
            joint_error: None,
        },
    )
}

/// Jacobian-transpose control to a target pose: `θ̇ = J_bᵀ K V_b` with the body twist
/// error `V_b` (tool frame, `(v, ω)`) and `K = diag(k_v I, k_ω I)`: the gradient of
/// `½ V_bᵀ K V_b`'s first-order model; no inverse, so it is well defined at
/// singularities (where it stalls in the lost directions). Then the limit handling.
/// The diagnostics carry the estimated `σ_min` of `J_b`.
///
/// # Errors
/// [`ControlError::NonFiniteJoints`], [`ControlError::NonFiniteTarget`],
/// [`ControlError::InvalidConfig`], [`ControlError::NumericalFailure`].
pub fn jacobian_transpose<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    q: &Joints<T, N>,
    target: &Pose<T>,
    cfg: &TransposeConfig<T>,
) -> Result<Command<T, N>, ControlError> {
    check_q(q)?;
    check_pose(target)?;
    if !nonneg(cfg.linear_gain) || !nonneg(cfg.angular_gain) {
        return Err(ControlError::InvalidConfig);
    }
    let k = chain.kinematics(q);
    let e = body_twist_error(&k.pose, target);
    let mut qd: Joints<T, N> =
        k.jacobian_body
            .tr_mul(&gained(&e, cfg.linear_gain, cfg.angular_gain));
    if !all_finite(qd.iter()) {
        return Err(ControlError::NumericalFailure);
    }
    let rep = apply_limits(chain.limits(), q, &mut qd, cfg.limits.lookahead);
    finish(
        qd,
        Diagnostics {
            sigma_min: Some(sigma_min_estimate(&k.jacobian_body, cfg.dls.iterations)),
            damping: T::zero(),
            limits: rep,
            position_error: Some((target.translation - k.pose.translation).norm()),
            orientation_error: Some(twist::angular(&e).norm()),
            joint_error: None,
        },
    )
}

/// Joint-space P control: `θ̇ = K (θ_d − θ)` with the target clamped into the position
/// limits, then the limit handling (so a far target is approached at the limited speed
/// with all joints arriving together).
///
/// # Errors
/// [`ControlError::NonFiniteJoints`], [`ControlError::NonFiniteTarget`],
/// [`ControlError::InvalidConfig`], [`ControlError::NumericalFailure`].
pub fn joint_p<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    q: &Joints<T, N>,
    target: &Joints<T, N>,
    cfg: &JointConfig<T>,
) -> Result<Command<T, N>, ControlError> {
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
        *e = (*t).max(l.lower).min(l.upper) - *p;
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
