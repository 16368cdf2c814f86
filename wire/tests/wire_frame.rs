//! Framing and message round trips: every message type survives encode → stream decode
//! → decode; corrupted, truncated, concatenated, oversized and random byte streams never
//! panic, are counted, and never cost more than the frame they touch.

use chasles_wire::frame::{cobs_decode_in_place, cobs_encode, cobs_max_len, CRC_LEN};
use chasles_wire::*;
use proptest::prelude::*;

fn jv(xs: &[f32]) -> JointVec {
    JointVec::from_slice(xs).unwrap()
}

fn pose() -> WirePose {
    WirePose {
        rotation: [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.4, -0.1, 0.3],
    }
}

fn model(n: usize) -> Model {
    Model {
        screws: (0..n)
            .map(|i| [0.0, -(i as f32) * 0.1, 0.0, 0.0, 0.0, 1.0])
            .collect(),
        home: pose(),
        limits: (0..n)
            .map(|_| WireJointLimits {
                lower: -6.0,
                upper: 6.0,
                velocity: 3.15,
                acceleration: 10.0,
                jerk: 100.0,
            })
            .collect(),
    }
}

/// Every field a different value, so a round trip would catch two swapped fields.
fn gains() -> Gains {
    Gains {
        linear: 3.5,
        angular: 2.25,
        joint: 6.0,
        damping: 0.04,
        sigma_threshold: 0.07,
        deceleration: 12.5,
    }
}

fn telemetry(n: usize) -> Telemetry {
    let q: Vec<f32> = (0..n).map(|i| i as f32 * 0.25 - 1.0).collect();
    Telemetry {
        tick: u32::MAX,
        mode: Mode::PoseMove,
        fault: Some(Fault::LimitViolation { joint: 7 }),
        flags: u16::MAX,
        positions: jv(&q),
        velocities: jv(&q),
        tool: pose(),
        position_error: Some(1e-3),
        orientation_error: Some(2e-3),
        joint_error: Some(f32::MAX),
        sigma_min: Some(0.01),
        last_move: MoveReport {
            id: u32::MAX,
            status: MoveStatus::Active,
        },
        counters: Counters {
            frames_ok: u32::MAX,
            crc_errors: u32::MAX,
            truncated: u32::MAX,
            oversized: u32::MAX,
            undecodable: u32::MAX,
            tx_dropped: u32::MAX,
            loop_overruns: u32::MAX,
            worst_step_cost: u32::MAX,
            last_step_cost: u32::MAX,
            rx_overruns: u32::MAX,
            link_errors: u32::MAX,
        },
        tracking_error: Some(f32::MAX),
        gravity_torque: Some(jv(&[f32::MAX; MAX_JOINTS][..n])),
        ready: u16::MAX,
        assumed: u16::MAX,
        program: Some(ProgramProgress {
            segment: u8::MAX,
            segments: u8::MAX,
        }),
    }
}

fn info() -> Info {
    Info {
        protocol_version: PROTOCOL_VERSION,
        firmware: "chasles-firmware".try_into().unwrap(),
        version: [0, 1, 0],
        board: "qemu-mps2-an386".try_into().unwrap(),
        dof: 6,
        tick_hz: 1000,
        max_payload: MAX_PAYLOAD as u16,
        telemetry_period: 20,
        watchdog_ms: 500,
        cost_unit: CostUnit::Cycles,
        config: ConfigStatus {
            configured: true,
            hash: u32::MAX,
            saved: Some(u32::MAX),
            storage: true,
            busy: true,
            failed: true,
        },
    }
}

