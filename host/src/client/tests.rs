//! The client over an in-memory fake device: sequence matching, retries, timeouts,
//! version checks, and the telemetry stream's gap and bad-frame handling.

use std::collections::VecDeque;
use std::io;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use chasles_wire::{
    self as wire, Command, CostUnit, Counters, Decoder, DeviceMsg, Event, Info, JointVec, Mode,
    Model, MotionScale, MoveReport, MoveStatus, Refusal, Reply, Request, Response, Telemetry,
    Tolerance, WirePose, PROTOCOL_VERSION,
};

use super::*;

/// What the fake device sends back for a request.
#[allow(clippy::large_enum_variant)]
enum Out {
    Msg(DeviceMsg),
    Raw(Vec<u8>),
}

type Handler = Box<dyn FnMut(&Request, &mut Vec<Out>)>;

struct Fake {
    to_host: VecDeque<u8>,
    rx: Decoder,
    handler: Handler,
    requests: Vec<Request>,
    /// When each of `requests` arrived.
    arrived: Vec<std::time::Instant>,
}

impl Fake {
    fn new(handler: impl FnMut(&Request, &mut Vec<Out>) + 'static) -> Self {
        Self {
            to_host: VecDeque::new(),
            rx: Decoder::new(),
            handler: Box::new(handler),
            requests: Vec::new(),
            arrived: Vec::new(),
        }
    }

    fn emit(&mut self, out: Vec<Out>) {
        for o in out {
            match o {
                Out::Msg(m) => self.to_host.extend(wire::encode(&m).unwrap().iter()),
                Out::Raw(b) => self.to_host.extend(b),
            }
        }
    }
}

impl Channel for Fake {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        for &b in bytes {
            if let Some(Ok(p)) = self.rx.push(b) {
                let req = wire::decode_request(p).unwrap();
                let mut out = Vec::new();
                (self.handler)(&req, &mut out);
                self.requests.push(req);
                self.arrived.push(std::time::Instant::now());
                self.emit(out);
            }
        }
        Ok(())
    }

    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        if self.to_host.is_empty() {
            std::thread::sleep(timeout.min(Duration::from_millis(1)));
            return Ok(0);
        }
        let n = buf.len().min(self.to_host.len());
        for (o, b) in buf.iter_mut().zip(self.to_host.drain(..n)) {
            *o = b;
        }
        Ok(n)
    }

    fn name(&self) -> &str {
        "fake"
    }
}

fn info(version: u16) -> Info {
    let firmware = "fake-firmware".try_into().unwrap();
    let board = "fake".try_into().unwrap();
    Info {
        protocol_version: version,
        firmware,
        version: [9, 8, 7],
        board,
        dof: 2,
        tick_hz: 1000,
        max_payload: 512,
        telemetry_period: 10,
        watchdog_ms: 500,
        cost_unit: CostUnit::Nanoseconds,
        config: Default::default(),
    }
}

fn telemetry(tick: u32, move_id: u32, status: MoveStatus) -> Telemetry {
    Telemetry {
        tick,
        mode: Mode::Idle,
        fault: None,
        flags: 0,
        positions: JointVec::from_slice(&[0.1, 0.2]).unwrap(),
        velocities: JointVec::from_slice(&[0.0, 0.0]).unwrap(),
        tool: WirePose::IDENTITY,
        position_error: None,
        orientation_error: None,
        joint_error: None,
        sigma_min: None,
        last_move: MoveReport {
            id: move_id,
            status,
        },
        counters: Counters::default(),
        tracking_error: None,
        gravity_torque: None,
        ready: 0b11,
        assumed: 0,
        program: None,
    }
}

fn reply(req: &Request, r: Result<Reply, Refusal>) -> Out {
    Out::Msg(DeviceMsg::Response(Response {
        seq: req.seq,
        result: r,
    }))
}

/// Answers the handshake and a few queries like a controller of `version`.
fn basic(version: u16, req: &Request, out: &mut Vec<Out>) -> bool {
    match &req.command {
        Command::Ping { nonce } => out.push(reply(req, Ok(Reply::Pong { nonce: *nonce }))),
        Command::Heartbeat => out.push(reply(req, Ok(Reply::Done))),
        Command::GetInfo => out.push(reply(req, Ok(Reply::Info(info(version))))),
        Command::GetState => out.push(reply(
            req,
            Ok(Reply::State(telemetry(5, 0, MoveStatus::None))),
        )),
        _ => return false,
    }
    true
}

fn quick() -> ClientConfig {
    ClientConfig {
        reply_timeout: Duration::from_millis(30),
        connect_timeout: Duration::from_millis(200),
        ping_interval: Duration::from_millis(20),
        ..ClientConfig::default()
    }
}

fn client(handler: impl FnMut(&Request, &mut Vec<Out>) + 'static) -> Client<Fake> {
    Client::over(Fake::new(handler), quick()).expect("connects")
}

#[test]
fn connects_and_reads_info() {
    let mut c = client(|r, o| {
        basic(PROTOCOL_VERSION, r, o);
    });
    assert_eq!(c.info().firmware.as_str(), "fake-firmware");
    assert_eq!(c.info().dof, 2);
    assert!(c.ping().is_ok());
    assert_eq!(c.state().unwrap().tick, 5);
}

#[test]
fn connect_retries_pings_until_answered() {
    // The first three pings are lost (like QEMU's pty right after open).
    let mut lost = 3;
    let c = client(move |r, o| {
        if matches!(r.command, Command::Ping { .. }) && lost > 0 {
            lost -= 1;
            return;
        }
        basic(PROTOCOL_VERSION, r, o);
    });
    assert_eq!(
        c.channel
            .requests
            .iter()
            .filter(|r| matches!(r.command, Command::Ping { .. }))
            .count(),
        4
    );
}

