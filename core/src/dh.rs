//! Denavit–Hartenberg tables (standard and Craig's modified form) to a POE [`Chain`].
//!
//! Both conventions are walked with [`ChainBuilder`], so a DH arm and the same arm from
//! a URDF file end up as the same screws:
//! - standard: `ⁱ⁻¹Tᵢ = Rz(θᵢ) Tz(dᵢ) Tx(aᵢ) Rx(αᵢ)`, joint `i` moves about `z_{i−1}`;
//! - modified: `ⁱ⁻¹Tᵢ = Rx(α_{i−1}) Tx(a_{i−1}) Rz(θᵢ) Tz(dᵢ)`, joint `i` moves about `zᵢ`.
//!
//! `θᵢ = theta + qᵢ` for a revolute joint, `dᵢ = d + qᵢ` for a prismatic one.

use crate::chain::ChainError;
use crate::chain::{Chain, ChainBuilder, JointKind, JointLimits};
use crate::pose::Pose;
use crate::scalar::{Real, Vec3};
use crate::so3;

/// The DH convention of a table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DhConvention {
    /// Standard (distal) DH.
    Standard,
    /// Craig's modified (proximal) DH; `a` and `alpha` of row `i` are `a_{i−1}`, `α_{i−1}`.
    Modified,
}

/// One row of a DH table (metres, radians). `theta` and `d` are the values at `q = 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DhRow<T> {
    /// Link length `a` (`a_{i−1}` in the modified convention).
    pub a: T,
    /// Link twist `α` (`α_{i−1}` in the modified convention).
    pub alpha: T,
    /// Link offset `d` (joint variable offset for a prismatic joint).
    pub d: T,
    /// Joint angle `θ` (joint variable offset for a revolute joint).
    pub theta: T,
    /// Which of `θ` or `d` the joint moves.
    pub kind: JointKind,
}

impl<T: Real> DhRow<T> {
    /// A revolute row.
    #[must_use]
    pub fn revolute(a: T, alpha: T, d: T, theta: T) -> Self {
        Self {
            a,
            alpha,
            d,
            theta,
            kind: JointKind::Revolute,
        }
    }
    /// A prismatic row.
    #[must_use]
    pub fn prismatic(a: T, alpha: T, d: T, theta: T) -> Self {
        Self {
            a,
            alpha,
            d,
            theta,
            kind: JointKind::Prismatic,
        }
    }
}

fn tz<T: Real>(d: T) -> Pose<T> {
    Pose::from_translation(Vec3::new(T::zero(), T::zero(), d))
}
fn tx<T: Real>(a: T) -> Pose<T> {
    Pose::from_translation(Vec3::new(a, T::zero(), T::zero()))
}
fn rz<T: Real>(t: T) -> Pose<T> {
    Pose::new(so3::rot_z(t), Vec3::zeros())
}
fn rx<T: Real>(t: T) -> Pose<T> {
    Pose::new(so3::rot_x(t), Vec3::zeros())
}

/// The POE chain of a DH table followed by a fixed `tool` transform (last DH frame to
/// tool), with the given limits.
///
/// # Errors
/// Any [`ChainError`] of the resulting screws or limits (e.g. a NaN entry).
pub fn chain_from_dh<T: Real, const N: usize>(
    rows: &[DhRow<T>; N],
    convention: DhConvention,
    tool: &Pose<T>,
    limits: [JointLimits<T>; N],
) -> Result<Chain<T, N>, ChainError> {
    let mut b = ChainBuilder::<T, N>::new();
    for (row, lim) in rows.iter().zip(limits.iter()) {
        push_row(&mut b, row, lim, convention);
    }
    b.fixed(tool);
    b.build()
}

/// One DH row's transforms and joint appended to `b` (out of line in an MCU image: the
/// rows' loop unrolls to calls, not to N copies of the four transforms).
#[cfg_attr(target_os = "none", inline(never))]
fn push_row<T: Real, const N: usize>(
    b: &mut ChainBuilder<T, N>,
    row: &DhRow<T>,
    lim: &JointLimits<T>,
    convention: DhConvention,
) {
    if convention == DhConvention::Modified {
        b.fixed(&rx(row.alpha)).fixed(&tx(row.a));
    }
    b.joint(row.kind, &Vec3::z(), *lim);
    b.fixed(&rz(row.theta)).fixed(&tz(row.d));
    if convention == DhConvention::Standard {
        b.fixed(&tx(row.a)).fixed(&rx(row.alpha));
    }
}
