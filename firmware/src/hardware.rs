//! The board boundary: three small traits the controller is generic over, and where
//! the configuration persists ([`ConfigStorage`]).
//!
//! - [`JointIo`]: joint sensors and drives, fallible (a reading names the joint and the
//!   cause of a failure, [`JointError`]). The drivers in [`crate::drivers`] implement it
//!   over `embedded-hal` 1.0 pins and `embedded-io` serial ports.
//! - [`TickSource`]: the control tick and a cost counter.
//! - [`ByteChannel`]: the byte channel to the host, non-blocking. [`crate::io::IoChannel`]
//!   implements it for any `embedded_io::{Read, ReadReady, Write, WriteReady}` serial port, so a UART of
//!   any HAL plugs in unchanged.
//!
//! All three are polled once per control tick by [`crate::run`] and must not block
//! (a bus-servo read may wait for its replies, bounded by the driver's timeout).

use crate::calibration::Calibration;
use crate::storage::StoreError;

/// Why a joint could not be read or commanded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointFault {
    /// The reading was NaN or infinite.
    NotFinite,
    /// A bus device did not answer within the timeout.
    NoReply,
    /// A reply failed its checksum.
    Checksum,
    /// A reply was malformed (wrong header, id, length).
    Malformed,
    /// The device reported an error (its status bits).
    Device(u8),
    /// The bus or port itself failed (a read or write error of the serial port).
    Bus,
    /// The encoder and the step count disagree by more than the allowed slip.
    Following,
    /// A drive pin could not be driven.
    Pin,
    /// The drive cannot take the calibration it was given (another kind of drive, an
    /// unusable scale).
    Calibration,
}

/// A joint failure: which joint, and why. The controller faults with
/// [`Fault::SensorFault`](crate::wire::Fault::SensorFault) naming the joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct JointError {
    /// The joint (0-based).
    pub joint: u8,
    /// The cause.
    pub cause: JointFault,
}

impl JointError {
    /// A failure of joint `joint` (saturated at 255).
    #[must_use]
    pub fn new(joint: usize, cause: JointFault) -> Self {
        Self {
            joint: u8::try_from(joint).unwrap_or(u8::MAX),
            cause,
        }
    }
}

/// Joint sensors and drives of an `N`-joint arm.
pub trait JointIo<const N: usize> {
    /// The measured joint positions (rad, or m for prismatic joints).
    ///
    /// # Errors
    /// The first joint that could not be read, and why. The controller also treats a
    /// non-finite value as [`JointFault::NotFinite`].
    fn read_positions(&mut self) -> Result<[f32; N], JointError>;
    /// Commands joint velocities (rad/s or m/s); called exactly once per tick, with
    /// finite values within the model's velocity limits (zeros when stopped).
    ///
    /// # Errors
    /// The first joint whose drive refused the command.
    fn command_velocities(&mut self, velocities: &[f32; N]) -> Result<(), JointError>;
    /// Optional: a torque feed-forward for drives that take one (moteus-, ODrive-class
    /// drives with a torque or current loop). Called exactly once per tick, before
    /// [`command_velocities`](Self::command_velocities), with finite joint torques (N m,
    /// or N for prismatic joints): the gravity torques `g(q)` plus the inverse dynamics
    /// of the commanded trajectory state, `RNEA(q, q̇_cmd, q̈_cmd)` (which includes
    /// `g(q)`), when the links' inertias are set; zeros when they are not, and zeros
    /// on and after an e-stop. The default ignores it: velocity-only drives need not
    /// implement it.
    fn feed_forward_torques(&mut self, _tau: &[f32; N]) {}
    /// Installs the drives' calibration (raw counts ↔ joint positions, see
    /// [`calibration`](crate::calibration)): at boot, and whenever the configuration or a
    /// homing changes it. Drives that report joint units ([`DriveKind::Direct`](crate::wire::DriveKind::Direct))
    /// ignore it; the default does.
    ///
    /// # Errors
    /// The first joint whose drive cannot take its calibration (the old one stays).
    fn set_calibration(&mut self, _cal: &[Calibration; N]) -> Result<(), JointError> {
        Ok(())
    }
    /// The drives' raw counts (encoder counts, microsteps) for calibration and homing;
    /// the default (drives without raw counts) reads zeros.
    ///
    /// # Errors
    /// The first joint that could not be read.
    fn read_raw(&mut self) -> Result<[i32; N], JointError> {
        Ok([0; N])
    }
    /// The home (limit) switches: bit `i` set while joint `i`'s switch is pressed
    /// (debounced by the board). The default has none.
    fn home_switches(&mut self) -> u16 {
        0
    }
}

