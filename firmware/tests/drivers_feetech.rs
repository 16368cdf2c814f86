//! The Feetech STS driver against an emulated servo bus: a fake UART that parses the
//! instruction packets and answers as the servos would (sync read in id order, sync
//! write applied silently), with servos that can be made silent, corrupt or erroring.

use std::collections::VecDeque;
use std::convert::Infallible;

use chasles_firmware::drivers::feetech::{
    checksum, BusConfig, FeetechBus, Series, ServoCal, GOAL_POSITION, PRESENT_POSITION, SYNC_READ,
    SYNC_WRITE,
};
use chasles_firmware::hardware::{JointFault, JointIo, NoChannel, TickSource};
use chasles_firmware::{model, Config, Controller, Identity};
use chasles_wire::{CostUnit, Fault};
use embedded_hal::delay::DelayNs;
use embedded_io::{ErrorType, Read, ReadReady, Write};

#[derive(Clone, Copy, Default)]
struct Servo {
    id: u8,
    raw: i32,
    silent: bool,
    corrupt: bool,
    error_bits: u8,
}

/// The servos behind a half-duplex line.
struct Bus {
    servos: Vec<Servo>,
    inbox: Vec<u8>,
    outbox: VecDeque<u8>,
    echo: bool,
    sync_writes: u32,
}
impl ErrorType for Bus {
    type Error = Infallible;
}
impl ReadReady for Bus {
    fn read_ready(&mut self) -> Result<bool, Infallible> {
        Ok(!self.outbox.is_empty())
    }
}
impl Read for Bus {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        let n = buf.len().min(self.outbox.len());
        for b in buf.iter_mut().take(n) {
            *b = self.outbox.pop_front().unwrap();
        }
        Ok(n)
    }
}
impl Write for Bus {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        if self.echo {
            self.outbox.extend(buf.iter().copied());
        }
        self.inbox.extend_from_slice(buf);
        self.parse();
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}
impl Bus {
    fn new(raws: &[i32]) -> Self {
        Self {
            servos: raws
                .iter()
                .enumerate()
                .map(|(i, &raw)| Servo {
                    id: i as u8 + 1,
                    raw,
                    ..Servo::default()
                })
                .collect(),
            inbox: Vec::new(),
            outbox: VecDeque::new(),
            echo: false,
            sync_writes: 0,
        }
    }

    /// Answers every complete instruction packet in the inbox.
    fn parse(&mut self) {
        loop {
            let p = &self.inbox;
            if p.len() < 6 {
                return;
            }
            assert_eq!(&p[..2], &[0xFF, 0xFF], "packet header");
            let len = usize::from(p[3]);
            if p.len() < 4 + len {
                return;
            }
            let pkt: Vec<u8> = self.inbox.drain(..4 + len).collect();
            let body = &pkt[2..pkt.len() - 1];
            assert_eq!(checksum(body), pkt[pkt.len() - 1], "instruction checksum");
            let (id, instr, params) = (pkt[2], pkt[4], &pkt[5..pkt.len() - 1]);
            assert_eq!(id, 0xFE, "sync instructions are broadcast");
            match instr {
                SYNC_READ => {
                    assert_eq!(&params[..2], &[PRESENT_POSITION, 2]);
                    for &sid in &params[2..] {
                        let Some(s) = self.servos.iter().find(|s| s.id == sid).copied() else {
                            continue;
                        };
                        if s.silent {
                            continue;
                        }
                        let v = Series::Sts.encode(s.raw);
                        let mut r = vec![0xFF, 0xFF, s.id, 4, s.error_bits, v[0], v[1]];
                        let mut c = checksum(&r[2..]);
                        if s.corrupt {
                            c ^= 0x5A;
                        }
                        r.push(c);
                        self.outbox.extend(r);
                    }
                }
                SYNC_WRITE => {
                    self.sync_writes += 1;
                    let (addr, dlen) = (params[0], usize::from(params[1]));
                    for rec in params[2..].chunks(dlen + 1) {
                        if let Some(s) = self.servos.iter_mut().find(|s| s.id == rec[0]) {
                            if addr == GOAL_POSITION && dlen == 2 {
                                // The emulated servo reaches its goal at once.
                                s.raw = Series::Sts.decode([rec[1], rec[2]]);
                            }
                        }
                    }
                }
                other => panic!("unexpected instruction {other:#x}"),
            }
        }
    }
}

