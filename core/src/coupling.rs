//! Coupled joints: a chain of `M` joints moved by `N ≤ M` independent coordinates,
//! each joint following one coordinate as `q_joint = k · x_coordinate + b` (URDF's
//! `<mimic joint=… multiplier=k offset=b>`: a gripper's second finger, a
//! parallelogram's passive joint).
//!
//! Words: the chain has **joints** (`M`, base to tool, what [`Chain`] moves); the model
//! has **coordinates** (`N`, the independent joints, in chain order). The map is linear
//! up to the offsets, `q = C x + b` with `C` the `M × N` matrix holding `k` at
//! (joint, its coordinate), so everything follows from the joint-space quantities:
//!
//! ```text
//!   J_x = J_q C                        (Jacobians; column of a coordinate += k · mimic column)
//!   M_x = Cᵀ M_q C                     (mass matrix)
//!   τ_x = Cᵀ τ_q(C x + b, C ẋ, C ẍ)     (inverse dynamics; C is constant: no Ċ term)
//!   g_x = Cᵀ g_q,   h_x = Cᵀ h_q
//! ```
//!
//! A coordinate's limits are the intersection, over every joint it drives, of that
//! joint's range mapped back, `(range − b) / k` (the bounds swapped for `k < 0`), and
//! of its rate limits divided by `|k|`.
//!
//! [`JointSource`] describes each joint as URDF does (independent, or a mimic of another
//! joint); [`Coupling::new`] resolves mimics of mimics to their root coordinate and
//! refuses cycles. [`CoupledChain`] is a chain with its coupling (FK, Jacobians, numeric
//! IK in the coordinates), [`CoupledDynamics`] the same for the dynamics. The slice
//! forms [`resolve`] and [`coordinate_limits_into`] serve a host whose joint count is
//! known only at run time. `no_std`, heap-free, fixed `M` and `N`.

use core::fmt;

use nalgebra::SMatrix;

use crate::chain::{Chain, JointLimits};
use crate::dynamics::{cholesky_solve, DynamicChain, DynamicsError, MassMatrix};
use crate::ik::numeric::{solve_numeric_on, IkModel};
use crate::ik::weighted::solve_weighted_on;
use crate::ik::{IkError, IkGoal, NumericConfig, NumericSolution};
use crate::kinematics::Kinematics;
use crate::pose::Pose;
use crate::scalar::{Jacobian, Joints, Real};
use crate::spatial::Wrench;

/// How one joint of a chain moves, as a URDF file describes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointSource<T> {
    /// An independent coordinate.
    Independent,
    /// `q = multiplier · q_leader + offset`, `leader` the zero-based index of another
    /// joint of the same chain (itself independent or a mimic).
    Mimic {
        /// The joint followed (zero-based chain index).
        leader: u8,
        /// `k`: finite, non-zero.
        multiplier: T,
        /// `b`: finite.
        offset: T,
    },
}

/// One joint as a function of the coordinates: `q = multiplier · x[coordinate] + offset`
/// (`1`, `0` for an independent joint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointDrive<T> {
    /// The coordinate that moves the joint (zero-based).
    pub coordinate: u8,
    /// `k`.
    pub multiplier: T,
    /// `b`.
    pub offset: T,
}

impl<T: Real> JointDrive<T> {
    /// The joint's position at coordinate value `x`.
    #[must_use]
    pub fn position(&self, x: T) -> T {
        self.multiplier * x + self.offset
    }
}

