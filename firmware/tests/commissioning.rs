//! Commissioning on the controller: an unconfigured device refuses motion, hard limits
//! and joint setups only change with the drives disabled, joints that are not homed
//! refuse moves and jog at reduced speed, calibration at a reference pose and homing by
//! a limit switch land the true joints, a switch that never triggers faults within its
//! travel bound, and the configuration goes to a record and back unchanged.
//!
//! The arm here has a physical truth the controller does not know: hidden raw offsets
//! and directions on absolute encoders, and steppers with a home switch at a physical
//! position.

#![allow(clippy::needless_range_loop)] // joints indexed by number, as the protocol names them

mod rig;

use chasles_firmware::calibration::Calibration;
use chasles_firmware::controller::RecordFault;
use chasles_firmware::hardware::{ConfigStorage, JointError, JointIo};
use chasles_firmware::model::{self, DOF};
use chasles_firmware::run::{self, Boot, Platform};
use chasles_firmware::storage::StoreError;
use chasles_firmware::{board, Controller, Identity, Persist, REDUCED_SPEED};
use chasles_wire::*;
use rig::{jv, Channel, Clock};

const STS: f32 = 4096.0 / core::f32::consts::TAU;
const STEPS: f32 = 3200.0 / core::f32::consts::TAU;

#[derive(Clone, Copy)]
enum Truth {
    /// Absolute encoder: raw = (offset + s·q·STS) mod 4096.
    Encoder { offset: i32, reversed: bool },
    /// Stepper: raw = start + s·q·STEPS; a switch pressed at q ≥ `switch`.
    Stepper {
        start: i32,
        reversed: bool,
        switch: f32,
    },
}

/// The arm's true joints, with the drives' raw counts and the controller's calibration
/// between them and the controller.
struct Arm {
    q: [f32; DOF],
    qd: [f32; DOF],
    truth: [Truth; DOF],
    cal: [Calibration; DOF],
    /// Switches that never trigger (a broken wire).
    dead_switches: bool,
    dt: f32,
}

fn sign(r: bool) -> f32 {
    if r {
        -1.0
    } else {
        1.0
    }
}

impl Arm {
    fn raw(&self, j: usize) -> i32 {
        match self.truth[j] {
            Truth::Encoder { offset, reversed } => {
                (offset + (sign(reversed) * self.q[j] * STS).round() as i32).rem_euclid(4096)
            }
            Truth::Stepper {
                start, reversed, ..
            } => start + (sign(reversed) * self.q[j] * STEPS).round() as i32,
        }
    }

    fn advance(&mut self) {
        for j in 0..DOF {
            self.q[j] += self.qd[j] * self.dt;
        }
    }
}

impl JointIo<DOF> for Arm {
    fn read_positions(&mut self) -> Result<[f32; DOF], JointError> {
        Ok(core::array::from_fn(|j| {
            if self.cal[j].cal.kind == DriveKind::Direct {
                self.q[j]
            } else {
                self.cal[j].to_joint(self.raw(j))
            }
        }))
    }

    fn command_velocities(&mut self, v: &[f32; DOF]) -> Result<(), JointError> {
        for j in 0..DOF {
            let c = &self.cal[j].cal;
            self.qd[j] = if c.kind == DriveKind::Direct {
                v[j]
            } else {
                // Raw rate from the controller's calibration; the true joint follows
                // the drive's true direction and scale.
                let raw_rate = sign(c.reversed) * v[j] * c.counts_per_unit;
                let (s, per) = match self.truth[j] {
                    Truth::Encoder { reversed, .. } => (sign(reversed), STS),
                    Truth::Stepper { reversed, .. } => (sign(reversed), STEPS),
                };
                s * raw_rate / per
            };
        }
        Ok(())
    }

    fn set_calibration(&mut self, cal: &[Calibration; DOF]) -> Result<(), JointError> {
        self.cal = *cal;
        Ok(())
    }

    fn read_raw(&mut self) -> Result<[i32; DOF], JointError> {
        Ok(core::array::from_fn(|j| self.raw(j)))
    }

    fn home_switches(&mut self) -> u16 {
        let mut bits = 0;
        for j in 0..DOF {
            if let Truth::Stepper { switch, .. } = self.truth[j] {
                if self.q[j] >= switch && !self.dead_switches {
                    bits |= 1 << j;
                }
            }
        }
        bits
    }
}

