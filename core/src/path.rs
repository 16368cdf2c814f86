//! Straight-line Cartesian paths (the industrial `MoveL`).
//!
//! A [`LinePath`] from `g_0 = (R_0, p_0)` to `g_1 = (R_1, p_1)` is parameterised by
//! `s ∈ [0, 1]`:
//! - the tool origin moves on the segment, `p(s) = p_0 + s (p_1 − p_0)`;
//! - the orientation by slerp of the relative rotation,
//!   `R(s) = R_0 exp(s [φ]^)` with `φ = log(R_0ᵀ R_1)` (the shortest rotation; at
//!   exactly π either way is shortest and `so3::log`'s choice is taken).
//!
//! Both move on one time scaling `s(t)`: the path's rate [`LinePath::rate`] times `ṡ` is
//! the tool's velocity in base coordinates, `(ṗ, ω)` (Pinocchio's
//! LOCAL_WORLD_ALIGNED, as [`Kinematics::jacobian_world_aligned`](crate::Kinematics::jacobian_world_aligned)),
//! so joint velocities follow from that Jacobian. [`LinePath::scalar_limits`] turns
//! Cartesian speed, acceleration and jerk limits into limits on `s` so that both the
//! linear and the angular motion respect theirs.

use crate::pose::Pose;
use crate::scalar::{lit, Real, Vec3};
use crate::so3;
use crate::spatial::Twist;
use crate::trajectory::AxisLimits;

/// Cartesian limits of a straight-line move (tool origin: m/s, m/s², m/s³; rotation:
/// rad/s, rad/s², rad/s³).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CartesianLimits<T> {
    /// Tool-origin speed.
    pub linear_velocity: T,
    /// Tool-origin acceleration.
    pub linear_acceleration: T,
    /// Tool-origin jerk.
    pub linear_jerk: T,
    /// Angular speed.
    pub angular_velocity: T,
    /// Angular acceleration.
    pub angular_acceleration: T,
    /// Angular jerk.
    pub angular_jerk: T,
}

impl<T: Real> Default for CartesianLimits<T> {
    /// 0.25 m/s, 1 m/s², 10 m/s³; 1 rad/s, 4 rad/s², 40 rad/s³.
    fn default() -> Self {
        Self {
            linear_velocity: lit(0.25),
            linear_acceleration: lit(1.0),
            linear_jerk: lit(10.0),
            angular_velocity: lit(1.0),
            angular_acceleration: lit(4.0),
            angular_jerk: lit(40.0),
        }
    }
}

/// Why a path could not be made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum PathError {
    /// A pose entry is NaN or infinite.
    NonFinite,
    /// A Cartesian limit is not positive and finite.
    NonPositiveLimit,
    /// A speed or acceleration scale is outside `(0, 1]`.
    ScaleOutOfRange,
}

impl core::fmt::Display for PathError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "path pose has a non-finite entry",
            Self::NonPositiveLimit => "path limit is not positive and finite",
            Self::ScaleOutOfRange => "path speed or acceleration scale is outside (0, 1]",
        })
    }
}

impl core::error::Error for PathError {}

/// A straight line from one tool pose to another (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinePath<T: Real> {
    start: Pose<T>,
    end: Pose<T>,
    /// `p_1 − p_0` (base frame).
    dp: Vec3<T>,
    /// `φ = log(R_0ᵀ R_1)` (start tool frame).
    phi: Vec3<T>,
    /// `θ = ‖φ‖` and the unit axis `φ/θ` (zero when `θ = 0`).
    theta: T,
    axis: Vec3<T>,
}

impl<T: Real> LinePath<T> {
    /// The line from `start` to `end`.
    ///
    /// # Errors
    /// [`PathError::NonFinite`] for a non-finite pose entry.
    pub fn new(start: &Pose<T>, end: &Pose<T>) -> Result<Self, PathError> {
        let finite = |g: &Pose<T>| {
            g.rotation
                .iter()
                .chain(g.translation.iter())
                .all(|x| x.is_finite())
        };
        if !finite(start) || !finite(end) {
            return Err(PathError::NonFinite);
        }
        let phi = so3::log(&(start.rotation.transpose() * end.rotation));
        if !phi.iter().all(|x| x.is_finite()) {
            return Err(PathError::NonFinite);
        }
        let theta = phi.norm();
        let axis = if theta > T::zero() {
            phi / theta
        } else {
            Vec3::zeros()
        };
        Ok(Self {
            start: *start,
            end: *end,
            dp: end.translation - start.translation,
            phi,
            theta,
            axis,
        })
    }