/// Why joint sources do not make a coupling, or joint limits no coordinate limits.
/// `joint` is the zero-based chain index of the mimic joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CouplingError {
    /// A mimic joint follows a joint index the chain does not have.
    LeaderOutOfRange {
        /// The mimic joint.
        joint: u8,
    },
    /// Following the leaders from this joint comes back to it (or to a joint already
    /// passed): no independent joint drives it.
    Cycle {
        /// The joint where the loop was found.
        joint: u8,
    },
    /// A mimic's multiplier or offset is NaN or infinite (or their product with the
    /// leaders' overflows).
    NonFinite {
        /// The mimic joint.
        joint: u8,
    },
    /// A mimic's multiplier is zero: the joint would be locked (make it a fixed joint).
    ZeroMultiplier {
        /// The mimic joint.
        joint: u8,
    },
    /// The number of independent joints is not the coupling's `N`.
    CoordinateCount {
        /// How many independent joints there are.
        found: u8,
    },
    /// The joint's range mapped onto its coordinate does not meet the other joints'
    /// ranges on it: no coordinate value keeps every joint within its limits.
    EmptyRange {
        /// The joint whose range closed the coordinate's range.
        joint: u8,
    },
    /// The slices given to [`resolve`] or [`coordinate_limits_into`] are not of matching
    /// lengths (at most 255 joints).
    Length,
}

impl fmt::Display for CouplingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::LeaderOutOfRange { joint } => {
                write!(f, "joint {joint} mimics a joint the chain does not have")
            }
            Self::Cycle { joint } => write!(
                f,
                "joint {joint}: its mimic leaders form a loop, no independent joint drives it"
            ),
            Self::NonFinite { joint } => {
                write!(f, "joint {joint}: mimic multiplier or offset is not finite")
            }
            Self::ZeroMultiplier { joint } => write!(
                f,
                "joint {joint}: mimic multiplier is 0 (a locked joint: make it fixed)"
            ),
            Self::CoordinateCount { found } => write!(
                f,
                "{found} independent joints for the coupling's coordinate count"
            ),
            Self::EmptyRange { joint } => write!(
                f,
                "joint {joint}: its limits leave its coordinate no value within every driven joint's limits"
            ),
            Self::Length => f.write_str("coupling slices of mismatched lengths"),
        }
    }
}

impl core::error::Error for CouplingError {}

/// Resolves `sources` (one per joint) into `drives` (same length): each mimic joint
/// follows the root coordinate of its leaders, with the multipliers multiplied and the
/// offsets carried (`q_a = k₁ q_b + b₁`, `q_b = k₂ x + b₂` ⇒ `q_a = k₁k₂ x + k₁b₂ + b₁`).
/// Coordinates are numbered in chain order of the independent joints. Returns the
/// number of coordinates.
///
/// # Errors
/// [`CouplingError::Length`] (`drives` not as long as `sources`, or more than 255),
/// [`CouplingError::LeaderOutOfRange`], [`CouplingError::NonFinite`],
/// [`CouplingError::ZeroMultiplier`], [`CouplingError::Cycle`].
pub fn resolve<T: Real>(
    sources: &[JointSource<T>],
    drives: &mut [JointDrive<T>],
) -> Result<usize, CouplingError> {
    let m = sources.len();
    if drives.len() != m || m > usize::from(u8::MAX) {
        return Err(CouplingError::Length);
    }
    for (j, s) in sources.iter().enumerate() {
        if let JointSource::Mimic {
            leader,
            multiplier,
            offset,
        } = *s
        {
            let joint = j as u8;
            if usize::from(leader) >= m {
                return Err(CouplingError::LeaderOutOfRange { joint });
            }
            if !(multiplier.is_finite() && offset.is_finite()) {
                return Err(CouplingError::NonFinite { joint });
            }
            if multiplier == T::zero() {
                return Err(CouplingError::ZeroMultiplier { joint });
            }
        }
    }
    // Coordinate of each independent joint, in chain order.
    let mut count: u8 = 0;
    for (s, d) in sources.iter().zip(drives.iter_mut()) {
        if matches!(s, JointSource::Independent) {
            *d = JointDrive {
                coordinate: count,
                multiplier: T::one(),
                offset: T::zero(),
            };
            count += 1;
        }
    }
    for j in 0..m {
        let (mut k, mut b) = (T::one(), T::zero());
        let mut at = j;
        let mut steps = 0;
        // A walk of more than m leaders has revisited a joint: a loop.
        while let JointSource::Mimic {
            leader,
            multiplier,
            offset,
        } = sources[at]
        {
            if steps >= m {
                return Err(CouplingError::Cycle { joint: j as u8 });
            }
            steps += 1;
            // q_j = k q_at + b, q_at = multiplier q_leader + offset.
            b += k * offset;
            k *= multiplier;
            at = usize::from(leader);
        }
        if steps > 0 {
            if !(k.is_finite() && b.is_finite()) {
                return Err(CouplingError::NonFinite { joint: j as u8 });
            }
            if k == T::zero() {
                return Err(CouplingError::ZeroMultiplier { joint: j as u8 });
            }
            drives[j] = JointDrive {
                coordinate: drives[at].coordinate,
                multiplier: k,
                offset: b,
            };
        }
    }
    Ok(usize::from(count))
}