struct Bench {
    ctl: Controller<DOF>,
    arm: Arm,
    channel: Channel,
    now: u32,
    rx: Decoder,
    seq: u32,
}

fn encoder_setup() -> JointSetup {
    JointSetup {
        drive: DriveCal {
            kind: DriveKind::AbsoluteEncoder,
            id: 1,
            counts_per_unit: STS,
            counts_per_turn: 4096,
            reversed: false,
            zero: 2048,
        },
        homing: Homing {
            method: HomingMethod::Calibration,
            ..Homing::NONE
        },
        calibrated: false,
    }
}

fn stepper_setup(switch: f32) -> JointSetup {
    JointSetup {
        drive: DriveCal {
            kind: DriveKind::Stepper,
            id: 0,
            counts_per_unit: STEPS,
            counts_per_turn: 0,
            reversed: false,
            zero: 0,
        },
        homing: Homing {
            method: HomingMethod::LimitSwitch,
            toward_upper: true,
            switch_position: switch,
            seek_speed: 0.3,
            slow_speed: 0.05,
            backoff: 0.05,
            travel_limit: 2.0,
            timeout_ms: 60_000,
        },
        calibrated: false,
    }
}

impl Bench {
    /// The UR5 at READY with these truths (the first tick taken).
    fn new(truth: [Truth; DOF]) -> Self {
        let (ctl, _) = board::simulated_arm_with(
            Identity::new("test", CostUnit::Cycles),
            chasles_firmware::Config::default(),
        )
        .unwrap();
        let mut b = Self {
            ctl,
            arm: Arm {
                q: model::READY,
                qd: [0.0; DOF],
                truth,
                cal: [Calibration::default(); DOF],
                dead_switches: false,
                dt: 1e-3,
            },
            channel: Channel {
                write_cap: usize::MAX,
                ..Channel::default()
            },
            now: 0,
            rx: Decoder::new(),
            seq: 0,
        };
        b.step();
        b
    }

    fn step(&mut self) {
        self.arm.advance();
        self.now += 1;
        self.ctl
            .tick(&mut self.arm, &mut self.channel, &Clock(self.now));
        self.channel.outbox.clear();
    }

    fn run(&mut self, n: u32) {
        for _ in 0..n {
            self.step();
        }
    }

    fn request(&mut self, command: Command) -> Result<Reply, Refusal> {
        self.seq += 1;
        let f = encode(&Request {
            seq: self.seq,
            command,
        })
        .unwrap();
        self.channel.inbox.extend(f.iter());
        self.ctl.serve(&mut self.arm, &mut self.channel);
        let mut got = None;
        for b in std::mem::take(&mut self.channel.outbox) {
            if let Some(Ok(p)) = self.rx.push(b) {
                if let Ok(DeviceMsg::Response(r)) = decode::<DeviceMsg>(p) {
                    if r.seq == self.seq {
                        got = Some(r.result);
                    }
                }
            }
        }
        got.expect("a response")
    }

    fn ok(&mut self, c: Command) -> Reply {
        let name = c.name();
        self.request(c).unwrap_or_else(|e| panic!("{name}: {e}"))
    }

    fn estop(&mut self) {
        self.ok(Command::EStop);
        self.run(2);
    }

    fn clear_estop(&mut self) {
        self.ok(Command::ClearFault {
            fault: Fault::EStop,
        });
        self.run(2);
    }

    /// Runs a move to its end, keeping the link alive.
    fn run_while(&mut self, max_ticks: u32, mode: Mode) {
        for i in 0..max_ticks {
            if self.ctl.mode() != mode {
                return;
            }
            if i.is_multiple_of(100) {
                self.ok(Command::Heartbeat);
            }
            self.step();
        }
        panic!("still {mode:?} after {max_ticks} ticks");
    }
}

fn hidden_encoders() -> [Truth; DOF] {
    // Offsets that put some joints' raw ranges across the 4095 → 0 wrap.
    let offsets = [4000, 37, 2048, 4095, 1234, 3900];
    let reversed = [false, true, false, true, true, false];
    core::array::from_fn(|j| Truth::Encoder {
        offset: offsets[j],
        reversed: reversed[j],
    })
}