/// A delay that only counts (the timeout is counted in polls).
#[derive(Default)]
struct Delay {
    us: u64,
}
impl DelayNs for Delay {
    fn delay_ns(&mut self, ns: u32) {
        self.us += u64::from(ns) / 1000;
    }
}

fn cal(n: usize) -> Vec<ServoCal> {
    (0..n)
        .map(|i| {
            let mut c = ServoCal::sts3215(i as u8 + 1);
            c.reversed = i % 2 == 1;
            c.zero = 2048 + 10 * i as i32;
            c
        })
        .collect()
}

fn bus6(raws: [i32; 6], echo: bool) -> FeetechBus<Bus, Delay, 6> {
    let mut b = Bus::new(&raws);
    b.echo = echo;
    let cfg = BusConfig {
        echo,
        // Every lost reply is the joint's error here (the tolerance is tested below).
        max_missed: 0,
        ..BusConfig::default()
    };
    FeetechBus::new(b, Delay::default(), cal(6).try_into().unwrap(), cfg)
}

#[test]
fn reads_positions_with_offsets_and_directions() {
    for echo in [false, true] {
        let raws = [2048, 2058 + 512, 2068 + 1024, 2078 - 300, 2088, 2098 - 2000];
        let mut d = bus6(raws, echo);
        let q = d.read_positions().unwrap();
        let k = 4096.0 / std::f32::consts::TAU;
        let want = [0.0, -512.0 / k, 1024.0 / k, 300.0 / k, 0.0, 2000.0 / k];
        for (a, b) in q.iter().zip(want.iter()) {
            assert!((a - b).abs() < 1e-5, "echo {echo}: {q:?} vs {want:?}");
        }
    }
}

#[test]
fn goals_integrate_velocities_and_are_sync_written() {
    let mut d = bus6([2048, 2058, 2068, 2078, 2088, 2098], false);
    d.read_positions().unwrap();
    // 1 rad/s on joint 0 and -1 rad/s on joint 1 (reversed) for 100 ticks of 1 ms.
    for _ in 0..100 {
        d.command_velocities(&[1.0, -1.0, 0.0, 0.0, 0.0, 0.0])
            .unwrap();
        d.read_positions().unwrap();
    }
    assert_eq!(d.uart_mut().sync_writes, 100);
    let q = d.read_positions().unwrap();
    assert!((q[0] - 0.1).abs() < 2e-3, "{q:?}");
    assert!((q[1] + 0.1).abs() < 2e-3, "{q:?}");
    let k = 4096.0 / std::f32::consts::TAU;
    assert!((d.uart_mut().servos[1].raw - (2058 + (0.1 * k).round() as i32)).abs() <= 1);
}

#[test]
fn a_silent_servo_is_no_reply_on_its_joint() {
    let mut d = bus6([2048; 6], false);
    d.uart_mut().servos[3].silent = true;
    let e = d.read_positions().unwrap_err();
    assert_eq!((e.joint, e.cause), (3, JointFault::NoReply));
    assert_eq!(d.stats(3).no_reply, 1);
    // The timeout (1 ms) was waited once, not forever.
    let waited = d.delay().us;
    assert!(waited < 1100, "waited {waited} µs");
    // The last servo silent: its reply never comes and the full timeout is waited.
    let mut d = bus6([2048; 6], false);
    d.uart_mut().servos[5].silent = true;
    let e = d.read_positions().unwrap_err();
    assert_eq!((e.joint, e.cause), (5, JointFault::NoReply));
    let waited = d.delay().us;
    assert!((1000..1100).contains(&waited), "waited {waited} µs");
}

