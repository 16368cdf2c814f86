//! Jerk-limited trajectories: every motion the controller commands is one a real arm
//! can follow.
//!
//! ```text
//!   AxisLimits, AxisState ── profile (1-D, time-optimal, any start state → target at rest)
//!                              ├── sync      (N joints, one common duration)
//!                              ├── velocity  (jog / ramped stop, one period at a time)
//!                              ├── braking   (speed cap toward a position limit)
//!                              └── clock     (the time into a move, tick by tick, no drift)
//! ```
//!
//! # The profile family
//!
//! A 1-D move from `(p₀, v₀, a₀)` to `target` at rest is bang-bang in jerk (`±j_max`
//! or 0) and has at most seven phases. It is parameterised by its **peak velocity**
//! `v_p ∈ [−v_max, v_max]`, the velocity at which the acceleration passes through zero:
//!
//! 1. the time-optimal jerk-limited velocity change `(v₀, a₀) → (v_p, 0)` (at most three
//!    phases: ramp the acceleration toward `±a_max`, hold it, ramp it back to zero;
//!    an `|a₀| > a_max` is first ramped back into the limit, a `|v₀| > v_max` is braked
//!    down to `v_p`);
//! 2. a cruise at `v_p` for `t_c ≥ 0`;
//! 3. the velocity change `(v_p, 0) → (0, 0)`.
//!
//! The displacement `D(v_p)` of phases 1 and 3 is continuous but not monotone near the
//! velocity `v₀ + a₀|a₀|/(2j)` reached by ramping `a` straight to zero (a cusp: there
//! the profile switches between Ruckig's UDDU and UDUD shapes), nor where both changes
//! push the same way. The `v_p` range is cut at every shape change (the cusp, where
//! the first change starts holding `±a_max`, `0`, `±a_max²/j`); on each piece `D` and
//! the duration `T₁₃` of phases 1 and 3 are polynomials in one variable (`v_p`, or the
//! peak acceleration of a triangular change), so `D(v_p) = d` is a polynomial of degree
//! ≤ 4 there — ≤ 6 where both changes are triangles, on their conic rationally
//! parametrised — solved in closed form up to degree 2 and, above, by isolating each
//! root between the roots of the derivative and a bracketed Newton iteration
//! (`shapes.rs`, `roots.rs`). The minimum-time move is the fastest of every root (no
//! cruise) and the cruise at `±v_max` where it fits; the chosen root is polished by a
//! secant step on the exact ramps. From rest this is the textbook 7-phase S-curve,
//! exact.
//!
//! A longer duration `T` (time synchronisation) lowers the peak velocity: `T(v_p) =
//! T₁₃(v_p) + (d − D(v_p))/v_p`, i.e. `v_p·(T₁₃ − T) − (D − d) = 0` with a cruise
//! `T − T₁₃ ≥ 0`, is again one polynomial per piece (same degrees). Near `v_p = 0`
//! the duration grows without bound, so every `T` past the nearest root `r₀` is
//! reachable between `0` and `r₀`: the piece where it is crossed is found from exact
//! durations at the breakpoints, and solved by one bracketed Newton solve (a shorter
//! `T` searches the other pieces, the smallest `|v_p|` kept). The non-monotone `D` can leave **blocked intervals** of
//! durations between the minimum and that root (Ruckig's too). [`JointTrajectory`]
//! then moves the common duration to the next candidate duration that every joint can
//! meet; no limit is ever exceeded.
//!
//! A root is only a candidate: the one a plan uses is polished on the exact ramps and
//! **verified** (its phases, integrated from the start state, reach `(v_p, 0)`, then
//! the target at rest; `|v_p| ≤ v_max`, cruise ≥ 0), and each built profile is
//! checked to land. With no verified candidate the plan falls back on the
//! peak-velocity scan the shapes replaced (`scan.rs`), kept as the reference.
//!
//! Iteration counts are bounded everywhere (at most seven pieces, 40 Newton steps per
//! monotone stretch, the scan's fixed grid); nothing allocates or panics.
//!
//! Sampling evaluates a stored cubic (no re-solve).
//!
//! # Example
//!
//! ```
//! use chasles_core::trajectory::{velocity_step, AxisLimits, AxisState, JointTrajectory, Profile};
//!
//! // v = a = j = 1 over 10: 1 s jerk ramps, cruise 8 s, T = 12 s (the textbook case).
//! let l = AxisLimits::<f64>::new(1.0, 1.0, 1.0)?;
//! let p = Profile::plan(AxisState::at_rest(0.0), 10.0, &l)?;
//! assert!((p.duration() - 12.0).abs() < 1e-12);
//! // Preempted at 3 s toward 2.0: the new move starts from the sampled state.
//! let mid = p.sample(3.0).state();
//! let q = Profile::plan(mid, 2.0, &l)?;
//! assert_eq!(q.sample(0.0).state(), mid);
//! let end = q.sample(q.duration());
//! assert_eq!((end.state(), end.jerk), (AxisState::at_rest(2.0), 0.0));
//! // Two joints on one clock: the short move is stretched to the long one's 12 s.
//! let both = JointTrajectory::plan(
//!     &[AxisState::at_rest(0.0); 2],
//!     &[10.0, 1.0],
//!     &[l; 2],
//! )?;
//! assert_eq!(both.profiles()[1].duration(), both.duration());
//! // A ramped stop, one 1 ms period at a time: |Δa| ≤ j·dt.
//! let s = velocity_step(AxisState::new(0.0, 1.0, 0.0), 0.0, &l, 1e-3);
//! assert!((s.acceleration + 1e-3).abs() < 1e-12);
//! # Ok::<(), chasles_core::trajectory::TrajectoryError>(())
//! ```
//!
//! # Cost
//!
//! The Cortex-M4F's instruction counts of a 6-joint sample and a synchronised plan are
//! in `docs/performance.md` (generated by `cargo xtask performance`); host timings come
//! from `cargo bench -p chasles-bench --bench trajectory`, which asserts none.
//!
//! A plan solves each joint's shapes once for its minimum time and keeps the roots and
//! the pieces (their bounds and one byte of shape each: a few words per joint), then
//! once per round of the common-duration search. Only the minimum time of the joint that sets the common duration is
//! polished and verified (the others need only meet it; their profiles for it are
//! verified when solved). [`JointTrajectory::replan`] plans into an existing
//! trajectory by the same code, building each profile once straight into it, and
//! leaves it unchanged on an error (restored from a copy kept first: one copy costs
//! less than building every profile twice, once to check it): what a controller
//! re-planning the reference it follows uses. Placeholders (the planning state of each
//! joint, the profiles a plan builds into) hold a run-time value, written by stores,
//! where zeros would be cleared word by word by a call.

