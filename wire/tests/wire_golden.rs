//! Golden bytes: the wire format, pinned. A failure here means the encoding changed —
//! a reordered field or variant, a changed type — which breaks every deployed device or
//! host: bump `PROTOCOL_VERSION` and update these on purpose, never by accident.
//!
//! The hand-checkable ones, in postcard's rules: varint integers, enum variant index
//! as varint, `f32` little-endian, `Option`/`Result` as a 0/1 tag, sequences and strings
//! length-prefixed.

use chasles_wire::frame::CRC32C;
use chasles_wire::*;
use serde::Serialize;

fn ser<T: Serialize>(v: &T) -> Vec<u8> {
    let mut b = [0u8; 1024];
    postcard::to_slice(v, &mut b).unwrap().to_vec()
}

#[track_caller]
fn golden<T: Serialize + for<'a> serde::Deserialize<'a> + PartialEq + core::fmt::Debug>(
    value: T,
    bytes: &[u8],
) {
    assert_eq!(ser(&value), bytes, "encoding of {value:?}");
    assert_eq!(decode::<T>(bytes).unwrap(), value);
}

#[test]
fn protocol_version_is_9() {
    assert_eq!(PROTOCOL_VERSION, 9);
    assert_eq!(MAX_PAYLOAD, 512);
    assert_eq!(MAX_FRAME, 520);
    assert_eq!(Command::COUNT, 37);
    assert_eq!(CONFIG_FORMAT, 1);
}

// ----- appended in protocol version 9: a jog renewed by its id -----

#[test]
fn jog_renew_is_variant_36_and_jog_ended_refusal_28() {
    // variant 36; move id 5; six f32 (v_x = 0.5 first), frame Body = 1, 300 ms = AC 02.
    let mut b = vec![0x04, 36, 0x05, 0x00, 0x00, 0x00, 0x3F];
    b.extend_from_slice(&[0; 20]);
    b.extend_from_slice(&[0x01, 0xAC, 0x02]);
    golden(
        req(Command::JogRenew {
            move_id: 5,
            twist: [0.5, 0.0, 0.0, 0.0, 0.0, 0.0],
            frame: ReferenceFrame::Body,
            duration_ms: 300,
        }),
        &b,
    );
    golden(Refusal::JogEnded, &[28]);
    let renew = Command::JogRenew {
        move_id: 1,
        twist: [0.0; 6],
        frame: ReferenceFrame::Body,
        duration_ms: 1,
    };
    assert_eq!(renew.name(), "JogRenew");
    assert!(!renew.is_query());
}

// ----- appended in protocol version 8: waypoint programs -----

#[test]
fn program_commands_are_variants_33_to_35() {
    golden(req(Command::ProgramClear), &[0x04, 33]);
    golden(
        req(Command::ProgramAppend {
            program: 2,
            index: 1,
            segment: ProgramSegment {
                target: SegmentTarget::Joints(heapless::Vec::from_slice(&[1.0, -0.5]).unwrap()),
                scale: MotionScale {
                    speed: 0.5,
                    accel: 1.0,
                },
                blend: 0.5,
            },
        }),
        &[
            0x04, 34, 0x02, 0x01, 0x00, 0x02, 0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0xBF, 0x00,
            0x00, 0x00, 0x3F, 0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0x3F,
        ],
    );
    let line = req(Command::ProgramAppend {
        program: 300,
        index: 0,
        segment: ProgramSegment {
            target: SegmentTarget::Line {
                target: WirePose::IDENTITY,
                tolerance: Tolerance {
                    position: 1.0,
                    orientation: 2.0,
                },
            },
            scale: MotionScale::FULL,
            blend: 0.0,
        },
    });
    let b = ser(&line);
    // seq, variant, program 300 (varint), index 0, target variant 1 (line).
    assert_eq!(&b[..6], &[0x04, 34, 0xAC, 0x02, 0x00, 0x01]);
    // 12 pose floats, 2 tolerance floats, 2 scale floats, the blend.
    assert_eq!(b.len(), 6 + 17 * 4);
    assert_eq!(
        &b[b.len() - 20..],
        &[
            0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0x40, 0x00, 0x00, 0x80, 0x3F, 0x00, 0x00,
            0x80, 0x3F, 0x00, 0x00, 0x00, 0x00
        ]
    );
    assert_eq!(decode::<Request>(&b).unwrap(), line);
    golden(req(Command::ProgramRun { program: 7 }), &[0x04, 35, 0x07]);
    assert_eq!(PROGRAM_CAPACITY, 16);
    assert_eq!(MAX_BLEND, 1.0);
}

