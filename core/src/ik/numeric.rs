//! Numeric inverse kinematics for any chain: Newton–Raphson on the body twist error
//! `V_b = log(g_st(θ)⁻¹ g_d)^∨` (tool frame, `(v, ω)`), each step the damped
//! least-squares solution `Δθ = J_b⁺ V_b` of [`crate::control::dls`] (damping rising as
//! the estimated `σ_min` falls, and fading as the error vanishes), limited in size, backtracked when it does not reduce
//! the error, and projected into the joint limits. A bounded number of iterations per
//! start; starts are the caller's seeds, then deterministic pseudo-random
//! configurations inside the limits. Never loops unbounded, never returns a NaN.

use crate::chain::Chain;
use crate::control::{body_twist_error, dls, ControlError, DlsConfig};
use crate::ik::IkError;
use crate::pose::Pose;
use crate::scalar::{lit, Jacobian, Joints, Real};
use crate::spatial::Twist;

/// Settings of [`solve_numeric`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct NumericConfig<T> {
    /// Newton iterations per start.
    pub max_iterations: u16,
    /// Converged when `‖p_d − p‖ ≤` this (metres)…
    pub position_tolerance: T,
    /// …and the rotation angle of `R⁻¹R_d` is `≤` this (radians).
    pub orientation_tolerance: T,
    /// Largest joint step per iteration (max-norm, rad or m); longer steps are scaled.
    pub max_step: T,
    /// Damped least squares for each step.
    pub dls: DlsConfig<T>,
    /// Pseudo-random restarts after the seeds are exhausted.
    pub restarts: u8,
    /// Seed of the restarts' generator (deterministic).
    pub rng_seed: u32,
}

impl<T: Real> Default for NumericConfig<T> {
    fn default() -> Self {
        let dls = DlsConfig {
            sigma_threshold: lit(0.02),
            max_damping: lit(0.02),
            ..DlsConfig::default()
        };
        Self {
            max_iterations: 100,
            position_tolerance: lit(1e-9),
            orientation_tolerance: lit(1e-9),
            max_step: lit(0.5),
            dls,
            restarts: 0,
            rng_seed: 0x2545_F491,
        }
    }
}

/// The result of [`solve_numeric`]: the best configuration found (converged or not).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NumericSolution<T: Real, const N: usize> {
    /// Joint positions, within the joint limits (revolute joints wrapped into
    /// `(−π, π]` where that stays within the limits).
    pub q: Joints<T, N>,
    /// `‖p_d − p(θ)‖` in metres.
    pub position_error: T,
    /// Rotation angle of `R(θ)⁻¹ R_d` in radians.
    pub orientation_error: T,
    /// Newton iterations used, over all starts.
    pub iterations: u32,
    /// Whether both tolerances were met.
    pub converged: bool,
}

fn clamp_limits<T: Real, const N: usize>(chain: &Chain<T, N>, q: &mut Joints<T, N>) {
    for (x, l) in q.iter_mut().zip(chain.limits().iter()) {
        *x = (*x).max(l.lower).min(l.upper);
    }
}

fn wrap_within<T: Real, const N: usize>(chain: &Chain<T, N>, q: &mut Joints<T, N>) {
    for ((x, l), k) in q
        .iter_mut()
        .zip(chain.limits().iter())
        .zip(chain.kinds().iter())
    {
        if *k == crate::chain::JointKind::Revolute {
            let w = crate::kinematics::wrap_angle(*x);
            if l.contains(w) {
                *x = w;
            }
        }
    }
}

struct XorShift(u32);
impl XorShift {
    fn unit<T: Real>(&mut self) -> T {
        let mut s = self.0;
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        self.0 = s;
        lit(f64::from(s) / f64::from(u32::MAX))
    }
}