/// The monotonic control tick and a fine-grained cost counter.
pub trait TickSource {
    /// Control ticks since boot, wrapping. The controller counts a jump of more than
    /// one between two steps as missed ticks (loop overruns).
    fn now(&self) -> u32;
    /// Cost of the current step so far (since [`begin_step`](Self::begin_step)), in
    /// the board's unit ([`CostUnit`](crate::wire::CostUnit)): CPU cycles on an MCU,
    /// nanoseconds on the host.
    fn step_cost(&self) -> u32;
    /// Marks the start of a step (the tick that woke the loop). Called by the run
    /// loop before each step; the default does nothing.
    fn begin_step(&mut self, _tick: u32) {}
}

/// Counters of a channel's receive path, reported in telemetry.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ChannelStats {
    /// Received bytes lost before the controller saw them (receive ring full, UART
    /// overrun).
    pub rx_overruns: u32,
    /// Read or write errors the port reported (framing, noise, parity, ...).
    pub errors: u32,
}

/// A full-duplex byte stream (UART, pseudo-terminal, in-memory pipe). Non-blocking.
pub trait ByteChannel {
    /// Copies received bytes into `buf`; returns how many (0 when none are waiting).
    fn read(&mut self, buf: &mut [u8]) -> usize;
    /// Queues `bytes` for sending; returns how many were accepted (the rest stays with
    /// the caller and is offered again on the next tick).
    fn write(&mut self, bytes: &[u8]) -> usize;
    /// Bytes lost and errors seen so far (wrapping). The default reports none.
    fn stats(&self) -> ChannelStats {
        ChannelStats::default()
    }
}

/// A channel to no host: nothing ever arrives and everything sent is dropped. For a
/// loop run without a host channel (benches, tests, a board whose link is not wired yet).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoChannel;

impl ByteChannel for NoChannel {
    fn read(&mut self, _: &mut [u8]) -> usize {
        0
    }
    fn write(&mut self, bytes: &[u8]) -> usize {
        bytes.len()
    }
}

/// Where the device configuration persists: one opaque record of at most
/// [`MAX_RECORD`](crate::storage::MAX_RECORD) bytes (the controller's encoding).
/// [`ConfigStore`](crate::storage::ConfigStore) implements it over any NOR flash, with
/// the guarantee that a power cut during a save leaves the old or the new record;
/// [`NoStorage`](crate::storage::NoStorage) for a board without storage.
pub trait ConfigStorage {
    /// Copies the stored record into `buf`; its length, or `None` when there is none.
    ///
    /// # Errors
    /// [`StoreError`] if `buf` is too short or the storage failed.
    fn load(&mut self, buf: &mut [u8]) -> Result<Option<usize>, StoreError>;
    /// Replaces the stored record with `record`. May block: a flash erase can take
    /// seconds (see the board's docs); call it with the drives disabled.
    ///
    /// # Errors
    /// [`StoreError`]; the previous record is then still the stored one.
    fn save(&mut self, record: &[u8]) -> Result<(), StoreError>;
    /// Removes the stored record (factory reset): `load` finds none after it.
    ///
    /// # Errors
    /// [`StoreError`] if the storage failed.
    fn erase(&mut self) -> Result<(), StoreError>;
}

impl<const N: usize, T: JointIo<N> + ?Sized> JointIo<N> for &mut T {
    fn read_positions(&mut self) -> Result<[f32; N], JointError> {
        (**self).read_positions()
    }
    fn command_velocities(&mut self, velocities: &[f32; N]) -> Result<(), JointError> {
        (**self).command_velocities(velocities)
    }
    fn feed_forward_torques(&mut self, tau: &[f32; N]) {
        (**self).feed_forward_torques(tau);
    }
    fn set_calibration(&mut self, cal: &[Calibration; N]) -> Result<(), JointError> {
        (**self).set_calibration(cal)
    }
    fn read_raw(&mut self) -> Result<[i32; N], JointError> {
        (**self).read_raw()
    }
    fn home_switches(&mut self) -> u16 {
        (**self).home_switches()
    }
}

impl<T: TickSource + ?Sized> TickSource for &T {
    fn now(&self) -> u32 {
        (**self).now()
    }
    fn step_cost(&self) -> u32 {
        (**self).step_cost()
    }
}

impl<T: TickSource + ?Sized> TickSource for &mut T {
    fn now(&self) -> u32 {
        (**self).now()
    }
    fn step_cost(&self) -> u32 {
        (**self).step_cost()
    }
    fn begin_step(&mut self, tick: u32) {
        (**self).begin_step(tick);
    }
}

impl<T: ByteChannel + ?Sized> ByteChannel for &mut T {
    fn read(&mut self, buf: &mut [u8]) -> usize {
        (**self).read(buf)
    }
    fn write(&mut self, bytes: &[u8]) -> usize {
        (**self).write(bytes)
    }
    fn stats(&self) -> ChannelStats {
        (**self).stats()
    }
}