#[test]
fn version_mismatch_is_named() {
    let e = Client::over(
        Fake::new(|r, o| {
            basic(PROTOCOL_VERSION + 1, r, o);
        }),
        quick(),
    )
    .unwrap_err();
    let s = e.to_string();
    assert!(
        matches!(e, ClientError::VersionMismatch { device, host, .. } if device == PROTOCOL_VERSION + 1 && host == PROTOCOL_VERSION),
        "{s}"
    );
    assert!(s.contains("protocol version mismatch"), "{s}");
    assert!(s.contains("fake-firmware 9.8.7"), "{s}");
}

#[test]
fn silence_is_no_answer() {
    let e = Client::over(Fake::new(|_, _| {}), quick()).unwrap_err();
    assert!(
        matches!(e, ClientError::NoAnswer { attempts, .. } if attempts >= 2),
        "{e}"
    );
    assert!(e.to_string().starts_with("no answer from fake"), "{e}");
}

#[test]
fn stale_and_duplicate_replies_are_ignored() {
    let mut c = client(|r, o| {
        if matches!(r.command, Command::GetGains) {
            // A stale reply (earlier seq) and a duplicate of another, then ours.
            o.push(Out::Msg(DeviceMsg::Response(Response {
                seq: r.seq.wrapping_sub(1),
                result: Ok(Reply::Done),
            })));
            o.push(reply(r, Ok(Reply::Gains(test_gains()))));
            o.push(reply(r, Ok(Reply::Gains(test_gains()))));
            return;
        }
        basic(PROTOCOL_VERSION, r, o);
    });
    assert_eq!(c.gains().unwrap(), test_gains());
    assert_eq!(
        c.state().unwrap().tick,
        5,
        "the duplicate is not taken for this reply"
    );
    assert_eq!(c.stats().stale_replies, 2);
}

fn test_gains() -> wire::Gains {
    wire::Gains {
        linear: 1.0,
        angular: 2.0,
        joint: 3.0,
        damping: 0.1,
        sigma_threshold: 0.1,
        deceleration: 5.0,
    }
}

#[test]
fn requests_are_retried_with_the_same_seq() {
    let mut dropped = 2;
    let mut c = client(move |r, o| {
        if matches!(r.command, Command::GetGains) {
            if dropped > 0 {
                dropped -= 1;
                return;
            }
            o.push(reply(r, Ok(Reply::Gains(test_gains()))));
            return;
        }
        basic(PROTOCOL_VERSION, r, o);
    });
    assert_eq!(c.gains().unwrap(), test_gains());
    assert_eq!(c.stats().retries, 2);
    let seqs: Vec<u32> = c
        .channel
        .requests
        .iter()
        .filter(|r| matches!(r.command, Command::GetGains))
        .map(|r| r.seq)
        .collect();
    assert_eq!(seqs.len(), 3);
    assert!(seqs.iter().all(|s| *s == seqs[0]));
}

/// Past the retry window a copy would reach a device that forgot the first one's
/// reply: it is not sent, and the error says the request may have run.
#[test]
fn no_retry_is_sent_after_the_retry_window() {
    let mut c = client(|r, o| {
        // Every ClearFault reply is lost.
        if !matches!(r.command, Command::ClearFault { .. }) {
            basic(PROTOCOL_VERSION, r, o);
        }
    });
    let mut cfg = *c.config();
    // Copies at 0, 0.6 and 1.2 s; a fourth at 1.8 s would be past the window.
    cfg.reply_timeout = Duration::from_millis(600);
    cfg.retries = 3;
    c.set_config(cfg);
    let e = c.clear_fault(wire::Fault::EStop).unwrap_err();
    let sent: Vec<std::time::Instant> = c
        .channel
        .requests
        .iter()
        .zip(&c.channel.arrived)
        .filter(|(r, _)| matches!(r.command, Command::ClearFault { .. }))
        .map(|(_, t)| *t)
        .collect();
    let last = sent[sent.len() - 1].duration_since(sent[0]);
    println!(
        "figure: {} copies of ClearFault, the last {:.0} ms after the first (window {} ms)",
        sent.len(),
        last.as_secs_f64() * 1e3,
        wire::RETRY_WINDOW_MS
    );
    assert!(
        last < Duration::from_millis(u64::from(wire::RETRY_WINDOW_MS)),
        "a copy went {last:?} after the first"
    );
    assert_eq!(sent.len(), 3);
    assert!(
        matches!(e, ClientError::RetryWindowClosed { attempts: 3, .. }),
        "{e:?}"
    );
    let s = e.to_string();
    assert!(s.contains("may or may not have run"), "{s}");
    assert!(s.contains("read the state"), "{s}");
}

#[test]
fn a_stale_retry_refusal_is_its_own_error() {
    let mut c = client(|r, o| {
        if matches!(r.command, Command::ClearFault { .. }) {
            o.push(reply(r, Err(Refusal::StaleRetry)));
            return;
        }
        basic(PROTOCOL_VERSION, r, o);
    });
    let e = c.clear_fault(wire::Fault::EStop).unwrap_err();
    assert!(matches!(e, ClientError::StaleRetry { .. }), "{e:?}");
    let s = e.to_string();
    assert!(s.contains("refused, not run again"), "{s}");
    assert!(s.contains("read the state"), "{s}");
}

