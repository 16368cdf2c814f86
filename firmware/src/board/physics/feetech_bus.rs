//! An emulated Feetech servo bus: a half-duplex UART on a simulated clock, with the
//! servo models ([`SharedServo`]) behind it, so the real
//! [`drivers::feetech::FeetechBus`](crate::drivers::feetech::FeetechBus) runs against
//! it unchanged.
//!
//! - [`FeetechSimBus`] is the UART (`embedded_io::{Read, ReadReady, Write}`):
//!   every byte takes 10 bit times on the line (8N1, [`BusParams::baud`]); a byte sent
//!   is on the wire until its stop bit (the UART's `flush` waits for it), and is echoed
//!   back at that time when [`BusParams::echo`] (a single-wire adapter that hears
//!   itself). A complete instruction packet with a good checksum is answered as an STS
//!   servo would: PING, READ and WRITE by the addressed servo, SYNC WRITE silently,
//!   SYNC READ by each listed servo in turn. A reply starts
//!   [`BusParams::reply_latency_ns`] after the request's (or the previous reply's)
//!   last byte and is readable byte by byte as its bytes arrive.
//! - [`SimDelay`] is the driver's `DelayNs`: it advances the same [`SimClock`], so the
//!   driver's timeouts are counted in simulated time.
//! - Faults on demand: a fraction of replies corrupted (one byte after the header
//!   flipped, seeded: always a bad checksum); a servo unplugged (it answers nothing).
//!   Both are counted per servo in [`EmuStats`], to compare with the driver's
//!   `ServoStats`.
//!
//! Registers: torque enable (40), goal position (42–43), torque limit (48–49, 0–1000
//! of full), present position (56–57) and present speed (58–59) are the servo model's;
//! every other address is plain memory. 16-bit values are STS order (low byte first,
//! bit 15 the sign).

use core::cell::Cell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::vec::Vec;

use embedded_hal::delay::DelayNs;
use embedded_io::{ErrorType, Read, ReadReady, Write};
use rand_core::{Rng, SeedableRng};
use rand_xorshift::XorShiftRng;

use super::feetech_servo::{FeetechServo, ServoParams, SharedServo};
use crate::drivers::feetech::{
    checksum, Series, BROADCAST, GOAL_POSITION, PRESENT_POSITION, READ, SYNC_READ, SYNC_WRITE,
    TORQUE_ENABLE, WRITE,
};

/// Instruction: ping.
pub const PING: u8 = 0x01;
/// Register: torque limit (2 bytes, 0–1000 of full).
pub const TORQUE_LIMIT: u8 = 48;
/// Register: present speed (2 bytes, counts/s).
pub const PRESENT_SPEED: u8 = 58;

/// The simulated time, shared by the bus, its delay and whoever steps the arm (ns).
#[derive(Clone, Debug, Default)]
pub struct SimClock(Rc<Cell<u64>>);

impl SimClock {
    /// A clock at 0.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Now (ns).
    #[must_use]
    pub fn now_ns(&self) -> u64 {
        self.0.get()
    }

    /// Moves time on by `ns`.
    pub fn advance_ns(&self, ns: u64) {
        self.0.set(self.0.get().saturating_add(ns));
    }

    /// Moves time on to `t` (ns) if it is earlier (time never runs back).
    pub fn advance_to(&self, t: u64) {
        if t > self.0.get() {
            self.0.set(t);
        }
    }
}

/// The driver's delay: it waits in simulated time.
#[derive(Clone, Debug)]
pub struct SimDelay(SimClock);

impl DelayNs for SimDelay {
    fn delay_ns(&mut self, ns: u32) {
        self.0.advance_ns(u64::from(ns));
    }
}

/// The line's and the servos' timing and faults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BusParams {
    /// Bits per second (8N1: 10 bits a byte).
    pub baud: u32,
    /// From a request's (or the previous reply's) last byte to a reply's first (ns):
    /// the servo's processing plus its return delay register (0 on an SO-101, as its
    /// set-up writes it; an assumed 20 µs of processing).
    pub reply_latency_ns: u64,
    /// The adapter echoes what is sent.
    pub echo: bool,
    /// Fraction of replies corrupted (0..=1).
    pub corruption: f64,
    /// Seed of the corruption.
    pub seed: u64,
}

impl Default for BusParams {
    fn default() -> Self {
        Self {
            baud: 1_000_000,
            reply_latency_ns: 20_000,
            echo: false,
            corruption: 0.0,
            seed: 0,
        }
    }
}