#[test]
fn program_replies_refusals_event_mode_param_and_telemetry() {
    golden(Reply::ProgramOpened { program: 5 }, &[14, 0x05]);
    golden(Reply::ProgramAppended { count: 3 }, &[15, 0x03]);
    golden(
        Reply::ProgramStarted {
            move_id: 4,
            segments: 6,
            duration: 1.5,
        },
        &[16, 0x04, 0x06, 0x00, 0x00, 0xC0, 0x3F],
    );
    assert_eq!(Reply::ProgramOpened { program: 0 }.name(), "ProgramOpened");
    assert_eq!(
        Reply::ProgramAppended { count: 0 }.name(),
        "ProgramAppended"
    );
    golden(Refusal::ProgramMismatch { current: 9 }, &[24, 0x09]);
    golden(Refusal::ProgramFull { capacity: 16 }, &[25, 0x10]);
    golden(Refusal::ProgramOrder { expected: 2 }, &[26, 0x02]);
    golden(Refusal::ProgramEmpty, &[27]);
    golden(Mode::Program, &[9]);
    golden(
        Event::SegmentFinished {
            move_id: 3,
            segment: 1,
            blended: true,
        },
        &[2, 0x03, 0x01, 0x01],
    );
    golden(
        Refusal::OutOfRange {
            param: Param::BlendTolerance,
        },
        &[6, 16],
    );
    golden(
        Some(ProgramProgress {
            segment: 2,
            segments: 5,
        }),
        &[0x01, 0x02, 0x05],
    );
    assert_eq!(Command::ProgramRun { program: 1 }.name(), "ProgramRun");
    assert!(!Command::ProgramRun { program: 1 }.is_query());
}

// ----- appended in protocol version 7: streamed targets -----

#[test]
fn stream_commands_are_variants_31_and_32() {
    golden(
        req(Command::StreamJoints {
            stream_seq: 300,
            target: heapless::Vec::from_slice(&[1.0, -0.5]).unwrap(),
            scale: MotionScale {
                speed: 0.5,
                accel: 1.0,
            },
            deadline_ms: 100,
        }),
        &[
            0x04, 31, 0xAC, 0x02, 0x02, 0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0xBF, 0x00, 0x00,
            0x00, 0x3F, 0x00, 0x00, 0x80, 0x3F, 0x64,
        ],
    );
    let b = ser(&req(Command::StreamPose {
        stream_seq: 7,
        target: WirePose::IDENTITY,
        scale: MotionScale::FULL,
        deadline_ms: 50,
    }));
    assert_eq!(&b[..3], &[0x04, 32, 0x07]);
    // 12 pose floats, 2 scale floats, the deadline.
    assert_eq!(b.len(), 3 + 14 * 4 + 1);
    assert_eq!(
        &b[b.len() - 9..],
        &[0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x80, 0x3F, 50]
    );
    assert_eq!(
        decode::<Request>(&b).unwrap(),
        req(Command::StreamPose {
            stream_seq: 7,
            target: WirePose::IDENTITY,
            scale: MotionScale::FULL,
            deadline_ms: 50,
        })
    );
}

#[test]
fn stream_reply_refusals_mode_status_and_param() {
    golden(
        Reply::StreamTarget {
            move_id: 3,
            duration: 1.5,
            clamped: 0x0101,
        },
        &[13, 0x03, 0x00, 0x00, 0xC0, 0x3F, 0x81, 0x02],
    );
    assert_eq!(
        Reply::StreamTarget {
            move_id: 0,
            duration: 0.0,
            clamped: 0
        }
        .name(),
        "StreamTarget"
    );
    golden(Refusal::StaleTarget { latest: 9 }, &[22, 0x09]);
    golden(Refusal::PoseUnreachable, &[23]);
    golden(Mode::Streaming, &[8]);
    golden(MoveStatus::StreamEnded, &[8]);
    golden(
        Refusal::OutOfRange {
            param: Param::StreamDeadline,
        },
        &[6, 15],
    );
    assert_eq!(MIN_STREAM_DEADLINE_MS, 20);
}

// ----- appended in protocol version 6: commissioning, calibration, homing -----

fn req(command: Command) -> Request {
    Request { seq: 4, command }
}