/// The coordinates' limits (`out`, one per coordinate) from the joints' (`joints`, one
/// per drive): each coordinate starts unlimited and is narrowed by every joint it
/// drives — the position range to `(range − b) / k` (bounds swapped for `k < 0`), the
/// velocity, acceleration and jerk limits to the joint's over `|k|`.
///
/// # Errors
/// [`CouplingError::Length`] for `joints` not as long as `drives` or a drive's
/// coordinate outside `out`; [`CouplingError::EmptyRange`] naming the joint whose range
/// left its coordinate none.
pub fn coordinate_limits_into<T: Real>(
    drives: &[JointDrive<T>],
    joints: &[JointLimits<T>],
    out: &mut [JointLimits<T>],
) -> Result<(), CouplingError> {
    if drives.len() != joints.len() {
        return Err(CouplingError::Length);
    }
    out.fill(JointLimits::unlimited());
    for (j, (d, l)) in drives.iter().zip(joints).enumerate() {
        let c = out
            .get_mut(usize::from(d.coordinate))
            .ok_or(CouplingError::Length)?;
        let (k, b) = (d.multiplier, d.offset);
        let (lo, hi) = if d.multiplier == T::one() && d.offset == T::zero() {
            (l.lower, l.upper)
        } else if k > T::zero() {
            ((l.lower - b) / k, (l.upper - b) / k)
        } else {
            ((l.upper - b) / k, (l.lower - b) / k)
        };
        let ka = k.abs();
        c.lower = c.lower.max(lo);
        c.upper = c.upper.min(hi);
        c.velocity = c.velocity.min(l.velocity / ka);
        c.acceleration = c.acceleration.min(l.acceleration / ka);
        c.jerk = c.jerk.min(l.jerk / ka);
        if c.lower > c.upper {
            return Err(CouplingError::EmptyRange { joint: j as u8 });
        }
    }
    Ok(())
}

/// The coupling of `M` joints to `N` coordinates: a [`JointDrive`] per joint, and the
/// joint of each coordinate (its independent joint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coupling<T, const M: usize, const N: usize> {
    drives: [JointDrive<T>; M],
    coordinate_joints: [u8; N],
}

impl<T: Real, const M: usize, const N: usize> Coupling<T, M, N> {
    /// The coupling `sources` describe (see [`resolve`]).
    ///
    /// # Errors
    /// As [`resolve`]; [`CouplingError::CoordinateCount`] when the number of
    /// independent joints is not `N`.
    pub fn new(sources: &[JointSource<T>; M]) -> Result<Self, CouplingError> {
        let mut drives = [JointDrive {
            coordinate: 0,
            multiplier: T::one(),
            offset: T::zero(),
        }; M];
        let n = resolve(sources, &mut drives)?;
        if n != N {
            return Err(CouplingError::CoordinateCount { found: n as u8 });
        }
        let mut coordinate_joints = [0u8; N];
        let mut c = 0;
        for (j, s) in sources.iter().enumerate() {
            if matches!(s, JointSource::Independent) {
                coordinate_joints[c] = j as u8;
                c += 1;
            }
        }
        Ok(Self {
            drives,
            coordinate_joints,
        })
    }

    /// Each joint as a function of the coordinates.
    #[must_use]
    pub fn drives(&self) -> &[JointDrive<T>; M] {
        &self.drives
    }

    /// The chain index of each coordinate's independent joint.
    #[must_use]
    pub fn coordinate_joints(&self) -> &[u8; N] {
        &self.coordinate_joints
    }