/// One servo's traffic as the emulator saw it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EmuStats {
    /// Requests addressed to it (its id, or broadcast naming it).
    pub requests: u32,
    /// Replies it sent.
    pub replies: u32,
    /// Replies corrupted on the line.
    pub corrupted: u32,
    /// Replies it did not send (unplugged).
    pub unanswered: u32,
    /// Goal positions written.
    pub goals: u32,
}

struct Slot {
    id: u8,
    servo: SharedServo,
    unplugged: bool,
    memory: [u8; 256],
    stats: EmuStats,
}

/// The emulated bus: the UART the driver talks to, the servos behind it.
pub struct FeetechSimBus {
    clock: SimClock,
    params: BusParams,
    slots: Vec<Slot>,
    /// Bytes on their way to the driver: (arrival time ns, byte), in time order.
    rx: VecDeque<(u64, u8)>,
    /// Bytes received from the driver, not yet a whole packet.
    inbox: Vec<u8>,
    /// When the driver's transmitter is free again (ns).
    tx_free: u64,
    /// When the servos' side of the line is free again (ns).
    line_free: u64,
    rng: XorShiftRng,
    bad_requests: u32,
}

impl FeetechSimBus {
    /// A bus with `servos` (bus id, servo) on `clock`.
    #[must_use]
    pub fn new(clock: SimClock, servos: Vec<(u8, SharedServo)>, params: BusParams) -> Self {
        Self {
            clock,
            params,
            slots: servos
                .into_iter()
                .map(|(id, servo)| Slot {
                    id,
                    servo,
                    unplugged: false,
                    memory: [0; 256],
                    stats: EmuStats::default(),
                })
                .collect(),
            rx: VecDeque::new(),
            inbox: Vec::new(),
            tx_free: 0,
            line_free: 0,
            rng: XorShiftRng::seed_from_u64(params.seed),
            bad_requests: 0,
        }
    }

    /// An arm of STS3215s (`params`), ids 1, 2, …, at output angles `q0`, on a new
    /// clock: the bus and the servos (to hand to the arm as its joints' actuators).
    #[must_use]
    pub fn sts3215_arm(
        q0: &[f64],
        servo: ServoParams,
        params: BusParams,
    ) -> (Self, Vec<SharedServo>) {
        let servos: Vec<SharedServo> = q0
            .iter()
            .map(|&q| SharedServo::new(FeetechServo::new(servo, q)))
            .collect();
        let ids = servos
            .iter()
            .cloned()
            .enumerate()
            .map(|(i, s)| (u8::try_from(i + 1).unwrap_or(u8::MAX), s))
            .collect();
        (Self::new(SimClock::new(), ids, params), servos)
    }

    /// The clock.
    #[must_use]
    pub fn clock(&self) -> &SimClock {
        &self.clock
    }

    /// A delay on the bus's clock (for the driver).
    #[must_use]
    pub fn delay(&self) -> SimDelay {
        SimDelay(self.clock.clone())
    }

    /// The bus parameters.
    #[must_use]
    pub fn params(&self) -> &BusParams {
        &self.params
    }

    /// Sets the fraction of replies corrupted.
    pub fn set_corruption(&mut self, fraction: f64) {
        self.params.corruption = fraction;
    }

    /// Unplugs (or plugs back) the servo with bus id `id`; false when there is none.
    pub fn set_unplugged(&mut self, id: u8, unplugged: bool) -> bool {
        self.slot_mut(id).map(|s| s.unplugged = unplugged).is_some()
    }

    /// The emulator's counts for servo `id`.
    #[must_use]
    pub fn stats(&self, id: u8) -> EmuStats {
        self.slots
            .iter()
            .find(|s| s.id == id)
            .map(|s| s.stats)
            .unwrap_or_default()
    }

    /// Instruction packets refused (bad checksum, unknown instruction).
    #[must_use]
    pub fn bad_requests(&self) -> u32 {
        self.bad_requests
    }

    /// The servo with bus id `id`.
    #[must_use]
    pub fn servo(&self, id: u8) -> Option<&SharedServo> {
        self.slots.iter().find(|s| s.id == id).map(|s| &s.servo)
    }

    /// Time until everything sent and answered has crossed the line (ns from now; 0:
    /// the line is idle).
    #[must_use]
    pub fn busy_ns(&self) -> u64 {
        let end = self.tx_free.max(self.line_free);
        end.saturating_sub(self.clock.now_ns())
    }

    fn slot_mut(&mut self, id: u8) -> Option<&mut Slot> {
        self.slots.iter_mut().find(|s| s.id == id)
    }

    fn byte_ns(&self) -> u64 {
        10_000_000_000 / u64::from(self.params.baud.max(1))
    }