#[test]
fn commissioning_commands_are_variants_21_to_30() {
    golden(req(Command::GetHardLimits), &[0x04, 21]);
    golden(
        req(Command::SetHardLimits {
            limits: heapless::Vec::from_slice(&[WireJointLimits {
                lower: -1.0,
                upper: 1.0,
                velocity: 2.0,
                acceleration: 4.0,
                jerk: 8.0,
            }])
            .unwrap(),
        }),
        &[
            0x04, 22, 0x01, 0x00, 0x00, 0x80, 0xBF, 0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0x40,
            0x00, 0x00, 0x80, 0x40, 0x00, 0x00, 0x00, 0x41,
        ],
    );
    golden(req(Command::GetJointSetup { joint: 2 }), &[0x04, 23, 0x02]);
    golden(
        req(Command::SetJointSetup {
            joint: 1,
            setup: JointSetup {
                drive: DriveCal {
                    kind: DriveKind::AbsoluteEncoder,
                    id: 7,
                    counts_per_unit: 2.0,
                    counts_per_turn: 4096,
                    reversed: true,
                    zero: -3,
                },
                homing: Homing {
                    method: HomingMethod::LimitSwitch,
                    toward_upper: true,
                    switch_position: 1.0,
                    seek_speed: 0.5,
                    slow_speed: 0.25,
                    backoff: 0.125,
                    travel_limit: 4.0,
                    timeout_ms: 300,
                },
                calibrated: false,
            },
        }),
        &[
            0x04, 24, 0x01, // joint 1
            0x01, 0x07, 0x00, 0x00, 0x00, 0x40, 0x80, 0x20, 0x01,
            0x05, // drive, zero -3 zigzag
            0x02, 0x01, 0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0x3F, 0x00, 0x00, 0x80, 0x3E,
            0x00, 0x00, 0x00, 0x3E, 0x00, 0x00, 0x80, 0x40, 0xAC, 0x02, // homing
            0x00, // calibrated
        ],
    );
    golden(req(Command::SaveConfig), &[0x04, 25]);
    golden(req(Command::FactoryReset), &[0x04, 26]);
    golden(req(Command::Home { joint: None }), &[0x04, 27, 0x00]);
    golden(
        req(Command::Home { joint: Some(3) }),
        &[0x04, 27, 0x01, 0x03],
    );
    golden(
        req(Command::CalibrateZero {
            joint: 0,
            position: 1.0,
        }),
        &[0x04, 28, 0x00, 0x00, 0x00, 0x80, 0x3F],
    );
    golden(
        req(Command::ConfirmPose {
            positions: JointVec::from_slice(&[0.0]).unwrap(),
        }),
        &[0x04, 29, 0x01, 0x00, 0x00, 0x00, 0x00],
    );
    golden(req(Command::GetRaw), &[0x04, 30]);
}

#[test]
fn commissioning_replies_refusals_mode_and_fault() {
    golden(
        Reply::Raw {
            counts: heapless::Vec::from_slice(&[4095, -1]).unwrap(),
        },
        &[12, 0x02, 0xFE, 0x3F, 0x01],
    );
    assert_eq!(Reply::JointSetup(JointSetup::DIRECT).name(), "JointSetup");
    golden(Refusal::Unconfigured, &[16]);
    golden(Refusal::NotHomed { joints: 0x0105 }, &[17, 0x85, 0x02]);
    golden(Refusal::DrivesEnabled, &[18]);
    golden(Refusal::NoStorage, &[19]);
    golden(Refusal::InvalidSetup { joint: 4 }, &[20, 0x04]);
    golden(Refusal::NoHoming { joint: 255 }, &[21, 0xFF]);
    golden(Mode::Homing, &[7]);
    golden(Fault::HomingFailed { joint: 2 }, &[8, 0x02]);
}

#[test]
fn telemetry_and_info_end_with_readiness_and_config_status() {
    let status = ConfigStatus {
        configured: true,
        hash: 0x8000_0000,
        saved: Some(1),
        storage: true,
        busy: false,
        failed: true,
    };
    golden(
        status,
        &[
            0x01, 0x80, 0x80, 0x80, 0x80, 0x08, 0x01, 0x01, 0x01, 0x00, 0x01,
        ],
    );
}