#[test]
fn an_unconfigured_device_refuses_every_motion_but_takes_commissioning() {
    let mut b = Bench::new(hidden_encoders());
    b.ctl.set_unconfigured();
    let Reply::Info(i) = b.ok(Command::GetInfo) else {
        panic!()
    };
    assert!(!i.config.configured);
    let target = jv(&model::READY);
    assert_eq!(
        b.request(Command::MoveJoints { target }),
        Err(Refusal::Unconfigured)
    );
    assert_eq!(
        b.request(Command::Jog {
            twist: [0.01, 0.0, 0.0, 0.0, 0.0, 0.0],
            frame: ReferenceFrame::WorldAligned,
            duration_ms: 100,
        }),
        Err(Refusal::Unconfigured)
    );
    assert_eq!(
        b.request(Command::Home { joint: None }),
        Err(Refusal::NoHoming { joint: 255 })
    );
    // Commissioning needs no e-stop while unconfigured.
    b.ok(Command::SetJointSetup {
        joint: 0,
        setup: stepper_setup(1.0),
    });
    // No storage on this board: a save is refused, and says so.
    assert_eq!(b.request(Command::SaveConfig), Err(Refusal::NoStorage));
}

#[test]
fn hard_limits_and_joint_setups_change_only_with_the_drives_disabled() {
    let mut b = Bench::new(hidden_encoders());
    let Reply::HardLimits { limits } = b.ok(Command::GetHardLimits) else {
        panic!()
    };
    assert_eq!(limits.len(), DOF);
    let mut narrow = limits.clone();
    narrow[2].upper = 1.0;
    narrow[2].velocity = 1.5;
    let set = Command::SetHardLimits {
        limits: narrow.clone(),
    };
    assert_eq!(b.request(set.clone()), Err(Refusal::DrivesEnabled));
    assert_eq!(
        b.request(Command::SetJointSetup {
            joint: 1,
            setup: stepper_setup(1.0)
        }),
        Err(Refusal::DrivesEnabled)
    );
    assert_eq!(
        b.request(Command::CalibrateZero {
            joint: 1,
            position: 0.0
        }),
        Err(Refusal::InvalidSetup { joint: 1 }),
        "a direct drive has no zero to calibrate"
    );
    b.estop();
    b.ok(set);
    // The model was narrowed to fit.
    let Reply::Model(m) = b.ok(Command::GetModel) else {
        panic!()
    };
    assert_eq!(m.limits[2].upper, 1.0);
    assert_eq!(m.limits[2].velocity, 1.5);
    // An upload may not widen them again.
    let mut wide = m.clone();
    wide.limits[2].velocity = 2.0;
    assert_eq!(
        b.request(Command::SetModel(wide)),
        Err(Refusal::InvalidModel(ModelError::WiderThanHardLimits {
            joint: 2
        }))
    );
    // Non-finite or unordered hard limits are refused, and change nothing.
    let mut bad = narrow.clone();
    bad[4].velocity = f32::INFINITY;
    assert!(matches!(
        b.request(Command::SetHardLimits { limits: bad }),
        Err(Refusal::InvalidModel(_))
    ));
    let Reply::HardLimits { limits: now } = b.ok(Command::GetHardLimits) else {
        panic!()
    };
    assert_eq!(now, narrow);
    // A setup whose encoder cannot cover the joint's range (±2π > one turn) is refused.
    assert_eq!(
        b.request(Command::SetJointSetup {
            joint: 0,
            setup: encoder_setup()
        }),
        Err(Refusal::InvalidSetup { joint: 0 })
    );
}

/// Hard limits of ±3 rad so a 4096-count encoder covers each joint.
fn three_rad_limits(b: &mut Bench) -> heapless::Vec<WireJointLimits, MAX_JOINTS> {
    let Reply::HardLimits { mut limits } = b.ok(Command::GetHardLimits) else {
        panic!()
    };
    for l in &mut limits {
        l.lower = -3.0;
        l.upper = 3.0;
    }
    limits
}

