//! The test rig shared by the controller tests: the real controller and simulated plant
//! with a fake link and tick, driven through encoded frames as a host would send them.
#![allow(dead_code)]

use std::collections::VecDeque;

use chasles_core::{Joints, Pose};
use chasles_firmware::hardware::{ByteChannel, TickSource};
use chasles_firmware::{board, model, Controller, Identity, Plant};
use chasles_wire::{self as wire, *};

pub const DOF: usize = model::DOF;

#[derive(Default)]
pub struct Channel {
    pub inbox: VecDeque<u8>,
    pub outbox: Vec<u8>,
    /// Bytes the link takes per write (`usize::MAX`: all).
    pub write_cap: usize,
}

impl ByteChannel for Channel {
    fn read(&mut self, buf: &mut [u8]) -> usize {
        let n = buf.len().min(self.inbox.len());
        for b in buf.iter_mut().take(n) {
            *b = self.inbox.pop_front().unwrap();
        }
        n
    }
    fn write(&mut self, bytes: &[u8]) -> usize {
        let n = bytes.len().min(self.write_cap);
        self.outbox.extend_from_slice(&bytes[..n]);
        n
    }
}

pub struct Clock(pub u32);
impl TickSource for Clock {
    fn now(&self) -> u32 {
        self.0
    }
    fn step_cost(&self) -> u32 {
        self.0 % 7
    }
}

pub struct Rig {
    pub ctl: Controller<DOF>,
    pub plant: Plant<DOF>,
    pub channel: Channel,
    pub now: u32,
    pub rx: Decoder,
    pub seq: u32,
    pub responses: Vec<Response>,
    pub telemetry: Vec<Telemetry>,
    pub events: Vec<Event>,
    pub frame_errors: Vec<ChannelError>,
}

impl Rig {
    pub fn new() -> Self {
        // The real board's configuration (5 missed ticks in a row fault).
        let (ctl, plant) = board::simulated_arm_with(
            Identity::new("test", CostUnit::Cycles),
            chasles_firmware::Config::default(),
        )
        .unwrap();
        let mut r = Self {
            ctl,
            plant,
            channel: Channel {
                write_cap: usize::MAX,
                ..Channel::default()
            },
            now: 0,
            rx: Decoder::new(),
            seq: 0,
            responses: Vec::new(),
            telemetry: Vec::new(),
            events: Vec::new(),
            frame_errors: Vec::new(),
        };
        r.step();
        r
    }

    pub fn step(&mut self) {
        self.plant.advance();
        self.now += 1;
        self.ctl
            .tick(&mut self.plant, &mut self.channel, &Clock(self.now));
        self.drain();
    }

    pub fn run(&mut self, ticks: u32) {
        for _ in 0..ticks {
            self.step();
        }
    }

    /// Runs until `f` holds (at most `max` ticks); the ticks it took.
    pub fn run_until(&mut self, max: u32, mut f: impl FnMut(&Self) -> bool) -> Option<u32> {
        for i in 0..max {
            if f(self) {
                return Some(i);
            }
            self.step();
        }
        None
    }

    /// Runs out a ramped stop toward `fault` (at most `max` ticks) and checks how it
    /// ends: faulted with `fault`, at rest, the event sent.
    pub fn ends_faulted_with(&mut self, max: u32, fault: Fault) {
        self.run_until(max, |r| r.ctl.mode() == Mode::Faulted)
            .expect("faulted after the ramp");
        assert_eq!(self.ctl.fault(), Some(fault));
        assert_eq!(self.speed(), 0.0);
        assert!(self.events.contains(&Event::Faulted { fault }));
    }

    pub fn drain(&mut self) {
        let out = std::mem::take(&mut self.channel.outbox);
        for b in out {
            if let Some(r) = self.rx.push(b) {
                match wire::decode::<DeviceMsg>(r.expect("device frames are good")).unwrap() {
                    DeviceMsg::Response(r) => self.responses.push(r),
                    DeviceMsg::Telemetry(t) => self.telemetry.push(t),
                    DeviceMsg::Event(e) => self.events.push(e),
                    DeviceMsg::FrameDropped(e) => self.frame_errors.push(e),
                }
            }
        }
    }

    pub fn send(&mut self, command: Command) -> u32 {
        self.seq += 1;
        let f = wire::encode(&Request {
            seq: self.seq,
            command,
        })
        .unwrap();
        self.channel.inbox.extend(f.iter());
        self.seq
    }