/// A pseudo-random configuration inside the limits (`[−π, π]` where unlimited); with
/// `edges`, each joint lies with probability 1/3 each in the lowest or highest 5 % of
/// its range, or anywhere: solutions near a limit, often several joints at once, have
/// small basins that uniform restarts rarely hit.
fn random_in_limits<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    rng: &mut XorShift,
    edges: bool,
) -> Joints<T, N> {
    let mut q = Joints::<T, N>::zeros();
    for (x, l) in q.iter_mut().zip(chain.limits().iter()) {
        let lo = if l.lower.is_finite() {
            l.lower
        } else {
            -T::pi()
        };
        let hi = if l.upper.is_finite() {
            l.upper
        } else {
            T::pi()
        };
        let lo = lo.max(-lit::<T>(1e3));
        let hi = hi.min(lit::<T>(1e3)).max(lo);
        let u = rng.unit::<T>();
        *x = if edges {
            let band = lit::<T>(0.05);
            let pick = rng.unit::<T>() * lit::<T>(3.0);
            if pick < T::one() {
                lo + (hi - lo) * band * u
            } else if pick < lit(2.0) {
                hi - (hi - lo) * band * u
            } else {
                lo + (hi - lo) * u
            }
        } else {
            lo + (hi - lo) * u
        };
    }
    q
}

/// Numeric IK: the joint positions `θ` with `g_st(θ) = target` (tool to base), from
/// each of `seeds` in turn and then `cfg.restarts` pseudo-random starts within the
/// limits, stopping at the first start that converges. Each start runs at most
/// `cfg.max_iterations` Newton steps; a step that does not reduce the twist error is
/// halved up to four times. When no start converges, the best configuration found is
/// returned with `converged = false`. With no seeds and no restarts, one start at the
/// zero configuration (projected into the limits) is made.
///
/// # Errors
/// [`IkError::NonFiniteTarget`], [`IkError::NonFiniteSeed`],
/// [`IkError::InvalidConfig`] (non-positive tolerance or step, bad DLS setting),
/// [`IkError::Singular`] when a step meets a singular Jacobian with damping disabled.
pub fn solve_numeric<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    target: &Pose<T>,
    seeds: &[Joints<T, N>],
    cfg: &NumericConfig<T>,
) -> Result<NumericSolution<T, N>, IkError> {
    if !target
        .rotation
        .iter()
        .chain(target.translation.iter())
        .all(|x| x.is_finite())
    {
        return Err(IkError::NonFiniteTarget);
    }
    if seeds.iter().any(|s| !s.iter().all(|x| x.is_finite())) {
        return Err(IkError::NonFiniteSeed);
    }
    let pos = |x: T| x.is_finite() && x > T::zero();
    if !pos(cfg.position_tolerance) || !pos(cfg.orientation_tolerance) || !pos(cfg.max_step) {
        return Err(IkError::InvalidConfig);
    }
    let mut rng = XorShift(cfg.rng_seed | 1);
    let starts = seeds.len().max(1) + usize::from(cfg.restarts);
    let mut best: Option<NumericSolution<T, N>> = None;
    let mut total: u32 = 0;
    for k in 0..starts {
        let mut q = match seeds.get(k) {
            Some(s) => *s,
            None if k == 0 && seeds.is_empty() => Joints::zeros(),
            // Restarts alternate between uniform and edge-biased configurations.
            None => random_in_limits(chain, &mut rng, k % 2 == 0),
        };
        clamp_limits(chain, &mut q);
        let mut sol = attempt(chain, target, q, cfg)?;
        total = total.saturating_add(sol.iterations);
        sol.iterations = total;
        let better = match &best {
            None => true,
            Some(b) => {
                sol.converged
                    || (!b.converged
                        && sol.position_error + sol.orientation_error
                            < b.position_error + b.orientation_error)
            }
        };
        if better {
            best = Some(sol);
        }
        if sol.converged {
            break;
        }
    }
    let mut out = best.ok_or(IkError::InvalidConfig)?;
    out.iterations = total;
    wrap_within(chain, &mut out.q);
    Ok(out)
}

