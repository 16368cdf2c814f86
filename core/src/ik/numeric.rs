//! Numeric inverse kinematics for any chain: a box-constrained Levenberg–Marquardt
//! solve of `g_st(θ) = g_d` on the body twist error `e = log(g_st(θ)⁻¹ g_d)^∨` (tool
//! frame, `(v, ω)`), the joint limits treated as constraints, with restarts.
//!
//! Each step minimises the linear model `‖e − J_b Δθ‖² + μ‖Δθ‖²` over the box
//! `lower − θ ≤ Δθ ≤ upper − θ`, `|Δθ_i| ≤ max_step` (`box_lsq`: an active-set
//! solve whose multiplier check lets a joint leave a limit it was pinned at). The
//! damping `μ` follows the gain ratio (actual over predicted reduction of `‖e‖²`,
//! Nielsen's rule): it falls when the model is good, so the last steps are
//! Gauss–Newton steps, and it rises after a rejected step, turning the step towards the
//! projected gradient. A start ends when it converges, when its iterations are spent,
//! or when it stalls (the model predicts no decrease: a minimum of the error in the box
//! that is not a solution; or several steps in a row without a 0.1 % decrease).
//!
//! The iteration budget is `max_iterations` for each of the caller's seeds (at least
//! one start) and each restart; a start that stalls early leaves its unused iterations
//! to further restarts (unless [`NumericConfig::restart_stalled`] is off). Restarts are pseudo-random configurations inside the limits,
//! from a generator seeded by `rng_seed` and the target (so a hard target gets other
//! restarts than its neighbours, yet the answer is deterministic), in a cycle of four:
//! two near the best configuration found so far, one edge-biased, one uniform. Never
//! loops unbounded, never returns a NaN.

use crate::chain::{Chain, JointLimits};
use crate::control::{body_twist_error, is_positive, Sq};
use crate::ik::box_lsq::box_lsq;
use crate::ik::IkError;
use crate::pose::Pose;
use crate::rng::XorShift32;
use crate::scalar::{lit, Jacobian, Joints, Real};
use nalgebra::Vector6;

/// What the numeric solvers need of a model: `N` coordinates with position limits, and
/// the tool pose with its body Jacobian in those coordinates. A [`Chain`] (its joints
/// are the coordinates) and a [`CoupledChain`](crate::CoupledChain) (its independent
/// coordinates, mimic joints following them) are models; so may be a host type whose
/// joint count is known only at run time.
pub trait IkModel<T: Real, const N: usize> {
    /// The coordinates' limits (only `lower` and `upper` are used).
    fn coordinate_limits(&self) -> &[JointLimits<T>; N];
    /// Whether coordinate `i` is an angle modulo 2π: a turn by 2π of it leaves the tool
    /// where it was, so a solution may be wrapped into `(−π, π]`.
    fn turns_modulo_2pi(&self, i: usize) -> bool;
    /// The tool pose `g_st` at `q` and the body Jacobian `∂V^b/∂q` (rows `(v, ω)`).
    fn pose_jacobian_body(&self, q: &Joints<T, N>) -> (Pose<T>, Jacobian<T, N>);
}

impl<T: Real, const N: usize> IkModel<T, N> for Chain<T, N> {
    #[inline(always)]
    fn coordinate_limits(&self) -> &[JointLimits<T>; N] {
        self.limits()
    }

    #[inline(always)]
    fn turns_modulo_2pi(&self, i: usize) -> bool {
        Chain::turns_modulo_2pi(self, i)
    }

    #[inline(always)]
    fn pose_jacobian_body(&self, q: &Joints<T, N>) -> (Pose<T>, Jacobian<T, N>) {
        Chain::pose_jacobian_body(self, q)
    }
}