    pub fn request(&mut self, command: Command) -> Result<Reply, Refusal> {
        self.seq += 1;
        let seq = self.seq;
        request_seq(self, seq, command)
    }

    pub fn ok(&mut self, command: Command) -> Reply {
        let c = format!("{command:?}");
        self.request(command).unwrap_or_else(|e| panic!("{c}: {e}"))
    }

    pub fn move_id(&mut self, command: Command) -> u32 {
        match self.ok(command) {
            Reply::MoveStarted { move_id } => move_id,
            r => panic!("not a move: {r:?}"),
        }
    }

    pub fn state(&mut self) -> Telemetry {
        match self.ok(Command::GetState) {
            Reply::State(t) => t,
            r => panic!("{r:?}"),
        }
    }

    pub fn q(&self) -> Joints<f32, DOF> {
        Joints::from(self.plant.positions())
    }

    pub fn speed(&self) -> f32 {
        self.plant
            .velocities()
            .iter()
            .fold(0.0f32, |m, v| m.max(v.abs()))
    }

    pub fn finished(&self, id: u32) -> Option<MoveStatus> {
        self.events.iter().find_map(|e| match e {
            Event::MoveFinished { move_id, status } if *move_id == id => Some(*status),
            _ => None,
        })
    }

    /// Everything about the controller a refused command must not change.
    pub fn snapshot(&mut self) -> (Mode, Option<Fault>, MoveReport, Gains, Info, Model) {
        let gains = match self.ok(Command::GetGains) {
            Reply::Gains(g) => g,
            r => panic!("{r:?}"),
        };
        let info = match self.ok(Command::GetInfo) {
            Reply::Info(i) => i,
            r => panic!("{r:?}"),
        };
        let model = match self.ok(Command::GetModel) {
            Reply::Model(m) => m,
            r => panic!("{r:?}"),
        };
        (
            self.ctl.mode(),
            self.ctl.fault(),
            self.ctl.last_move(),
            gains,
            info,
            model,
        )
    }
}

pub fn jv(q: &[f32]) -> JointVec {
    JointVec::from_slice(q).unwrap()
}

pub fn near_ready(dq: [f32; DOF]) -> [f32; DOF] {
    let mut q = model::READY;
    for (a, d) in q.iter_mut().zip(dq) {
        *a += d;
    }
    q
}

pub fn tol() -> Tolerance {
    Tolerance {
        position: 1e-3,
        orientation: 5e-3,
    }
}

pub fn pose_of(q: [f32; DOF]) -> Pose<f32> {
    model::ur5().unwrap().fk(&Joints::from(q))
}

/// The control period of the rig (1 kHz).
pub const DT: f32 = 1e-3;

/// Sends `command` under sequence number `seq` (a retry reuses one) and returns its
/// reply.
pub fn request_seq(r: &mut Rig, seq: u32, command: Command) -> Result<Reply, Refusal> {
    let f = wire::encode(&Request { seq, command }).unwrap();
    r.channel.inbox.extend(f.iter());
    r.step();
    let i = r
        .responses
        .iter()
        .position(|x| x.seq == seq)
        .expect("a reply with the request's seq");
    r.responses.remove(i).result
}

/// Largest per-tick change of the command, as a multiple of each joint's `a_max·dt`.
pub fn worst_accel_ratio(r: &Rig, rows: &[[f32; DOF]]) -> f32 {
    let lim = r.ctl.chain().limits();
    rows.windows(2)
        .flat_map(|w| (0..DOF).map(move |i| (w[1][i] - w[0][i]).abs() / (lim[i].acceleration * DT)))
        .fold(0.0, f32::max)
}

/// Largest per-tick change of the command's acceleration (the second difference of
/// the commanded velocities), as a multiple of each joint's `j_max`: the jerk of what
/// the drives are sent, feedback included.
pub fn worst_jerk_ratio(r: &Rig, rows: &[[f32; DOF]]) -> f32 {
    let lim = r.ctl.chain().limits();
    rows.windows(3)
        .flat_map(|w| {
            (0..DOF).map(move |i| {
                let d2 = (w[2][i] - w[1][i]) - (w[1][i] - w[0][i]);
                d2.abs() / (DT * DT) / lim[i].jerk
            })
        })
        .fold(0.0, f32::max)
}
