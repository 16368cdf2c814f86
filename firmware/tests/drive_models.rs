//! The firmware's real drivers against the simulator's drive models, through the real
//! controller: the Feetech bus driver over an emulated 1 Mbaud bus of STS3215 models,
//! and the stepper driver's step generator over hybrid stepper models with encoders.
//! Each joint is a 1-DoF load integrated here (an inertia, a gravity term, viscous
//! friction); the drives see it only through the `Actuator` trait.
#![cfg(feature = "sim")]

use std::cell::RefCell;
use std::collections::VecDeque;

use chasles_firmware::board::physics::feetech_bus::{BusParams, FeetechSimBus, SimDelay};
use chasles_firmware::board::physics::feetech_servo::{ServoParams, SharedServo, COUNTS_PER_RAD};
use chasles_firmware::board::physics::stepper_motor::{
    DirPin, EnableLine, EnablePin, SimQuadrature, StepPin, StepperMotor, StepperParams,
};
use chasles_firmware::board::physics::Actuator;
use chasles_firmware::drivers::feetech::{BusConfig, FeetechBus, ServoCal};
use chasles_firmware::drivers::stepper::{
    AxisCal, Encoder, StepConfig, StepGenerator, StepTiming, StepperJoints,
};
use chasles_firmware::hardware::{ByteChannel, TickSource};
use chasles_firmware::{model, Config, Controller, Identity};
use chasles_wire::{self as wire, Command, CostUnit, Fault, JointVec, Request};
use critical_section::Mutex;

const DOF: usize = model::DOF;
const TICK_NS: u64 = 1_000_000;

/// A host link that only sends (the replies are not read here).
#[derive(Default)]
struct Link {
    inbox: VecDeque<u8>,
    seq: u32,
}

impl ByteChannel for Link {
    fn read(&mut self, buf: &mut [u8]) -> usize {
        let n = buf.len().min(self.inbox.len());
        for b in buf.iter_mut().take(n) {
            *b = self.inbox.pop_front().unwrap();
        }
        n
    }
    fn write(&mut self, bytes: &[u8]) -> usize {
        bytes.len()
    }
}

