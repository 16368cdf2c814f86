//! A serial chain of `N` one-degree-of-freedom joints as screw axes in the base frame at
//! the home configuration, the home pose `g_st(0)`, and per-joint limits.
//!
//! Chains are built either directly from space screws ([`Chain::new`]) or by walking the
//! links from base to tool with [`ChainBuilder`] (fixed transforms and joints about a
//! local axis), which is how DH tables and URDF files are converted.

use crate::error::ChainError;
use crate::pose::Pose;
use crate::scalar::{cast, lit, sqrt_eps, Real, Twist, Vec3};
use crate::twist;

/// The kind of a one-degree-of-freedom joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about an axis (`ω` unit; `v = −ω × q`, plus `hω` for a helical joint).
    Revolute,
    /// Translation along an axis (`ω = 0`, `v` unit).
    Prismatic,
}

/// Acceleration limit used where a model gives none (rad/s², or m/s² for prismatic
/// joints).
pub const DEFAULT_ACCELERATION: f64 = 10.0;
/// Jerk limit used where a model gives none (rad/s³, or m/s³).
pub const DEFAULT_JERK: f64 = 100.0;

/// Position, velocity, acceleration and jerk limits of one joint (radians or metres,
/// per second, per second², per second³).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits<T> {
    /// Lowest allowed position.
    pub lower: T,
    /// Highest allowed position.
    pub upper: T,
    /// Largest allowed speed (absolute value), > 0.
    pub velocity: T,
    /// Largest allowed acceleration (absolute value), > 0.
    pub acceleration: T,
    /// Largest allowed jerk (absolute value), > 0.
    pub jerk: T,
}

impl<T: Real> Limits<T> {
    /// No position limit, no velocity limit.
    #[must_use]
    pub fn unlimited() -> Self {
        let inf = lit::<T>(f64::INFINITY);
        Self {
            lower: -inf,
            upper: inf,
            velocity: inf,
            acceleration: inf,
            jerk: inf,
        }
    }

    /// Position and velocity limits with the default acceleration and jerk limits
    /// ([`DEFAULT_ACCELERATION`], [`DEFAULT_JERK`]).
    #[must_use]
    pub fn new(lower: T, upper: T, velocity: T) -> Self {
        Self {
            lower,
            upper,
            velocity,
            acceleration: lit(DEFAULT_ACCELERATION),
            jerk: lit(DEFAULT_JERK),
        }
    }

    /// True when `q` lies within `[lower, upper]`.
    #[must_use]
    pub fn contains(&self, q: T) -> bool {
        q >= self.lower && q <= self.upper
    }
}

impl<T: Real> Default for Limits<T> {
    fn default() -> Self {
        Self::unlimited()
    }
}

/// A serial chain with `N` joints: space screws `ξ_i = (v_i, ω_i)` at the home
/// configuration, home pose `g_st(0)`, and limits. Invariants (checked on construction):
/// finite values, unit revolute axes, prismatic screws `(unit v, 0)`, a rigid home pose,
/// ordered limits and positive velocity limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chain<T: Real, const N: usize> {
    pub(crate) kinds: [JointKind; N],
    pub(crate) space: [Twist<T>; N],
    pub(crate) body: [Twist<T>; N],
    /// Per joint, for the fast forward pass: the axis direction (ω, or v for prismatic),
    /// the point on the axis closest to the origin, and the pitch (ωᵀv; 0 if prismatic).
    pub(crate) axis: [Vec3<T>; N],
    pub(crate) point: [Vec3<T>; N],
    pub(crate) pitch: [T; N],
    pub(crate) home: Pose<T>,
    pub(crate) limits: [Limits<T>; N],
}