    /// Queues `bytes` for the driver, arriving one byte time apart from `start`.
    fn queue(&mut self, start: u64, bytes: &[u8]) -> u64 {
        let b = self.byte_ns();
        let mut t = start;
        for &byte in bytes {
            t += b;
            let at = self.rx.partition_point(|(when, _)| *when <= t);
            self.rx.insert(at, (t, byte));
        }
        t
    }

    /// Answers with `params` from servo slot `k` (if plugged in), after `after` (ns);
    /// the time its reply ends (or `after` when none is sent).
    fn reply(&mut self, k: usize, params: &[u8], after: u64) -> u64 {
        // A uniform draw in [0, 1) from the top 53 bits.
        #[allow(clippy::cast_precision_loss)]
        let u = (self.rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let corrupt = u < self.params.corruption;
        let pick = self.rng.next_u32();
        let Some(slot) = self.slots.get_mut(k) else {
            return after;
        };
        if slot.unplugged {
            slot.stats.unanswered += 1;
            return after;
        }
        slot.stats.replies += 1;
        let Ok(len) = u8::try_from(params.len() + 2) else {
            return after;
        };
        let mut r = Vec::with_capacity(params.len() + 6);
        r.extend_from_slice(&[0xFF, 0xFF, slot.id, len, 0]);
        r.extend_from_slice(params);
        r.push(checksum(r.get(2..).unwrap_or(&[])));
        if corrupt {
            slot.stats.corrupted += 1;
            // One byte from the error byte on, flipped by a non-zero mask: the sum
            // changes, so the checksum fails; the header and length stay.
            let span = r.len() - 4;
            let at = 4 + (pick as usize) % span;
            let mask = ((pick >> 16) as u8) | 1;
            if let Some(b) = r.get_mut(at) {
                *b ^= mask;
            }
        }
        let start = after.max(self.line_free) + self.params.reply_latency_ns;
        let end = self.queue(start, &r);
        self.line_free = end;
        end
    }

    /// Register `addr` of servo slot `k` (a byte).
    fn register(&self, k: usize, addr: u8) -> u8 {
        let Some(slot) = self.slots.get(k) else {
            return 0;
        };
        let word = |v: i32, hi: bool| {
            let [lo, h] = Series::Sts.encode(v);
            if hi {
                h
            } else {
                lo
            }
        };
        slot.servo.with(|s| match addr {
            TORQUE_ENABLE => u8::from(s.torque_enabled()),
            a if a == GOAL_POSITION || a == GOAL_POSITION + 1 => word(s.goal(), a != GOAL_POSITION),
            a if a == TORQUE_LIMIT || a == TORQUE_LIMIT + 1 => {
                #[allow(clippy::cast_possible_truncation)]
                let l = (s.torque_limit() * 1000.0).round() as i32;
                word(l, a != TORQUE_LIMIT)
            }
            a if a == PRESENT_POSITION || a == PRESENT_POSITION + 1 => {
                word(s.present_counts(), a != PRESENT_POSITION)
            }
            a if a == PRESENT_SPEED || a == PRESENT_SPEED + 1 => {
                word(s.present_speed(), a != PRESENT_SPEED)
            }
            a => slot.memory.get(usize::from(a)).copied().unwrap_or(0),
        })
    }

    /// Writes `data` from register `addr` on in servo slot `k`.
    fn write_registers(&mut self, k: usize, addr: u8, data: &[u8]) {
        let Some(slot) = self.slots.get_mut(k) else {
            return;
        };
        for (i, &b) in data.iter().enumerate() {
            if let Some(m) = slot.memory.get_mut(usize::from(addr) + i) {
                *m = b;
            }
        }
        let word = |a: u8| {
            let lo = slot.memory.get(usize::from(a)).copied().unwrap_or(0);
            let hi = slot.memory.get(usize::from(a) + 1).copied().unwrap_or(0);
            Series::Sts.decode([lo, hi])
        };
        let end = usize::from(addr) + data.len();
        let covers =
            |a: u8, n: usize| usize::from(addr) <= usize::from(a) && end >= usize::from(a) + n;
        if covers(TORQUE_ENABLE, 1) {
            let on = slot
                .memory
                .get(usize::from(TORQUE_ENABLE))
                .copied()
                .unwrap_or(0)
                != 0;
            slot.servo.with(|s| s.set_torque_enabled(on));
        }
        if covers(GOAL_POSITION, 2) {
            let g = word(GOAL_POSITION);
            slot.stats.goals += 1;
            slot.servo.with(|s| s.set_goal(g));
        }
        if covers(TORQUE_LIMIT, 2) {
            let l = f64::from(word(TORQUE_LIMIT)) / 1000.0;
            slot.servo.with(|s| s.set_torque_limit(l));
        }
    }

    fn index(&self, id: u8) -> Option<usize> {
        self.slots.iter().position(|s| s.id == id)
    }

    /// Handles one instruction packet whose last byte left the driver at `end`.
    fn handle(&mut self, pkt: &[u8], end: u64) {
        let (Some(&id), Some(&instr)) = (pkt.get(2), pkt.get(4)) else {
            return;
        };
        let body = pkt.get(2..pkt.len().saturating_sub(1)).unwrap_or(&[]);
        if pkt.last().copied() != Some(checksum(body)) {
            self.bad_requests += 1;
            return;
        }
        let params = pkt.get(5..pkt.len().saturating_sub(1)).unwrap_or(&[]);
        let mut t = end;
        match instr {
            PING | READ | WRITE => {
                if id == BROADCAST {
                    if instr == WRITE {
                        if let Some((&addr, data)) = params.split_first() {
                            for k in 0..self.slots.len() {
                                self.write_registers(k, addr, data);
                            }
                        }
                    }
                    return;
                }
                let Some(k) = self.index(id) else { return };
                if let Some(s) = self.slots.get_mut(k) {
                    s.stats.requests += 1;
                }
                let answer: Vec<u8> = match (instr, params) {
                    (READ, [addr, n, ..]) => (0..*n)
                        .map(|i| self.register(k, addr.wrapping_add(i)))
                        .collect(),
                    (WRITE, [addr, data @ ..]) => {
                        if !self.slots.get(k).is_some_and(|s| s.unplugged) {
                            self.write_registers(k, *addr, data);
                        }
                        Vec::new()
                    }
                    _ => Vec::new(),
                };
                self.reply(k, &answer, t);
            }
            SYNC_WRITE => {
                let (Some(&addr), Some(&n)) = (params.first(), params.get(1)) else {
                    return;
                };
                let n = usize::from(n);
                for rec in params.get(2..).unwrap_or(&[]).chunks(n + 1) {
                    let (Some(&sid), Some(data)) = (rec.first(), rec.get(1..)) else {
                        continue;
                    };
                    if data.len() != n {
                        continue;
                    }
                    if let Some(k) = self.index(sid) {
                        let unplugged = self.slots.get(k).is_some_and(|s| s.unplugged);
                        if let Some(s) = self.slots.get_mut(k) {
                            s.stats.requests += 1;
                        }
                        if !unplugged {
                            self.write_registers(k, addr, data);
                        }
                    }
                }
            }
            SYNC_READ => {
                let (Some(&addr), Some(&n)) = (params.first(), params.get(1)) else {
                    return;
                };
                for &sid in params.get(2..).unwrap_or(&[]) {
                    let Some(k) = self.index(sid) else { continue };
                    if let Some(s) = self.slots.get_mut(k) {
                        s.stats.requests += 1;
                    }
                    let answer: Vec<u8> = (0..n)
                        .map(|i| self.register(k, addr.wrapping_add(i)))
                        .collect();
                    // Each servo answers after the previous reply (or the request).
                    t = self.reply(k, &answer, t);
                }
            }
            _ => self.bad_requests += 1,
        }
    }

    /// Takes every complete packet from the inbox.
    fn parse(&mut self, end: u64) {
        loop {
            // Resynchronise on the header.
            let start = self
                .inbox
                .windows(2)
                .position(|w| w == [0xFF, 0xFF])
                .unwrap_or(self.inbox.len().saturating_sub(1));
            if start > 0 {
                self.bad_requests += 1;
                self.inbox.drain(..start);
            }
            let Some(&len) = self.inbox.get(3) else {
                return;
            };
            let n = 4 + usize::from(len);
            if self.inbox.len() < n {
                return;
            }
            let pkt: Vec<u8> = self.inbox.drain(..n).collect();
            self.handle(&pkt, end);
        }
    }
}

impl ErrorType for FeetechSimBus {
    type Error = core::convert::Infallible;
}

impl ReadReady for FeetechSimBus {
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        let now = self.clock.now_ns();
        Ok(self.rx.front().is_some_and(|(t, _)| *t <= now))
    }
}