/// The damped-least-squares step `Δθ` of `J Δθ = e` that respects the joint limits at
/// `q`: a joint whose step would leave its range is moved exactly to the limit and
/// fixed there (its column removed, its motion's effect taken off `e`), and the other
/// joints are solved again to make up for it, until no free joint leaves its range
/// (an active-set solve of the box-constrained least-squares step; at most `N` rounds).
/// Clamping the unconstrained step instead bends it off the descent direction, which
/// stalls Newton's method when the solution lies near a limit.
fn limited_step<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    jb: &Jacobian<T, N>,
    e: &Twist<T>,
    q: &Joints<T, N>,
    cfg: &DlsConfig<T>,
) -> Result<Joints<T, N>, ControlError> {
    let mut j = *jb;
    let mut rhs = *e;
    let mut fixed = [false; N];
    let mut step = dls(&j, &rhs, cfg)?.velocity;
    for _ in 0..N {
        let mut changed = false;
        for (i, l) in chain.limits().iter().enumerate() {
            if fixed[i] {
                continue;
            }
            let to = q[i] + step[i];
            if to > l.upper || to < l.lower {
                let d = to.max(l.lower).min(l.upper) - q[i];
                fixed[i] = true;
                changed = true;
                step[i] = d;
                let mut col = j.column_mut(i);
                rhs -= Twist::from_vector(col.clone_owned() * d);
                col.fill(T::zero());
            }
        }
        if !changed {
            break;
        }
        // A reduced problem that fails numerically keeps the clamped step so far.
        let Ok(free) = dls(&j, &rhs, cfg) else {
            break;
        };
        for i in 0..N {
            if !fixed[i] {
                step[i] = free.velocity[i];
            }
        }
    }
    Ok(step)
}

fn attempt<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    target: &Pose<T>,
    q0: Joints<T, N>,
    cfg: &NumericConfig<T>,
) -> Result<NumericSolution<T, N>, IkError> {
    let mut q = q0;
    let mut k = chain.kinematics(&q);
    let mut e = body_twist_error(&k.pose, target);
    let mut merit = e.norm_squared();
    let mut it: u32 = 0;
    // After a step that does not reduce the error, the next one is tried plainly
    // clamped instead of limit-aware (state 1), then both with strong damping (2, 3);
    // a fourth failure ends this start.
    let mut state: u8 = 0;
    let done = |g: &Pose<T>| {
        let (p, o) = g.error_to(target);
        (
            p,
            o,
            p <= cfg.position_tolerance && o <= cfg.orientation_tolerance,
        )
    };
    let (mut pe, mut oe, mut ok) = done(&k.pose);
    while !ok && it < u32::from(cfg.max_iterations) {
        it += 1;
        // Damping fades with the error (Levenberg–Marquardt style, as in Sugihara's
        // method): near a singular *target* a fixed damping would stall the last
        // digits, while a small error needs only a small, well-conditioned step.
        let boost = if state >= 2 { lit::<T>(10.0) } else { T::one() };
        let mut dcfg = cfg.dls;
        let fade = (merit.sqrt() / lit::<T>(0.1)).min(T::one());
        dcfg.max_damping = cfg.dls.max_damping * fade * boost;
        if state >= 2 {
            // After a failed step: damp in every direction, not only near σ_min = 0.
            dcfg.sigma_threshold = lit(1e30);
        }
        let step = if state & 1 == 0 {
            limited_step(chain, &k.jacobian_body, &e, &q, &dcfg)
        } else {
            dls(&k.jacobian_body, &e, &dcfg).map(|s| s.velocity)
        };
        let mut dq = match step {
            Ok(d) => d,
            Err(ControlError::Singular) => return Err(IkError::Singular),
            Err(ControlError::InvalidConfig) => return Err(IkError::InvalidConfig),
            Err(_) => break,
        };
        let m = dq.amax();
        if m > cfg.max_step {
            dq *= cfg.max_step / m;
        }
        let mut accepted = false;
        for _ in 0..5 {
            let mut qn = q + dq;
            clamp_limits(chain, &mut qn);
            let kn = chain.kinematics(&qn);
            let en = body_twist_error(&kn.pose, target);
            let mn = en.norm_squared();
            if mn.is_finite() && mn < merit {
                q = qn;
                k = kn;
                e = en;
                merit = mn;
                accepted = true;
                break;
            }
            dq *= lit::<T>(0.5);
        }
        if !accepted {
            if state >= 3 {
                // Stuck even with strong damping (a local minimum of the error, or a
                // limit): give up on this start.
                break;
            }
            state += 1;
            continue;
        }
        state = 0;
        (pe, oe, ok) = done(&k.pose);
    }
    Ok(NumericSolution {
        q,
        position_error: pe,
        orientation_error: oe,
        iterations: it,
        converged: ok,
    })
}