#![deny(
    clippy::indexing_slicing,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic
)]

mod braking;
mod joint_trajectory;
mod move_time;
mod profile;
mod roots;
mod scan;
mod shapes;
mod velocity;

use core::fmt;

use crate::chain::JointLimits;
use crate::scalar::Real;

pub use braking::{braking_speed, braking_speed_decelerating, stopping_distance};
pub use joint_trajectory::JointTrajectory;
pub use move_time::MoveTime;
pub use profile::Profile;
pub use velocity::velocity_step;

/// Kinematic limits of one axis (a joint, or a path parameter). Each must be finite
/// and positive: check with [`AxisLimits::new`] or [`AxisLimits::validate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisLimits<T> {
    /// Maximum speed `|v|` (rad/s or m/s).
    pub velocity: T,
    /// Maximum `|a|` (rad/s² or m/s²).
    pub acceleration: T,
    /// Maximum `|jerk|` (rad/s³ or m/s³).
    pub jerk: T,
}

/// A joint's velocity, acceleration and jerk limits, as a trajectory's (its position
/// limits are the planner's concern, not the profile's).
impl<T: Copy> From<&JointLimits<T>> for AxisLimits<T> {
    fn from(l: &JointLimits<T>) -> Self {
        Self {
            velocity: l.velocity,
            acceleration: l.acceleration,
            jerk: l.jerk,
        }
    }
}

impl<T: Real> AxisLimits<T> {
    /// Validated limits.
    ///
    /// # Errors
    /// [`TrajectoryError::NonFinite`] or [`TrajectoryError::NonPositiveLimit`].
    pub fn new(velocity: T, acceleration: T, jerk: T) -> Result<Self, TrajectoryError> {
        let l = Self {
            velocity,
            acceleration,
            jerk,
        };
        l.validate()?;
        Ok(l)
    }

    /// Checks that every limit is finite and positive.
    ///
    /// # Errors
    /// [`TrajectoryError::NonFinite`] or [`TrajectoryError::NonPositiveLimit`].
    pub fn validate(&self) -> Result<(), TrajectoryError> {
        for x in [self.velocity, self.acceleration, self.jerk] {
            if !x.is_finite() {
                return Err(TrajectoryError::NonFinite);
            }
            if x <= T::zero() {
                return Err(TrajectoryError::NonPositiveLimit);
            }
        }
        Ok(())
    }