#[test]
fn calibration_at_a_reference_pose_lands_the_true_joints_within_one_count() {
    let mut b = Bench::new(hidden_encoders());
    b.estop();
    let limits = three_rad_limits(&mut b);
    b.ok(Command::SetHardLimits { limits });
    for j in 0..DOF as u8 {
        let mut s = encoder_setup();
        // The firmware's nominal direction is wrong on the reversed joints: the
        // calibration's setup says so (the operator saw the joint move the other way).
        if let Truth::Encoder { reversed, .. } = hidden_encoders()[usize::from(j)] {
            s.drive.reversed = reversed;
        }
        b.ok(Command::SetJointSetup { joint: j, setup: s });
    }
    b.run(2);
    let st = b.ctl.telemetry();
    assert_eq!(st.ready, 0, "no joint is calibrated yet");
    b.clear_estop();
    // Moves are refused, naming every joint; jogs run at reduced speed.
    assert_eq!(
        b.request(Command::MoveJoints {
            target: jv(&[0.0; DOF])
        }),
        Err(Refusal::NotHomed { joints: 0b11_1111 })
    );
    b.ok(Command::Jog {
        twist: [0.0, 0.0, 0.0, 0.0, 0.0, 0.5],
        frame: ReferenceFrame::WorldAligned,
        duration_ms: 400,
    });
    let mut fastest = 0f32;
    for _ in 0..300 {
        b.step();
        fastest = b
            .ctl
            .commanded()
            .iter()
            .fold(fastest, |m, v| m.max(v.abs()));
    }
    let vmax = b.ctl.chain().limits()[0].velocity;
    assert!(fastest > 0.0, "the jog moved");
    assert!(
        fastest <= REDUCED_SPEED * vmax * 1.0001,
        "jog at {fastest} rad/s, reduced limit {}",
        REDUCED_SPEED * vmax
    );
    b.run_while(5_000, Mode::Jog);
    b.run(500);
    // The operator holds the arm at the reference pose (here: wherever it is, whose true
    // positions the test knows) with the drives off, and calibrates each joint.
    b.estop();
    let truth = b.arm.q;
    for j in 0..DOF {
        b.ok(Command::CalibrateZero {
            joint: j as u8,
            position: truth[j],
        });
    }
    b.run(2);
    assert_eq!(b.ctl.telemetry().ready, 0b11_1111);
    b.clear_estop();
    // A joint move lands the TRUE joints on the target within one encoder count.
    let target = [0.4, -1.2, 1.0, -0.8, 0.6, 2.5];
    b.ok(Command::MoveJoints {
        target: jv(&target),
    });
    b.run_while(20_000, Mode::JointMove);
    b.run(300);
    assert_eq!(b.ctl.last_move().status, MoveStatus::Reached);
    for j in 0..DOF {
        let err = (b.arm.q[j] - target[j]).abs();
        assert!(
            err <= 1.5 / STS,
            "joint {j}: true {} vs target {} ({} counts)",
            b.arm.q[j],
            target[j],
            err * STS
        );
    }
    // Joint 0 (offset 4000) and joint 3 (offset 4095) cross the raw wrap on the way.
    let Reply::JointSetup(s) = b.ok(Command::GetJointSetup { joint: 0 }) else {
        panic!()
    };
    assert!(s.calibrated);
}