#[test]
fn a_device_config_round_trips_through_its_record_and_checks_its_format() {
    let cfg = DeviceConfig {
        format: CONFIG_FORMAT,
        model: Model {
            screws: heapless::Vec::from_slice(&[[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]]).unwrap(),
            home: WirePose::IDENTITY,
            limits: heapless::Vec::from_slice(&[WireJointLimits {
                lower: -1.0,
                upper: 1.0,
                velocity: 2.0,
                acceleration: 4.0,
                jerk: 8.0,
            }])
            .unwrap(),
        },
        inertias: heapless::Vec::new(),
        hard_limits: heapless::Vec::new(),
        joints: heapless::Vec::from_slice(&[JointSetup::DIRECT]).unwrap(),
        gains: Gains {
            linear: 1.0,
            angular: 1.0,
            joint: 1.0,
            damping: 0.1,
            sigma_threshold: 0.1,
            deceleration: 1.0,
        },
    };
    let mut buf = [0u8; MAX_CONFIG_RECORD];
    let bytes = cfg.encode(&mut buf).unwrap().to_vec();
    // The format (u16 LE), then the commands that recreate the configuration, in
    // their protocol encoding: SetHardLimits (22) with no limits, SetModel (3), ...
    assert_eq!(&bytes[..4], &[0x01, 0x00, 22, 0x00]);
    assert_eq!(bytes[4], 3);
    let commands: Vec<Command> = RecordCommands::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert_eq!(
        commands.iter().map(Command::name).collect::<Vec<_>>(),
        [
            "SetHardLimits",
            "SetModel",
            "SetInertias",
            "SetJointSetup",
            "SetGains"
        ]
    );
    assert_eq!(DeviceConfig::decode(&bytes).unwrap(), cfg);
    assert_eq!(cfg.hash(), CRC32C.checksum(&bytes));
    let mut other = bytes.clone();
    other[0] = 0x02;
    assert_eq!(
        DeviceConfig::decode(&other),
        Err(RecordError::Format { found: 2 })
    );
    assert_eq!(
        DeviceConfig::decode(&bytes[..bytes.len() - 1]),
        Err(RecordError::Undecodable)
    );
    assert_eq!(cfg.encode(&mut [0u8; 8]), Err(RecordError::TooLong));
}

// ----- appended in protocol version 5 -----

#[test]
fn stale_retries_and_limit_floors() {
    // Err, Refusal::StaleRetry = 15.
    golden(
        DeviceMsg::Response(Response {
            seq: 9,
            result: Err(Refusal::StaleRetry),
        }),
        &[0x00, 0x09, 0x01, 0x0F],
    );
    // InvalidModel = 9, ModelError::LimitBelowFloor = 7, joint 2.
    golden(
        Refusal::InvalidModel(ModelError::LimitBelowFloor { joint: 2 }),
        &[0x09, 0x07, 0x02],
    );
}

// ----- changed and appended in protocol version 4 -----

#[test]
fn clear_fault_names_the_fault_and_estop_is_unchanged() {
    // seq 3, ClearFault = variant 10, Fault::EStop = 0.
    golden(
        Request {
            seq: 3,
            command: Command::ClearFault {
                fault: Fault::EStop,
            },
        },
        &[0x03, 0x0A, 0x00],
    );
    // Fault::SensorFault = 2, joint 4.
    golden(
        Request {
            seq: 3,
            command: Command::ClearFault {
                fault: Fault::SensorFault { joint: 4 },
            },
        },
        &[0x03, 0x0A, 0x02, 0x04],
    );
    // The e-stop's bytes are those of every earlier version: an old or new host's
    // e-stop reaches any device.
    golden(
        Request {
            seq: 3,
            command: Command::EStop,
        },
        &[0x03, 0x09],
    );
    // v3's bare ClearFault (no fault byte) no longer decodes: an old host cannot
    // clear unnamed.
    assert!(decode::<Request>(&[0x03, 0x0A]).is_err());
}

#[test]
fn heartbeat_is_variant_20() {
    golden(
        Request {
            seq: 300,
            command: Command::Heartbeat,
        },
        &[0xAC, 0x02, 0x14],
    );
}