#[test]
fn a_device_frame_error_resends_at_once() {
    let mut first = true;
    let mut c = client(move |r, o| {
        if matches!(r.command, Command::GetGains) {
            if first {
                first = false;
                o.push(Out::Msg(DeviceMsg::FrameDropped(
                    wire::ChannelError::BadCrc,
                )));
                return;
            }
            o.push(reply(r, Ok(Reply::Gains(test_gains()))));
            return;
        }
        basic(PROTOCOL_VERSION, r, o);
    });
    let t = std::time::Instant::now();
    c.gains().unwrap();
    assert!(
        t.elapsed() < Duration::from_millis(25),
        "did not wait for the timeout"
    );
    assert_eq!(c.stats().device_frame_errors, 1);
}

#[test]
fn moves_are_retried_with_one_seq_and_timeouts_say_what() {
    let mut c = client(|r, o| {
        basic(PROTOCOL_VERSION, r, o);
    });
    let e = c
        .move_to_pose(
            WirePose::IDENTITY,
            wire::Tolerance {
                position: 1e-3,
                orientation: 1e-2,
            },
        )
        .unwrap_err();
    let s = e.to_string();
    assert!(s.contains("waiting for reply to MoveToPose #"), "{s}");
    assert!(s.ends_with("(3 attempts)"), "{s}");
    // Sent three times with one sequence number: the device executes it once and
    // answers the copies with the stored reply.
    let seqs: Vec<u32> = c
        .channel
        .requests
        .iter()
        .filter(|r| matches!(r.command, Command::MoveToPose { .. }))
        .map(|r| r.seq)
        .collect();
    assert_eq!(seqs.len(), 3);
    assert!(seqs.iter().all(|x| *x == seqs[0]));
    let e = c.gains().unwrap_err();
    assert!(e.to_string().ends_with("(3 attempts)"), "{e}");
}

#[test]
fn refusals_carry_the_device_reason() {
    let mut c = client(|r, o| {
        if matches!(r.command, Command::MoveJoints { .. }) {
            o.push(reply(r, Err(Refusal::JointOutOfLimits { joint: 1 })));
            return;
        }
        basic(PROTOCOL_VERSION, r, o);
    });
    let e = c.move_joints(&[0.0, 9.0]).unwrap_err();
    assert!(matches!(
        e,
        ClientError::Refused {
            error: Refusal::JointOutOfLimits { joint: 1 },
            ..
        }
    ));
    assert!(
        e.to_string()
            .starts_with("the device refused the joint move (request #"),
        "{e}"
    );
    assert!(
        e.to_string()
            .contains("the target of q2 is outside its limits"),
        "{e}"
    );
}

#[test]
fn telemetry_survives_bad_frames_and_reports_gaps() {
    let mut c = client(|r, o| {
        if matches!(r.command, Command::GetGains) {
            // Telemetry around the reply, one frame corrupted, one missing (tick 30).
            o.push(Out::Msg(DeviceMsg::Telemetry(telemetry(
                10,
                0,
                MoveStatus::None,
            ))));
            let mut bad = wire::encode(&DeviceMsg::Telemetry(telemetry(20, 0, MoveStatus::None)))
                .unwrap()
                .to_vec();
            bad[5] ^= 0x55;
            o.push(Out::Raw(bad));
            o.push(Out::Raw(vec![0x13, 0x37, 0x00])); // line noise
            o.push(reply(r, Ok(Reply::Gains(test_gains()))));
            o.push(Out::Msg(DeviceMsg::Telemetry(telemetry(
                40,
                0,
                MoveStatus::None,
            ))));
            o.push(Out::Msg(DeviceMsg::Event(Event::MoveFinished {
                move_id: 3,
                status: MoveStatus::Reached,
            })));
            return;
        }
        basic(PROTOCOL_VERSION, r, o);
    });
    c.gains().unwrap();
    let got: Vec<Update> = c
        .updates(Duration::from_millis(20))
        .collect::<Result<_, _>>()
        .unwrap();
    assert!(
        matches!(&got[0], Update::Telemetry(t) if t.tick == 10),
        "{got:?}"
    );
    assert_eq!(
        got[1],
        Update::Gap(Gap {
            after_tick: 10,
            before_tick: 40,
            missed: 2
        })
    );
    assert!(matches!(&got[2], Update::Telemetry(t) if t.tick == 40));
    assert!(matches!(
        got[3],
        Update::Event(Event::MoveFinished { move_id: 3, .. })
    ));
    assert_eq!(got.len(), 4);
    let s = c.stats();
    assert_eq!(s.telemetry, 2);
    assert_eq!(s.telemetry_missed, 2);
    assert!(s.bad_crc + s.truncated >= 2, "{s:?}");
}

#[test]
fn wait_move_follows_the_move_to_its_end() {
    let mut polls = 0;
    let beats = std::rc::Rc::new(std::cell::Cell::new(0u32));
    let b = std::rc::Rc::clone(&beats);
    let mut c = client(move |r, o| match r.command {
        Command::MoveJoints { .. } => o.push(reply(r, Ok(Reply::MoveStarted { move_id: 7 }))),
        // The waiting host owns the move: it feeds the watchdog with heartbeats (its
        // state polls do not).
        Command::Heartbeat => {
            b.set(b.get() + 1);
            o.push(reply(r, Ok(Reply::Done)));
        }
        Command::GetState => {
            polls += 1;
            let status = if polls < 3 {
                MoveStatus::Active
            } else {
                MoveStatus::Reached
            };
            o.push(reply(
                r,
                Ok(Reply::State(telemetry(100 + polls, 7, status))),
            ));
        }
        _ => {
            basic(PROTOCOL_VERSION, r, o);
        }
    });
    let id = c.move_joints(&[0.3, 0.4]).unwrap();
    assert_eq!(id, 7);
    let mut seen = 0;
    let opts = WaitOptions {
        poll: Duration::from_millis(2),
        ..WaitOptions::default()
    };
    let out = c.wait_move(id, &opts, |_| seen += 1).unwrap();
    assert_eq!(out.status, MoveStatus::Reached);
    assert_eq!(seen, 3);
    assert!(!out.cancelled);
    assert_eq!(
        beats.get(),
        2,
        "one heartbeat after each poll of a running move"
    );
}