impl<T: Real, const N: usize> Chain<T, N> {
    /// A chain from space screws `(v, ω)` and the home pose `g_st(0)`, without limits.
    /// The kind of each joint follows from its screw (`ω ≠ 0`: revolute). Axes within
    /// `√ε` of unit length are renormalised.
    ///
    /// # Errors
    /// A [`ChainError`] naming the first invalid joint, or the home pose.
    pub fn new(screws: [Twist<T>; N], home: Pose<T>) -> Result<Self, ChainError> {
        let mut kinds = [JointKind::Revolute; N];
        let mut space = screws;
        let tol = lit::<T>(10.0) * sqrt_eps::<T>();
        for (i, xi) in space.iter_mut().enumerate() {
            let j = i as u8;
            if !xi.iter().all(|x| x.is_finite()) {
                return Err(ChainError::NonFinite { joint: Some(j) });
            }
            let w = twist::angular(xi);
            let v = twist::linear(xi);
            let wn = w.norm();
            if wn > tol {
                if (wn - T::one()).abs() > tol {
                    return Err(ChainError::AxisNotUnit { joint: j });
                }
                // Renormalise ω and keep the screw's line and pitch.
                let s = twist::Screw::from_twist(xi);
                *xi = twist::Screw {
                    magnitude: T::one(),
                    ..s
                }
                .to_twist();
            } else {
                let vn = v.norm();
                if (vn - T::one()).abs() > tol {
                    return Err(ChainError::BadPrismatic { joint: j });
                }
                *xi = twist::prismatic(&(v / vn));
                kinds[i] = JointKind::Prismatic;
            }
        }
        let home = Pose::try_new(home.rotation, home.translation).map_err(|e| match e {
            crate::error::PoseError::NonFinite => ChainError::NonFinite { joint: None },
            _ => ChainError::HomeNotRigid,
        })?;
        let inv = home.inverse();
        let body = space.map(|xi| inv.ad(&xi));
        let (mut axis, mut point, mut pitch) =
            ([Vec3::zeros(); N], [Vec3::zeros(); N], [T::zero(); N]);
        for i in 0..N {
            let (v, w) = (twist::linear(&space[i]), twist::angular(&space[i]));
            if kinds[i] == JointKind::Revolute {
                axis[i] = w;
                point[i] = w.cross(&v);
                pitch[i] = w.dot(&v);
            } else {
                axis[i] = v;
            }
        }
        Ok(Self {
            axis,
            point,
            pitch,
            kinds,
            space,
            body,
            home,
            limits: [Limits::unlimited(); N],
        })
    }

    /// The same chain with these joint limits.
    ///
    /// # Errors
    /// [`ChainError::NonFinite`] for a NaN bound, [`ChainError::LimitsOrder`] when
    /// `lower > upper`, [`ChainError::VelocityLimit`], [`ChainError::AccelerationLimit`]
    /// or [`ChainError::JerkLimit`] when that limit is not > 0.
    pub fn with_limits(mut self, limits: [Limits<T>; N]) -> Result<Self, ChainError> {
        for (i, l) in limits.iter().enumerate() {
            let j = i as u8;
            if [l.lower, l.upper, l.velocity, l.acceleration, l.jerk]
                .iter()
                .any(|x| x.partial_cmp(x).is_none())
            {
                return Err(ChainError::NonFinite { joint: Some(j) });
            }
            if l.lower > l.upper {
                return Err(ChainError::LimitsOrder { joint: j });
            }
            if l.velocity <= T::zero() {
                return Err(ChainError::VelocityLimit { joint: j });
            }
            if l.acceleration <= T::zero() {
                return Err(ChainError::AccelerationLimit { joint: j });
            }
            if l.jerk <= T::zero() {
                return Err(ChainError::JerkLimit { joint: j });
            }
        }
        self.limits = limits;
        Ok(self)
    }

    /// The number of joints, `N`.
    #[must_use]
    pub const fn dof(&self) -> usize {
        N
    }

    /// The space screws `ξ_i = (v_i, ω_i)` at the home configuration (base frame).
    #[must_use]
    pub fn space_screws(&self) -> &[Twist<T>; N] {
        &self.space
    }

    /// The body screws `B_i = Ad_{g_st(0)⁻¹} ξ_i` (tool frame at home), `(v, ω)`.
    #[must_use]
    pub fn body_screws(&self) -> &[Twist<T>; N] {
        &self.body
    }