#[test]
fn wire_errors_without_the_frame_layer() {
    // Err, Refusal::OutOfRange = 6, Param::WatchdogTimeout = 7.
    golden(
        DeviceMsg::Response(Response {
            seq: 2,
            result: Err(Refusal::OutOfRange {
                param: Param::WatchdogTimeout,
            }),
        }),
        &[0x00, 0x02, 0x01, 0x06, 0x07],
    );
    golden(Refusal::Undecodable, &[0x00]);
    golden(Refusal::UnknownCommand, &[0x01]);
    golden(
        Refusal::OutOfRange {
            param: Param::AccelScale,
        },
        &[0x06, 0x0E],
    );
    // FaultMismatch = 12, Some(EStop) / None.
    golden(
        Refusal::FaultMismatch {
            active: Some(Fault::EStop),
        },
        &[0x0C, 0x01, 0x00],
    );
    golden(Refusal::FaultMismatch { active: None }, &[0x0C, 0x00]);
    golden(Refusal::NotController, &[0x0D]);
    golden(Refusal::PlanningFailed, &[0x0E]);
    // Frame-layer errors: the same bytes as v3's `FrameError(Refusal::…)`.
    golden(DeviceMsg::FrameDropped(ChannelError::BadCrc), &[0x03, 0x00]);
    golden(
        DeviceMsg::FrameDropped(ChannelError::Truncated),
        &[0x03, 0x01],
    );
    golden(
        DeviceMsg::FrameDropped(ChannelError::TooLong),
        &[0x03, 0x02],
    );
    golden(
        DeviceMsg::FrameDropped(ChannelError::Undecodable),
        &[0x03, 0x03],
    );
}

#[test]
fn model_errors_carry_the_cores_errors_whole() {
    use chasles_wire::WireInertiaError as InertiaError;
    // InvalidModel = 9, ModelError::Chain = 1, ChainError::TooFewJoints = 9, found 2:
    // the count v3 lost.
    golden(
        Refusal::InvalidModel(ModelError::Chain(WireChainError::TooFewJoints { found: 2 })),
        &[0x09, 0x01, 0x09, 0x02],
    );
    golden(
        ModelError::Chain(WireChainError::TooManyJoints),
        &[0x01, 0x06],
    );
    // ChainError::OutOfReach = 10 (appended in v4), joint Some(2).
    golden(
        ModelError::Chain(WireChainError::OutOfReach { joint: Some(2) }),
        &[0x01, 0x0A, 0x01, 0x02],
    );
    golden(
        ModelError::Chain(WireChainError::NonFinite { joint: None }),
        &[0x01, 0x00, 0x00],
    );
    golden(
        ModelError::WrongJointCount {
            expected: 6,
            got: 5,
        },
        &[0x00, 0x06, 0x05],
    );
    golden(
        ModelError::PositionLimitInfinite { joint: 3 },
        &[0x02, 0x03],
    );
    golden(ModelError::WiderThanHardLimits { joint: 1 }, &[0x03, 0x01]);
    // Inertia = 4, link 2, InertiaError variants 0..=4.
    for (e, b) in [
        (InertiaError::NonFinite, 0u8),
        (InertiaError::NegativeMass, 1),
        (InertiaError::NotSymmetric, 2),
        (InertiaError::NotPositiveSemiDefinite, 3),
        (InertiaError::TriangleInequality, 4),
    ] {
        golden(ModelError::Inertia { link: 2, error: e }, &[0x04, 0x02, b]);
    }
    golden(ModelError::NoInertia, &[0x05]);
    golden(ModelError::NonFinite, &[0x06]);
}

// ----- appended in protocol version 3 -----

fn one_inertia() -> WireInertia {
    WireInertia {
        mass: 2.0,
        com: [0.0, 0.0, 0.5],
        inertia: [1.0, 0.0, 0.0, 1.0, 0.0, 0.5],
    }
}

const ONE_INERTIA: [u8; 40] = [
    0x00, 0x00, 0x00, 0x40, // mass 2
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x3F, // com
    0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // xx xy xz
    0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x3F, // yy yz zz
];

#[test]
fn wire_inertia_is_mass_com_then_six_tensor_entries() {
    golden(one_inertia(), &ONE_INERTIA);
}

#[test]
fn set_inertias_request_is_variant_18() {
    // seq 1, variant 18, one link.
    let mut bytes = vec![0x01, 0x12, 0x01];
    bytes.extend_from_slice(&ONE_INERTIA);
    golden(
        Request {
            seq: 1,
            command: Command::SetInertias {
                links: heapless::Vec::from_slice(&[one_inertia()]).unwrap(),
            },
        },
        &bytes,
    );
    // An empty list (clears them).
    golden(
        Request {
            seq: 2,
            command: Command::SetInertias {
                links: heapless::Vec::new(),
            },
        },
        &[0x02, 0x12, 0x00],
    );
}