/// Settings of [`solve_numeric`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct NumericConfig<T> {
    /// Iterations per start (each is one trial step: a forward pass with its Jacobian).
    pub max_iterations: u16,
    /// Converged when `‖p_d − p‖ ≤` this (metres)…
    pub position_tolerance: T,
    /// …and the rotation angle of `R⁻¹R_d` is `≤` this (radians).
    pub orientation_tolerance: T,
    /// Largest joint step per iteration (max-norm, rad or m).
    pub max_step: T,
    /// The first step's Levenberg–Marquardt damping `μ`, relative to the largest
    /// diagonal entry of `J_bᵀJ_b`.
    pub damping: T,
    /// Restarts after the seeds: each adds `max_iterations` to the budget.
    pub restarts: u8,
    /// Whether a start that stalls before its `max_iterations` leaves the rest of its
    /// iterations to further restarts (on by default). Off: exactly one start per seed
    /// and per restart, for a purely local polish of a known branch.
    pub restart_stalled: bool,
    /// Seed of the restarts' generator (deterministic; mixed with the target).
    pub rng_seed: u32,
}

impl<T: Real> Default for NumericConfig<T> {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            position_tolerance: lit(1e-9),
            orientation_tolerance: lit(1e-9),
            max_step: lit(0.5),
            damping: lit(1e-3),
            restarts: 0,
            restart_stalled: true,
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
    /// Iterations used, over all starts.
    pub iterations: u32,
    /// Whether both tolerances were met.
    pub converged: bool,
}

fn clamp_limits<T: Real, const N: usize, K: IkModel<T, N> + ?Sized>(
    chain: &K,
    q: &mut Joints<T, N>,
) {
    for (x, l) in q.iter_mut().zip(chain.coordinate_limits().iter()) {
        *x = (*x).max(l.lower).min(l.upper);
    }
}

fn wrap_within<T: Real, const N: usize, K: IkModel<T, N> + ?Sized>(
    chain: &K,
    q: &mut Joints<T, N>,
) {
    for (i, (x, l)) in q
        .iter_mut()
        .zip(chain.coordinate_limits().iter())
        .enumerate()
    {
        // Not a helical joint: its turn by 2π moves the tool.
        if chain.turns_modulo_2pi(i) {
            let w = crate::kinematics::wrap_angle(*x);
            if l.contains(w) {
                *x = w;
            }
        }
    }
}

/// The restarts' generator state for `target`: `seed` mixed with the bits of the
/// target's entries (FNV-1a over their `f64` images), never zero.
pub(crate) fn target_seed<'a, T: Real + 'a>(
    seed: u32,
    numbers: impl Iterator<Item = &'a T>,
) -> u32 {
    let mut h: u64 = 0xCBF2_9CE4_8422_2325 ^ u64::from(seed);
    for x in numbers {
        h ^= x.as_f64().to_bits();
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    let folded = (h ^ (h >> 32)) as u32;
    folded | 1
}

/// A joint's range for sampling: its limits, `[−π, π]` where unlimited, at most ±1e3.
fn sample_range<T: Real>(l: &JointLimits<T>) -> (T, T) {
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
    (lo, hi.min(lit::<T>(1e3)).max(lo))
}

/// How a restart is drawn.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Draw {
    /// Each joint uniform in its range.
    Uniform,
    /// Each joint with probability 1/3 each in the lowest or highest 5 % of its range,
    /// or anywhere: solutions near a limit, often several joints at once, have small
    /// basins that uniform restarts rarely hit.
    Edges,
    /// Within `r` of `around` (uniform per joint, clamped into the limits).
    Near,
}

