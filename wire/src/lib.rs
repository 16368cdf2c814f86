//! The wire protocol between the firmware and the host: one definition, used by both.
//!
//! ```text
//!  host                                              device
//!  Request { seq, Command } ──frame──────────────▶  decode_request → controller
//!                          ◀──frame── DeviceMsg::Response { seq, Result<Reply, Refusal> }
//!                          ◀──frame── DeviceMsg::Telemetry (every k ticks)
//!                          ◀──frame── DeviceMsg::Event (move finished, faulted)
//!                          ◀──frame── DeviceMsg::FrameDropped (bad CRC / too long / …)
//!
//!  frame = COBS(postcard(msg) ‖ CRC-32C_le) ‖ 0x00        (≤ MAX_FRAME bytes)
//! ```
//!
//! | command            | reply                  | refused with (besides the mode checks)        |
//! |--------------------|------------------------|-----------------------------------------------|
//! | `Ping{nonce}`      | `Pong{nonce}`          |                                               |
//! | `GetInfo`          | `Info`                 |                                               |
//! | `GetModel`         | `Model`                |                                               |
//! | `SetModel(Model)`  | `Done`                 | `InvalidModel(ModelError)`                    |
//! | `GetState`         | `State(Telemetry)`     |                                               |
//! | `MoveJoints`       | `MoveStarted{move_id}` | `WrongJointCount`, `NotFinite`, `JointOutOfLimits` |
//! | `MoveToPose`       | `MoveStarted{move_id}` | `NotFinite`, `InvalidPose`, `OutOfRange` (tolerance) |
//! | `Jog`              | `MoveStarted{move_id}` | `NotFinite`, `OutOfRange` (speed, deadline)   |
//! | `Stop`, `EStop`    | `Done`                 |                                               |
//! | `ClearFault{fault}`| `Done`                 | `FaultMismatch{active}` (another fault, or none) |
//! | `Heartbeat`        | `Done`                 |                                               |
//! | `GetGains`         | `Gains`                |                                               |
//! | `SetGains`         | `Done`                 | `NotFinite`, `OutOfRange`                     |
//! | `SetTelemetry`     | `Done`                 | `OutOfRange`                                  |
//! | `SetWatchdog`      | `Done`                 | `OutOfRange`                                  |
//! | `ComputeFk`        | `Fk(WirePose)`         | `WrongJointCount`, `NotFinite`                |
//! | `MoveJointsScaled`, `MoveLine` | `MovePlanned` | as `MoveJoints` / `MoveToPose`, `PathUnreachable` |
//! | `SetInertias`      | `Done`                 | `InvalidModel(ModelError)` (count, inertia)   |
//! | `GetInertias`      | `Inertias{links}`      |                                               |
//! | `GetHardLimits`    | `HardLimits{limits}`   |                                               |
//! | `SetHardLimits`    | `Done`                 | `DrivesEnabled`, `WrongJointCount`, `InvalidModel` |
//! | `GetJointSetup`    | `JointSetup`           | `JointOutOfLimits` (no such joint)            |
//! | `SetJointSetup`    | `Done`                 | `DrivesEnabled`, `InvalidSetup{joint}`        |
//! | `SaveConfig`, `FactoryReset` | `Done` (started) | `DrivesEnabled`, `NoStorage`, `Busy`     |
//! | `Home{joint}`      | `MoveStarted{move_id}` | `Unconfigured`, `NoHoming{joint}`             |
//! | `CalibrateZero`    | `Done`                 | `DrivesEnabled`, `InvalidSetup{joint}`        |
//! | `ConfirmPose`      | `Done`                 | `WrongJointCount`, `NotFinite`, `JointOutOfLimits` |
//! | `GetRaw`           | `Raw{counts}`          |                                               |
//!
//! The device configuration ([`DeviceConfig`], in [`setup`]) is the model, the hard
//! limits, each joint's drive calibration and homing, and the gains. An unconfigured
//! device refuses every motion with `Unconfigured`; until every joint is homed or
//! calibrated ([`Telemetry::ready`]) moves get `NotHomed{joints}` and jogging runs at
//! 10 % of the limits.
//!
//! A refused request changes nothing on the device. Motion commands while faulted get
//! `Faulted{fault}`, while decelerating `Busy`; `SetModel` while moving `WrongMode`.
//! Control commands (every command but the queries, [`Command::is_query`]) feed the
//! device's motion watchdog; queries do not, so an observer polling the state never
//! keeps a dead host's move alive. A controlling host with nothing to say while the
//! arm moves sends `Heartbeat`s. Frames dropped before a request could be read are
//! reported as [`DeviceMsg::FrameDropped`] with a [`ChannelError`].
//!
//! Conversions between wire types and the core's types live here too, so both ends
//! validate the same way: [`Model::to_chain`] goes through [`Chain::new`] and
//! [`Chain::with_limits`].
//!
//! ```
//! use chasles_wire::{self as wire, Command, Request};
//!
//! let req = Request { seq: 7, command: Command::Ping { nonce: 42 } };
//! let frame = wire::frame::encode(&req)?;
//! assert_eq!(frame.last(), Some(&0)); // the delimiter
//!
//! let mut rx = wire::Decoder::new();
//! let mut got = None;
//! for &b in frame.iter() {
//!     if let Some(Ok(payload)) = rx.push(b) {
//!         got = Some(wire::decode_request(payload).map_err(|e| e.1)?);
//!     }
//! }
//! assert_eq!(got, Some(req));
//! # Ok::<(), Box<dyn core::error::Error>>(())
//! ```
#![no_std]
#![deny(
    clippy::indexing_slicing,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic
)]