#[test]
fn get_inertias_request_is_variant_19() {
    golden(
        Request {
            seq: 7,
            command: Command::GetInertias,
        },
        &[0x07, 0x13],
    );
}

#[test]
fn inertias_reply_is_variant_9() {
    // Response, seq 4, Ok, Reply variant 9, one link.
    let mut bytes = vec![0x00, 0x04, 0x00, 0x09, 0x01];
    bytes.extend_from_slice(&ONE_INERTIA);
    golden(
        DeviceMsg::Response(Response {
            seq: 4,
            result: Ok(Reply::Inertias {
                links: heapless::Vec::from_slice(&[one_inertia()]).unwrap(),
            }),
        }),
        &bytes,
    );
}

#[test]
fn telemetry_ends_with_the_gravity_torques() {
    let t = Telemetry {
        tick: 1,
        mode: Mode::Hold,
        fault: None,
        flags: 0,
        positions: JointVec::from_slice(&[0.0]).unwrap(),
        velocities: JointVec::from_slice(&[0.0]).unwrap(),
        tool: WirePose::IDENTITY,
        position_error: None,
        orientation_error: None,
        joint_error: None,
        sigma_min: None,
        last_move: MoveReport {
            id: 0,
            status: MoveStatus::None,
        },
        counters: Counters::default(),
        tracking_error: None,
        gravity_torque: None,
        ready: 0,
        assumed: 0,
        program: None,
    };
    let none = ser(&t);
    // ..., gravity None, ready 0, assumed 0, program None.
    assert_eq!(&none[none.len() - 4..], &[0x00, 0x00, 0x00, 0x00]);
    let with = Telemetry {
        gravity_torque: Some(JointVec::from_slice(&[1.0, -2.0]).unwrap()),
        ..t.clone()
    };
    let b = ser(&with);
    // Same prefix; Some, two entries, 1.0 and -2.0; ready, assumed, program.
    assert_eq!(&b[..none.len() - 4], &none[..none.len() - 4]);
    assert_eq!(
        &b[none.len() - 4..],
        &[0x01, 0x02, 0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0xC0, 0x00, 0x00, 0x00]
    );
    let ready = Telemetry {
        ready: 0x3F,
        assumed: 0x200,
        ..t.clone()
    };
    let r = ser(&ready);
    assert_eq!(&r[r.len() - 4..], &[0x3F, 0x80, 0x04, 0x00]);
    assert_eq!(decode::<Telemetry>(&b).unwrap(), with);
}

// ----- appended in protocol version 2 -----

#[test]
fn joint_limits_carry_acceleration_and_jerk() {
    golden(
        WireJointLimits {
            lower: -1.0,
            upper: 1.0,
            velocity: 2.0,
            acceleration: 10.0,
            jerk: 100.0,
        },
        &[
            0x00, 0x00, 0x80, 0xBF, 0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0x40, 0x00, 0x00,
            0x20, 0x41, 0x00, 0x00, 0xC8, 0x42,
        ],
    );
}

#[test]
fn move_joints_scaled_request() {
    // seq 3, variant 16, one joint 0.5, speed 0.5, accel 1.0.
    golden(
        Request {
            seq: 3,
            command: Command::MoveJointsScaled {
                target: JointVec::from_slice(&[0.5]).unwrap(),
                scale: MotionScale {
                    speed: 0.5,
                    accel: 1.0,
                },
            },
        },
        &[
            0x03, 0x10, 0x01, 0x00, 0x00, 0x00, 0x3F, 0x00, 0x00, 0x00, 0x3F, 0x00, 0x00, 0x80,
            0x3F,
        ],
    );
}

#[test]
fn move_line_request_is_variant_17() {
    let b = ser(&Request {
        seq: 1,
        command: Command::MoveLine {
            target: WirePose::IDENTITY,
            tolerance: Tolerance {
                position: 1e-3,
                orientation: 1e-2,
            },
            scale: MotionScale::FULL,
        },
    });
    assert_eq!(&b[..2], &[0x01, 0x11]);
    // 12 pose floats, 2 tolerance floats, 2 scale floats.
    assert_eq!(b.len(), 2 + 16 * 4);
    assert_eq!(
        &b[b.len() - 8..],
        &[0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x80, 0x3F]
    );
}

#[test]
fn move_planned_reply() {
    // Response, seq 4, Ok, Reply variant 8, move 2, 1.5 s.
    golden(
        DeviceMsg::Response(Response {
            seq: 4,
            result: Ok(Reply::MovePlanned {
                move_id: 2,
                duration: 1.5,
            }),
        }),
        &[0x00, 0x04, 0x00, 0x08, 0x02, 0x00, 0x00, 0xC0, 0x3F],
    );
}