    /// The joint positions at coordinates `x`: `q = C x + b`.
    #[must_use]
    pub fn joint_positions(&self, x: &Joints<T, N>) -> Joints<T, M> {
        Joints::from_fn(|j, _| {
            let d = &self.drives[j];
            d.position(x[usize::from(d.coordinate)])
        })
    }

    /// The joint rates (velocities or accelerations) at coordinate rates `ẋ`: `C ẋ`.
    #[must_use]
    pub fn joint_rates(&self, xd: &Joints<T, N>) -> Joints<T, M> {
        Joints::from_fn(|j, _| {
            let d = &self.drives[j];
            d.multiplier * xd[usize::from(d.coordinate)]
        })
    }

    /// Joint forces or torques mapped onto the coordinates: `Cᵀ τ` (the coordinates'
    /// generalised forces, by virtual work).
    #[must_use]
    pub fn coordinate_forces(&self, tau: &Joints<T, M>) -> Joints<T, N> {
        let mut out = Joints::<T, N>::zeros();
        for (d, t) in self.drives.iter().zip(tau.iter()) {
            out[usize::from(d.coordinate)] += d.multiplier * *t;
        }
        out
    }

    /// A joint-space Jacobian (any frame) in the coordinates: `J C`.
    #[must_use]
    pub fn coordinate_jacobian(&self, j: &Jacobian<T, M>) -> Jacobian<T, N> {
        let mut out = Jacobian::<T, N>::zeros();
        for (i, d) in self.drives.iter().enumerate() {
            let c = usize::from(d.coordinate);
            for r in 0..6 {
                out[(r, c)] += d.multiplier * j[(r, i)];
            }
        }
        out
    }

    /// The joint-space mass matrix in the coordinates: `Cᵀ M C`.
    #[must_use]
    pub fn coordinate_mass_matrix(&self, m: &MassMatrix<T, M>) -> MassMatrix<T, N> {
        let mut out = MassMatrix::<T, N>::zeros();
        for (i, di) in self.drives.iter().enumerate() {
            for (j, dj) in self.drives.iter().enumerate() {
                out[(usize::from(di.coordinate), usize::from(dj.coordinate))] +=
                    di.multiplier * dj.multiplier * m[(i, j)];
            }
        }
        out
    }

    /// The matrix `C` (`M × N`): `k` at (joint, its coordinate), zero elsewhere.
    #[must_use]
    pub fn matrix(&self) -> SMatrix<T, M, N> {
        let mut c = SMatrix::<T, M, N>::zeros();
        for (j, d) in self.drives.iter().enumerate() {
            c[(j, usize::from(d.coordinate))] = d.multiplier;
        }
        c
    }

    /// The coordinates' limits from the joints' (see [`coordinate_limits_into`]).
    ///
    /// # Errors
    /// [`CouplingError::EmptyRange`].
    pub fn coordinate_limits(
        &self,
        joints: &[JointLimits<T>; M],
    ) -> Result<[JointLimits<T>; N], CouplingError> {
        let mut out = [JointLimits::unlimited(); N];
        coordinate_limits_into(&self.drives, joints, &mut out)?;
        Ok(out)
    }
}

/// A [`Chain`] of `M` joints moved by `N` coordinates through a [`Coupling`]: the pose,
/// the Jacobians in the coordinates, and numeric IK within the coordinates' limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoupledChain<T: Real, const M: usize, const N: usize> {
    chain: Chain<T, M>,
    coupling: Coupling<T, M, N>,
    limits: [JointLimits<T>; N],
    wraps: [bool; N],
}