#[test]
fn homing_by_a_switch_sets_the_zero_so_the_true_joint_lands_on_its_target() {
    let mut truth = [Truth::Encoder {
        offset: 0,
        reversed: false,
    }; DOF];
    truth[1] = Truth::Stepper {
        start: 123_456,
        reversed: true,
        switch: -0.8,
    };
    let mut b = Bench::new(truth);
    b.estop();
    let mut s = stepper_setup(-0.8);
    s.drive.reversed = true;
    b.ok(Command::SetJointSetup { joint: 1, setup: s });
    b.clear_estop();
    assert_eq!(b.ctl.ready() & 0b10, 0);
    let id = match b.ok(Command::Home { joint: Some(1) }) {
        Reply::MoveStarted { move_id } => move_id,
        r => panic!("{r:?}"),
    };
    assert_eq!(b.ctl.mode(), Mode::Homing);
    b.run_while(60_000, Mode::Homing);
    // The new zero reaches the drive on the next tick.
    b.run(2);
    assert_eq!(b.ctl.fault(), None);
    assert_eq!(b.ctl.last_move().id, id);
    assert_eq!(b.ctl.last_move().status, MoveStatus::Reached);
    assert_eq!(b.ctl.ready(), 0b11_1111);
    // The reading now agrees with the truth within a step or two (the trigger tick).
    let read = b.ctl.positions()[1];
    assert!(
        (read - b.arm.q[1]).abs() < 3.0 / STEPS + 0.05 * 1e-3,
        "read {read}, true {}",
        b.arm.q[1]
    );
    b.ok(Command::MoveJoints {
        target: jv(&[
            model::READY[0],
            -1.0,
            model::READY[2],
            model::READY[3],
            model::READY[4],
            model::READY[5],
        ]),
    });
    b.run_while(20_000, Mode::JointMove);
    b.run(300);
    assert!(
        (b.arm.q[1] + 1.0).abs() < 3.0 / STEPS,
        "true {}, read {}, {:?} {:?}",
        b.arm.q[1],
        b.ctl.positions()[1],
        b.ctl.last_move(),
        b.ctl.fault()
    );
    assert_eq!(b.ctl.last_move().status, MoveStatus::Reached);
}

#[test]
fn a_switch_pressed_at_the_start_is_left_first() {
    let mut truth = [Truth::Encoder {
        offset: 0,
        reversed: false,
    }; DOF];
    // The switch is at −2.0 toward the upper end: pressed at READY (−1.2…) already.
    truth[2] = Truth::Stepper {
        start: 0,
        reversed: false,
        switch: model::READY[2] - 0.2,
    };
    let mut b = Bench::new(truth);
    b.estop();
    b.ok(Command::SetJointSetup {
        joint: 2,
        setup: stepper_setup(model::READY[2] - 0.2),
    });
    b.clear_estop();
    assert_eq!(b.arm.home_switches(), 0b100);
    b.ok(Command::Home { joint: None });
    let mut lowest = b.arm.q[2];
    for _ in 0..60_000 {
        if b.ctl.mode() != Mode::Homing {
            break;
        }
        if b.now.is_multiple_of(100) {
            b.ok(Command::Heartbeat);
        }
        b.step();
        lowest = lowest.min(b.arm.q[2]);
    }
    assert_eq!(b.ctl.fault(), None);
    assert_eq!(b.ctl.ready(), 0b11_1111);
    assert!(
        lowest < model::READY[2] - 0.2 - 0.04,
        "backed off below the switch: {lowest}"
    );
}

#[test]
fn a_switch_that_never_triggers_faults_within_the_travel_limit() {
    let mut truth = [Truth::Encoder {
        offset: 0,
        reversed: false,
    }; DOF];
    truth[0] = Truth::Stepper {
        start: 0,
        reversed: false,
        switch: 1.0,
    };
    let mut b = Bench::new(truth);
    b.arm.dead_switches = true;
    b.estop();
    let s = stepper_setup(1.0);
    b.ok(Command::SetJointSetup { joint: 0, setup: s });
    b.clear_estop();
    let start = b.arm.q[0];
    b.ok(Command::Home { joint: Some(0) });
    for _ in 0..60_000 {
        if b.ctl.mode() == Mode::Faulted {
            break;
        }
        if b.now.is_multiple_of(100) {
            b.ok(Command::Heartbeat);
        }
        b.step();
    }
    assert_eq!(b.ctl.fault(), Some(Fault::HomingFailed { joint: 0 }));
    let travelled = b.arm.q[0] - start;
    // The travel limit plus the ramped stop from the seek speed at the reduced limits
    // of a joint not homed: v²/2a + v·a/2j = 0.045 + 0.015 rad (a = 1 rad/s², j = 10
    // rad/s³), with margin.
    let bound = s.homing.travel_limit + 0.08;
    assert!(
        travelled > s.homing.travel_limit && travelled < bound,
        "travelled {travelled} (limit {}, bound {bound})",
        s.homing.travel_limit
    );
    assert_eq!(b.ctl.ready() & 1, 0, "not homed");
}

