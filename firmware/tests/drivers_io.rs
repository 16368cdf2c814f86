//! The `embedded-io` → byte-link adapter and the interrupt ring: partial reads and
//! writes, "nothing ready", errors counted, and ring overruns reaching the
//! controller's telemetry counters.

use std::collections::VecDeque;
use std::sync::atomic::AtomicU32;

use chasles_firmware::hardware::{ByteChannel, JointError, JointIo, TickSource};
use chasles_firmware::io::{IoChannel, IsrRing};
use chasles_firmware::{model, Config, Controller, Identity};
use chasles_wire::{self as wire, Command, CostUnit, Reply, Request};
use embedded_io::{ErrorKind, ErrorType, Read, ReadReady, Write, WriteReady};
use proptest::prelude::*;

#[derive(Debug, Clone, Copy, PartialEq)]
struct PortError(ErrorKind);
impl embedded_io::Error for PortError {
    fn kind(&self) -> ErrorKind {
        self.0
    }
}

/// A scripted serial port: what it has to read, how much it takes per write, and
/// errors to return.
#[derive(Default)]
struct Port {
    rx: VecDeque<u8>,
    rx_chunk: usize,
    tx: Vec<u8>,
    tx_room: usize,
    tx_chunk: usize,
    read_errors: VecDeque<ErrorKind>,
    write_errors: VecDeque<ErrorKind>,
    blocked_reads: u32,
}
impl ErrorType for Port {
    type Error = PortError;
}
impl ReadReady for Port {
    fn read_ready(&mut self) -> Result<bool, PortError> {
        Ok(!self.rx.is_empty() || !self.read_errors.is_empty())
    }
}
impl Read for Port {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, PortError> {
        if let Some(k) = self.read_errors.pop_front() {
            return Err(PortError(k));
        }
        if self.rx.is_empty() {
            // A real port would block here: the adapter must never get this far.
            self.blocked_reads += 1;
            return Ok(0);
        }
        let n = buf.len().min(self.rx.len()).min(self.rx_chunk.max(1));
        for b in buf.iter_mut().take(n) {
            *b = self.rx.pop_front().unwrap();
        }
        Ok(n)
    }
}
impl WriteReady for Port {
    fn write_ready(&mut self) -> Result<bool, PortError> {
        Ok(self.tx_room > 0 || !self.write_errors.is_empty())
    }
}
impl Write for Port {
    fn write(&mut self, buf: &[u8]) -> Result<usize, PortError> {
        if let Some(k) = self.write_errors.pop_front() {
            return Err(PortError(k));
        }
        assert!(self.tx_room > 0, "write while not ready would block");
        let n = buf.len().min(self.tx_room).min(self.tx_chunk.max(1));
        self.tx.extend_from_slice(&buf[..n]);
        self.tx_room -= n;
        Ok(n)
    }
    fn flush(&mut self) -> Result<(), PortError> {
        Ok(())
    }
}

#[test]
fn nothing_ready_reads_nothing_without_blocking() {
    let mut l = IoChannel::new(Port::default());
    let mut buf = [0u8; 8];
    assert_eq!(l.read(&mut buf), 0);
    assert_eq!(l.write(b"abc"), 0, "no room: nothing taken");
    assert_eq!(l.port_mut().blocked_reads, 0);
    assert_eq!(l.stats().errors, 0);
}

proptest! {
    /// Whatever the chunking on each side, every byte arrives once, in order, and a
    /// write takes exactly what the port had room for.
    #[test]
    fn partial_reads_and_writes_lose_and_repeat_nothing(
        data in proptest::collection::vec(any::<u8>(), 0..600),
        rx_chunk in 1usize..40,
        buf_len in 1usize..70,
        tx_chunk in 1usize..40,
        room in 0usize..700,
    ) {
        let mut l = IoChannel::new(Port {
            rx: data.iter().copied().collect(),
            rx_chunk,
            tx_room: room,
            tx_chunk,
            ..Port::default()
        });
        let mut got = Vec::new();
        let mut buf = vec![0u8; buf_len];
        loop {
            let n = l.read(&mut buf);
            if n == 0 { break; }
            prop_assert!(n <= buf_len);
            got.extend_from_slice(&buf[..n]);
        }
        prop_assert_eq!(&got, &data);
        let took = l.write(&data);
        prop_assert_eq!(took, data.len().min(room));
        prop_assert_eq!(&l.port_mut().tx[..], &data[..took]);
        prop_assert_eq!(l.port_mut().blocked_reads, 0);
    }
}

