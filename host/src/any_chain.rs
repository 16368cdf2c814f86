//! A chain whose joint count is known only at run time.
//!
//! The core's [`Chain<T, N>`] fixes `N` at compile time (no heap on the MCU). A URDF
//! file decides `N` when it is read, so the host wraps the supported sizes in one enum,
//! [`AnyChain`], and the [`with_chain!`](crate::with_chain) macro runs the same generic
//! code on whichever size is inside — one copy of each algorithm, monomorphised eight
//! times, instead of eight hand-written copies.
//!
//! ```
//! use chasles_core::{Chain, Pose, Vec3, twist};
//! use chasles_host::{with_chain, AnyChain};
//!
//! let z = Vec3::z();
//! let chain = Chain::<f64, 2>::new(
//!     [twist::revolute(&z, &Vec3::zeros()), twist::revolute(&z, &Vec3::x())],
//!     Pose::from_translation(Vec3::new(2.0, 0.0, 0.0)),
//! )?;
//! let any = AnyChain::from(chain);
//! // Inside the macro `c` is a `&Chain<f64, N>` for the N that `any` holds.
//! let home_x = with_chain!(&any, c => c.home().translation.x);
//! assert_eq!(any.dof(), 2);
//! assert_eq!(home_x, 2.0);
//! # Ok::<(), chasles_core::ChainError>(())
//! ```

use chasles_core::ik::Family;
use chasles_core::{
    AnalyticIk, Chain, ChainBuilder, ChainError, JointKind, JointLimits, Pose, Vec3,
};

/// The largest joint count [`AnyChain`] supports: the count a wire message carries.
pub use chasles_wire::MAX_JOINTS;

/// A `Chain<f64, N>` for any `N` in `1..=`[`MAX_JOINTS`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(missing_docs)]
// Variant `Ck` holds a k-joint chain.
// Variants grow by ~200 B a joint by design; one per loaded arm, and boxing would cost
// the `Copy` the offline commands rely on.
#[allow(clippy::large_enum_variant)]
pub enum AnyChain {
    C1(Chain<f64, 1>),
    C2(Chain<f64, 2>),
    C3(Chain<f64, 3>),
    C4(Chain<f64, 4>),
    C5(Chain<f64, 5>),
    C6(Chain<f64, 6>),
    C7(Chain<f64, 7>),
    C8(Chain<f64, 8>),
}

/// Runs an expression on the `Chain<f64, N>` inside an [`AnyChain`], whatever `N` is.
///
/// `with_chain!(expr, c => body)`: `expr` is an `AnyChain` or a reference to one; `c` is
/// bound to the chain (by value or by reference, following `expr`) and `body` is
/// compiled once per supported `N`, so it may call functions generic over
/// `const N: usize`. Every arm must produce the same type.
#[macro_export]
macro_rules! with_chain {
    ($any:expr, $c:ident => $body:expr) => {
        match $any {
            $crate::AnyChain::C1($c) => $body,
            $crate::AnyChain::C2($c) => $body,
            $crate::AnyChain::C3($c) => $body,
            $crate::AnyChain::C4($c) => $body,
            $crate::AnyChain::C5($c) => $body,
            $crate::AnyChain::C6($c) => $body,
            $crate::AnyChain::C7($c) => $body,
            $crate::AnyChain::C8($c) => $body,
        }
    };
}

macro_rules! impl_from_chain {
    ($($n:literal => $v:ident),*) => {$(
        impl From<Chain<f64, $n>> for AnyChain {
            fn from(c: Chain<f64, $n>) -> Self {
                Self::$v(c)
            }
        }
    )*};
}
impl_from_chain!(1 => C1, 2 => C2, 3 => C3, 4 => C4, 5 => C5, 6 => C6, 7 => C7, 8 => C8);

/// One step of a walk from the base to the tool, as [`ChainBuilder`] takes them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step {
    /// A fixed transform, child in the current frame's coordinates.
    Fixed(Pose<f64>),
    /// A joint about/along the unit `axis` in the current frame, through its origin.
    Joint {
        /// Revolute or prismatic.
        kind: JointKind,
        /// Unit axis in the current frame.
        axis: Vec3<f64>,
        /// Position and velocity limits.
        limits: JointLimits<f64>,
    },
}

/// Why a list of [`Step`]s does not make an [`AnyChain`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// The walk has no joint.
    #[error("the chain has no movable joint")]
    NoJoints,
    /// The walk has more joints than [`MAX_JOINTS`].
    #[error("the chain has {found} movable joints, more than the {MAX_JOINTS} supported")]
    TooManyJoints {
        /// How many joints the walk has.
        found: usize,
    },
    /// The core rejected the screws or limits.
    #[error(transparent)]
    Chain(#[from] ChainError),
}

