//! The three small traits a board implements; the controller knows nothing else about
//! the hardware (embassy-style: portable logic over driver traits, one module per board
//! implements them).
//!
//! All three are polled once per control tick and must not block.

/// Joint sensors and drives of an `N`-joint arm.
pub trait JointIo<const N: usize> {
    /// The measured joint positions (rad, or m for prismatic joints). A NaN or infinite
    /// reading faults the controller ([`Fault::SensorFault`](crate::wire::Fault)).
    fn read_positions(&mut self) -> [f32; N];
    /// Commands joint velocities (rad/s or m/s); called exactly once per tick, with
    /// finite values within the model's velocity limits (zeros when stopped).
    fn command_velocities(&mut self, velocities: &[f32; N]);
}

/// The monotonic control tick and a fine-grained cost counter.
pub trait TickSource {
    /// Control ticks since boot, wrapping. The controller counts a jump of more than
    /// one between two steps as missed ticks (loop overruns).
    fn now(&self) -> u32;
    /// Cost of the current step so far (since this tick began), in the board's unit
    /// ([`CostUnit`](crate::wire::CostUnit)): CPU cycles on an MCU, nanoseconds on the
    /// host.
    fn step_cost(&self) -> u32;
}

/// A full-duplex byte stream (UART, pseudo-terminal, in-memory pipe). Non-blocking.
pub trait ByteLink {
    /// Copies received bytes into `buf`; returns how many (0 when none are waiting).
    fn read(&mut self, buf: &mut [u8]) -> usize;
    /// Queues `bytes` for sending; returns how many were accepted (the rest stays with
    /// the caller and is offered again on the next tick).
    fn write(&mut self, bytes: &[u8]) -> usize;
}

impl<const N: usize, T: JointIo<N> + ?Sized> JointIo<N> for &mut T {
    fn read_positions(&mut self) -> [f32; N] {
        (**self).read_positions()
    }
    fn command_velocities(&mut self, velocities: &[f32; N]) {
        (**self).command_velocities(velocities);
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

impl<T: ByteLink + ?Sized> ByteLink for &mut T {
    fn read(&mut self, buf: &mut [u8]) -> usize {
        (**self).read(buf)
    }
    fn write(&mut self, bytes: &[u8]) -> usize {
        (**self).write(bytes)
    }
}