#[test]
fn errors_are_counted_and_interrupted_is_not() {
    let mut l = IoChannel::new(Port {
        rx: b"xy".iter().copied().collect(),
        rx_chunk: 8,
        tx_room: 8,
        tx_chunk: 8,
        read_errors: [ErrorKind::InvalidData, ErrorKind::Interrupted].into(),
        write_errors: [ErrorKind::Other].into(),
        ..Port::default()
    });
    let mut buf = [0u8; 8];
    assert_eq!(l.read(&mut buf), 0, "framing error: nothing read");
    assert_eq!(l.read(&mut buf), 0, "interrupted: retried next call");
    assert_eq!(l.read(&mut buf), 2);
    assert_eq!(&buf[..2], b"xy");
    assert_eq!(l.read_errors(), 1);
    assert_eq!(l.write(b"hello"), 0, "write error: nothing taken");
    assert_eq!(l.write(b"hello"), 5);
    assert_eq!(l.write_errors(), 1);
    assert_eq!(l.stats().errors, 2);
}

#[test]
fn the_ring_counts_what_it_drops_and_keeps_order() {
    static DROPPED: AtomicU32 = AtomicU32::new(0);
    let ring: IsrRing<16> = IsrRing::new();
    for b in 0..40u8 {
        ring.push_or_count(b, &DROPPED);
    }
    assert_eq!(ring.len(), 16);
    assert_eq!(DROPPED.load(std::sync::atomic::Ordering::Relaxed), 24);
    let mut buf = [0u8; 32];
    assert_eq!(ring.pop_into(&mut buf), 16);
    assert_eq!(&buf[..16], &(0..16).collect::<Vec<u8>>()[..]);
    assert!(ring.is_empty());
    // Free-running indices wrap cleanly.
    for round in 0..100u8 {
        assert!(ring.push(round));
        assert_eq!(ring.pop(), Some(round));
    }
}

#[test]
fn the_ring_is_sound_across_threads() {
    static DROPPED: AtomicU32 = AtomicU32::new(0);
    static RING: IsrRing<64> = IsrRing::new();
    const TOTAL: u32 = 200_000;
    let producer = std::thread::spawn(|| {
        for i in 0..TOTAL {
            RING.push_or_count((i % 251) as u8, &DROPPED);
        }
    });
    let mut got = 0u32;
    while !producer.is_finished() || !RING.is_empty() {
        if RING.pop().is_some() {
            got += 1;
        }
    }
    producer.join().unwrap();
    let dropped = DROPPED.load(std::sync::atomic::Ordering::Relaxed);
    assert_eq!(got + dropped, TOTAL, "every byte delivered or counted");
}

/// A ring overrun reaches the controller's telemetry counters through the link.
#[test]
fn ring_overruns_show_in_the_telemetry_counters() {
    static DROPPED: AtomicU32 = AtomicU32::new(0);
    static RX: IsrRing<64> = IsrRing::new();

    struct RingPort;
    impl ErrorType for RingPort {
        type Error = core::convert::Infallible;
    }
    impl ReadReady for RingPort {
        fn read_ready(&mut self) -> Result<bool, Self::Error> {
            Ok(!RX.is_empty())
        }
    }
    impl Read for RingPort {
        fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
            Ok(RX.pop_into(buf))
        }
    }
    impl WriteReady for RingPort {
        fn write_ready(&mut self) -> Result<bool, Self::Error> {
            Ok(true)
        }
    }
    impl Write for RingPort {
        fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
            Ok(buf.len())
        }
        fn flush(&mut self) -> Result<(), Self::Error> {
            Ok(())
        }
    }
    struct Still;
    impl JointIo<6> for Still {
        fn read_positions(&mut self) -> Result<[f32; 6], JointError> {
            Ok(model::READY)
        }
        fn command_velocities(&mut self, _: &[f32; 6]) -> Result<(), JointError> {
            Ok(())
        }
    }
    struct Clock(u32);
    impl TickSource for Clock {
        fn now(&self) -> u32 {
            self.0
        }
        fn step_cost(&self) -> u32 {
            0
        }
    }
    let chain = model::ur5().unwrap();
    let mut ctl = Controller::try_new(
        chain,
        Config::default(),
        Identity::new("test", CostUnit::Cycles),
    )
    .unwrap();
    let mut link = IoChannel::new(RingPort).with_overrun_counter(&DROPPED);
    ctl.tick(&mut Still, &mut link, &Clock(0));
    assert_eq!(ctl.counters().rx_overruns, 0);
    // 100 bytes of noise land between two ticks: 36 do not fit.
    for _ in 0..100 {
        RX.push_or_count(0x55, &DROPPED);
    }
    ctl.tick(&mut Still, &mut link, &Clock(1));
    assert_eq!(ctl.counters().rx_overruns, 36);
    // And a GetState reply carries it.
    let frame = wire::encode(&Request {
        seq: 9,
        command: Command::GetState,
    })
    .unwrap();
    RX.push(0);
    for b in frame.iter() {
        assert!(RX.push(*b));
    }
    ctl.tick(&mut Still, &mut link, &Clock(2));
    assert_eq!(
        ctl.counters().frames_ok,
        1,
        "the request behind the noise served"
    );
    let reply = ctl.handle(Command::GetState).unwrap();
    let Reply::State(t) = reply else {
        panic!("{reply:?}")
    };
    assert_eq!(t.counters.rx_overruns, 36);
}