fn draw<T: Real, const N: usize, K: IkModel<T, N> + ?Sized>(
    chain: &K,
    rng: &mut XorShift32,
    how: Draw,
    around: &Joints<T, N>,
    r: T,
) -> Joints<T, N> {
    let mut q = Joints::<T, N>::zeros();
    for ((x, l), c) in q
        .iter_mut()
        .zip(chain.coordinate_limits().iter())
        .zip(around.iter())
    {
        let (lo, hi) = sample_range(l);
        let u = rng.unit::<T>();
        *x = match how {
            Draw::Uniform => lo + (hi - lo) * u,
            Draw::Edges => {
                let band = lit::<T>(0.05);
                let pick = rng.unit::<T>() * lit::<T>(3.0);
                if pick < T::one() {
                    lo + (hi - lo) * band * u
                } else if pick < lit(2.0) {
                    hi - (hi - lo) * band * u
                } else {
                    lo + (hi - lo) * u
                }
            }
            Draw::Near => (*c + r * (u + u - T::one())).max(lo).min(hi),
        };
    }
    q
}

/// Numeric IK: the joint positions `θ` with `g_st(θ) = target` (tool to base) within
/// the joint limits, from each of `seeds` in turn and then pseudo-random restarts
/// within the limits (see the module docs), stopping at the first start that
/// converges. The budget is `(max(seeds, 1) + restarts) · max_iterations` iterations,
/// each start at most `max_iterations` of them. When no start converges, the best
/// configuration found is returned with `converged = false` and its residual. With no
/// seeds, the first start is the zero configuration (projected into the limits).
///
/// # Errors
/// [`IkError::NonFiniteTarget`], [`IkError::NonFiniteSeed`],
/// [`IkError::InvalidConfig`] (a tolerance, step or damping not positive and finite).
pub fn solve_numeric<T: Real, const N: usize>(
    chain: &Chain<T, N>,
    target: &Pose<T>,
    seeds: &[Joints<T, N>],
    cfg: &NumericConfig<T>,
) -> Result<NumericSolution<T, N>, IkError> {
    solve_numeric_on(chain, target, seeds, cfg)
}

/// [`solve_numeric`] on any [`IkModel`]: the same search in the model's `N`
/// coordinates (a [`CoupledChain`](crate::CoupledChain)'s independent coordinates,
/// within their limits).
///
/// # Errors
/// As [`solve_numeric`].
pub fn solve_numeric_on<T: Real, const N: usize, K: IkModel<T, N> + ?Sized>(
    chain: &K,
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
    check_config(seeds, cfg)?;
    let seed = target_seed(
        cfg.rng_seed,
        target.rotation.iter().chain(target.translation.iter()),
    );
    Ok(search(chain, &FullPose(target), seeds, cfg, seed))
}

/// The checks every numeric solve makes of its seeds and settings.
pub(crate) fn check_config<T: Real, const N: usize>(
    seeds: &[Joints<T, N>],
    cfg: &NumericConfig<T>,
) -> Result<(), IkError> {
    if seeds.iter().any(|s| !s.iter().all(|x| x.is_finite())) {
        return Err(IkError::NonFiniteSeed);
    }
    let pos = |x: T| x.is_finite() && x > T::zero();
    if !pos(cfg.position_tolerance)
        || !pos(cfg.orientation_tolerance)
        || !pos(cfg.max_step)
        || !pos(cfg.damping)
    {
        return Err(IkError::InvalidConfig);
    }
    Ok(())
}

/// What the Levenberg–Marquardt search drives to zero: a residual `e(θ)` (at most six
/// entries, the unused ones zero) with the Jacobian `J` of its linear model
/// `e(θ + Δθ) ≈ e(θ) − J Δθ`, and the convergence test.
pub(crate) trait Objective<T: Real, const N: usize> {
    /// The tool pose at `q`, the residual and its Jacobian.
    fn residual<K: IkModel<T, N> + ?Sized>(
        &self,
        chain: &K,
        q: &Joints<T, N>,
    ) -> (Pose<T>, Vector6<T>, Jacobian<T, N>);
    /// The position and orientation errors at `pose` (as the result reports them) and
    /// whether both meet the tolerances.
    fn errors(&self, pose: &Pose<T>, cfg: &NumericConfig<T>) -> (T, T, bool);
}