fn build<const N: usize>(steps: &[Step]) -> Result<Chain<f64, N>, ChainError> {
    let mut b = ChainBuilder::<f64, N>::new();
    for step in steps {
        match step {
            Step::Fixed(g) => b.fixed(g),
            Step::Joint { kind, axis, limits } => b.joint(*kind, axis, *limits),
        };
    }
    b.build()
}

impl AnyChain {
    /// Walks `steps` with a [`ChainBuilder`] of the size their joint count calls for.
    ///
    /// # Errors
    /// [`BuildError::NoJoints`], [`BuildError::TooManyJoints`], or the core's
    /// [`ChainError`] for an invalid axis, pose or limit.
    pub fn from_steps(steps: &[Step]) -> Result<Self, BuildError> {
        let n = steps
            .iter()
            .filter(|s| matches!(s, Step::Joint { .. }))
            .count();
        Ok(match n {
            0 => return Err(BuildError::NoJoints),
            1 => Self::C1(build(steps)?),
            2 => Self::C2(build(steps)?),
            3 => Self::C3(build(steps)?),
            4 => Self::C4(build(steps)?),
            5 => Self::C5(build(steps)?),
            6 => Self::C6(build(steps)?),
            7 => Self::C7(build(steps)?),
            8 => Self::C8(build(steps)?),
            found => return Err(BuildError::TooManyJoints { found }),
        })
    }

    /// The number of joints.
    #[must_use]
    pub fn dof(&self) -> usize {
        with_chain!(self, c => c.dof())
    }

    /// The joint kinds, base to tool.
    #[must_use]
    pub fn kinds(&self) -> &[JointKind] {
        with_chain!(self, c => c.kinds().as_slice())
    }

    /// Whether joint `i` is a revolute joint of pitch 0, whose pose repeats every whole
    /// turn (false for a helical or prismatic joint, and past the last joint).
    #[must_use]
    pub fn turns_modulo_2pi(&self, i: usize) -> bool {
        with_chain!(self, c => c.turns_modulo_2pi(i))
    }

    /// The joint limits, base to tool.
    #[must_use]
    pub fn limits(&self) -> &[JointLimits<f64>] {
        with_chain!(self, c => c.limits().as_slice())
    }

    /// The home pose `g_st(0)` (tool to base).
    #[must_use]
    pub fn home(&self) -> &Pose<f64> {
        with_chain!(self, c => c.home())
    }

    /// The space screws `(v, ω)` at the home configuration, base to tool.
    #[must_use]
    pub fn space_screws(&self) -> &[chasles_core::Twist<f64>] {
        with_chain!(self, c => c.space_screws().as_slice())
    }
}

/// How [`offline::ik`](fn@crate::offline::ik) solves `chain` by default:
/// `closed form (FAMILY)` for a 6R chain of a family the closed-form solvers cover,
/// else `numeric`.
#[must_use]
pub fn ik_family(chain: &AnyChain) -> String {
    if let AnyChain::C6(c) = chain {
        if let Ok(ik) = AnalyticIk::new(c) {
            return format!("closed form ({})", family_name(ik.classification().family));
        }
    }
    "numeric".to_owned()
}

pub(crate) fn family_name(f: Family) -> &'static str {
    match f {
        Family::SphericalWristIntersecting => "spherical_wrist_intersecting",
        Family::SphericalWristParallel => "spherical_wrist_parallel",
        Family::ThreeParallel => "three_parallel",
        _ => "other",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rev_z() -> Step {
        Step::Joint {
            kind: JointKind::Revolute,
            axis: Vec3::z(),
            limits: JointLimits::unlimited(),
        }
    }

    #[test]
    fn size_follows_joint_count() {
        for n in 1..=MAX_JOINTS {
            let steps: Vec<Step> = (0..n)
                .flat_map(|_| [rev_z(), Step::Fixed(Pose::from_translation(Vec3::x()))])
                .collect();
            let c = AnyChain::from_steps(&steps).unwrap();
            assert_eq!(c.dof(), n);
            assert_eq!(c.kinds().len(), n);
            assert_eq!(c.limits().len(), n);
            assert_eq!(c.space_screws().len(), n);
            assert!((c.home().translation.x - n as f64).abs() < 1e-15);
        }
    }

    #[test]
    fn rejects_zero_and_too_many() {
        let fixed = [Step::Fixed(Pose::identity())];
        assert_eq!(AnyChain::from_steps(&fixed), Err(BuildError::NoJoints));
        let nine = vec![rev_z(); 9];
        assert_eq!(
            AnyChain::from_steps(&nine),
            Err(BuildError::TooManyJoints { found: 9 })
        );
    }

    #[test]
    fn core_errors_pass_through() {
        let bad = [Step::Joint {
            kind: JointKind::Revolute,
            axis: Vec3::new(2.0, 0.0, 0.0),
            limits: JointLimits::unlimited(),
        }];
        assert_eq!(
            AnyChain::from_steps(&bad),
            Err(BuildError::Chain(ChainError::AxisNotUnit { joint: 0 }))
        );
    }
}