mod core_errors;
pub mod frame;
pub mod messages;
pub mod setup;

pub use core_errors::{WireChainError, WireInertiaError};

pub use frame::{
    decode, decode_request, encode, encode_to_slice, Decoder, FrameBuf, FrameError, FrameStats,
    MAX_FRAME, MAX_PAYLOAD,
};
pub use messages::*;
pub use setup::*;

use chasles_core::chain::{Chain, ChainError, JointLimits};
use chasles_core::dynamics::{DynamicChain, DynamicsError, InertiaError, LinkInertia};
use chasles_core::pose::Pose;
use chasles_core::scalar::{cast, Joints, Mat3, Real, Vec3};
use chasles_core::spatial::Twist;

impl From<ChainError> for ModelError {
    fn from(e: ChainError) -> Self {
        Self::Chain(e.into())
    }
}

fn count_u8(n: usize) -> u8 {
    u8::try_from(n).unwrap_or(u8::MAX)
}

impl WirePose {
    /// The wire form of a pose (rounded to `f32`).
    #[must_use]
    pub fn from_pose<T: Real>(g: &Pose<T>) -> Self {
        let r = &g.rotation;
        let p = &g.translation;
        let f = |x: T| cast::<T, f32>(x);
        Self {
            rotation: [
                [f(r[(0, 0)]), f(r[(0, 1)]), f(r[(0, 2)])],
                [f(r[(1, 0)]), f(r[(1, 1)]), f(r[(1, 2)])],
                [f(r[(2, 0)]), f(r[(2, 1)]), f(r[(2, 2)])],
            ],
            translation: [f(p.x), f(p.y), f(p.z)],
        }
    }

    /// The pose, with no check (for display of trusted values).
    #[must_use]
    pub fn to_pose_unchecked<T: Real>(&self) -> Pose<T> {
        let r = &self.rotation;
        let c = |x: f32| cast::<f32, T>(x);
        Pose::new(
            Mat3::new(
                c(r[0][0]),
                c(r[0][1]),
                c(r[0][2]),
                c(r[1][0]),
                c(r[1][1]),
                c(r[1][2]),
                c(r[2][0]),
                c(r[2][1]),
                c(r[2][2]),
            ),
            Vec3::new(
                c(self.translation[0]),
                c(self.translation[1]),
                c(self.translation[2]),
            ),
        )
    }

    /// The pose after checking it ([`Pose::try_new`]: finite, rotation to `√ε`,
    /// re-orthonormalised).
    ///
    /// # Errors
    /// [`Refusal::NotFinite`] or [`Refusal::InvalidPose`].
    pub fn to_pose<T: Real>(&self) -> Result<Pose<T>, Refusal> {
        if !self
            .rotation
            .iter()
            .flatten()
            .chain(self.translation.iter())
            .all(|x| x.is_finite())
        {
            return Err(Refusal::NotFinite);
        }
        let g = self.to_pose_unchecked::<T>();
        Pose::try_new(g.rotation, g.translation).map_err(|_| Refusal::InvalidPose)
    }
}