/// The full pose: the body twist error `log(g⁻¹ g_d)^∨` and the body Jacobian.
struct FullPose<'a, T: Real>(&'a Pose<T>);

impl<T: Real, const N: usize> Objective<T, N> for FullPose<'_, T> {
    #[inline(always)]
    fn residual<K: IkModel<T, N> + ?Sized>(
        &self,
        chain: &K,
        q: &Joints<T, N>,
    ) -> (Pose<T>, Vector6<T>, Jacobian<T, N>) {
        let (pose, jb) = chain.pose_jacobian_body(q);
        let e = *body_twist_error(&pose, self.0).as_vector();
        (pose, e, jb)
    }

    #[inline(always)]
    fn errors(&self, pose: &Pose<T>, cfg: &NumericConfig<T>) -> (T, T, bool) {
        let (p, o) = pose.error_to(self.0);
        (
            p,
            o,
            p <= cfg.position_tolerance && o <= cfg.orientation_tolerance,
        )
    }
}

/// The restarts around [`attempt`] (see the module docs), the inputs checked.
pub(crate) fn search<T: Real, const N: usize, K: IkModel<T, N> + ?Sized, O: Objective<T, N>>(
    chain: &K,
    obj: &O,
    seeds: &[Joints<T, N>],
    cfg: &NumericConfig<T>,
    rng_seed: u32,
) -> NumericSolution<T, N> {
    let mut rng = XorShift32::new(rng_seed);
    let per_start = u32::from(cfg.max_iterations);
    let starts = u32::try_from(seeds.len().max(1))
        .unwrap_or(u32::MAX)
        .saturating_add(u32::from(cfg.restarts));
    let budget = starts.saturating_mul(per_start);
    let mut best: Option<NumericSolution<T, N>> = None;
    let mut total: u32 = 0;
    let mut k: usize = 0;
    let mut restart: u32 = 0;
    loop {
        let mut q = match (seeds.get(k), &best) {
            (Some(s), _) => *s,
            (None, None) => Joints::zeros(),
            (None, Some(b)) => {
                // A cycle of four: within 0.3 rad and 0.6 rad of the best so far (a
                // warm seed's solution is close to it, often across a limit or a
                // singularity the start stalled at), edge-biased, uniform.
                restart += 1;
                let how = match restart % 4 {
                    1 | 2 => Draw::Near,
                    3 => Draw::Edges,
                    _ => Draw::Uniform,
                };
                let r = lit::<T>(0.3) * lit::<T>(f64::from(2 - restart % 2));
                draw(chain, &mut rng, how, &b.q, r)
            }
        };
        k += 1;
        clamp_limits(chain, &mut q);
        let allowed = per_start.min(budget.saturating_sub(total));
        let sol = attempt(chain, obj, q, cfg, allowed);
        total = total.saturating_add(sol.iterations);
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
        // A start that used no iteration (budget spent, or nothing left to try) ends
        // the search too.
        let out_of_starts = !cfg.restart_stalled && u32::try_from(k).map_or(true, |k| k >= starts);
        if sol.converged
            || total >= budget
            || out_of_starts
            || (sol.iterations == 0 && k >= seeds.len())
        {
            break;
        }
    }
    let mut out = best.unwrap_or(NumericSolution {
        q: Joints::zeros(),
        position_error: lit(f64::INFINITY),
        orientation_error: lit(f64::INFINITY),
        iterations: 0,
        converged: false,
    });
    out.iterations = total;
    wrap_within(chain, &mut out.q);
    out
}