#[test]
fn wait_move_stops_on_cancel_and_notices_a_restart() {
    let stopped = std::rc::Rc::new(std::cell::Cell::new(false));
    let s2 = stopped.clone();
    let mut c = client(move |r, o| match r.command {
        Command::Jog { .. } => o.push(reply(r, Ok(Reply::MoveStarted { move_id: 2 }))),
        Command::Stop => {
            s2.set(true);
            o.push(reply(r, Ok(Reply::Done)));
        }
        Command::GetState => {
            let st = if s2.get() {
                MoveStatus::Stopped
            } else {
                MoveStatus::Active
            };
            o.push(reply(r, Ok(Reply::State(telemetry(50, 2, st)))));
        }
        _ => {
            basic(PROTOCOL_VERSION, r, o);
        }
    });
    let id = c
        .jog(
            [0.0; 6],
            wire::ReferenceFrame::WorldAligned,
            Duration::from_secs(1),
        )
        .unwrap();
    let flag = AtomicBool::new(true);
    let opts = WaitOptions {
        cancel: Some(&flag),
        ..WaitOptions::default()
    };
    let out = c.wait_move(id, &opts, |_| {}).unwrap();
    assert!(stopped.get());
    assert!(out.cancelled);
    assert_eq!(out.status, MoveStatus::Stopped);

    // A device that forgot the move (move id back to 0) restarted.
    let mut c = client(|r, o| {
        if matches!(r.command, Command::MoveJoints { .. }) {
            o.push(reply(r, Ok(Reply::MoveStarted { move_id: 4 })));
            return;
        }
        basic(PROTOCOL_VERSION, r, o);
    });
    let id = c.move_joints(&[0.0, 0.0]).unwrap();
    let e = c
        .wait_move(id, &WaitOptions::default(), |_| {})
        .unwrap_err();
    assert!(matches!(e, ClientError::DeviceRestarted { .. }), "{e}");
}

#[test]
fn pose_errors_are_distance_and_angle() {
    let a = WirePose::IDENTITY;
    let mut b = WirePose::IDENTITY;
    b.translation = [0.3, 0.0, 0.4];
    let (c, s) = (0.1f32.cos(), 0.1f32.sin());
    b.rotation = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]];
    let (p, o) = pose_errors(&b, &a);
    assert!((p - 0.5).abs() < 1e-6);
    assert!((o - 0.1).abs() < 1e-6);
}

#[test]
fn frames_of_another_protocol_are_named() {
    // Good CRCs, payloads that are not device messages of this protocol.
    let e = Client::over(
        Fake::new(|_, o| o.push(Out::Raw(wire::encode(&(200u32, 7u8)).unwrap().to_vec()))),
        quick(),
    )
    .unwrap_err();
    assert!(
        matches!(e, ClientError::Undecodable { frames, .. } if frames >= 2),
        "{e}"
    );
    assert!(e.to_string().contains("another protocol version"), "{e}");
}

/// A planar 2R arm (unit links about z), the fake device's model.
fn planar_2r() -> chasles_core::Chain<f64, 2> {
    chasles_core::robots::planar_2r(1.0, 1.0)
        .and_then(|c| c.with_limits([chasles_core::JointLimits::new(-3.0, 3.0, 2.0); 2]))
        .unwrap()
}

/// A fake that answers the handshake, GetModel (the planar 2R arm) and every move
/// with `MovePlanned` (id 4, 1.25 s), recording the commands it was sent.
fn planning_fake(sent: std::rc::Rc<std::cell::RefCell<Vec<Command>>>) -> Client<Fake> {
    client(move |r, o| {
        if basic(PROTOCOL_VERSION, r, o) {
            return;
        }
        sent.borrow_mut().push(r.command.clone());
        let answer = match &r.command {
            Command::GetModel => Reply::Model(Model::from_chain(&planar_2r())),
            _ => Reply::MovePlanned {
                move_id: 4,
                duration: 1.25,
            },
        };
        o.push(reply(r, Ok(answer)));
    })
}

#[test]
fn scaled_joint_and_line_moves_return_their_planned_duration() {
    let sent = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
    let mut c = planning_fake(sent.clone());
    let scale = MotionScale {
        speed: 0.5,
        accel: 0.25,
    };
    let p = c.move_joints_scaled(&[0.3, -0.4], scale).unwrap();
    assert_eq!(p.move_id, 4);
    assert_eq!(p.duration, Some(Duration::from_secs_f32(1.25)));
    let tol = Tolerance {
        position: 1e-3,
        orientation: 1e-2,
    };
    let l = c.move_line(WirePose::IDENTITY, tol, scale).unwrap();
    assert_eq!(l.duration, Some(Duration::from_millis(1250)));
    // The default pose move is the straight line.
    let m = c
        .move_pose(
            WirePose::IDENTITY,
            tol,
            MotionScale::FULL,
            PosePath::default(),
        )
        .unwrap();
    assert_eq!(m.joints, None);
    let sent = sent.borrow();
    assert_eq!(
        sent[0],
        Command::MoveJointsScaled {
            target: JointVec::from_slice(&[0.3, -0.4]).unwrap(),
            scale
        }
    );
    assert_eq!(
        sent[1],
        Command::MoveLine {
            target: WirePose::IDENTITY,
            tolerance: tol,
            scale
        }
    );
    assert_eq!(
        sent[2],
        Command::MoveLine {
            target: WirePose::IDENTITY,
            tolerance: tol,
            scale: MotionScale::FULL
        }
    );
    assert_eq!(sent.len(), 3);
}

