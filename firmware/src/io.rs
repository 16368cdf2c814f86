//! The host channel over any `embedded-io` serial port.
//!
//! [`IoChannel`] turns a port implementing `embedded_io::{Read, ReadReady, Write,
//! WriteReady}` (a UART of stm32f4xx-hal, embassy, the QEMU board's CMSDK UART, an
//! in-memory fake) into the controller's non-blocking [`ByteChannel`]:
//!
//! - it reads only when [`ReadReady`] says bytes are waiting and writes only while
//!   [`WriteReady`] says there is room, so the loop never blocks (embedded-io's `read`
//!   and `write` may block when nothing is ready: that is what the `*Ready` traits are
//!   for);
//! - partial reads and writes are normal: what `write` did not take stays with the
//!   controller and is offered again next tick;
//! - an error is counted, never propagated: the tick goes on with what it has.
//!   `Interrupted` is retried on the next call and not counted (it is not a fault);
//!   `Ok(0)` from a read that said it was ready is treated as "none waiting";
//! - bytes the board lost before they reached the port's reader (its receive ring
//!   full, a hardware overrun) are counted by the board in an `AtomicU32` that the
//!   link reports ([`IoChannel::with_overrun_counter`]).

use core::sync::atomic::{AtomicU32, AtomicU8, AtomicUsize, Ordering};

use embedded_io::{Error as _, ErrorKind, Read, ReadReady, Write, WriteReady};

use crate::hardware::{ByteChannel, ChannelStats};

/// An `embedded-io` port as the controller's [`ByteChannel`], with error counters.
#[derive(Debug)]
pub struct IoChannel<T> {
    port: T,
    read_errors: u32,
    write_errors: u32,
    overruns: Option<&'static AtomicU32>,
}

impl<T> IoChannel<T> {
    /// Wraps `port`.
    #[must_use]
    pub fn new(port: T) -> Self {
        Self {
            port,
            read_errors: 0,
            write_errors: 0,
            overruns: None,
        }
    }

    /// Reports `counter` (bytes the board dropped, e.g. in its interrupt ring) as
    /// [`ChannelStats::rx_overruns`].
    #[must_use]
    pub fn with_overrun_counter(mut self, counter: &'static AtomicU32) -> Self {
        self.overruns = Some(counter);
        self
    }

    /// Read errors the port reported so far.
    #[must_use]
    pub fn read_errors(&self) -> u32 {
        self.read_errors
    }

    /// Write errors the port reported so far.
    #[must_use]
    pub fn write_errors(&self) -> u32 {
        self.write_errors
    }

    /// The port.
    pub fn port_mut(&mut self) -> &mut T {
        &mut self.port
    }

    /// The port, unwrapped.
    pub fn into_inner(self) -> T {
        self.port
    }
}

fn counted(kind: ErrorKind) -> bool {
    kind != ErrorKind::Interrupted
}

impl<T: Read + ReadReady + Write + WriteReady> ByteChannel for IoChannel<T> {
    fn read(&mut self, buf: &mut [u8]) -> usize {
        if buf.is_empty() {
            return 0;
        }
        match self.port.read_ready() {
            Ok(true) => {}
            Ok(false) => return 0,
            Err(e) => {
                if counted(e.kind()) {
                    self.read_errors = self.read_errors.wrapping_add(1);
                }
                return 0;
            }
        }
        match self.port.read(buf) {
            Ok(n) => n.min(buf.len()),
            Err(e) => {
                if counted(e.kind()) {
                    self.read_errors = self.read_errors.wrapping_add(1);
                }
                0
            }
        }
    }

    fn write(&mut self, bytes: &[u8]) -> usize {
        let mut done = 0;
        while let Some(rest) = bytes.get(done..).filter(|r| !r.is_empty()) {
            match self.port.write_ready() {
                Ok(true) => {}
                Ok(false) => break,
                Err(e) => {
                    if counted(e.kind()) {
                        self.write_errors = self.write_errors.wrapping_add(1);
                    }
                    break;
                }
            }
            match self.port.write(rest) {
                Ok(0) => break,
                Ok(n) => done += n.min(rest.len()),
                Err(e) => {
                    if counted(e.kind()) {
                        self.write_errors = self.write_errors.wrapping_add(1);
                    }
                    break;
                }
            }
        }
        done
    }

    fn stats(&self) -> ChannelStats {
        ChannelStats {
            rx_overruns: self.overruns.map_or(0, |c| c.load(Ordering::Relaxed)),
            errors: self.read_errors.wrapping_add(self.write_errors),
        }
    }
}

/// A single-producer (an interrupt handler) single-consumer (the control loop) byte
/// ring for a board's receive path, usable in a `static`.
///
/// Every slot is its own `AtomicU8`, so neither side ever forms a reference to the
/// whole array (or to a slot the other side may be touching): no aliasing `&mut`, no
/// data race. Indices are free-running; only the producer stores `head`, only the
/// consumer `tail`, and the Release/Acquire pairs order the slot accesses. A byte that
/// finds the ring full is dropped and counted ([`IsrRing::push_or_count`]), never lost
/// silently.
pub struct IsrRing<const N: usize> {
    slots: [AtomicU8; N],
    head: AtomicUsize,
    tail: AtomicUsize,
}

impl<const N: usize> IsrRing<N> {
    /// An empty ring.
    #[must_use]
    pub const fn new() -> Self {
        // A `const` item may be repeated in an array expression (AtomicU8 is not Copy).
        #[allow(clippy::declare_interior_mutable_const)]
        const EMPTY: AtomicU8 = AtomicU8::new(0);
        Self {
            slots: [EMPTY; N],
            head: AtomicUsize::new(0),
            tail: AtomicUsize::new(0),
        }
    }

    /// Producer side. False when full (the byte is not stored).
    pub fn push(&self, b: u8) -> bool {
        let head = self.head.load(Ordering::Relaxed);
        let tail = self.tail.load(Ordering::Acquire);
        if N == 0 || head.wrapping_sub(tail) >= N {
            return false;
        }
        if let Some(slot) = self.slots.get(head % N) {
            slot.store(b, Ordering::Relaxed);
        }
        self.head.store(head.wrapping_add(1), Ordering::Release);
        true
    }

    /// Producer side: pushes `b`, or counts it in `dropped` when the ring is full.
    pub fn push_or_count(&self, b: u8, dropped: &AtomicU32) {
        if !self.push(b) {
            dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Consumer side.
    pub fn pop(&self) -> Option<u8> {
        let tail = self.tail.load(Ordering::Relaxed);
        let head = self.head.load(Ordering::Acquire);
        if tail == head || N == 0 {
            return None;
        }
        let b = self.slots.get(tail % N).map(|s| s.load(Ordering::Relaxed));
        self.tail.store(tail.wrapping_add(1), Ordering::Release);
        b
    }

    /// Consumer side: pops into `buf`; how many.
    pub fn pop_into(&self, buf: &mut [u8]) -> usize {
        let mut n = 0;
        for slot in buf.iter_mut() {
            match self.pop() {
                Some(b) => {
                    *slot = b;
                    n += 1;
                }
                None => break,
            }
        }
        n
    }

    /// Bytes waiting.
    pub fn len(&self) -> usize {
        self.head
            .load(Ordering::Acquire)
            .wrapping_sub(self.tail.load(Ordering::Acquire))
    }

    /// Nothing waiting.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl<const N: usize> Default for IsrRing<N> {
    fn default() -> Self {
        Self::new()
    }
}