/// `JᵀJ` (lower triangle) and `Jᵀe`.
fn normal_equations<T: Real, const N: usize>(
    j: &Jacobian<T, N>,
    e: &Vector6<T>,
) -> (Sq<T, N>, [T; N]) {
    let mut g: Sq<T, N> = [[T::zero(); N]; N];
    let mut b = [T::zero(); N];
    for (i, (row, bi)) in g.iter_mut().zip(b.iter_mut()).enumerate() {
        let ci = j.column(i);
        *bi = ci.dot(e);
        for (c, gij) in row.iter_mut().enumerate().take(i + 1) {
            *gij = ci.dot(&j.column(c));
        }
    }
    (g, b)
}

/// One start of the box-constrained Levenberg–Marquardt solve, at most `budget`
/// iterations.
fn attempt<T: Real, const N: usize, K: IkModel<T, N> + ?Sized, O: Objective<T, N>>(
    chain: &K,
    obj: &O,
    q0: Joints<T, N>,
    cfg: &NumericConfig<T>,
    budget: u32,
) -> NumericSolution<T, N> {
    let done = |g: &Pose<T>| obj.errors(g, cfg);
    let mut q = q0;
    let (pose, mut e, mut jb) = obj.residual(chain, &q);
    let mut merit = e.norm_squared();
    let (mut pe, mut oe, mut ok) = done(&pose);
    let (mut g, mut b) = normal_equations(&jb, &e);
    let scale = g
        .iter()
        .enumerate()
        .filter_map(|(i, r)| r.get(i))
        .fold(T::zero(), |m, d| m.max(*d));
    // A floor keeps H positive definite (a redundant arm's JᵀJ is singular).
    let floor = scale * T::default_epsilon() * lit(1e3) + lit(1e-30);
    let mut mu = (scale * cfg.damping).max(floor);
    let mut nu = lit::<T>(2.0);
    let mut poor: u8 = 0;
    let mut it: u32 = 0;
    let limits = chain.coordinate_limits();
    while !ok && it < budget && merit.is_finite() {
        it += 1;
        let mut lo = [T::zero(); N];
        let mut hi = [T::zero(); N];
        for i in 0..N {
            lo[i] = (limits[i].lower - q[i]).max(-cfg.max_step).min(T::zero());
            hi[i] = (limits[i].upper - q[i]).min(cfg.max_step).max(T::zero());
        }
        let Some(dq) = box_lsq(&g, &b, mu, &lo, &hi) else {
            mu *= nu;
            nu += nu;
            continue;
        };
        // Predicted decrease of ‖e‖²: ‖e‖² − ‖e − JΔθ‖² = 2bᵀΔθ − ΔθᵀJᵀJΔθ.
        let mut pred = T::zero();
        for i in 0..N {
            let mut gi = T::zero();
            for j in 0..N {
                let gij = if i >= j { g[i][j] } else { g[j][i] };
                gi += gij * dq[j];
            }
            pred += dq[i] * (b[i] + b[i] - gi);
        }
        if !is_positive(pred - merit * T::default_epsilon()) {
            // The model cannot reduce the error inside the box: a stationary point.
            break;
        }
        let mut qn = q + Joints::<T, N>::from(dq);
        clamp_limits(chain, &mut qn);
        let (pn, en, jn) = obj.residual(chain, &qn);
        let mn = en.norm_squared();
        if mn.is_finite() && mn < merit {
            let rho = (merit - mn) / pred;
            poor = if merit - mn < merit * lit(2e-2) {
                poor + 1
            } else {
                0
            };
            q = qn;
            jb = jn;
            e = en;
            merit = mn;
            (g, b) = normal_equations(&jb, &e);
            let t = rho + rho - T::one();
            mu *= (T::one() - t * t * t).max(lit(1.0 / 3.0));
            mu = mu.max(floor);
            nu = lit(2.0);
            (pe, oe, ok) = done(&pn);
        } else {
            poor += 1;
            mu *= nu;
            nu += nu;
        }
        if poor >= 5 || !mu.is_finite() {
            break;
        }
    }
    NumericSolution {
        q,
        position_error: pe,
        orientation_error: oe,
        iterations: it,
        converged: ok,
    }
}