/// One of every command, in variant order.
fn commands() -> Vec<Command> {
    vec![
        Command::Ping { nonce: 0xDEAD_BEEF },
        Command::GetInfo,
        Command::GetModel,
        Command::SetModel(model(6)),
        Command::GetState,
        Command::MoveJoints {
            target: jv(&[0.1, -0.2, 0.3, -0.4, 0.5, -0.6]),
        },
        Command::MoveToPose {
            target: pose(),
            tolerance: Tolerance {
                position: 1e-3,
                orientation: 1e-2,
            },
        },
        Command::Jog {
            twist: [0.01, 0.0, -0.02, 0.0, 0.1, 0.0],
            frame: ReferenceFrame::Body,
            duration_ms: 250,
        },
        Command::Stop,
        Command::EStop,
        Command::ClearFault {
            fault: Fault::SensorFault { joint: 2 },
        },
        Command::GetGains,
        Command::SetGains(gains()),
        Command::SetTelemetry { period_ticks: 20 },
        Command::SetWatchdog { timeout_ms: 300 },
        Command::ComputeFk {
            joints: jv(&[0.0; 6]),
        },
        Command::MoveJointsScaled {
            target: jv(&[0.1; 8]),
            scale: MotionScale {
                speed: 0.25,
                accel: 0.5,
            },
        },
        Command::MoveLine {
            target: pose(),
            tolerance: Tolerance {
                position: 1e-3,
                orientation: 1e-2,
            },
            scale: MotionScale::FULL,
        },
        Command::SetInertias { links: inertias(6) },
        Command::GetInertias,
        Command::Heartbeat,
        Command::GetHardLimits,
        Command::SetHardLimits {
            limits: model(MAX_JOINTS).limits,
        },
        Command::GetJointSetup { joint: 7 },
        Command::SetJointSetup {
            joint: 7,
            setup: JointSetup::DIRECT,
        },
        Command::SaveConfig,
        Command::FactoryReset,
        Command::Home { joint: Some(7) },
        Command::CalibrateZero {
            joint: 7,
            position: -1.5,
        },
        Command::ConfirmPose {
            positions: jv(&[f32::MAX; MAX_JOINTS]),
        },
        Command::GetRaw,
        Command::StreamJoints {
            stream_seq: u32::MAX,
            target: jv(&[f32::MAX; MAX_JOINTS]),
            scale: MotionScale::FULL,
            deadline_ms: u16::MAX,
        },
        Command::StreamPose {
            stream_seq: u32::MAX,
            target: pose(),
            scale: MotionScale::FULL,
            deadline_ms: u16::MAX,
        },
        Command::ProgramClear,
        Command::ProgramAppend {
            program: u32::MAX,
            index: u8::MAX,
            segment: ProgramSegment {
                target: SegmentTarget::Joints(jv(&[f32::MAX; MAX_JOINTS])),
                scale: MotionScale::FULL,
                blend: f32::MAX,
            },
        },
        Command::ProgramRun { program: u32::MAX },
        Command::JogRenew {
            move_id: u32::MAX,
            twist: [0.01, 0.0, -0.02, 0.0, 0.1, 0.0],
            frame: ReferenceFrame::WorldAligned,
            duration_ms: 400,
        },
    ]
}

fn inertias(n: usize) -> heapless::Vec<WireInertia, MAX_JOINTS> {
    (0..n)
        .map(|i| WireInertia {
            mass: f32::MAX,
            com: [0.1, -0.2, i as f32],
            inertia: [f32::MAX, 0.0, 0.0, f32::MAX, 0.0, f32::MAX],
        })
        .collect()
}

fn replies() -> Vec<Reply> {
    vec![
        Reply::Pong { nonce: 1 },
        Reply::Info(info()),
        Reply::Model(model(6)),
        Reply::State(telemetry(6)),
        Reply::Done,
        Reply::MoveStarted { move_id: 9 },
        Reply::Gains(gains()),
        Reply::Fk(pose()),
        Reply::MovePlanned {
            move_id: u32::MAX,
            duration: 12.5,
        },
        Reply::Inertias {
            links: inertias(MAX_JOINTS),
        },
        Reply::StreamTarget {
            move_id: u32::MAX,
            duration: 3.5,
            clamped: u16::MAX,
        },
        Reply::ProgramOpened { program: u32::MAX },
        Reply::ProgramAppended { count: u8::MAX },
        Reply::ProgramStarted {
            move_id: u32::MAX,
            segments: u8::MAX,
            duration: f32::MAX,
        },
    ]
}