    /// The path that stays at `g` (length and angle 0).
    #[must_use]
    pub fn at(g: &Pose<T>) -> Self {
        Self {
            start: *g,
            end: *g,
            dp: Vec3::zeros(),
            phi: Vec3::zeros(),
            theta: T::zero(),
            axis: Vec3::zeros(),
        }
    }

    /// The start pose `g_0`.
    #[must_use]
    pub fn start(&self) -> &Pose<T> {
        &self.start
    }

    /// The end pose `g_1`.
    #[must_use]
    pub fn end(&self) -> &Pose<T> {
        &self.end
    }

    /// `‖p_1 − p_0‖` (m).
    #[must_use]
    pub fn length(&self) -> T {
        self.dp.norm()
    }

    /// The rotation angle from `R_0` to `R_1` (rad, in `[0, π]`).
    #[must_use]
    pub fn angle(&self) -> T {
        self.theta
    }

    /// The pose at `s` (clamped to `[0, 1]`); exactly `g_0` at 0 and `g_1` at 1.
    #[must_use]
    pub fn pose(&self, s: T) -> Pose<T> {
        if s <= T::zero() {
            return self.start;
        }
        if s >= T::one() {
            return self.end;
        }
        // Rodrigues about the fixed unit axis with the crate's fast sine and cosine
        // (single precision stays single precision on an MCU).
        let rotation = if self.theta > T::zero() {
            self.start.rotation * so3::exp_unit(&self.axis, self.theta * s)
        } else {
            self.start.rotation
        };
        Pose::new(rotation, self.start.translation + self.dp * s)
    }

    /// `d/ds` of the pose at `s` as `(dp/ds, ω/ṡ)` in base coordinates: the tool-origin
    /// velocity and the angular velocity per unit `ṡ` (`(v, ω)`, LOCAL_WORLD_ALIGNED).
    #[must_use]
    pub fn rate(&self, s: T) -> Twist<T> {
        // R(s) φ = R_0 exp(sφ̂) φ = R_0 φ: the axis is fixed by its own rotation, so the
        // angular rate is constant in base coordinates too.
        let _ = s;
        let w = self.start.rotation * self.phi;
        Twist::new(self.dp.x, self.dp.y, self.dp.z, w.x, w.y, w.z)
    }

    /// Limits on `s` such that the tool origin keeps within the linear limits and the
    /// rotation within the angular ones, with speeds scaled by `speed` and
    /// accelerations by `accel` (each in `(0, 1]`; jerks are kept). A path that neither
    /// translates nor rotates gets infinite limits (which [`AxisLimits::validate`]
    /// refuses: such a path needs no profile).
    ///
    /// # Errors
    /// [`PathError::NonPositiveLimit`] for a limit that is not positive and finite,
    /// [`PathError::ScaleOutOfRange`] for a scale outside `(0, 1]`.
    pub fn scalar_limits(
        &self,
        limits: &CartesianLimits<T>,
        speed: T,
        accel: T,
    ) -> Result<AxisLimits<T>, PathError> {
        let all = [
            limits.linear_velocity,
            limits.linear_acceleration,
            limits.linear_jerk,
            limits.angular_velocity,
            limits.angular_acceleration,
            limits.angular_jerk,
        ];
        let positive = |x: T| x.is_finite() && x > T::zero();
        if !all.iter().all(|x| positive(*x)) {
            return Err(PathError::NonPositiveLimit);
        }
        if !(positive(speed) && positive(accel) && speed <= T::one() && accel <= T::one()) {
            return Err(PathError::ScaleOutOfRange);
        }
        let (len, ang) = (self.length(), self.angle());
        let inf = lit::<T>(f64::INFINITY);
        let per = |lim_lin: T, lim_ang: T| {
            let a = if len > T::zero() { lim_lin / len } else { inf };
            let b = if ang > T::zero() { lim_ang / ang } else { inf };
            a.min(b)
        };
        Ok(AxisLimits {
            velocity: per(limits.linear_velocity, limits.angular_velocity) * speed,
            acceleration: per(limits.linear_acceleration, limits.angular_acceleration) * accel,
            jerk: per(limits.linear_jerk, limits.angular_jerk),
        })
    }
}