impl Link {
    fn send(&mut self, command: Command) {
        self.seq += 1;
        let f = wire::encode(&Request {
            seq: self.seq,
            command,
        })
        .unwrap();
        self.inbox.extend(f.iter());
    }
    fn move_to(&mut self, q: &[f32; DOF]) {
        self.send(Command::MoveJoints {
            target: JointVec::from_slice(q).unwrap(),
        });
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

/// One joint's load: `J q̈ = τ − G cos(q − q_h) − c q̇` (an arm horizontal at `q_h`).
#[derive(Clone, Copy)]
struct Load {
    j: f64,
    g: f64,
    q_h: f64,
    c: f64,
    q: f64,
    qd: f64,
}

impl Load {
    fn new(q0: f64, j: f64, g: f64, c: f64) -> Self {
        Self {
            j,
            g,
            q_h: q0,
            c,
            q: q0,
            qd: 0.0,
        }
    }

    /// One semi-implicit Euler sub-step under `a`.
    fn step(&mut self, a: &mut impl Actuator, dt: f64) {
        let tau = a.torque(self.q, self.qd, dt);
        let load = -self.g * (self.q - self.q_h).cos() - self.c * self.qd;
        self.qd += (tau + load) * dt / self.j;
        self.q += self.qd * dt;
    }
}

/// The fault the controller is in or ramping down toward.
fn fault_of(ctl: &Controller<DOF>) -> Option<Fault> {
    ctl.fault().or(ctl.pending_fault())
}

fn controller(tracking_limit: f32) -> Controller<DOF> {
    let mut cfg = Config::default();
    cfg.tracking_limit = tracking_limit;
    Controller::try_new(
        model::ur5().unwrap(),
        cfg,
        Identity::new("t", CostUnit::Cycles),
    )
    .unwrap()
}

type Bus = FeetechBus<FeetechSimBus, SimDelay, DOF>;

/// Six STS3215 models on the emulated bus behind the real driver, on loads at READY.
struct ServoArm {
    ctl: Controller<DOF>,
    bus: Bus,
    servos: Vec<SharedServo>,
    loads: Vec<Load>,
    link: Link,
    tick: u32,
    /// Simulated time the driver spent on the bus in each tick (ns).
    bus_ns: Vec<u64>,
}

impl ServoArm {
    fn new(params: BusParams) -> Self {
        let q0: Vec<f64> = model::READY.iter().map(|&q| f64::from(q)).collect();
        let (emu, servos) = FeetechSimBus::sts3215_arm(&q0, ServoParams::sts3215(), params);
        let delay = emu.delay();
        let bus = FeetechBus::new(
            emu,
            delay,
            core::array::from_fn(|i| ServoCal::sts3215(i as u8 + 1)),
            BusConfig {
                echo: params.echo,
                ..BusConfig::default()
            },
        );
        // SO-101-like links: 0.01 kg·m², 0.3 N·m of gravity at the horizontal.
        let loads = q0.iter().map(|&q| Load::new(q, 0.01, 0.3, 0.02)).collect();
        Self {
            // The servo's own loop is soft (kp = 10 N·m/rad): it lags a move by tens
            // of mrad, more than the stiff plant's 0.05 rad allows.
            ctl: controller(0.2),
            bus,
            servos,
            loads,
            link: Link::default(),
            tick: 0,
            bus_ns: Vec::new(),
        }
    }

    /// One control tick: the arm's four sub-steps, then the controller's step at the
    /// tick's start time on the bus clock.
    fn step(&mut self) {
        for _ in 0..4 {
            for (l, s) in self.loads.iter_mut().zip(self.servos.iter_mut()) {
                l.step(s, 0.25e-3);
            }
        }
        self.tick += 1;
        let start = u64::from(self.tick) * TICK_NS;
        let clock = self.bus.uart_mut().clock().clone();
        clock.advance_to(start);
        let t0 = clock.now_ns();
        self.ctl
            .tick(&mut self.bus, &mut self.link, &Clock(self.tick));
        self.bus_ns.push(clock.now_ns() - t0);
        if self.tick.is_multiple_of(100) {
            self.link.send(Command::Heartbeat);
        }
    }
}

/// 60 s at 1 kHz of moves with 1 % of the replies corrupted on the line: the driver
/// tolerates them (its last good reading stands in, two in a row at most), the
/// controller never faults, and the driver counted every corrupted reply the emulator
/// sent.
#[test]
fn one_percent_corrupted_replies_for_a_minute_fault_nothing_and_are_all_counted() {
    let mut arm = ServoArm::new(BusParams {
        corruption: 0.01,
        seed: 0x5eed,
        ..BusParams::default()
    });
    let a = model::READY;
    let mut b = a;
    for (i, q) in b.iter_mut().enumerate() {
        *q += if i % 2 == 0 { 0.3 } else { -0.3 };
    }
    let mut worst_error: f64 = 0.0;
    for t in 0..60_000u32 {
        if t % 3000 == 10 {
            arm.link.move_to(if (t / 3000) % 2 == 0 { &b } else { &a });
        }
        arm.step();
        assert_eq!(fault_of(&arm.ctl), None, "faulted at tick {t}");
        for (l, q) in arm.loads.iter().zip(arm.ctl.positions().iter()) {
            worst_error = worst_error.max((l.q - f64::from(*q)).abs());
        }
    }
    let mut corrupted = 0;
    for j in 0..DOF {
        let id = j as u8 + 1;
        let emu = arm.bus.uart_mut().stats(id);
        let drv = arm.bus.stats(j);
        assert_eq!(
            drv.checksum, emu.corrupted,
            "servo {id}: {drv:?} vs {emu:?}"
        );
        assert_eq!(
            (drv.no_reply, drv.malformed, drv.device),
            (0, 0, 0),
            "{drv:?}"
        );
        assert!(emu.goals > 59_000, "{emu:?}");
        corrupted += emu.corrupted;
    }
    let replies: u32 = (1..=6).map(|id| arm.bus.uart_mut().stats(id).replies).sum();
    // One sync read a tick (the driver keeps the raw counts' sample for the position
    // reading) × 6 servos × 60 000 ticks.
    assert_eq!(replies, 360_000);
    assert!(
        (3_200..4_000).contains(&corrupted),
        "{corrupted} of {replies}"
    );
    // The reading the firmware used was never more than the joint moves in two reads
    // of staleness plus a count of quantisation away from the truth.
    assert!(worst_error < 0.01, "worst reading error {worst_error} rad");
    let worst_bus = arm.bus_ns.iter().copied().max().unwrap();
    // SYNC READ 14 bytes, six replies of 20 µs + 8 bytes, SYNC WRITE 26 bytes: 1 ms.
    assert!(worst_bus <= TICK_NS, "{worst_bus} ns of bus time in a tick");
    let mean_bus = arm.bus_ns.iter().sum::<u64>() / arm.bus_ns.len() as u64;
    println!(
        "corrupted replies {corrupted} of {replies}, all counted by the driver; \
         worst reading error {:.2} counts; bus time per tick mean {} µs, worst {} µs",
        worst_error * COUNTS_PER_RAD,
        mean_bus / 1000,
        worst_bus / 1000
    );
}

/// On a single-wire adapter that echoes what is sent, the driver reads its own bytes
/// back first: the same traffic, no fault, every corrupted reply counted.
#[test]
fn an_echoing_bus_reads_the_same() {
    let mut arm = ServoArm::new(BusParams {
        corruption: 0.01,
        seed: 3,
        echo: true,
        ..BusParams::default()
    });
    let mut b = model::READY;
    b[0] += 0.3;
    arm.link.move_to(&b);
    for t in 0..3000 {
        arm.step();
        assert_eq!(fault_of(&arm.ctl), None, "faulted at tick {t}");
    }
    let mut corrupted = 0;
    for j in 0..DOF {
        let emu = arm.bus.uart_mut().stats(j as u8 + 1);
        assert_eq!(arm.bus.stats(j).checksum, emu.corrupted);
        corrupted += emu.corrupted;
    }
    assert!(corrupted > 0);
    assert!(
        (arm.loads[0].q - f64::from(b[0])).abs() < 3.0 / COUNTS_PER_RAD,
        "joint 0 at {} for {}",
        arm.loads[0].q,
        b[0]
    );
}

/// A servo unplugged in the middle of a move: its joint's `SensorFault` follows in
/// the third control tick (two lost replies tolerated, one read a tick), and the
/// others are ramped to a stop.
#[test]
fn a_servo_unplugged_mid_move_is_a_sensor_fault_within_three_ticks() {
    let mut arm = ServoArm::new(BusParams::default());
    let mut b = model::READY;
    for q in &mut b {
        *q += 0.4;
    }
    arm.link.move_to(&b);
    for _ in 0..300 {
        arm.step();
    }
    assert_eq!(arm.ctl.fault(), None);
    let moving = arm.loads[2].qd.abs();
    assert!(moving > 0.1, "joint 2 is moving ({moving} rad/s)");
    assert!(arm.bus.uart_mut().set_unplugged(3, true));
    let clock = arm.bus.uart_mut().clock().clone();
    let t_unplug = clock.now_ns();
    let mut ticks = 0;
    while fault_of(&arm.ctl).is_none() {
        arm.step();
        ticks += 1;
        assert!(ticks <= 10, "no fault {ticks} ticks after unplugging");
    }
    assert_eq!(fault_of(&arm.ctl), Some(Fault::SensorFault { joint: 2 }));
    assert_eq!(ticks, 3, "detected in {ticks} ticks");
    let detect_us = (clock.now_ns() - t_unplug) / 1000;
    let stats = arm.bus.stats(2);
    // One read a tick: the third lost reply is the raw-count read's error, and the
    // position read then reads again (a fourth), whose error the controller faults on.
    assert_eq!(stats.no_reply, 4, "{stats:?}");
    assert_eq!(arm.bus.uart_mut().stats(3).unanswered, 4);
    assert!(detect_us < 4_000, "{detect_us} µs");
    // The others are ramped to a stop, and it ends faulted.
    let mut ramp = 0;
    while arm.ctl.fault().is_none() {
        arm.step();
        ramp += 1;
        assert!(ramp < 5_000, "the ramped stop never ended");
    }
    assert_eq!(arm.ctl.fault(), Some(Fault::SensorFault { joint: 2 }));
    println!(
        "unplugged servo 3 (joint 2): SensorFault after {ticks} ticks, {detect_us} µs \
         of simulated time; stopped and faulted {ramp} ticks later"
    );
}

const ISR_HZ: u32 = 50_000;
const GEAR: f64 = 10.0;

type Gen = StepGenerator<StepPin, DirPin, EnablePin, DOF>;
type Joints<'a> = StepperJoints<'a, StepPin, DirPin, EnablePin, SimQuadrature, DOF>;

/// Steppers (NEMA 17, 10:1 gear) through the real step generator on every joint,
/// with or without encoders; joint 1 carries `g1` N·m of gravity.
fn run_stepper_overload(with_encoder: bool, g1: f64) -> (Option<Fault>, u32, f64, i64, f64) {
    let params = StepperParams {
        gear: GEAR,
        ..StepperParams::nema17()
    };
    let line = EnableLine::new(true);
    let q0: Vec<f64> = model::READY.iter().map(|&q| f64::from(q)).collect();
    let mut motors: Vec<StepperMotor> = q0
        .iter()
        .map(|&q| StepperMotor::new(params, q, &line))
        .collect();
    let timing = StepTiming::new(&StepConfig {
        isr_hz: ISR_HZ,
        max_step_hz: 25_000,
        pulse_ns: 2_000,
        dir_setup_ns: 5_000,
    })
    .unwrap();
    let gen: Mutex<RefCell<Gen>> = Mutex::new(RefCell::new(StepGenerator::new(
        timing,
        core::array::from_fn(|i| motors[i].step_pin()),
        core::array::from_fn(|i| motors[i].dir_pin()),
        line.pin(),
        true,
    )));
    // 4000 counts per motor turn (a 1000-line encoder), on the joint side of the gear.
    let cpt = 4000.0 * GEAR;
    let full_step = std::f32::consts::TAU / 200.0 / GEAR as f32;
    let cal: [AxisCal; DOF] = core::array::from_fn(|i| AxisCal {
        steps_per_unit: params.steps_per_rad() as f32,
        reversed: false,
        zero: model::READY[i],
        velocity_limit: 3.2,
        counts_per_unit: if with_encoder {
            (cpt / std::f64::consts::TAU) as f32
        } else {
            0.0
        },
        // Two full steps: more than the most a held rotor lags (one full step, at
        // the pull-out angle), less than one slipped electrical turn (four).
        max_slip: 2.0 * full_step,
    });
    let encoders: [Option<Encoder<SimQuadrature>>; DOF] =
        core::array::from_fn(|i| with_encoder.then(|| Encoder::new(motors[i].encoder(cpt))));
    let mut joints: Joints = StepperJoints::new(&gen, cal, encoders).unwrap();
    joints.set_enabled(true);
    let mut loads: Vec<Load> = q0
        .iter()
        .enumerate()
        .map(|(i, &q)| {
            let g = if i == 1 { g1 } else { 0.0 };
            // At rest where the field holds it against its load (a load dropped onto
            // the motor at once would overshoot and slip).
            let lag = params.lag_under(-g).unwrap_or(0.0);
            Load::new(q + lag, 0.05, g, 0.05)
        })
        .collect();

    let mut ctl = controller(0.05);
    let mut link = Link::default();
    // Settle under the load, then raise joint 1 by 1 rad against it.
    let dt = 0.5 / f64::from(ISR_HZ);
    let mut tick = 0u32;
    let mut detected = None;
    let mut target = model::READY;
    target[1] += 1.0;
    for t in 0..6000u32 {
        if t == 200 {
            link.move_to(&target);
        }
        if t.is_multiple_of(100) {
            link.send(Command::Heartbeat);
        }
        tick += 1;
        ctl.tick(&mut joints, &mut link, &Clock(tick));
        if detected.is_none() && fault_of(&ctl).is_some() {
            let m = &motors[1];
            detected = Some((t, (m.commanded_position() - loads[1].q).abs()));
        }
        for _ in 0..ISR_HZ / 1000 {
            critical_section::with(|cs| gen.borrow_ref_mut(cs).tick());
            for _ in 0..2 {
                for (l, m) in loads.iter_mut().zip(motors.iter_mut()) {
                    l.step(m, dt);
                }
            }
        }
    }
    let (at, err) = detected.unwrap_or((u32::MAX, 0.0));
    (
        fault_of(&ctl),
        at,
        err,
        motors[1].lost_full_steps(),
        loads[1].q - f64::from(target[1]),
    )
}

/// A stepper loaded past its pull-out torque at speed (3.5 N·m at the joint is 0.35
/// N·m at the motor: held at rest, 0.45 N·m, but not above 8.6 rad/s of motor speed,
/// where the pull-out falls below it) loses steps while raising its joint. With an
/// encoder the driver's following check sees the step count and the encoder disagree
/// and the controller faults, the position error then bounded by the slip allowed plus
/// one slipped electrical turn; without one, the firmware never knows.
#[test]
fn a_stepper_overloaded_past_pull_out_loses_steps_and_the_encoder_catches_it() {
    // Below the overload, a plain move is reached with no fault and no lost step.
    let (fault, _, _, lost, off) = run_stepper_overload(true, 1.0);
    assert_eq!(fault, None);
    assert_eq!(lost, 0);
    assert!(off.abs() < 0.01, "reached within {off} rad");

    let (fault, at, err, lost, _) = run_stepper_overload(true, 3.5);
    assert_eq!(fault, Some(Fault::SensorFault { joint: 1 }), "at tick {at}");
    assert!(lost >= 4, "{lost} full steps lost");
    let full_step = std::f64::consts::TAU / 200.0 / GEAR;
    let bound = 2.0 * full_step + 4.0 * full_step + 1.0 / (4000.0 * GEAR / std::f64::consts::TAU);
    assert!(err <= bound, "error at detection {err} rad > {bound}");

    let (fault, _, _, lost_blind, off) = run_stepper_overload(false, 3.5);
    assert_eq!(fault, None, "without an encoder nothing is seen");
    assert!(lost_blind >= 4, "{lost_blind}");
    println!(
        "stepper past pull-out: with an encoder SensorFault at tick {at} (move started at \
         200), position error at detection {:.2} mrad (bound {:.2} mrad, 2 + 4 full steps \
         + a count), {lost} full steps lost; without an encoder no fault, {lost_blind} \
         full steps lost, the joint {:.1} mrad from where the firmware believes it is",
        err * 1e3,
        bound * 1e3,
        off.abs() * 1e3
    );
}