impl<T: Real, const M: usize, const N: usize> CoupledChain<T, M, N> {
    /// The chain with its coupling; the coordinates' limits from the chain's joint
    /// limits ([`Coupling::coordinate_limits`]).
    ///
    /// # Errors
    /// [`CouplingError::EmptyRange`].
    pub fn new(chain: Chain<T, M>, coupling: Coupling<T, M, N>) -> Result<Self, CouplingError> {
        let limits = coupling.coordinate_limits(chain.limits())?;
        let mut wraps = [true; N];
        for (j, d) in coupling.drives().iter().enumerate() {
            let k = d.multiplier;
            // A turn of the coordinate turns this joint by k turns: the same pose only
            // for a whole k.
            if !(chain.turns_modulo_2pi(j) && k == k.round()) {
                wraps[usize::from(d.coordinate)] = false;
            }
        }
        Ok(Self {
            chain,
            coupling,
            limits,
            wraps,
        })
    }

    /// The chain of all `M` joints.
    #[must_use]
    pub fn chain(&self) -> &Chain<T, M> {
        &self.chain
    }

    /// The coupling.
    #[must_use]
    pub fn coupling(&self) -> &Coupling<T, M, N> {
        &self.coupling
    }

    /// The coordinates' limits.
    #[must_use]
    pub fn limits(&self) -> &[JointLimits<T>; N] {
        &self.limits
    }

    /// The joint positions at coordinates `x`.
    #[must_use]
    pub fn joint_positions(&self, x: &Joints<T, N>) -> Joints<T, M> {
        self.coupling.joint_positions(x)
    }

    /// The tool pose `g_st` at coordinates `x`.
    #[must_use]
    pub fn fk(&self, x: &Joints<T, N>) -> Pose<T> {
        self.chain.fk(&self.joint_positions(x))
    }

    /// The pose and both Jacobians in the coordinates (`J^s C`, `J^b C`) at `x`.
    #[must_use]
    pub fn kinematics(&self, x: &Joints<T, N>) -> Kinematics<T, N> {
        let k = self.chain.kinematics(&self.joint_positions(x));
        Kinematics {
            pose: k.pose,
            jacobian_space: self.coupling.coordinate_jacobian(&k.jacobian_space),
            jacobian_body: self.coupling.coordinate_jacobian(&k.jacobian_body),
        }
    }

    /// The spatial Jacobian in the coordinates at `x`.
    #[must_use]
    pub fn jacobian_space(&self, x: &Joints<T, N>) -> Jacobian<T, N> {
        let q = self.joint_positions(x);
        self.coupling
            .coordinate_jacobian(&self.chain.jacobian_space(&q))
    }

    /// The body Jacobian in the coordinates at `x`.
    #[must_use]
    pub fn jacobian_body(&self, x: &Joints<T, N>) -> Jacobian<T, N> {
        let q = self.joint_positions(x);
        self.coupling
            .coordinate_jacobian(&self.chain.jacobian_body(&q))
    }

    /// Numeric IK of the whole pose in the coordinates ([`crate::solve_numeric`]'s
    /// search, within the coordinates' limits, so every joint stays within its own).
    ///
    /// # Errors
    /// As [`crate::solve_numeric`].
    pub fn solve_numeric(
        &self,
        target: &Pose<T>,
        seeds: &[Joints<T, N>],
        cfg: &NumericConfig<T>,
    ) -> Result<NumericSolution<T, N>, IkError> {
        solve_numeric_on(self, target, seeds, cfg)
    }

    /// Numeric IK of a partial goal in the coordinates ([`crate::solve_weighted`]).
    ///
    /// # Errors
    /// As [`crate::solve_weighted`].
    pub fn solve_weighted(
        &self,
        goal: &IkGoal<T>,
        seeds: &[Joints<T, N>],
        cfg: &NumericConfig<T>,
    ) -> Result<NumericSolution<T, N>, IkError> {
        solve_weighted_on(self, goal, seeds, cfg)
    }
}

impl<T: Real, const M: usize, const N: usize> IkModel<T, N> for CoupledChain<T, M, N> {
    fn coordinate_limits(&self) -> &[JointLimits<T>; N] {
        &self.limits
    }

    fn turns_modulo_2pi(&self, i: usize) -> bool {
        self.wraps.get(i).copied().unwrap_or(false)
    }

    fn pose_jacobian_body(&self, x: &Joints<T, N>) -> (Pose<T>, Jacobian<T, N>) {
        let (pose, jb) = self
            .chain
            .pose_jacobian_body(&self.coupling.joint_positions(x));
        (pose, self.coupling.coordinate_jacobian(&jb))
    }
}