    /// The limits scaled for a slower move: velocity by `speed`, acceleration by
    /// `accel`, and jerk by `accel` too, so the acceleration ramp time
    /// `acceleration / jerk` is kept.
    ///
    /// # Errors
    /// [`TrajectoryError::NonFinite`] for a NaN/infinite fraction,
    /// [`TrajectoryError::ScaleOutOfRange`] for a fraction outside `(0, 1]`, and the
    /// errors of [`AxisLimits::validate`].
    pub fn scaled(&self, speed: T, accel: T) -> Result<Self, TrajectoryError> {
        for f in [speed, accel] {
            if !f.is_finite() {
                return Err(TrajectoryError::NonFinite);
            }
            if f <= T::zero() || f > T::one() {
                return Err(TrajectoryError::ScaleOutOfRange);
            }
        }
        self.validate()?;
        let l = Self {
            velocity: self.velocity * speed,
            acceleration: self.acceleration * accel,
            jerk: self.jerk * accel,
        };
        // Subnormal products could round to zero.
        l.validate()?;
        Ok(l)
    }
}

/// Position, velocity and acceleration of one axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisState<T> {
    /// Position (rad or m).
    pub position: T,
    /// Velocity.
    pub velocity: T,
    /// Acceleration.
    pub acceleration: T,
}

impl<T: Real> AxisState<T> {
    /// A state from its parts.
    #[must_use]
    pub fn new(position: T, velocity: T, acceleration: T) -> Self {
        Self {
            position,
            velocity,
            acceleration,
        }
    }

    /// At rest at `position`.
    #[must_use]
    pub fn at_rest(position: T) -> Self {
        Self::new(position, T::zero(), T::zero())
    }

    /// Whether all three entries are finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.position.is_finite() && self.velocity.is_finite() && self.acceleration.is_finite()
    }

    /// The state after `dt` at constant `jerk` (exact cubic).
    #[must_use]
    pub fn advance(&self, jerk: T, dt: T) -> Self {
        let half = crate::scalar::lit::<T>(0.5);
        let sixth = crate::scalar::lit::<T>(1.0 / 6.0);
        Self {
            position: self.position
                + dt * (self.velocity + dt * (self.acceleration * half + dt * jerk * sixth)),
            velocity: self.velocity + dt * (self.acceleration + dt * jerk * half),
            acceleration: self.acceleration + dt * jerk,
        }
    }
}

/// One axis of a trajectory at an instant: its state and the jerk it is under there
/// ([`Profile::sample`], [`JointTrajectory::sample`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample<T> {
    /// Position (rad or m).
    pub position: T,
    /// Velocity.
    pub velocity: T,
    /// Acceleration.
    pub acceleration: T,
    /// Jerk (the current phase's; zero at rest after the end).
    pub jerk: T,
}

impl<T: Copy> Sample<T> {
    /// A sample from a state and a jerk.
    #[must_use]
    pub fn new(state: AxisState<T>, jerk: T) -> Self {
        Self {
            position: state.position,
            velocity: state.velocity,
            acceleration: state.acceleration,
            jerk,
        }
    }

    /// The position, velocity and acceleration, without the jerk.
    #[must_use]
    pub fn state(&self) -> AxisState<T> {
        AxisState {
            position: self.position,
            velocity: self.velocity,
            acceleration: self.acceleration,
        }
    }
}

impl<T: Copy> From<Sample<T>> for AxisState<T> {
    fn from(s: Sample<T>) -> Self {
        s.state()
    }
}

/// Why a trajectory cannot be planned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// A start state, target, limit, duration or scale is NaN or infinite.
    NonFinite,
    /// A velocity, acceleration or jerk limit is zero or negative.
    NonPositiveLimit,
    /// A speed or acceleration fraction is outside `(0, 1]`.
    ScaleOutOfRange,
    /// The requested duration is shorter than the minimum time of the move.
    DurationTooShort,
    /// The requested duration lies in a blocked interval: the axis can finish earlier
    /// and later, but not then.
    DurationBlocked,
    /// The numbers are so large that the profile overflows.
    Overflow,
}

impl fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "trajectory input is not finite",
            Self::NonPositiveLimit => "velocity, acceleration and jerk limits must be positive",
            Self::ScaleOutOfRange => "speed and acceleration fractions must be in (0, 1]",
            Self::DurationTooShort => "requested duration is below the minimum time",
            Self::DurationBlocked => "requested duration is in a blocked interval",
            Self::Overflow => "trajectory computation overflowed",
        })
    }
}

impl core::error::Error for TrajectoryError {}