fn errors() -> Vec<Refusal> {
    vec![
        Refusal::Undecodable,
        Refusal::UnknownCommand,
        Refusal::WrongMode { mode: Mode::Jog },
        Refusal::Faulted {
            fault: Fault::LinkLost,
        },
        Refusal::NotFinite,
        Refusal::JointOutOfLimits { joint: 3 },
        Refusal::OutOfRange {
            param: Param::JogDuration,
        },
        Refusal::WrongJointCount {
            expected: 6,
            got: 5,
        },
        Refusal::InvalidPose,
        Refusal::InvalidModel(ModelError::Chain(
            chasles_wire::WireChainError::AxisNotUnit { joint: 2 },
        )),
        Refusal::Busy,
        Refusal::PathUnreachable,
        Refusal::FaultMismatch {
            active: Some(Fault::Overrun),
        },
        Refusal::NotController,
        Refusal::PlanningFailed,
        Refusal::StaleTarget { latest: u32::MAX },
        Refusal::PoseUnreachable,
        Refusal::ProgramMismatch { current: u32::MAX },
        Refusal::ProgramFull { capacity: u8::MAX },
        Refusal::ProgramOrder { expected: u8::MAX },
        Refusal::ProgramEmpty,
    ]
}

fn device_msgs() -> Vec<DeviceMsg> {
    let mut v: Vec<DeviceMsg> = replies()
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            DeviceMsg::Response(Response {
                seq: i as u32 * 1000,
                result: Ok(r),
            })
        })
        .collect();
    v.extend(errors().into_iter().map(|e| {
        DeviceMsg::Response(Response {
            seq: 5,
            result: Err(e),
        })
    }));
    v.push(DeviceMsg::Telemetry(telemetry(6)));
    for status in [
        MoveStatus::None,
        MoveStatus::Active,
        MoveStatus::Reached,
        MoveStatus::Stopped,
        MoveStatus::Preempted,
        MoveStatus::Stalled,
        MoveStatus::Aborted,
    ] {
        v.push(DeviceMsg::Event(Event::MoveFinished { move_id: 3, status }));
    }
    for fault in [
        Fault::EStop,
        Fault::LinkLost,
        Fault::SensorFault { joint: 1 },
        Fault::LimitViolation { joint: 2 },
        Fault::ControlFailure,
        Fault::HomingFailed { joint: 7 },
    ] {
        v.push(DeviceMsg::Event(Event::Faulted { fault }));
    }
    for blended in [false, true] {
        v.push(DeviceMsg::Event(Event::SegmentFinished {
            move_id: u32::MAX,
            segment: u8::MAX,
            blended,
        }));
    }
    for e in [
        ChannelError::BadCrc,
        ChannelError::Truncated,
        ChannelError::TooLong,
        ChannelError::Undecodable,
    ] {
        v.push(DeviceMsg::FrameDropped(e));
    }
    v
}

/// Feeds a whole stream, collecting the good payloads' decoded values.
fn feed<M: for<'a> serde::Deserialize<'a>>(rx: &mut Decoder, bytes: &[u8]) -> Vec<M> {
    let mut out = Vec::new();
    for &b in bytes {
        if let Some(Ok(p)) = rx.push(b) {
            if let Ok(m) = decode::<M>(p) {
                out.push(m);
            }
        }
    }
    out
}

#[test]
fn every_request_round_trips_through_the_stream_decoder() {
    let mut rx = Decoder::new();
    for (i, command) in commands().into_iter().enumerate() {
        let req = Request {
            seq: i as u32 * 77_777,
            command,
        };
        let frame = encode(&req).unwrap();
        assert!(frame.len() <= MAX_FRAME);
        assert_eq!(frame.iter().filter(|b| **b == 0).count(), 1, "{req:?}");
        let mut got = None;
        for &b in frame.iter() {
            if let Some(r) = rx.push(b) {
                got = Some(decode_request(r.unwrap()).unwrap());
            }
        }
        assert_eq!(got.as_ref(), Some(&req));
    }
    assert_eq!(rx.stats().ok, commands().len() as u32);
}