#[test]
fn scaled_moves_accept_move_started_and_are_sent_once() {
    // Firmware that does not plan answers MoveStarted: no duration.
    let mut c = client(|r, o| {
        if !basic(PROTOCOL_VERSION, r, o) {
            if let Command::MoveJointsScaled { .. } = r.command {
                o.push(reply(r, Ok(Reply::MoveStarted { move_id: 9 })));
            }
        }
    });
    let p = c
        .move_joints_scaled(&[0.0, 0.0], MotionScale::FULL)
        .unwrap();
    assert_eq!((p.move_id, p.duration), (9, None));
    // Silence: retried with the same seq (the device executes it once), then an error.
    let before = c.channel_mut().requests.len();
    let tol = Tolerance {
        position: 1e-3,
        orientation: 1e-2,
    };
    let e = c
        .move_line(WirePose::IDENTITY, tol, MotionScale::FULL)
        .unwrap_err();
    assert!(
        matches!(
            e,
            ClientError::Timeout {
                command: "MoveLine",
                attempts: 3,
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(c.channel_mut().requests.len(), before + 3);
    let last: Vec<u32> = c.channel_mut().requests[before..]
        .iter()
        .map(|r| r.seq)
        .collect();
    assert!(last.iter().all(|s| *s == last[0]), "{last:?}");
    // A refused line names the cause.
    let mut c = client(|r, o| {
        if !basic(PROTOCOL_VERSION, r, o) {
            o.push(reply(r, Err(Refusal::PathUnreachable)));
        }
    });
    let e = c
        .move_line(WirePose::IDENTITY, tol, MotionScale::FULL)
        .unwrap_err();
    assert!(
        matches!(
            e,
            ClientError::Refused {
                command: "MoveLine",
                error: Refusal::PathUnreachable,
                ..
            }
        ),
        "{e}"
    );
    // A planned duration that is not a duration is not passed on.
    let mut c = client(|r, o| {
        if !basic(PROTOCOL_VERSION, r, o) {
            o.push(reply(
                r,
                Ok(Reply::MovePlanned {
                    move_id: 1,
                    duration: f32::NAN,
                }),
            ));
        }
    });
    assert!(matches!(
        c.move_joints_scaled(&[0.0, 0.0], MotionScale::FULL),
        Err(ClientError::UnexpectedReply { .. })
    ));
}

#[test]
fn a_joint_space_pose_move_goes_to_the_nearest_ik_solution() {
    use chasles_core::Joints;
    let sent = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
    let mut c = planning_fake(sent.clone());
    let arm = planar_2r();
    // The fake's arm is at (0.1, 0.2); the target pose has two solutions (elbow up
    // and down): (0.5, -0.3) and the mirrored one, far from the current joints.
    let goal = Joints::<f64, 2>::new(0.5, -0.3);
    let target = WirePose::from_pose(&arm.fk(&goal));
    let tol = Tolerance {
        position: 1e-3,
        orientation: 1e-2,
    };
    let scale = MotionScale {
        speed: 0.3,
        accel: 0.6,
    };
    let m = c
        .move_pose(target, tol, scale, PosePath::JointSpace)
        .unwrap();
    assert_eq!(m.planned.move_id, 4);
    let q = m.joints.unwrap();
    assert!((f64::from(q[0]) - 0.5).abs() < 1e-5, "{q:?}");
    assert!((f64::from(q[1]) + 0.3).abs() < 1e-5, "{q:?}");
    let sent = sent.borrow();
    assert_eq!(sent[0], Command::GetModel);
    assert_eq!(
        sent.last().unwrap(),
        &Command::MoveJointsScaled {
            target: JointVec::from_slice(&q).unwrap(),
            scale
        }
    );
    assert!(!sent.iter().any(|c| matches!(c, Command::MoveLine { .. })));
}

#[test]
fn an_unreachable_joint_space_pose_sends_no_move() {
    let sent = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
    let mut c = planning_fake(sent.clone());
    // 3 m away: the 2 m arm cannot reach it.
    let mut target = WirePose::IDENTITY;
    target.translation = [3.0, 0.0, 0.0];
    let tol = Tolerance {
        position: 1e-3,
        orientation: 1e-2,
    };
    let e = c
        .move_pose(target, tol, MotionScale::FULL, PosePath::JointSpace)
        .unwrap_err();
    assert!(
        matches!(e, ClientError::Unreachable { position_error, .. } if position_error > 0.5),
        "{e}"
    );
    assert!(e.to_string().contains("no joint configuration"), "{e}");
    assert!(!sent.borrow().iter().any(|c| matches!(
        c,
        Command::MoveJointsScaled { .. } | Command::MoveLine { .. }
    )));
}

#[test]
fn inertias_are_sent_read_back_and_refusals_named() {
    use std::cell::RefCell;
    use std::rc::Rc;
    let held: Rc<RefCell<Vec<wire::WireInertia>>> = Rc::default();
    let h = Rc::clone(&held);
    let mut c = client(move |r, o| match &r.command {
        Command::SetInertias { links } => {
            if links.iter().any(|l| l.mass < 0.0) {
                o.push(reply(
                    r,
                    Err(Refusal::InvalidModel(wire::ModelError::Inertia {
                        link: 0,
                        error: chasles_wire::WireInertiaError::NegativeMass,
                    })),
                ));
            } else {
                *h.borrow_mut() = links.to_vec();
                o.push(reply(r, Ok(Reply::Done)));
            }
        }
        Command::GetInertias => o.push(reply(
            r,
            Ok(Reply::Inertias {
                links: wire::WireInertias::from_slice(&h.borrow()).unwrap(),
            }),
        )),
        _ => {
            basic(PROTOCOL_VERSION, r, o);
        }
    });
    let link = wire::WireInertia {
        mass: 1.5,
        com: [0.1, 0.0, 0.2],
        inertia: [0.01, 0.0, 0.0, 0.01, 0.0, 0.02],
    };
    c.set_inertias(&[link, link]).unwrap();
    assert_eq!(c.inertias().unwrap(), vec![link, link]);
    let bad = wire::WireInertia { mass: -1.0, ..link };
    let e = c.set_inertias(&[bad, link]).unwrap_err();
    assert!(matches!(
        e,
        ClientError::Refused {
            command: "SetInertias",
            error: Refusal::InvalidModel(wire::ModelError::Inertia {
                link: 0,
                error: chasles_wire::WireInertiaError::NegativeMass
            }),
            ..
        }
    ));
    assert_eq!(held.borrow().len(), 2);
    // More links than a message carries: refused before sending.
    let e = c.set_inertias(&[link; 9]).unwrap_err();
    assert!(
        matches!(
            e,
            ClientError::TooMany {
                what: "inertia list",
                got: 9,
                max: 8
            }
        ),
        "{e}"
    );
    assert_eq!(Command::GetInertias.name(), "GetInertias");
}

/// `set_model` retries a `Busy` refusal (hold pushing back, a stop ramping) until the
/// device takes the model, and gives up with the refusal after 3 s.
#[test]
fn set_model_retries_busy_and_then_gives_up() {
    let mut busy = 3;
    let mut c = client(move |r, o| {
        if basic(PROTOCOL_VERSION, r, o) {
            return;
        }
        if let Command::SetModel(_) = r.command {
            let answer = if busy > 0 {
                busy -= 1;
                Err(Refusal::Busy)
            } else {
                Ok(Reply::Done)
            };
            o.push(reply(r, answer));
        }
    });
    let m = Model::from_chain(&planar_2r());
    assert!(c.set_model(&m).is_ok());
    let sent = |c: &Client<Fake>| {
        c.channel
            .requests
            .iter()
            .filter(|r| matches!(r.command, Command::SetModel(_)))
            .count()
    };
    assert_eq!(sent(&c), 4, "three refusals, then taken");

    let mut always = client(|r, o| {
        if !basic(PROTOCOL_VERSION, r, o) {
            o.push(reply(r, Err(Refusal::Busy)));
        }
    });
    let t = std::time::Instant::now();
    match always.set_model(&m) {
        Err(ClientError::Refused {
            error: Refusal::Busy,
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    assert!(t.elapsed() >= Duration::from_secs(3), "{:?}", t.elapsed());
    assert!(sent(&always) > 10);
}

/// The whole configuration is written part by part in the order the device needs (hard
/// limits before the model, inertias after it), read back the same way, and a save is
/// followed until the device's storage is idle.
#[test]
fn a_configuration_is_written_and_read_part_by_part_and_a_save_is_followed() {
    use std::cell::RefCell;
    use std::rc::Rc;
    let limits = wire::WireJointLimits {
        lower: -1.0,
        upper: 1.0,
        velocity: 2.0,
        acceleration: 10.0,
        jerk: 100.0,
    };
    let config = wire::DeviceConfig {
        format: wire::CONFIG_FORMAT,
        model: Model {
            screws: heapless::Vec::from_slice(&[[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]; 2]).unwrap(),
            home: WirePose::IDENTITY,
            limits: heapless::Vec::from_slice(&[limits; 2]).unwrap(),
        },
        inertias: heapless::Vec::from_slice(
            &[wire::WireInertia {
                mass: 1.0,
                com: [0.0; 3],
                inertia: [0.01, 0.0, 0.0, 0.01, 0.0, 0.01],
            }; 2],
        )
        .unwrap(),
        hard_limits: heapless::Vec::from_slice(&[limits; 2]).unwrap(),
        joints: heapless::Vec::from_slice(&[
            wire::JointSetup::DIRECT,
            wire::JointSetup {
                calibrated: false,
                ..wire::JointSetup::DIRECT
            },
        ])
        .unwrap(),
        gains: test_gains(),
    };
    let held = Rc::new(RefCell::new(None::<wire::DeviceConfig>));
    let sent: Rc<RefCell<Vec<&'static str>>> = Rc::default();
    let busy_polls = Rc::new(RefCell::new(0u32));
    let (h, s, b) = (Rc::clone(&held), Rc::clone(&sent), Rc::clone(&busy_polls));
    let mut c = client(move |r, o| {
        let mut held = h.borrow_mut();
        let c = held.get_or_insert_with(|| wire::DeviceConfig {
            joints: heapless::Vec::from_slice(&[wire::JointSetup::DIRECT; 2]).unwrap(),
            inertias: heapless::Vec::new(),
            ..config_stub()
        });
        let done = Ok(Reply::Done);
        let result = match &r.command {
            Command::SetHardLimits { limits } => {
                c.hard_limits = limits.clone();
                done
            }
            Command::SetModel(m) => {
                c.model = m.clone();
                c.inertias.clear();
                done
            }
            Command::SetInertias { links } => {
                c.inertias = links.clone();
                done
            }
            Command::SetJointSetup { joint, setup } => {
                c.joints[usize::from(*joint)] = *setup;
                done
            }
            Command::SetGains(g) => {
                c.gains = *g;
                done
            }
            Command::SaveConfig => {
                *b.borrow_mut() = 2;
                done
            }
            Command::GetModel => Ok(Reply::Model(c.model.clone())),
            Command::GetInertias => Ok(Reply::Inertias {
                links: c.inertias.clone(),
            }),
            Command::GetGains => Ok(Reply::Gains(c.gains)),
            Command::GetHardLimits => Ok(Reply::HardLimits {
                limits: c.hard_limits.clone(),
            }),
            Command::GetJointSetup { joint } => {
                Ok(Reply::JointSetup(c.joints[usize::from(*joint)]))
            }
            Command::GetInfo => {
                let mut i = info(PROTOCOL_VERSION);
                let mut left = b.borrow_mut();
                i.config.busy = *left > 0;
                *left = left.saturating_sub(1);
                i.config.storage = true;
                i.config.hash = 7;
                i.config.saved = (!i.config.busy).then_some(7);
                Ok(Reply::Info(i))
            }
            _ => {
                drop(held);
                basic(PROTOCOL_VERSION, r, o);
                return;
            }
        };
        if !r.command.is_query() {
            s.borrow_mut().push(r.command.name());
        }
        o.push(reply(r, result));
    });
    c.write_config(&config).unwrap();
    assert_eq!(
        *sent.borrow(),
        [
            "SetHardLimits",
            "SetModel",
            "SetInertias",
            "SetJointSetup",
            "SetJointSetup",
            "SetGains"
        ]
    );
    assert_eq!(c.read_config().unwrap(), config);
    c.save_config().unwrap();
    let status = c.wait_config_idle(Duration::from_secs(2)).unwrap();
    assert!(
        !status.busy && status.saved == Some(status.hash),
        "{status:?}"
    );
    assert_eq!(*busy_polls.borrow(), 0, "polled until idle");
}

fn config_stub() -> wire::DeviceConfig {
    wire::DeviceConfig {
        format: wire::CONFIG_FORMAT,
        model: Model {
            screws: heapless::Vec::new(),
            home: WirePose::IDENTITY,
            limits: heapless::Vec::new(),
        },
        inertias: heapless::Vec::new(),
        hard_limits: heapless::Vec::new(),
        joints: heapless::Vec::new(),
        gains: test_gains(),
    }
}

/// A fake running a two-segment program as move 9: the first state poll finds it
/// running; the second answers after both segment ends and the move's end, all sent
/// in the same burst as the answer.
fn program_fake(started_segments: u8) -> (Client<Fake>, std::rc::Rc<std::cell::Cell<bool>>) {
    let stopped = std::rc::Rc::new(std::cell::Cell::new(false));
    let s = stopped.clone();
    let mut polls = 0;
    let c = client(move |r, o| match r.command {
        Command::ProgramRun { program: 5 } => o.push(reply(
            r,
            Ok(Reply::ProgramStarted {
                move_id: 9,
                segments: started_segments,
                duration: 0.5,
            }),
        )),
        Command::Stop => {
            s.set(true);
            o.push(reply(r, Ok(Reply::Done)));
        }
        Command::Heartbeat => o.push(reply(r, Ok(Reply::Done))),
        Command::GetState => {
            polls += 1;
            let status = if polls < 2 {
                MoveStatus::Active
            } else {
                for (segment, blended) in [(0, true), (1, false)] {
                    o.push(Out::Msg(DeviceMsg::Event(Event::SegmentFinished {
                        move_id: 9,
                        segment,
                        blended,
                    })));
                }
                o.push(Out::Msg(DeviceMsg::Event(Event::MoveFinished {
                    move_id: 9,
                    status: MoveStatus::Reached,
                })));
                MoveStatus::Reached
            };
            o.push(reply(
                r,
                Ok(Reply::State(telemetry(200 + polls, 9, status))),
            ));
        }
        _ => {
            basic(PROTOCOL_VERSION, r, o);
        }
    });
    (c, stopped)
}

#[test]
fn a_programs_last_segment_ends_reported_with_the_answer_that_ends_it_are_kept() {
    let (mut c, stopped) = program_fake(2);
    let uploaded = UploadedProgram {
        program: 5,
        segments: 2,
    };
    let opts = WaitOptions {
        poll: Duration::from_millis(2),
        ..WaitOptions::default()
    };
    let mut shown = Vec::new();
    let report = c
        .run_program(&uploaded, &opts, |p| {
            if let ProgramProgress::Segment(s) = p {
                shown.push(s.segment);
            }
        })
        .unwrap();
    assert_eq!(report.status, MoveStatus::Reached);
    let ends: Vec<(u8, bool)> = report
        .segments
        .iter()
        .map(|s| (s.segment, s.blended))
        .collect();
    assert_eq!(ends, [(0, true), (1, false)]);
    assert_eq!(shown, [0, 1]);
    assert!(!stopped.get());
}

#[test]
fn a_started_program_that_is_not_the_uploaded_one_is_stopped() {
    let (mut c, stopped) = program_fake(3);
    let uploaded = UploadedProgram {
        program: 5,
        segments: 2,
    };
    let e = c
        .run_program(&uploaded, &WaitOptions::default(), |_| {})
        .unwrap_err();
    assert!(
        matches!(
            e,
            ClientError::ProgramChanged {
                uploaded: 2,
                running: 3
            }
        ),
        "{e}"
    );
    assert!(stopped.get(), "the program was stopped");
    assert!(e.to_string().contains("upload the program again"), "{e}");
}

/// The deadlines a fake device is sent for joint targets at `times` (ms from the
/// start), streamed with `look_ahead`.
fn stream_deadlines(times_ms: &[u64], look_ahead: bool) -> Vec<u16> {
    let sent = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
    let seen = sent.clone();
    let mut c = client(move |r, o| {
        if basic(PROTOCOL_VERSION, r, o) {
            return;
        }
        if let Command::StreamJoints { deadline_ms, .. } = &r.command {
            seen.borrow_mut().push(*deadline_ms);
        }
        o.push(reply(
            r,
            Ok(Reply::StreamTarget {
                move_id: 3,
                duration: 0.1,
                clamped: 0,
            }),
        ));
    });
    let targets = times_ms
        .iter()
        .map(|&t| (Duration::from_millis(t), vec![0.1_f32, 0.2]));
    let opts = StreamOptions {
        look_ahead,
        ..StreamOptions::default()
    };
    let report = c.stream_joints(targets, &opts).expect("the stream");
    assert_eq!(report.sent as usize, times_ms.len());
    let d = sent.borrow().clone();
    d
}

#[test]
fn a_schedules_deadlines_cover_the_gap_to_the_next_target() {
    let times = [0, 20, 40, 240, 260];
    // Live: three times the gap before each target (the first: 100 ms), so the pause
    // after 40 ms outlasts that target's 60 ms deadline and would end the stream.
    assert_eq!(stream_deadlines(&times, false), [100, 60, 60, 600, 60]);
    // A schedule: three times the gap to the next (the last: the gap before it).
    assert_eq!(stream_deadlines(&times, true), [60, 60, 600, 60, 60]);
    // At least 50 ms, at most the device's 5 s.
    assert_eq!(stream_deadlines(&[0, 5, 10], true), [50, 50, 50]);
}

#[test]
fn a_gap_no_deadline_covers_is_named() {
    let ms = |v: &[u64]| -> Vec<Duration> { v.iter().map(|&t| Duration::from_millis(t)).collect() };
    assert_eq!(check_schedule(&ms(&[0, 100, 5000]), None), Ok(()));
    let gap = check_schedule(&ms(&[0, 100, 5001]), None).unwrap_err();
    assert_eq!(
        gap,
        ScheduleGap {
            index: 2,
            at: Duration::from_millis(5001),
            gap: Duration::from_millis(4901),
            deadline: None
        }
    );
    let text = gap.to_string();
    assert!(
        text.starts_with(
            "target 3 (t = 5.001 s) comes 4.901 s after the one before, longer than the 4.9 s"
        ),
        "{text}"
    );
    // A fixed deadline: every gap shorter than it.
    let d = Some(Duration::from_millis(200));
    assert_eq!(check_schedule(&ms(&[0, 199, 398]), d), Ok(()));
    let gap = check_schedule(&ms(&[0, 199, 399, 400]), d).unwrap_err();
    assert_eq!((gap.index, gap.gap), (2, Duration::from_millis(200)));
    assert!(
        gap.to_string()
            .contains("past the stream's 0.200 s deadline"),
        "{gap}"
    );
    // One target or none: nothing to cover.
    assert_eq!(check_schedule(&[], None), Ok(()));
    assert_eq!(check_schedule(&ms(&[7]), d), Ok(()));
}

/// A stream cancelled in a long gap between targets: the cancel is seen within the
/// gap (not when the next target is due), the arm stopped, and no later target sent.
#[test]
fn a_stream_cancelled_in_a_gap_sends_no_further_target() {
    use std::sync::atomic::Ordering;
    use std::time::Instant;
    let log = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
    let seen = log.clone();
    let mut c = client(move |r, o| {
        seen.borrow_mut().push((r.command.name(), Instant::now()));
        if basic(PROTOCOL_VERSION, r, o) {
            return;
        }
        o.push(reply(
            r,
            Ok(match r.command {
                Command::Stop => Reply::Done,
                _ => Reply::StreamTarget {
                    move_id: 3,
                    duration: 0.1,
                    clamped: 0,
                },
            }),
        ));
    });
    let targets = [0, 2000, 4000].map(|t| (Duration::from_millis(t), vec![0.1_f32, 0.2]));
    let flag = AtomicBool::new(false);
    let opts = StreamOptions {
        look_ahead: true,
        cancel: Some(&flag),
        ..StreamOptions::default()
    };
    let (report, cancelled_at, returned) = std::thread::scope(|s| {
        let setter = s.spawn(|| {
            std::thread::sleep(Duration::from_millis(300));
            flag.store(true, Ordering::SeqCst);
            Instant::now()
        });
        let report = c.stream_joints(targets, &opts).expect("the stream");
        let returned = Instant::now();
        (report, setter.join().unwrap(), returned)
    });
    let late = returned.saturating_duration_since(cancelled_at);
    assert!(
        late < Duration::from_millis(50),
        "returned {late:?} after the cancel"
    );
    assert!(report.cancelled, "{report:?}");
    assert_eq!(report.sent, 1);
    let log = log.borrow();
    let streamed = log.iter().filter(|(n, _)| *n == "StreamJoints").count();
    assert_eq!(streamed, 1, "a target was sent after the cancel: {log:?}");
    let (last, at) = log.last().unwrap();
    assert_eq!(*last, "Stop", "{log:?}");
    assert!(*at >= cancelled_at);
    // Heartbeats kept the link alive until the cancel.
    assert!(
        log.iter().filter(|(n, _)| *n == "Heartbeat").count() >= 2,
        "{log:?}"
    );
}