/// A [`DynamicChain`] of `M` joints moved by `N` coordinates: the equations of motion
/// in the coordinates, `τ_x = M_x(x) ẍ + h_x(x, ẋ)` with `M_x = Cᵀ M_q C` and
/// `h_x = Cᵀ h_q` (see the [module docs](self)). `τ_x` is what the independent joints'
/// actuators must supply when the mimic joints are driven by the coupling (a gear, a
/// linkage) rather than by actuators of their own.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoupledDynamics<T: Real, const M: usize, const N: usize> {
    dynamics: DynamicChain<T, M>,
    coupling: Coupling<T, M, N>,
}

impl<T: Real, const M: usize, const N: usize> CoupledDynamics<T, M, N> {
    /// The dynamic model with its coupling.
    #[must_use]
    pub fn new(dynamics: DynamicChain<T, M>, coupling: Coupling<T, M, N>) -> Self {
        Self { dynamics, coupling }
    }

    /// The model of all `M` joints.
    #[must_use]
    pub fn dynamics(&self) -> &DynamicChain<T, M> {
        &self.dynamics
    }

    /// The coupling.
    #[must_use]
    pub fn coupling(&self) -> &Coupling<T, M, N> {
        &self.coupling
    }

    /// Inverse dynamics in the coordinates: `Cᵀ τ_q(C x + b, C ẋ, C ẍ, F_tip)`.
    #[must_use]
    pub fn inverse_dynamics(
        &self,
        x: &Joints<T, N>,
        xd: &Joints<T, N>,
        xdd: &Joints<T, N>,
        tip: Option<&Wrench<T>>,
    ) -> Joints<T, N> {
        let c = &self.coupling;
        let tau = self.dynamics.inverse_dynamics(
            &c.joint_positions(x),
            &c.joint_rates(xd),
            &c.joint_rates(xdd),
            tip,
        );
        c.coordinate_forces(&tau)
    }

    /// Gravity torques in the coordinates: `Cᵀ g_q(C x + b)`.
    #[must_use]
    pub fn gravity_torques(&self, x: &Joints<T, N>) -> Joints<T, N> {
        let c = &self.coupling;
        c.coordinate_forces(&self.dynamics.gravity_torques(&c.joint_positions(x)))
    }

    /// Coriolis and centrifugal torques in the coordinates: `Cᵀ C_q(q, C ẋ) C ẋ`.
    #[must_use]
    pub fn coriolis_torques(&self, x: &Joints<T, N>, xd: &Joints<T, N>) -> Joints<T, N> {
        let c = &self.coupling;
        let tau = self
            .dynamics
            .coriolis_torques(&c.joint_positions(x), &c.joint_rates(xd));
        c.coordinate_forces(&tau)
    }

    /// The mass matrix in the coordinates: `Cᵀ M_q(C x + b) C`; symmetric, positive
    /// definite when every coordinate moves some inertia.
    #[must_use]
    pub fn mass_matrix(&self, x: &Joints<T, N>) -> MassMatrix<T, N> {
        let c = &self.coupling;
        c.coordinate_mass_matrix(&self.dynamics.mass_matrix(&c.joint_positions(x)))
    }

    /// Forward dynamics in the coordinates: `ẍ = M_x⁻¹ (τ_x − h_x(x, ẋ) − Cᵀ J^bᵀ F_tip)`.
    ///
    /// # Errors
    /// [`DynamicsError::SingularMassMatrix`] when `M_x` is not numerically positive
    /// definite.
    pub fn forward_dynamics(
        &self,
        x: &Joints<T, N>,
        xd: &Joints<T, N>,
        tau: &Joints<T, N>,
        tip: Option<&Wrench<T>>,
    ) -> Result<Joints<T, N>, DynamicsError> {
        let bias = self.inverse_dynamics(x, xd, &Joints::zeros(), tip);
        let mut out = tau - bias;
        cholesky_solve(self.mass_matrix(x), &mut out)?;
        Ok(out)
    }
}
