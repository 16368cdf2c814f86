//! Robot models on the wire: from a host chain (URDF import), validated the way the
//! device validates them, and compared after a read-back.

use chasles_core::wire::{Model, ModelError};
use chasles_core::Chain;

use crate::{with_chain, AnyChain};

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
/// limits); infinite when their joint counts differ.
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
            .max(d(l.velocity, k.velocity));
    }
    m
}