impl Read for FeetechSimBus {
    /// The bytes that have arrived; when none has yet, waits (in simulated time) for
    /// the next one; 0 when nothing is on its way.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        if buf.is_empty() {
            return Ok(0);
        }
        if let Some(&(t, _)) = self.rx.front() {
            self.clock.advance_to(t);
        }
        let now = self.clock.now_ns();
        let mut n = 0;
        for slot in buf.iter_mut() {
            match self.rx.front() {
                Some(&(t, b)) if t <= now => {
                    *slot = b;
                    self.rx.pop_front();
                    n += 1;
                }
                _ => break,
            }
        }
        Ok(n)
    }
}

impl Write for FeetechSimBus {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        let b = self.byte_ns();
        let mut t = self.tx_free.max(self.clock.now_ns());
        for &byte in buf {
            t += b;
            if self.params.echo {
                let at = self.rx.partition_point(|(when, _)| *when <= t);
                self.rx.insert(at, (t, byte));
            }
            self.inbox.push(byte);
        }
        self.tx_free = t;
        self.parse(t);
        Ok(buf.len())
    }

    /// Waits until the last byte has left (simulated time).
    fn flush(&mut self) -> Result<(), Self::Error> {
        self.clock.advance_to(self.tx_free);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec;

    fn packet(id: u8, instr: u8, params: &[u8]) -> Vec<u8> {
        let mut p = vec![0xFF, 0xFF, id, params.len() as u8 + 2, instr];
        p.extend_from_slice(params);
        p.push(checksum(&p[2..]));
        p
    }

    fn read_all(bus: &mut FeetechSimBus) -> Vec<u8> {
        let mut out = Vec::new();
        let mut b = [0u8; 64];
        loop {
            let n = bus.read(&mut b).unwrap();
            if n == 0 {
                return out;
            }
            out.extend_from_slice(&b[..n]);
        }
    }

    #[test]
    fn ping_read_write_answer_at_line_speed() {
        let (mut bus, servos) =
            FeetechSimBus::sts3215_arm(&[0.0, 0.1], ServoParams::sts3215(), BusParams::default());
        bus.write_all(&packet(2, PING, &[])).unwrap();
        bus.flush().unwrap();
        // 6 bytes out at 10 µs each.
        assert_eq!(bus.clock().now_ns(), 60_000);
        assert!(!bus.read_ready().unwrap(), "the reply is not there yet");
        let r = read_all(&mut bus);
        assert_eq!(r, vec![0xFF, 0xFF, 2, 2, 0, checksum(&[2, 2, 0])]);
        // latency 20 µs + 6 bytes of 10 µs after the request.
        assert_eq!(bus.clock().now_ns(), 60_000 + 20_000 + 60_000);
        // Present position of servo 2: 2048 + round(0.1 · 4096/2π) = 2113.
        bus.write_all(&packet(2, READ, &[PRESENT_POSITION, 2]))
            .unwrap();
        let r = read_all(&mut bus);
        assert_eq!(Series::Sts.decode([r[5], r[6]]), 2113);
        // A goal written reaches the model.
        bus.write_all(&packet(1, WRITE, &[GOAL_POSITION, 0x10, 0x09]))
            .unwrap();
        read_all(&mut bus);
        assert_eq!(servos[0].with(|s| s.goal()), 0x0910);
        assert_eq!(bus.stats(1).goals, 1);
        assert_eq!(bus.bad_requests(), 0);
    }

    #[test]
    fn corruption_is_seeded_and_counted_and_unplugged_servos_are_silent() {
        let params = BusParams {
            corruption: 0.25,
            seed: 7,
            echo: true,
            ..BusParams::default()
        };
        let (mut bus, _) = FeetechSimBus::sts3215_arm(&[0.0; 3], ServoParams::sts3215(), params);
        bus.set_unplugged(3, true);
        let mut bad = 0;
        for _ in 0..400 {
            let req = packet(BROADCAST, SYNC_READ, &[PRESENT_POSITION, 2, 1, 2, 3]);
            bus.write_all(&req).unwrap();
            bus.flush().unwrap();
            let r = read_all(&mut bus);
            assert_eq!(&r[..req.len()], &req[..], "the echo comes first");
            let replies = &r[req.len()..];
            assert_eq!(replies.len(), 16, "two replies of 8 bytes, servo 3 silent");
            for p in replies.chunks(8) {
                assert_eq!(&p[..4], &[0xFF, 0xFF, p[2], 4]);
                if checksum(&p[2..7]) != p[7] {
                    bad += 1;
                }
            }
        }
        let counted = bus.stats(1).corrupted + bus.stats(2).corrupted;
        assert_eq!(bad, counted, "every corrupted reply fails its checksum");
        assert!((150..250).contains(&counted), "{counted} of 800 at 25 %");
        assert_eq!(bus.stats(3).unanswered, 400);
        assert_eq!(bus.stats(3).replies, 0);
    }
}