#[test]
fn every_device_message_round_trips() {
    let mut stream = Vec::new();
    for m in device_msgs() {
        stream.extend_from_slice(&encode(&m).unwrap());
    }
    let mut rx = Decoder::new();
    let got: Vec<DeviceMsg> = feed(&mut rx, &stream);
    assert_eq!(got, device_msgs());
    assert_eq!(
        rx.stats().bad_crc + rx.stats().truncated + rx.stats().oversized,
        0
    );
}

#[test]
fn command_count_matches_the_variants() {
    for (i, c) in commands().iter().enumerate() {
        let bytes = ser(c);
        assert_eq!(u32::from(bytes[0]), i as u32, "{c:?}");
    }
    assert_eq!(commands().len() as u32, Command::COUNT);
}

/// postcard without `alloc`: serialize into a big buffer.
fn ser<T: serde::Serialize>(v: &T) -> Vec<u8> {
    let mut buf = [0u8; 2048];
    postcard::to_slice(v, &mut buf).unwrap().to_vec()
}

#[test]
fn the_largest_messages_fit_in_a_frame() {
    let big_model = Request {
        seq: u32::MAX,
        command: Command::SetModel(model(MAX_JOINTS)),
    };
    let n = ser(&big_model).len();
    assert!(n <= MAX_PAYLOAD, "model payload {n}");
    let big_inertias = Request {
        seq: u32::MAX,
        command: Command::SetInertias {
            links: inertias(MAX_JOINTS),
        },
    };
    let n = ser(&big_inertias).len();
    assert!(n <= MAX_PAYLOAD, "inertias payload {n}");
    assert!(encode(&big_inertias).unwrap().len() <= MAX_FRAME);
    let big_state = DeviceMsg::Response(Response {
        seq: u32::MAX,
        result: Ok(Reply::State(telemetry(MAX_JOINTS))),
    });
    let n = ser(&big_state).len();
    assert!(n <= MAX_PAYLOAD, "state payload {n}");
    assert!(encode(&big_model).unwrap().len() <= MAX_FRAME);
    assert!(encode(&big_state).unwrap().len() <= MAX_FRAME);
}

#[test]
fn a_message_over_the_payload_limit_is_refused_by_the_encoder() {
    // 600 bytes of string payload in a generic message.
    let big = [7u8; 600];
    let v: &[u8] = &big;
    assert_eq!(encode(&v).unwrap_err(), FrameError::PayloadTooLong);
    let mut small = [0u8; 8];
    assert_eq!(
        encode_to_slice(
            &Request {
                seq: 1,
                command: Command::GetInfo
            },
            &mut small[..3]
        )
        .unwrap_err(),
        FrameError::BufferTooSmall
    );
    assert!(encode_to_slice(
        &Request {
            seq: 1,
            command: Command::GetInfo
        },
        &mut small
    )
    .is_ok());
}

#[test]
fn unknown_command_and_trailing_bytes_are_told_apart() {
    // seq = 5, variant 200 (varint 0xC8 0x01): unknown.
    assert_eq!(
        decode_request(&[5, 0xC8, 0x01]),
        Err((Some(5), Refusal::UnknownCommand))
    );
    // seq = 5, variant GetInfo, then a stray byte.
    assert_eq!(
        decode_request(&[5, 1, 9]),
        Err((Some(5), Refusal::Undecodable))
    );
    // seq = 5, MoveJoints with a length of 9 joints (> MAX_JOINTS).
    assert_eq!(
        decode_request(&[5, 5, 9]),
        Err((Some(5), Refusal::Undecodable))
    );
    // Not even a sequence number.
    assert_eq!(decode_request(&[]), Err((None, Refusal::Undecodable)));
    assert_eq!(
        decode_request(&[0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]),
        Err((None, Refusal::Undecodable))
    );
}