#[test]
fn the_configuration_goes_to_a_record_and_back_and_a_save_marks_it_saved() {
    let mut b = Bench::new(hidden_encoders());
    b.estop();
    let limits = three_rad_limits(&mut b);
    b.ok(Command::SetHardLimits { limits });
    b.ok(Command::SetJointSetup {
        joint: 3,
        setup: encoder_setup(),
    });
    b.ok(Command::CalibrateZero {
        joint: 3,
        position: 0.5,
    });
    let record = b.ctl.config_record();
    let mut buf = [0u8; MAX_CONFIG_RECORD];
    let bytes = record.encode(&mut buf).unwrap().to_vec();
    let back = DeviceConfig::decode(&bytes).unwrap();
    assert_eq!(back, record);
    // A fresh controller given the record has the same configuration.
    let mut fresh = Bench::new(hidden_encoders());
    fresh.ctl.set_unconfigured();
    fresh.ctl.apply_config(&back).unwrap();
    assert!(fresh.ctl.configured());
    assert_eq!(fresh.ctl.config_record(), record);
    // Joint 3 was calibrated: ready at boot; the others are direct drives.
    assert_eq!(fresh.ctl.ready(), 0b11_1111);
    // A record that does not fit this board leaves it unconfigured.
    let mut wrong = back.clone();
    wrong.joints.pop();
    assert_eq!(
        fresh.ctl.apply_config(&wrong),
        Err(RecordFault::Record(RecordError::Undecodable))
    );
    assert!(!fresh.ctl.configured());
    let mut wider = back.clone();
    wider.model.limits[0].velocity = wider.hard_limits[0].velocity * 2.0;
    assert_eq!(
        fresh.ctl.apply_config(&wider),
        Err(RecordFault::Refused(Refusal::InvalidModel(
            ModelError::WiderThanHardLimits { joint: 0 }
        )))
    );
    assert!(!fresh.ctl.configured());
    fresh.ctl.apply_config(&back).unwrap();
    assert_eq!(fresh.ctl.config_record(), record);

    // Saving: the run loop carries out the save the controller asks for.
    b.ctl.set_storage(None);
    b.ok(Command::SaveConfig);
    assert_eq!(b.request(Command::SaveConfig), Err(Refusal::Busy));
    let Reply::Info(i) = b.ok(Command::GetInfo) else {
        panic!()
    };
    assert!(i.config.busy && i.config.storage);
    assert_eq!(b.ctl.take_persist(), Some(Persist::Save));
    let hash = b.ctl.config_record().hash();
    b.ctl.persist_done(Persist::Save, Ok(Some(hash)));
    let Reply::Info(i) = b.ok(Command::GetInfo) else {
        panic!()
    };
    assert_eq!(i.config.hash, hash);
    assert_eq!(i.config.saved, Some(hash));
    assert!(!i.config.busy && !i.config.failed && i.config.configured);
    // A factory reset erases the stored record: unconfigured at once, motion refused.
    b.ok(Command::FactoryReset);
    assert_eq!(b.ctl.take_persist(), Some(Persist::Erase));
    b.ctl.persist_done(Persist::Erase, Ok(None));
    assert!(!b.ctl.configured());
    let Reply::Info(i) = b.ok(Command::GetInfo) else {
        panic!()
    };
    assert_eq!(i.config.saved, None);
    b.clear_estop();
    assert_eq!(
        b.request(Command::MoveJoints {
            target: jv(&model::READY)
        }),
        Err(Refusal::Unconfigured)
    );
    // With the drives enabled nothing is saved.
    let mut c = Bench::new(hidden_encoders());
    c.ctl.set_storage(None);
    assert_eq!(c.request(Command::SaveConfig), Err(Refusal::DrivesEnabled));
}

/// A configuration storage in RAM (the flash store itself has its own tests).
#[derive(Default)]
struct Shelf {
    record: Option<Vec<u8>>,
    fail: bool,
}

impl ConfigStorage for Shelf {
    fn load(&mut self, buf: &mut [u8]) -> Result<Option<usize>, StoreError> {
        match &self.record {
            None => Ok(None),
            Some(r) => {
                buf[..r.len()].copy_from_slice(r);
                Ok(Some(r.len()))
            }
        }
    }
    fn save(&mut self, record: &[u8]) -> Result<(), StoreError> {
        if self.fail {
            return Err(StoreError::Flash);
        }
        self.record = Some(record.to_vec());
        Ok(())
    }
    fn erase(&mut self) -> Result<(), StoreError> {
        self.record = None;
        Ok(())
    }
}