    /// The home pose `g_st(0)` (tool to base).
    #[must_use]
    pub fn home(&self) -> &Pose<T> {
        &self.home
    }

    /// The joint kinds.
    #[must_use]
    pub fn kinds(&self) -> &[JointKind; N] {
        &self.kinds
    }

    /// The joint limits.
    #[must_use]
    pub fn limits(&self) -> &[Limits<T>; N] {
        &self.limits
    }

    /// The same chain in another precision (e.g. a host `f64` model for an `f32` MCU).
    #[must_use]
    pub fn cast<U: Real>(&self) -> Chain<U, N> {
        Chain {
            kinds: self.kinds,
            space: self.space.map(|x| x.map(cast)),
            body: self.body.map(|x| x.map(cast)),
            axis: self.axis.map(|x| x.map(cast)),
            point: self.point.map(|x| x.map(cast)),
            pitch: self.pitch.map(cast),
            home: self.home.cast(),
            limits: self.limits.map(|l| Limits {
                lower: cast(l.lower),
                upper: cast(l.upper),
                velocity: cast(l.velocity),
                acceleration: cast(l.acceleration),
                jerk: cast(l.jerk),
            }),
        }
    }
}

/// Builds a chain by walking from the base to the tool: fixed transforms and joints
/// that move about an axis given in the current link frame. Heap-free: the joints go
/// into a fixed array of `N`.
///
/// A joint added to the current frame `F` (base-to-link at the home configuration) gets
/// the space screw `Ad_F (0, a)` (revolute about `a` through the link origin) or
/// `Ad_F (a, 0)` (prismatic along `a`); the home pose is the final frame.
#[derive(Clone, Copy, Debug)]
pub struct ChainBuilder<T: Real, const N: usize> {
    frame: Pose<T>,
    screws: [Twist<T>; N],
    limits: [Limits<T>; N],
    count: usize,
    overflow: bool,
}

impl<T: Real, const N: usize> Default for ChainBuilder<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const N: usize> ChainBuilder<T, N> {
    /// An empty chain at the base frame.
    #[must_use]
    pub fn new() -> Self {
        Self {
            frame: Pose::identity(),
            screws: [Twist::zeros(); N],
            limits: [Limits::unlimited(); N],
            count: 0,
            overflow: false,
        }
    }

    /// Appends a fixed transform (child in the current frame's coordinates).
    pub fn fixed(&mut self, g: &Pose<T>) -> &mut Self {
        self.frame = self.frame.compose(g);
        self
    }

    /// Appends a joint of `kind` about/along the unit `axis` in the current frame, through
    /// its origin. Nothing moves at `q = 0`, so the frame stays where it is.
    pub fn joint(&mut self, kind: JointKind, axis: &Vec3<T>, limits: Limits<T>) -> &mut Self {
        let a = self.frame.transform_vector(axis);
        let screw = match kind {
            JointKind::Revolute => twist::revolute(&a, &self.frame.translation),
            JointKind::Prismatic => twist::prismatic(&a),
        };
        match (
            self.screws.get_mut(self.count),
            self.limits.get_mut(self.count),
        ) {
            (Some(s), Some(l)) => {
                *s = screw;
                *l = limits;
                self.count += 1;
            }
            _ => self.overflow = true,
        }
        self
    }

    /// The chain, with the current frame as home pose.
    ///
    /// # Errors
    /// [`ChainError::TooManyJoints`] / [`ChainError::TooFewJoints`] when the number of
    /// joints added is not `N`, or any validation error of [`Chain::new`] and
    /// [`Chain::with_limits`].
    pub fn build(&self) -> Result<Chain<T, N>, ChainError> {
        if self.overflow {
            return Err(ChainError::TooManyJoints);
        }
        if self.count != N {
            return Err(ChainError::TooFewJoints {
                found: self.count as u8,
            });
        }
        Chain::new(self.screws, self.frame)?.with_limits(self.limits)
    }
}