#[test]
fn a_good_payload_with_a_bad_crc_is_counted() {
    let req = Request {
        seq: 3,
        command: Command::Stop,
    };
    let mut raw = ser(&req);
    raw.extend_from_slice(&0xDEAD_BEEFu32.to_le_bytes());
    let mut enc = vec![0u8; cobs_max_len(raw.len())];
    let n = cobs_encode(&raw, &mut enc).unwrap();
    enc.truncate(n);
    enc.push(0);
    let mut rx = Decoder::new();
    let results: Vec<_> = enc
        .iter()
        .filter_map(|b| rx.push(*b).map(|r| r.map(<[u8]>::to_vec)))
        .collect();
    assert_eq!(results, vec![Err(FrameError::BadCrc)]);
    assert_eq!(rx.stats().bad_crc, 1);
}

#[test]
fn oversized_frames_are_counted_once_and_the_next_frame_survives() {
    let good = encode(&Request {
        seq: 1,
        command: Command::GetState,
    })
    .unwrap();
    let mut stream = vec![0x55u8; MAX_FRAME * 3];
    stream.push(0);
    stream.extend_from_slice(&good);
    let mut rx = Decoder::new();
    let mut errs = 0;
    let mut oks = 0;
    for &b in &stream {
        match rx.push(b) {
            Some(Ok(_)) => oks += 1,
            Some(Err(e)) => {
                assert_eq!(e, FrameError::Oversized);
                errs += 1;
            }
            None => {}
        }
    }
    assert_eq!((errs, oks), (1, 1));
    assert_eq!(rx.stats().oversized, 1);
    // The longest legal frame is accepted.
    let mut rx = Decoder::new();
    let longest = vec![0x11u8; MAX_PAYLOAD - 3];
    let f = encode(&longest.as_slice()).unwrap();
    assert!(f.len() > MAX_FRAME - 8, "{}", f.len());
    let mut seen = 0;
    for &b in f.iter() {
        if let Some(r) = rx.push(b) {
            let p = r.unwrap();
            let v: &[u8] = decode(p).unwrap();
            assert_eq!(v, longest.as_slice());
            seen += 1;
        }
    }
    assert_eq!(seen, 1);
}

#[test]
fn cobs_handles_block_boundaries() {
    for n in [0usize, 1, 253, 254, 255, 256, 508, 509, 510, 600] {
        for fill in [0u8, 1, 0xFF] {
            let src: Vec<u8> = (0..n)
                .map(|i| if fill == 1 { (i % 255) as u8 + 1 } else { fill })
                .collect();
            let mut enc = vec![0u8; cobs_max_len(n)];
            let m = cobs_encode(&src, &mut enc).unwrap();
            assert!(enc[..m].iter().all(|b| *b != 0));
            let mut dec = enc[..m].to_vec();
            let k = cobs_decode_in_place(&mut dec).unwrap();
            assert_eq!(&dec[..k], &src[..], "n={n} fill={fill}");
        }
    }
}