/// A wire joint vector from a core one.
#[must_use]
pub fn joints_to_wire<T: Real, const N: usize>(q: &Joints<T, N>) -> JointVec {
    q.iter()
        .take(MAX_JOINTS)
        .map(|x| cast::<T, f32>(*x))
        .collect()
}

/// A core joint vector from a wire one, checking its length and finiteness.
///
/// # Errors
/// [`Refusal::WrongJointCount`] or [`Refusal::NotFinite`].
pub fn joints_from_wire<T: Real, const N: usize>(v: &JointVec) -> Result<Joints<T, N>, Refusal> {
    if v.len() != N {
        return Err(Refusal::WrongJointCount {
            expected: count_u8(N),
            got: count_u8(v.len()),
        });
    }
    if !v.iter().all(|x| x.is_finite()) {
        return Err(Refusal::NotFinite);
    }
    Ok(Joints::<T, N>::from_iterator(
        v.iter().map(|x| cast::<f32, T>(*x)),
    ))
}

impl Model {
    /// The wire form of a chain (rounded to `f32`).
    #[must_use]
    pub fn from_chain<T: Real, const N: usize>(chain: &Chain<T, N>) -> Self {
        let screws = chain
            .space_screws()
            .iter()
            .take(MAX_JOINTS)
            .map(|xi| {
                let mut s = [0f32; 6];
                for (o, x) in s.iter_mut().zip(xi.as_vector().iter()) {
                    *o = cast::<T, f32>(*x);
                }
                s
            })
            .collect();
        let limits = chain
            .limits()
            .iter()
            .take(MAX_JOINTS)
            .map(WireJointLimits::from_limits)
            .collect();
        Self {
            screws,
            home: WirePose::from_pose(chain.home()),
            limits,
        }
    }

    /// The chain, validated by [`Chain::new`] and [`Chain::with_limits`] (unit axes,
    /// finite values, rigid home pose, ordered limits, positive velocity limits), plus
    /// the rules of the wire: velocity, acceleration and jerk limits must be finite.
    ///
    /// # Errors
    /// [`ModelError::WrongJointCount`] when the model has not `N` screws and limits,
    /// else the first validation error.
    pub fn to_chain<T: Real, const N: usize>(&self) -> Result<Chain<T, N>, ModelError> {
        let wrong = |got: usize| ModelError::WrongJointCount {
            expected: count_u8(N),
            got: count_u8(got),
        };
        if self.screws.len() != N {
            return Err(wrong(self.screws.len()));
        }
        if self.limits.len() != N {
            return Err(wrong(self.limits.len()));
        }
        let mut screws = [Twist::<T>::zeros(); N];
        for (o, s) in screws.iter_mut().zip(self.screws.iter()) {
            *o = Twist::from(s.map(cast::<f32, T>));
        }
        let mut limits = [JointLimits::<T>::unlimited(); N];
        for (i, (o, l)) in limits.iter_mut().zip(self.limits.iter()).enumerate() {
            *o = l.to_limits(count_u8(i))?;
        }
        let home = self.home.to_pose_unchecked::<T>();
        Ok(Chain::new(screws, home)?.with_limits(limits)?)
    }
}

impl WireJointLimits {
    /// The wire form of a joint's limits (rounded to `f32`).
    #[must_use]
    pub fn from_limits<T: Real>(l: &JointLimits<T>) -> Self {
        Self {
            lower: cast::<T, f32>(l.lower),
            upper: cast::<T, f32>(l.upper),
            velocity: cast::<T, f32>(l.velocity),
            acceleration: cast::<T, f32>(l.acceleration),
            jerk: cast::<T, f32>(l.jerk),
        }
    }

    /// Joint `joint`'s limits as [`Model::to_chain`] takes them: velocity, acceleration
    /// and jerk finite, the last two > 0. Out of line in an MCU image: the per-joint
    /// loop unrolls to calls (a model upload is cold).
    #[cfg_attr(target_os = "none", inline(never))]
    fn to_limits<T: Real>(self, joint: u8) -> Result<JointLimits<T>, ModelError> {
        if !self.velocity.is_finite() {
            return Err(ChainError::NonFinite { joint: Some(joint) }.into());
        }
        if !(self.acceleration.is_finite() && self.acceleration > 0.0) {
            return Err(ChainError::AccelerationLimit { joint }.into());
        }
        if !(self.jerk.is_finite() && self.jerk > 0.0) {
            return Err(ChainError::JerkLimit { joint }.into());
        }
        Ok(JointLimits {
            lower: cast::<f32, T>(self.lower),
            upper: cast::<f32, T>(self.upper),
            velocity: cast::<f32, T>(self.velocity),
            acceleration: cast::<f32, T>(self.acceleration),
            jerk: cast::<f32, T>(self.jerk),
        })
    }
}