#[test]
fn appended_faults_errors_and_statuses() {
    // Event::Faulted, Fault variant 5 (TrackingError), joint 2; 6 StopTimeout; 7 Overrun.
    golden(
        DeviceMsg::Event(Event::Faulted {
            fault: Fault::TrackingError { joint: 2 },
        }),
        &[0x02, 0x01, 0x05, 0x02],
    );
    golden(Fault::StopTimeout, &[0x06]);
    golden(Fault::Overrun, &[0x07]);
    // Err, Refusal variant 11 (PathUnreachable; 14 before v4 dropped the three
    // frame-layer variants).
    golden(
        DeviceMsg::Response(Response {
            seq: 5,
            result: Err(Refusal::PathUnreachable),
        }),
        &[0x00, 0x05, 0x01, 0x0B],
    );
    // InvalidModel (9), Chain (1), ChainError variants 7 and 8.
    golden(
        Refusal::InvalidModel(ModelError::Chain(
            chasles_wire::WireChainError::AccelerationLimit { joint: 1 },
        )),
        &[0x09, 0x01, 0x07, 0x01],
    );
    golden(
        ModelError::Chain(chasles_wire::WireChainError::JerkLimit { joint: 0 }),
        &[0x01, 0x08, 0x00],
    );
    // MoveFinished, move 3, MoveStatus variant 7 (Blocked).
    golden(
        DeviceMsg::Event(Event::MoveFinished {
            move_id: 3,
            status: MoveStatus::Blocked,
        }),
        &[0x02, 0x00, 0x03, 0x07],
    );
}

#[test]
fn counters_end_with_rx_overruns_and_link_errors() {
    let c = Counters {
        rx_overruns: 300,
        link_errors: 5,
        ..Counters::default()
    };
    // Nine varint zeros, then 300 = AC 02, then 5.
    golden(c, &[0, 0, 0, 0, 0, 0, 0, 0, 0, 0xAC, 0x02, 0x05]);
}

#[test]
fn crc_is_crc32c() {
    // The catalogue check value of CRC-32C (Castagnoli).
    assert_eq!(CRC32C.checksum(b"123456789"), 0xE306_9283);
}

#[test]
fn ping_request() {
    // seq 1, variant 0 (Ping), nonce 0x1234 = varint B4 24.
    golden(
        Request {
            seq: 1,
            command: Command::Ping { nonce: 0x1234 },
        },
        &[0x01, 0x00, 0xB4, 0x24],
    );
}

#[test]
fn move_joints_request() {
    // seq 300 = AC 02, variant 5, 2 joints, 0.5f32, -1.0f32.
    golden(
        Request {
            seq: 300,
            command: Command::MoveJoints {
                target: JointVec::from_slice(&[0.5, -1.0]).unwrap(),
            },
        },
        &[
            0xAC, 0x02, 0x05, 0x02, 0x00, 0x00, 0x00, 0x3F, 0x00, 0x00, 0x80, 0xBF,
        ],
    );
}