fn arb_request() -> impl Strategy<Value = Request> {
    (any::<u32>(), 0..commands().len()).prop_map(|(seq, i)| Request {
        seq,
        command: commands()[i].clone(),
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn cobs_round_trips(src in proptest::collection::vec(any::<u8>(), 0..1200)) {
        let mut enc = vec![0u8; cobs_max_len(src.len())];
        let m = cobs_encode(&src, &mut enc).unwrap();
        prop_assert!(enc[..m].iter().all(|b| *b != 0));
        let mut dec = enc[..m].to_vec();
        let k = cobs_decode_in_place(&mut dec).unwrap();
        prop_assert_eq!(&dec[..k], &src[..]);
    }

    /// Random bytes: no panic, and the counts add up to the delimiters seen.
    #[test]
    fn random_streams_are_counted(bytes in proptest::collection::vec(any::<u8>(), 0..4096)) {
        let mut rx = Decoder::new();
        let mut events = 0u32;
        for &b in &bytes {
            if rx.push(b).is_some() {
                events += 1;
            }
        }
        let s = rx.stats();
        prop_assert_eq!(s.ok + s.bad_crc + s.truncated + s.oversized, events);
        let delimiters = bytes.iter().filter(|b| **b == 0).count() as u32;
        prop_assert!(s.ok + s.bad_crc + s.truncated <= delimiters);
        // Random bytes essentially never pass a CRC-32 and decode as a request.
        let _ = decode_request(&bytes);
    }

    /// Garbage (any bytes) before two frames costs at most the first frame; with a
    /// leading delimiter it costs nothing.
    #[test]
    fn garbage_costs_at_most_one_frame(
        garbage in proptest::collection::vec(any::<u8>(), 0..1500),
        a in arb_request(),
        b in arb_request(),
        lead in any::<bool>(),
    ) {
        let mut stream = garbage.clone();
        if lead {
            stream.push(0);
        }
        stream.extend_from_slice(&encode(&a).unwrap());
        stream.extend_from_slice(&encode(&b).unwrap());
        let mut rx = Decoder::new();
        let got: Vec<Request> = feed(&mut rx, &stream);
        prop_assert!(got.last() == Some(&b), "second frame lost");
        if lead || garbage.last() == Some(&0) || garbage.is_empty() {
            prop_assert_eq!(got.len() >= 2, true);
            prop_assert_eq!(&got[got.len() - 2], &a);
        }
    }

    /// One flipped byte in a frame: the frame is dropped and counted, never accepted
    /// with a different content; the following frame still decodes.
    #[test]
    fn corrupted_frames_are_dropped(
        a in arb_request(),
        b in arb_request(),
        pos in any::<prop::sample::Index>(),
        x in 1u8..=255,
    ) {
        let mut fa = encode(&a).unwrap().to_vec();
        let body = fa.len() - 1; // not the delimiter
        let i = pos.index(body);
        fa[i] ^= x;
        let mut stream = fa;
        stream.extend_from_slice(&encode(&b).unwrap());
        let mut rx = Decoder::new();
        let got: Vec<Request> = feed(&mut rx, &stream);
        prop_assert!(!got.contains(&a) || got.len() == 2 && a == b, "{got:?}");
        prop_assert_eq!(got.last(), Some(&b));
        let s = rx.stats();
        prop_assert!(s.bad_crc + s.truncated >= 1);
    }

    /// A frame cut short (its tail lost): with its delimiter it alone is dropped;
    /// without, it merges with the next frame and that one merged frame is dropped —
    /// counted once either way — and the frame after decodes.
    #[test]
    fn truncated_frames_are_dropped(
        a in arb_request(),
        b in arb_request(),
        c in arb_request(),
        cut in any::<prop::sample::Index>(),
        terminate in any::<bool>(),
    ) {
        let fa = encode(&a).unwrap();
        let keep = 1 + cut.index(fa.len() - 2); // at least one byte, never the whole
        let mut stream = fa[..keep].to_vec();
        if terminate {
            stream.push(0);
        }
        stream.extend_from_slice(&encode(&b).unwrap());
        stream.extend_from_slice(&encode(&c).unwrap());
        let mut rx = Decoder::new();
        let got: Vec<Request> = feed(&mut rx, &stream);
        prop_assert_eq!(got.last(), Some(&c));
        if terminate {
            prop_assert_eq!(got.len(), 2);
            prop_assert_eq!(&got[0], &b);
        }
        let s = rx.stats();
        prop_assert_eq!(s.bad_crc + s.truncated + s.oversized, 1);
    }

    /// Many frames back to back all decode, in order.
    #[test]
    fn concatenated_frames_all_decode(reqs in proptest::collection::vec(arb_request(), 1..20)) {
        let mut stream = Vec::new();
        for r in &reqs {
            stream.extend_from_slice(&encode(r).unwrap());
        }
        let mut rx = Decoder::new();
        let got: Vec<Request> = feed(&mut rx, &stream);
        prop_assert_eq!(got, reqs);
    }
}

#[test]
fn crc_len_is_four() {
    assert_eq!(CRC_LEN, 4);
}
