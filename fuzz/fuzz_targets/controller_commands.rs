//! The controller's command handler: the controller (the firmware library, with fake
//! board traits — the simulated plant, an in-memory link, a counting clock) is put in
//! one of its modes (idle, hold, joint move, pose move, jog, stopping, faulted), then
//! fed the input as a sequence of postcard-decoded commands applied with
//! `Controller::handle` and raw link bytes served by `tick`, with ticks in between.
//!
//! Checked: no panic; a refused command changes nothing (mode, move, settings, model);
//! the commanded velocities are always finite and within the model's limits; telemetry
//! and replies always encode.
#![no_main]

use chasles_wire::{Command, CostUnit, ReferenceFrame, JointVec, Model, Tolerance, WirePose};
use chasles_firmware::hardware::{ByteChannel, TickSource};
use chasles_firmware::{model, Config, Controller, Identity, Plant};
use libfuzzer_sys::fuzz_target;

struct Channel<'a> {
    rx: &'a [u8],
}
impl ByteChannel for Channel<'_> {
    fn read(&mut self, buf: &mut [u8]) -> usize {
        let n = buf.len().min(self.rx.len());
        buf[..n].copy_from_slice(&self.rx[..n]);
        self.rx = &self.rx[n..];
        n
    }
    fn write(&mut self, bytes: &[u8]) -> usize {
        bytes.len()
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

struct Rig {
    ctl: Controller<6>,
    plant: Plant<6>,
    clock: Clock,
}

impl Rig {
    fn tick(&mut self, bytes: &[u8]) {
        self.clock.0 = self.clock.0.wrapping_add(1);
        self.plant.advance();
        let mut link = Channel { rx: bytes };
        self.ctl.tick(&mut self.plant, &mut link, &self.clock);
        let v = self.ctl.commanded();
        for (x, l) in v.iter().zip(self.ctl.chain().limits().iter()) {
            assert!(x.is_finite(), "non-finite command {v:?}");
            assert!(x.abs() <= l.velocity * 1.001, "{x} over {}", l.velocity);
        }
    }
    fn ticks(&mut self, n: u32) {
        for _ in 0..n {
            self.tick(&[]);
        }
    }
}

fn joints(q: [f32; 6]) -> JointVec {
    JointVec::from_slice(&q).expect("6")
}

fn setup(mode: u8) -> Rig {
    let chain = model::ur5().expect("built-in model");
    let lim = chain.limits();
    let plant = Plant::new(
        model::READY,
        lim.map(|l| l.lower),
        lim.map(|l| l.upper),
        6.3,
        1e-3,
    );
    let ctl = Controller::try_new(
        chain,
        Config::default(),
        Identity::new("fuzz", CostUnit::Cycles),
    )
    .expect("config");
    let mut r = Rig {
        ctl,
        plant,
        clock: Clock(0),
    };
    r.ticks(3);
    let mut far = model::READY;
    far[0] += 2.0;
    let mut near = model::READY;
    near[1] += 0.02;
    match mode % 7 {
        0 => {}
        1 => {
            let _ = r.ctl.handle(Command::MoveJoints {
                target: joints(near),
            });
            r.ticks(400);
        }
        2 => {
            let _ = r.ctl.handle(Command::MoveJoints {
                target: joints(far),
            });
            r.ticks(30);
        }
        3 => {
            let mut q = model::READY;
            q[2] -= 0.3;
            let target = WirePose::from_pose(&r.ctl.chain().fk(&q.into()));
            let _ = r.ctl.handle(Command::MoveToPose {
                target,
                tolerance: Tolerance {
                    position: 1e-3,
                    orientation: 5e-3,
                },
            });
            r.ticks(30);
        }
        4 => {
            let _ = r.ctl.handle(Command::Jog {
                twist: [0.0, 0.0, 0.05, 0.0, 0.1, 0.0],
                frame: ReferenceFrame::Body,
                duration_ms: 500,
            });
            r.ticks(30);
        }
        5 => {
            let _ = r.ctl.handle(Command::MoveJoints {
                target: joints(far),
            });
            r.ticks(200);
            let _ = r.ctl.handle(Command::Stop);
            r.ticks(1);
        }
        _ => {
            let _ = r.ctl.handle(Command::EStop);
            r.ticks(1);
        }
    }
    r
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, mut rest)) = data.split_first() else {
        return;
    };
    let mut r = setup(mode);
    let mut steps = 0;
    while !rest.is_empty() && steps < 64 {
        steps += 1;
        let (&op, tail) = rest.split_first().expect("non-empty");
        rest = tail;
        if op & 1 == 0 {
            // A decoded command, applied directly.
            let Ok((cmd, tail)) = postcard::take_from_bytes::<Command>(rest) else {
                continue;
            };
            rest = tail;
            let before = (
                r.ctl.mode(),
                r.ctl.last_move(),
                *r.ctl.config(),
                Model::from_chain(r.ctl.chain()),
            );
            let result = r.ctl.handle(cmd.clone());
            if let Err(e) = result {
                let after = (
                    r.ctl.mode(),
                    r.ctl.last_move(),
                    *r.ctl.config(),
                    Model::from_chain(r.ctl.chain()),
                );
                assert_eq!(
                    before, after,
                    "refused {cmd:?} ({e:?}) changed the controller"
                );
            }
        } else {
            // Raw bytes through the link, served by the tick.
            let n = usize::from(op >> 1).min(rest.len());
            let (bytes, tail) = rest.split_at(n);
            rest = tail;
            r.tick(bytes);
        }
        r.ticks(u32::from(op >> 4));
        let t = r.ctl.telemetry();
        assert!(chasles_wire::encode(&chasles_wire::DeviceMsg::Telemetry(t)).is_ok());
    }
});
