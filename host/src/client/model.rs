//! Robot models on the wire: from a host chain (URDF import), validated the way the
//! device validates them, and compared after a read-back.

use chasles_core::Chain;
use chasles_wire::{Model, ModelError};

use crate::{with_chain, AnyChain};

/// The host chain of a wire model (as the device reads it, in `f64`): for inverse
/// kinematics of the device's active model.
///
/// # Errors
/// [`ModelError::WrongJointCount`] for no joints or more than
/// [`MAX_JOINTS`](crate::MAX_JOINTS), or the error [`Model::to_chain`] finds.
pub fn chain_from_model(m: &Model) -> Result<AnyChain, ModelError> {
    Ok(match m.screws.len() {
        1 => m.to_chain::<f64, 1>()?.into(),
        2 => m.to_chain::<f64, 2>()?.into(),
        3 => m.to_chain::<f64, 3>()?.into(),
        4 => m.to_chain::<f64, 4>()?.into(),
        5 => m.to_chain::<f64, 5>()?.into(),
        6 => m.to_chain::<f64, 6>()?.into(),
        7 => m.to_chain::<f64, 7>()?.into(),
        8 => m.to_chain::<f64, 8>()?.into(),
        n => {
            return Err(ModelError::WrongJointCount {
                expected: crate::MAX_JOINTS as u8,
                got: u8::try_from(n).unwrap_or(u8::MAX),
            })
        }
    })
}

/// The wire model of `chain`, validated as the device will validate it
/// ([`Model::to_chain`]: unit axes, rigid home pose, ordered limits, finite positive
/// velocity limits) after rounding to `f32`.
///
/// # Errors
/// The [`ModelError`] the device would reply with.
pub fn model_from_chain(chain: &AnyChain) -> Result<Model, ModelError> {
    with_chain!(chain, c => checked(c))
}

fn checked<const N: usize>(c: &Chain<f64, N>) -> Result<Model, ModelError> {
    let m = Model::from_chain(c);
    m.to_chain::<f32, N>()?;
    Ok(m)
}

/// Largest absolute difference between two models' numbers (screws, home pose,
/// position, velocity, acceleration and jerk limits); infinite when their joint counts differ.
#[must_use]
pub fn model_difference(a: &Model, b: &Model) -> f32 {
    if a.screws.len() != b.screws.len() || a.limits.len() != b.limits.len() {
        return f32::INFINITY;
    }
    let d = |x: f32, y: f32| {
        if x == y {
            0.0
        } else {
            (x - y).abs()
        }
    };
    let mut m = 0f32;
    for (s, t) in a.screws.iter().zip(b.screws.iter()) {
        for (x, y) in s.iter().zip(t) {
            m = m.max(d(*x, *y));
        }
    }
    for (r, q) in a.home.rotation.iter().zip(b.home.rotation.iter()) {
        for (x, y) in r.iter().zip(q) {
            m = m.max(d(*x, *y));
        }
    }
    for (x, y) in a.home.translation.iter().zip(b.home.translation.iter()) {
        m = m.max(d(*x, *y));
    }
    for (l, k) in a.limits.iter().zip(b.limits.iter()) {
        m = m
            .max(d(l.lower, k.lower))
            .max(d(l.upper, k.upper))
            .max(d(l.velocity, k.velocity))
            .max(d(l.acceleration, k.acceleration))
            .max(d(l.jerk, k.jerk));
    }
    m
}