impl ModelError {
    /// The wire form of why link `link`'s inertia is not physical.
    #[must_use]
    pub fn from_inertia(link: u8, error: InertiaError) -> Self {
        Self::Inertia {
            link,
            error: error.into(),
        }
    }
}

impl WireInertia {
    /// The wire form of a link inertia (rounded to `f32`).
    #[must_use]
    pub fn from_inertia<T: Real>(l: &LinkInertia<T>) -> Self {
        let f = |x: T| cast::<T, f32>(x);
        let c = l.com();
        let i = l.inertia();
        Self {
            mass: f(l.mass()),
            com: [f(c.x), f(c.y), f(c.z)],
            inertia: [f(i.m11), f(i.m12), f(i.m13), f(i.m22), f(i.m23), f(i.m33)],
        }
    }

    /// The link inertia, validated by [`LinkInertia::new`] (finite, `m ≥ 0`, positive
    /// semi-definite, triangle inequality).
    ///
    /// # Errors
    /// The [`InertiaError`] of [`LinkInertia::new`].
    pub fn to_inertia<T: Real>(&self) -> Result<LinkInertia<T>, InertiaError> {
        let c = |x: f32| cast::<f32, T>(x);
        let [xx, xy, xz, yy, yz, zz] = self.inertia.map(c);
        let tensor = Mat3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
        let com = Vec3::new(c(self.com[0]), c(self.com[1]), c(self.com[2]));
        LinkInertia::new(c(self.mass), com, tensor)
    }
}

/// The wire form of a dynamic model's link inertias (base frame at home).
#[must_use]
pub fn inertias_to_wire<T: Real, const N: usize>(d: &DynamicChain<T, N>) -> WireInertias {
    d.home_inertias()
        .iter()
        .take(MAX_JOINTS)
        .map(WireInertia::from_inertia)
        .collect()
}

/// [`WireInertia::to_inertia`] into `o` (out of line in an MCU image: the per-link
/// loop unrolls to calls, not to N copies of the validation; a model upload is cold).
#[cfg_attr(target_os = "none", inline(never))]
fn inertia_into<T: Real>(o: &mut LinkInertia<T>, l: &WireInertia) -> Result<(), InertiaError> {
    *o = l.to_inertia()?;
    Ok(())
}

/// `chain` with the uploaded link inertias (default gravity), each validated by
/// [`WireInertia::to_inertia`].
///
/// # Errors
/// [`ModelError::WrongJointCount`] when there are not `N` links, the first link's
/// inertia error ([`ModelError::from_inertia`]), or [`ModelError::NoInertia`] when
/// every link is massless without rotational inertia.
pub fn dynamics_from_wire<T: Real, const N: usize>(
    chain: Chain<T, N>,
    links: &[WireInertia],
) -> Result<DynamicChain<T, N>, ModelError> {
    if links.len() != N {
        return Err(ModelError::WrongJointCount {
            expected: count_u8(N),
            got: count_u8(links.len()),
        });
    }
    let mut out = [LinkInertia::<T>::zero(); N];
    for (i, (o, l)) in out.iter_mut().zip(links.iter()).enumerate() {
        inertia_into(o, l).map_err(|e| ModelError::from_inertia(count_u8(i), e))?;
    }
    DynamicChain::from_base_inertias(chain, &out).map_err(|e| match e {
        DynamicsError::Inertia { link, error } => ModelError::from_inertia(link, error),
        // Not produced by `from_base_inertias`; named for completeness.
        DynamicsError::LinkFrame { link } => {
            ModelError::from_inertia(link, InertiaError::NonFinite)
        }
        DynamicsError::NonFiniteGravity => ModelError::NonFinite,
        DynamicsError::NoInertia | DynamicsError::SingularMassMatrix => ModelError::NoInertia,
    })
}