#[test]
fn jog_request() {
    // variant 7; six f32 (ω_z = 1.0 last), frame Tool = 1, 250 ms = FA 01.
    let mut b = vec![0x02, 0x07];
    b.extend_from_slice(&[0; 20]);
    b.extend_from_slice(&[0x00, 0x00, 0x80, 0x3F, 0x01, 0xFA, 0x01]);
    golden(
        Request {
            seq: 2,
            command: Command::Jog {
                twist: [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
                frame: ReferenceFrame::Body,
                duration_ms: 250,
            },
        },
        &b,
    );
}

#[test]
fn pong_response() {
    // DeviceMsg::Response = 0, seq 1, Ok = 0, Pong = 0, nonce.
    golden(
        DeviceMsg::Response(Response {
            seq: 1,
            result: Ok(Reply::Pong { nonce: 0x1234 }),
        }),
        &[0x00, 0x01, 0x00, 0x00, 0xB4, 0x24],
    );
}

#[test]
fn error_responses() {
    // Err = 1, JointOutOfLimits = 5, joint 3.
    golden(
        DeviceMsg::Response(Response {
            seq: 9,
            result: Err(Refusal::JointOutOfLimits { joint: 3 }),
        }),
        &[0x00, 0x09, 0x01, 0x05, 0x03],
    );
    // InvalidModel = 9, Chain = 1, ChainError::NonFinite = 0, Some = 1, joint 2.
    golden(
        DeviceMsg::Response(Response {
            seq: 10,
            result: Err(Refusal::InvalidModel(ModelError::Chain(
                chasles_wire::WireChainError::NonFinite { joint: Some(2) },
            ))),
        }),
        &[0x00, 0x0A, 0x01, 0x09, 0x01, 0x00, 0x01, 0x02],
    );
}

#[test]
fn move_finished_event() {
    // DeviceMsg::Event = 2, MoveFinished = 0, id 7, Reached = 2.
    golden(
        DeviceMsg::Event(Event::MoveFinished {
            move_id: 7,
            status: MoveStatus::Reached,
        }),
        &[0x02, 0x00, 0x07, 0x02],
    );
}

#[test]
fn info_response() {
    golden(
        DeviceMsg::Response(Response {
            seq: 1,
            result: Ok(Reply::Info(Info {
                protocol_version: 1,
                firmware: "chasles".try_into().unwrap(),
                version: [0, 1, 0],
                board: "sim".try_into().unwrap(),
                dof: 6,
                tick_hz: 1000,
                max_payload: 512,
                telemetry_period: 20,
                watchdog_ms: 500,
                cost_unit: CostUnit::Nanoseconds,
                config: ConfigStatus::default(),
            })),
        }),
        &[
            0x00, 0x01, 0x00, 0x01, 0x01, 0x07, b'c', b'h', b'a', b's', b'l', b'e', b's', 0x00,
            0x01, 0x00, 0x03, b's', b'i', b'm', 0x06, 0xE8, 0x07, 0x80, 0x04, 0x14, 0xF4, 0x03,
            0x01, // config: unconfigured, hash 0, nothing saved, no storage, idle, ok
            0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
        ],
    );
}

#[test]
fn whole_frames() {
    // payload 01 00 B4 24, CRC-32C 0x87027118 little-endian, COBS, delimiter.
    let f = encode(&Request {
        seq: 1,
        command: Command::Ping { nonce: 0x1234 },
    })
    .unwrap();
    assert_eq!(
        f.as_slice(),
        &[0x02, 0x01, 0x07, 0xB4, 0x24, 0x18, 0x71, 0x02, 0x87, 0x00]
    );
    let f = encode(&Request {
        seq: 0,
        command: Command::Stop,
    })
    .unwrap();
    assert_eq!(
        f.as_slice(),
        &[0x01, 0x06, 0x08, 0x1D, 0x2F, 0xB8, 0x7B, 0x00]
    );
}

#[test]
fn uploaded_inertias_are_validated_per_cause() {
    use chasles_core::{Chain, Pose, Twist};
    let chain =
        Chain::<f32, 1>::new([Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0)], Pose::identity()).unwrap();
    let d = dynamics_from_wire(chain, &[one_inertia()]).unwrap();
    assert_eq!(inertias_to_wire(&d).as_slice(), &[one_inertia()]);
    let bad = |f: fn(&mut WireInertia)| {
        let mut l = one_inertia();
        f(&mut l);
        dynamics_from_wire(chain, &[l]).unwrap_err()
    };
    assert_eq!(
        bad(|l| l.mass = -1.0),
        ModelError::Inertia {
            link: 0,
            error: chasles_wire::WireInertiaError::NegativeMass
        }
    );
    assert_eq!(
        bad(|l| l.com[1] = f32::NAN),
        ModelError::Inertia {
            link: 0,
            error: chasles_wire::WireInertiaError::NonFinite
        }
    );
    assert_eq!(
        bad(|l| l.inertia[1] = 2.0),
        ModelError::Inertia {
            link: 0,
            error: chasles_wire::WireInertiaError::NotPositiveSemiDefinite
        }
    );
    assert_eq!(
        bad(|l| l.inertia = [1.0, 0.0, 0.0, 1.0, 0.0, 3.0]),
        ModelError::Inertia {
            link: 0,
            error: chasles_wire::WireInertiaError::TriangleInequality
        }
    );
    assert_eq!(
        bad(|l| {
            l.mass = 0.0;
            l.inertia = [0.0; 6];
        }),
        ModelError::NoInertia
    );
    assert_eq!(
        dynamics_from_wire(chain, &[]).unwrap_err(),
        ModelError::WrongJointCount {
            expected: 1,
            got: 0
        }
    );
}
