//! A serial chain of `N` one-degree-of-freedom joints as screw axes in the base frame at
//! the home configuration, the home pose `g_st(0)`, and per-joint limits.
//!
//! Chains are built either directly from space screws ([`Chain::new`]) or by walking the
//! links from base to tool with [`ChainBuilder`] (fixed transforms and joints about a
//! local axis), which is how DH tables and URDF files are converted.
//!
//! One file, ~680 lines: the chain, the builder that makes it and the errors of both
//! share one set of invariants (unit axes, ordered limits), checked in one place.

use core::fmt;

use crate::pose::Pose;
use crate::scalar::{cast, lit, sqrt_eps, Mat3, Real, Vec3};
use crate::spatial::Twist;
use crate::twist;

/// The kind of a one-degree-of-freedom joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about an axis (`ω` unit; `v = −ω × q`, plus `hω` for a helical joint of
    /// pitch `h`, whose position is then not an angle modulo 2π: see
    /// [`Chain::turns_modulo_2pi`]).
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
pub struct JointLimits<T> {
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

impl<T: Real> JointLimits<T> {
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

impl<T: Real> Default for JointLimits<T> {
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
    /// The chain re-expressed for the fast forward pass: each joint moves about the z
    /// axis of its own frame (see [`LocalJoint`]); `base` is joint 0's frame at home,
    /// `tool` the home pose in the last joint's frame.
    pub(crate) local: [LocalJoint<T>; N],
    pub(crate) base: Pose<T>,
    pub(crate) tool: Pose<T>,
    /// `tool`'s rotation is the identity (to rounding at build, then exactly): the
    /// forward pass ends with a shift instead of a composition.
    pub(crate) tool_aligned: bool,
    pub(crate) home: Pose<T>,
    pub(crate) limits: [JointLimits<T>; N],
}

/// How far from the base a joint axis or the home position may lie (m): a revolute
/// screw's `‖v‖` and `‖p_st(0)‖` above it are refused ([`ChainError::OutOfReach`]).
pub const MAX_REACH: f64 = 100.0;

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
        for (i, (xi, kind)) in space.iter_mut().zip(kinds.iter_mut()).enumerate() {
            *kind = check_screw(i as u8, xi, tol)?;
        }
        let home = Pose::try_new(home.rotation, home.translation).map_err(|e| match e {
            crate::pose::PoseError::NonFinite => ChainError::NonFinite { joint: None },
            _ => ChainError::HomeNotRigid,
        })?;
        if home.translation.norm() > lit::<T>(MAX_REACH) {
            return Err(ChainError::OutOfReach { joint: None });
        }
        let inv = home.inverse();
        let body = space.map(|xi| inv.act(&xi));
        let (base, local, mut tool) = local_frames(&kinds, &space, &home);
        let tool_aligned =
            (tool.rotation - Mat3::identity()).amax() <= lit::<T>(16.0) * T::default_epsilon();
        if tool_aligned {
            tool.rotation = Mat3::identity();
        }
        Ok(Self {
            local,
            base,
            tool,
            tool_aligned,
            kinds,
            space,
            body,
            home,
            limits: [JointLimits::unlimited(); N],
        })
    }