struct Board(Shelf);

impl Platform<Arm> for Board {
    fn wait_for_interrupt(&mut self, _: &dyn Fn() -> bool) {}
    fn feed_watchdog(&mut self) {}
    fn with_storage(&mut self, op: &mut dyn FnMut(&mut dyn ConfigStorage)) -> bool {
        op(&mut self.0);
        true
    }
}

#[test]
fn a_saved_configuration_is_loaded_at_the_next_boot_and_an_empty_store_boots_unconfigured() {
    let mut board = Board(Shelf::default());
    let mut b = Bench::new(hidden_encoders());
    assert_eq!(
        run::load_configuration(&mut b.ctl, &mut board.0),
        Boot::Empty
    );
    assert!(!b.ctl.configured());
    let target = jv(&model::READY);
    assert_eq!(
        b.request(Command::MoveJoints {
            target: target.clone()
        }),
        Err(Refusal::Unconfigured)
    );
    // Commission: narrower hard limits, an encoder joint calibrated, then save.
    let limits = three_rad_limits(&mut b);
    b.ok(Command::SetHardLimits { limits });
    b.ok(Command::SetJointSetup {
        joint: 4,
        setup: encoder_setup(),
    });
    b.ok(Command::CalibrateZero {
        joint: 4,
        position: 0.25,
    });
    b.ok(Command::SaveConfig);
    let op = b.ctl.take_persist().expect("a save asked for");
    assert!(run::carry_out(&mut b.ctl, &mut board, op));
    let saved = board.0.record.clone().expect("stored");
    let Reply::Info(i) = b.ok(Command::GetInfo) else {
        panic!()
    };
    assert!(i.config.configured);
    assert_eq!(i.config.saved, Some(i.config.hash));
    assert_eq!(DeviceConfig::decode(&saved).unwrap(), b.ctl.config_record());

    // The next boot (a fresh controller on the same storage) has the same
    // configuration, configured, joint 4 ready without calibrating again.
    let mut next = Bench::new(hidden_encoders());
    let boot = run::load_configuration(&mut next.ctl, &mut board.0);
    assert_eq!(
        boot,
        Boot::Loaded {
            hash: i.config.hash
        }
    );
    assert_eq!(next.ctl.config_record(), b.ctl.config_record());
    assert_eq!(next.ctl.ready(), 0b11_1111);
    let Reply::Info(n) = next.ok(Command::GetInfo) else {
        panic!()
    };
    assert_eq!(n.config, i.config);

    // A failed save is reported, and the stored record stays the old one. (Configured
    // now: saves need the e-stop latched.)
    assert_eq!(b.request(Command::SaveConfig), Err(Refusal::DrivesEnabled));
    b.estop();
    board.0.fail = true;
    b.ok(Command::SetGains(Gains {
        joint: 4.0,
        ..b.ctl.config().gains
    }));
    b.ok(Command::SaveConfig);
    let op = b.ctl.take_persist().unwrap();
    run::carry_out(&mut b.ctl, &mut board, op);
    let Reply::Info(f) = b.ok(Command::GetInfo) else {
        panic!()
    };
    assert!(f.config.failed && !f.config.busy);
    assert_eq!(f.config.saved, Some(i.config.hash));
    assert_ne!(f.config.hash, i.config.hash);
    assert_eq!(board.0.record.as_deref(), Some(&saved[..]));

    // A record this board cannot take boots unconfigured, and says why.
    let mut bad = DeviceConfig::decode(&saved).unwrap();
    bad.joints[4].drive.counts_per_unit = -1.0;
    let mut buf = [0u8; MAX_CONFIG_RECORD];
    board.0.record = Some(bad.encode(&mut buf).unwrap().to_vec());
    let mut third = Bench::new(hidden_encoders());
    assert_eq!(
        run::load_configuration(&mut third.ctl, &mut board.0),
        Boot::Refused(Refusal::InvalidSetup { joint: 4 })
    );
    assert!(!third.ctl.configured());
    board.0.record = Some(vec![0xFF; 40]);
    assert_eq!(
        run::load_configuration(&mut third.ctl, &mut board.0),
        Boot::Undecodable
    );
}