#[test]
fn corrupted_and_erroring_replies_name_their_joint() {
    let mut d = bus6([2048; 6], false);
    d.uart_mut().servos[2].corrupt = true;
    let e = d.read_positions().unwrap_err();
    assert_eq!((e.joint, e.cause), (2, JointFault::Checksum));
    // The next read starts clean (stale bytes drained) and still finds it.
    let e = d.read_positions().unwrap_err();
    assert_eq!((e.joint, e.cause), (2, JointFault::Checksum));
    d.uart_mut().servos[2].corrupt = false;
    d.uart_mut().servos[5].error_bits = 0x20; // overload
    let e = d.read_positions().unwrap_err();
    assert_eq!((e.joint, e.cause), (5, JointFault::Device(0x20)));
    d.uart_mut().servos[5].error_bits = 0;
    d.uart_mut().servos[0].id = 9; // answers as someone else
    let e = d.read_positions().unwrap_err();
    assert_eq!(e.joint, 0);
    assert!(matches!(
        e.cause,
        JointFault::NoReply | JointFault::Malformed
    ));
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

/// Through the controller: a servo that stops answering faults the arm with
/// `SensorFault` naming its joint, and no goal is sent once faulted.
#[test]
fn a_silent_servo_faults_the_controller_with_its_joint() {
    let raws = model::READY.map(|q| 2048 + (q * 4096.0 / std::f32::consts::TAU).round() as i32);
    let mut d = FeetechBus::new(
        Bus::new(&raws),
        Delay::default(),
        core::array::from_fn(|i| ServoCal::sts3215(i as u8 + 1)),
        BusConfig::default(),
    );
    let chain = model::ur5().unwrap();
    let mut ctl = Controller::try_new(
        chain,
        Config::default(),
        Identity::new("t", CostUnit::Cycles),
    )
    .unwrap();
    for t in 0..5 {
        ctl.tick(&mut d, &mut NoChannel, &Clock(t));
    }
    assert_eq!(ctl.fault(), None);
    assert!((ctl.positions()[1] - model::READY[1]).abs() < 2e-3);
    d.uart_mut().servos[4].silent = true;
    // One bus read a tick, two lost replies tolerated: the third, in the third tick,
    // is the joint's error.
    for t in 5..7 {
        ctl.tick(&mut d, &mut NoChannel, &Clock(t));
        assert_eq!(ctl.fault(), None);
    }
    assert_eq!(d.stats(4).no_reply, 2);
    ctl.tick(&mut d, &mut NoChannel, &Clock(7));
    assert_eq!(ctl.fault(), Some(Fault::SensorFault { joint: 4 }));
    assert!(d.uart_mut().inbox.is_empty());
}

fn sts_cal(zero: i32, reversed: bool) -> chasles_firmware::calibration::Calibration {
    chasles_firmware::calibration::Calibration::new(
        chasles_wire::DriveCal {
            kind: chasles_wire::DriveKind::AbsoluteEncoder,
            id: 0,
            counts_per_unit: 4096.0 / std::f32::consts::TAU,
            counts_per_turn: 4096,
            reversed,
            zero,
        },
        -1.5,
        1.5,
    )
}

#[test]
fn a_joint_crossing_the_encoder_wrap_reads_and_moves_continuously() {
    let k = 4096.0 / std::f32::consts::TAU;
    let mut d = FeetechBus::new(
        Bus::new(&[4090]),
        Delay::default(),
        [ServoCal::sts3215(1)],
        BusConfig::default(),
    );
    // The zero at raw 4000: raw 4090 is +90 counts, raw 5 (past the wrap) +101.
    d.set_calibration(&[sts_cal(4000, false)]).unwrap();
    assert_eq!(
        d.servos()[0].id,
        1,
        "the bus id stays when the setup names none"
    );
    let q = d.read_positions().unwrap()[0];
    assert!((q - 90.0 / k).abs() < 1e-5, "{q}");
    d.uart_mut().servos[0].raw = 5;
    let q = d.read_positions().unwrap()[0];
    assert!((q - 101.0 / k).abs() < 1e-5, "{q}");
    assert_eq!(d.read_raw().unwrap(), [5]);
    // The position reading after it is of the same sample (one bus read a tick).
    assert!((d.read_positions().unwrap()[0] - 101.0 / k).abs() < 1e-5);
    // Driven at +1 rad/s from raw 4090 across the wrap: the goals are sent wrapped and
    // every reading follows on from the last.
    d.uart_mut().servos[0].raw = 4090;
    let mut last = d.read_positions().unwrap()[0];
    let mut crossed = false;
    for _ in 0..100 {
        d.command_velocities(&[1.0]).unwrap();
        let q = d.read_positions().unwrap()[0];
        assert!(q >= last && q - last < 0.01, "{last} -> {q}");
        last = q;
        let raw = d.uart_mut().servos[0].raw;
        assert!((0..4096).contains(&raw), "{raw}");
        crossed |= raw < 100;
    }
    assert!(crossed, "the servo never crossed the wrap");
    assert!((last - (90.0 / k + 0.1)).abs() < 2e-3, "{last}");
}

#[test]
fn a_calibration_the_servo_cannot_take_changes_nothing() {
    let mut d = bus6([2048; 6], false);
    let before = *d.servos();
    let mut cals = [sts_cal(100, true); 6];
    cals[3].cal.kind = chasles_wire::DriveKind::Stepper;
    let e = d.set_calibration(&cals).unwrap_err();
    assert_eq!((e.joint, e.cause), (3, JointFault::Calibration));
    assert_eq!(*d.servos(), before);
    // Direct joints keep their servo calibration; the others take theirs.
    cals[3] = chasles_firmware::calibration::Calibration::default();
    d.set_calibration(&cals).unwrap();
    assert_eq!(d.servos()[3], before[3]);
    assert_eq!((d.servos()[0].zero, d.servos()[0].reversed), (100, true));
    assert_eq!(d.read_raw().unwrap(), [2048; 6]);
}

/// A lost reply reads as the servo's last good position for `max_missed` reads in a
/// row, counted; the next is the joint's error. The replies after it are still read.
#[test]
fn lost_replies_are_tolerated_up_to_max_missed() {
    let mut b = Bus::new(&[2048; 6]);
    b.echo = false;
    let mut d = FeetechBus::new(
        b,
        Delay::default(),
        cal(6).try_into().unwrap(),
        BusConfig::default(),
    );
    assert_eq!(BusConfig::default().max_missed, 2);
    assert_eq!(d.read_raw().unwrap(), [2048; 6]);
    d.uart_mut().servos[2].corrupt = true;
    for (i, later) in [(1, 2100), (2, 2200)] {
        d.uart_mut().servos[5].raw = later;
        let raw = d.read_raw().unwrap();
        assert_eq!(raw[2], 2048, "the last good reading stands in");
        assert_eq!(raw[5], later, "the servos after the bad reply are read");
        assert_eq!(d.stats(2).checksum, i);
    }
    let e = d.read_raw().unwrap_err();
    assert_eq!((e.joint, e.cause), (2, JointFault::Checksum));
    // A good reply resets the count.
    d.uart_mut().servos[2].corrupt = false;
    d.uart_mut().servos[2].raw = 2300;
    assert_eq!(d.read_raw().unwrap()[2], 2300);
    d.uart_mut().servos[2].corrupt = true;
    assert_eq!(d.read_raw().unwrap()[2], 2300);
    // A silent servo in the middle: its slot holds the next one's reply, which is read.
    d.uart_mut().servos[2].corrupt = false;
    d.uart_mut().servos[3].silent = true;
    d.uart_mut().servos[4].raw = 2400;
    let raw = d.read_raw().unwrap();
    assert_eq!((raw[3], raw[4]), (2048, 2400));
    assert_eq!(d.stats(3).no_reply, 1);
}