    /// The same chain with these joint limits.
    ///
    /// # Errors
    /// [`ChainError::NonFinite`] for a NaN bound, [`ChainError::LimitsOrder`] when
    /// `lower > upper`, [`ChainError::VelocityLimit`], [`ChainError::AccelerationLimit`]
    /// or [`ChainError::JerkLimit`] when that limit is not > 0.
    pub fn with_limits(mut self, limits: [JointLimits<T>; N]) -> Result<Self, ChainError> {
        for (i, l) in limits.iter().enumerate() {
            check_limits(i as u8, l)?;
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

    /// Whether joint `i`'s position is an angle modulo 2π: a revolute joint of zero
    /// pitch. False for prismatic and helical joints (a helical joint's turn by 2π moves
    /// the tool by 2π times its pitch) and for `i ≥ N`.
    #[must_use]
    pub fn turns_modulo_2pi(&self, i: usize) -> bool {
        matches!(self.kinds.get(i), Some(JointKind::Revolute))
            && self.local.get(i).is_some_and(|l| l.pitch == T::zero())
    }

    /// The joint limits.
    #[must_use]
    pub fn limits(&self) -> &[JointLimits<T>; N] {
        &self.limits
    }

    /// The same chain in another precision (e.g. a host `f64` model for an `f32` MCU).
    #[must_use]
    pub fn cast<U: Real>(&self) -> Chain<U, N> {
        Chain {
            kinds: self.kinds,
            space: self.space.map(|x| x.cast()),
            body: self.body.map(|x| x.cast()),
            local: self.local.map(|j| j.cast()),
            base: self.base.cast(),
            tool: self.tool.cast(),
            tool_aligned: self.tool_aligned,
            home: self.home.cast(),
            limits: self.limits.map(|l| JointLimits {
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
    limits: [JointLimits<T>; N],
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
            limits: [JointLimits::unlimited(); N],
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
    pub fn joint(&mut self, kind: JointKind, axis: &Vec3<T>, limits: JointLimits<T>) -> &mut Self {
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

/// One joint of the chain in its own frame `F_i` (z along the joint axis, origin on
/// it): the joint moves its frame by `Rz(θ + offset)` (revolute; plus `Tz(pitch·θ)` if
/// helical) or by `Tz(θ)` after the fixed `Rz(offset)` (prismatic), and the next joint's
/// frame is reached by the fixed `T(shift) Rx(α)`. The frames are chosen at build time
/// (x along the common normal of consecutive axes, as in modified DH), so a joint costs
/// two plane rotations and one translation, without general 3×3 products.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LocalJoint<T> {
    /// True for a revolute or helical joint, false for a prismatic one.
    pub(crate) revolute: bool,
    /// Added to θ before its sine and cosine (revolute), or the fixed `Rz` angle
    /// (prismatic), whose sine and cosine the pass computes with the others'.
    pub(crate) offset: T,
    /// Translation per unit θ along z: the pitch (helical), 0 (revolute).
    pub(crate) pitch: T,
    /// To the next joint's frame: translation in this frame (after the joint's motion)…
    pub(crate) shift: Vec3<T>,
    /// …then `Rx(α)` as `(sin α, cos α)`; `(0, 1)` for the last joint…
    pub(crate) alpha_sc: (T, T),
    /// …with α's common values (0, ±π/2, π: a swap or sign change, no arithmetic)
    /// resolved here, at build time.
    pub(crate) turn: Turn,
}

/// The kind of the fixed `Rx(α)` between consecutive joint frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Turn {
    /// α = 0 (parallel axes).
    Zero,
    /// α = π/2.
    Quarter,
    /// α = −π/2.
    MinusQuarter,
    /// α = π (anti-parallel axes).
    Half,
    /// Any other angle.
    General,
}

/// Snaps `(sin α, cos α)` within a few ulp of 0, ±π/2 or π to the exact values.
fn classify_turn<T: Real>((s, c): (T, T)) -> ((T, T), Turn) {
    let tiny = lit::<T>(4.0) * T::default_epsilon();
    let (o, z) = (T::one(), T::zero());
    if s.abs() <= tiny {
        if c > z {
            ((z, o), Turn::Zero)
        } else {
            ((z, -o), Turn::Half)
        }
    } else if c.abs() <= tiny {
        if s > z {
            ((o, z), Turn::Quarter)
        } else {
            ((-o, z), Turn::MinusQuarter)
        }
    } else {
        ((s, c), Turn::General)
    }
}

impl<T: Real> LocalJoint<T> {
    fn cast<U: Real>(&self) -> LocalJoint<U> {
        LocalJoint {
            revolute: self.revolute,
            offset: cast(self.offset),
            pitch: cast(self.pitch),
            shift: self.shift.map(cast),
            alpha_sc: (cast(self.alpha_sc.0), cast(self.alpha_sc.1)),
            turn: self.turn,
        }
    }
}

/// A unit vector perpendicular to the unit `z`: `hint` made perpendicular if it is not
/// (nearly) parallel to `z`, else the coordinate axis least aligned with `z`, likewise.
fn perpendicular<T: Real>(z: &Vec3<T>, hint: &Vec3<T>) -> Vec3<T> {
    let half = lit::<T>(0.5);
    let h = hint - z * z.dot(hint);
    if h.norm() > half {
        return h.normalize();
    }
    let e = crate::so3::least_aligned_axis(z);
    (e - z * z.dot(&e)).normalize()
}

/// `(s, c)` scaled to unit length (both 0 → `(0, 1)`).
fn unit_sc<T: Real>(s: T, c: T) -> (T, T) {
    let n = (s * s + c * c).sqrt();
    if n > T::zero() {
        (s / n, c / n)
    } else {
        (T::zero(), T::one())
    }
}

/// Joint `j`'s screw validated (and its axis renormalised) in place, as
/// [`Chain::new`] documents; its kind. Out of line in an MCU image: the per-joint loop
/// unrolls to calls, not to N copies (chain construction is cold).
#[cfg_attr(target_os = "none", inline(never))]
fn check_screw<T: Real>(j: u8, xi: &mut Twist<T>, tol: T) -> Result<JointKind, ChainError> {
    if !xi.is_finite() {
        return Err(ChainError::NonFinite { joint: Some(j) });
    }
    let w = xi.angular();
    let v = xi.linear();
    let wn = w.norm();
    if wn > tol {
        if (wn - T::one()).abs() > tol {
            return Err(ChainError::AxisNotUnit { joint: j });
        }
        if v.norm() > lit::<T>(MAX_REACH) {
            return Err(ChainError::OutOfReach { joint: Some(j) });
        }
        // Renormalise ω and keep the screw's line and pitch.
        let s = twist::ScrewMotion::from_twist(xi);
        *xi = twist::ScrewMotion {
            magnitude: T::one(),
            ..s
        }
        .to_twist();
        Ok(JointKind::Revolute)
    } else {
        let vn = v.norm();
        if (vn - T::one()).abs() > tol {
            return Err(ChainError::BadPrismatic { joint: j });
        }
        *xi = twist::prismatic(&(v / vn));
        Ok(JointKind::Prismatic)
    }
}

/// Joint `j`'s limits checked as [`Chain::with_limits`] documents (out of line in an
/// MCU image, as [`check_screw`]).
#[cfg_attr(target_os = "none", inline(never))]
fn check_limits<T: Real>(j: u8, l: &JointLimits<T>) -> Result<(), ChainError> {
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
    Ok(())
}

/// The joint frames of [`LocalJoint`] from validated space screws and home pose:
/// `F_i` has z along joint `i`'s axis, origin the point of the axis nearest the previous
/// origin, and x along the common normal to the next axis (or, where consecutive axes
/// are parallel, the previous x). Returns `(F_0, joints, F_{N−1}⁻¹ g_st(0))`, with which
/// `e^{ξ̂₁θ₁}⋯e^{ξ̂ₙθₙ} g_st(0) = F_0 Z₀(θ₀) C₀ Z₁(θ₁) ⋯ Z_{N−1}(θ_{N−1}) tool`.
fn local_frames<T: Real, const N: usize>(
    kinds: &[JointKind; N],
    space: &[Twist<T>; N],
    home: &Pose<T>,
) -> (Pose<T>, [LocalJoint<T>; N], Pose<T>) {
    let dir = |i: usize| match kinds[i] {
        JointKind::Revolute => space[i].angular(),
        JointKind::Prismatic => space[i].linear(),
    };
    let mut local = [LocalJoint {
        revolute: true,
        offset: T::zero(),
        pitch: T::zero(),
        shift: Vec3::zeros(),
        alpha_sc: (T::zero(), T::one()),
        turn: Turn::Zero,
    }; N];
    // Joint i's frame at home, as (x, y, z, origin) in base coordinates.
    let frame = |z: Vec3<T>, o: Vec3<T>, x_hint: Vec3<T>, next: Option<Vec3<T>>| {
        let x = match next {
            Some(zn) => {
                let n = z.cross(&zn);
                let n = n - z * z.dot(&n);
                if n.norm() > T::default_epsilon() {
                    n.normalize()
                } else {
                    perpendicular(&z, &x_hint)
                }
            }
            None => perpendicular(&z, &x_hint),
        };
        (x, z.cross(&x), z, o)
    };
    let origin = |i: usize, prev: &Vec3<T>| match kinds[i] {
        JointKind::Revolute => {
            let (v, w) = (space[i].linear(), space[i].angular());
            let q = w.cross(&v);
            q + w * w.dot(&(prev - q))
        }
        JointKind::Prismatic => *prev,
    };
    if N == 0 {
        return (Pose::identity(), local, *home);
    }
    // The last joint's x: the tool's x where the tool's z is the last axis (a URDF
    // tool0, a DH flange), so that the tool's rotation in the last frame is the
    // identity and the forward pass ends with a shift ([`Chain::tool_aligned`]).
    let hz = home.rotation.column(2).into_owned();
    let last_hint = |x_hint: Vec3<T>| {
        if hz.dot(&dir(N - 1)) >= T::one() - lit::<T>(64.0) * T::default_epsilon() {
            home.rotation.column(0).into_owned()
        } else {
            x_hint
        }
    };
    let first_hint = if N == 1 {
        last_hint(Vec3::x())
    } else {
        Vec3::x()
    };
    let mut f = frame(
        dir(0),
        origin(0, &Vec3::zeros()),
        first_hint,
        (N > 1).then(|| dir(1)),
    );
    let base = Pose::new(Mat3::from_columns(&[f.0, f.1, f.2]), f.3);
    for i in 0..N {
        let (x, y, z, o) = f;
        let l = &mut local[i];
        if kinds[i] == JointKind::Revolute {
            let (v, w) = (space[i].linear(), space[i].angular());
            // A revolute joint's ωᵀv is rounding (≈1e-17): exactly 0, no shift per θ.
            let h = w.dot(&v);
            let tiny = lit::<T>(4.0) * T::default_epsilon() * (T::one() + v.norm());
            l.pitch = if h.abs() <= tiny { T::zero() } else { h };
        } else {
            l.revolute = false;
            l.pitch = T::one();
        }
        if i + 1 < N {
            let zn = dir(i + 1);
            let on = origin(i + 1, &o);
            let d = on - o;
            l.shift = Vec3::new(x.dot(&d), y.dot(&d), z.dot(&d));
            let ((sa, ca), turn) = classify_turn(unit_sc(-y.dot(&zn), z.dot(&zn)));
            l.alpha_sc = (sa, ca);
            l.turn = turn;
            // The frame after Rx(α): x stays, y' = c y + s z, z' = c z − s y (≈ zn).
            let yr = y * ca + z * sa;
            let zr = z * ca - y * sa;
            let next = (i + 2 < N).then(|| dir(i + 2));
            let hint = if i + 2 == N { last_hint(x) } else { x };
            let fx = frame(zr, on, hint, next);
            // Rz(φ) from (x, yr) to the next frame's x.
            let (sp, cp) = unit_sc(yr.dot(&fx.0), x.dot(&fx.0));
            let ln = &mut local[i + 1];
            ln.offset = sp.atan2(cp);
            // The next frame exactly as the pass will build it: (x, yr, zr) turned by φ.
            let xn = x * cp + yr * sp;
            let yn = yr * cp - x * sp;
            f = (xn, yn, zr, on);
        } else {
            let fi = Pose::new(Mat3::from_columns(&[x, y, z]), o);
            return (base, local, fi.inverse().compose(home));
        }
    }
    (base, local, *home)
}

/// Why a kinematic chain (screw axes, home pose, limits) is invalid. `joint` is the
/// zero-based joint index. Exhaustive on purpose: the wire protocol (the
/// `chasles-wire` crate) maps every variant to its own, so a new one cannot reach the
/// wire unnoticed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChainError {
    /// A screw, home-pose or limit entry is NaN (or an infinite screw/home entry).
    NonFinite {
        /// The joint, or `None` for the home pose.
        joint: Option<u8>,
    },
    /// A revolute joint's rotation axis is not of unit length.
    AxisNotUnit {
        /// The joint.
        joint: u8,
    },
    /// A prismatic joint has a rotational part, or its direction is not unit length.
    BadPrismatic {
        /// The joint.
        joint: u8,
    },
    /// The home pose's rotation is not a rotation matrix.
    HomeNotRigid,
    /// A joint's lower position limit is above its upper limit.
    LimitsOrder {
        /// The joint.
        joint: u8,
    },
    /// A joint's velocity limit is not positive.
    VelocityLimit {
        /// The joint.
        joint: u8,
    },
    /// More joints were added than the chain's fixed size `N`.
    TooManyJoints,
    /// A joint's acceleration limit is not positive.
    AccelerationLimit {
        /// The joint.
        joint: u8,
    },
    /// A joint's jerk limit is not positive.
    JerkLimit {
        /// The joint.
        joint: u8,
    },
    /// Fewer joints were added than the chain's fixed size `N`.
    TooFewJoints {
        /// How many were added.
        found: u8,
    },
    /// A joint axis (a revolute screw's moment `‖v‖`) or the home position lies farther
    /// than [`MAX_REACH`] from the base: no arm's geometry, and
    /// beyond it `f32` kinematics lose the precision the controller needs.
    OutOfReach {
        /// The joint, or `None` for the home pose.
        joint: Option<u8>,
    },
}

impl fmt::Display for ChainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::NonFinite { joint: Some(j) } => write!(f, "joint {j} has a non-finite value"),
            Self::NonFinite { joint: None } => f.write_str("home pose has a non-finite value"),
            Self::AxisNotUnit { joint } => {
                write!(f, "joint {joint}: rotation axis is not unit length")
            }
            Self::BadPrismatic { joint } => {
                write!(f, "joint {joint}: prismatic screw must be (unit v, 0)")
            }
            Self::HomeNotRigid => f.write_str("home pose rotation is not a rotation matrix"),
            Self::LimitsOrder { joint } => {
                write!(f, "joint {joint}: lower limit above upper limit")
            }
            Self::VelocityLimit { joint } => {
                write!(f, "joint {joint}: velocity limit must be positive")
            }
            Self::AccelerationLimit { joint } => {
                write!(f, "joint {joint}: acceleration limit must be positive")
            }
            Self::JerkLimit { joint } => write!(f, "joint {joint}: jerk limit must be positive"),
            Self::TooManyJoints => f.write_str("more joints than the chain's size"),
            Self::TooFewJoints { found } => write!(f, "only {found} joints for the chain's size"),
            Self::OutOfReach { joint: Some(j) } => {
                write!(f, "joint {j}'s axis lies farther than 100 m from the base")
            }
            Self::OutOfReach { joint: None } => {
                f.write_str("the home position lies farther than 100 m from the base")
            }
        }
    }
}

impl core::error::Error for ChainError {}
