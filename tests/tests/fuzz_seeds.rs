//! The fuzz targets' seed corpora (`fuzz/seeds/<target>/`, committed): generated here
//! from the current wire types, and checked to still mean what each target expects —
//! a stale seed (after a protocol change) is a corpus that no longer reaches the code
//! it was written for.
//!
//! `CHASLES_WRITE_SEEDS=1 cargo test -p chasles-tests --test fuzz_seeds` rewrites them;
//! `cargo xtask fuzz` hands them to libFuzzer beside the growing corpus.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use chasles_firmware::model;
use chasles_tests::scenarios::POSE_TOLERANCE;
use chasles_wire::{
    self as wire, Command, Decoder, DeviceMsg, Event, Fault, Gains, JointVec, Model, MotionScale,
    MoveStatus, ReferenceFrame, Refusal, Reply, Request, Response, WirePose,
};

/// The fuzz targets, as `fuzz/fuzz_targets/<name>.rs`.
const TARGETS: [&str; 5] = [
    "frame_decoder",
    "message_decoder",
    "controller_commands",
    "model_validation",
    "urdf_import",
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf()
}

fn seeds_dir(target: &str) -> PathBuf {
    root().join("fuzz").join("seeds").join(target)
}

fn q(x: [f32; 6]) -> JointVec {
    JointVec::from_slice(&x).expect("6 joints")
}

/// A representative of most commands (read-only and state-changing).
fn commands() -> Vec<(&'static str, Command)> {
    let chain = model::ur5().expect("built-in model");
    let m = Model::from_chain(&chain);
    let pose = WirePose::from_pose(&chain.fk(&model::READY.into()));
    let tol = POSE_TOLERANCE;
    let mut near = model::READY;
    near[0] += 0.2;
    vec![
        ("ping", Command::Ping { nonce: 0xC0FF_EE00 }),
        ("get_info", Command::GetInfo),
        ("get_model", Command::GetModel),
        ("set_model", Command::SetModel(m)),
        ("get_state", Command::GetState),
        ("move_joints", Command::MoveJoints { target: q(near) }),
        (
            "move_to_pose",
            Command::MoveToPose {
                target: pose,
                tolerance: tol,
            },
        ),
        (
            "jog",
            Command::Jog {
                twist: [0.0, 0.0, 0.05, 0.0, 0.1, 0.0],
                frame: ReferenceFrame::Body,
                duration_ms: 200,
            },
        ),
        ("stop", Command::Stop),
        ("estop", Command::EStop),
        ("get_gains", Command::GetGains),
        (
            "set_gains",
            Command::SetGains(Gains {
                joint: 4.0,
                ..chasles_firmware::Config::default().gains
            }),
        ),
        ("set_telemetry", Command::SetTelemetry { period_ticks: 10 }),
        ("set_watchdog", Command::SetWatchdog { timeout_ms: 300 }),
        (
            "compute_fk",
            Command::ComputeFk {
                joints: q(model::READY),
            },
        ),
        (
            "move_joints_scaled",
            Command::MoveJointsScaled {
                target: q(near),
                scale: MotionScale {
                    speed: 0.5,
                    accel: 0.5,
                },
            },
        ),
        (
            "move_line",
            Command::MoveLine {
                target: pose,
                tolerance: tol,
                scale: MotionScale::FULL,
            },
        ),
        ("get_inertias", Command::GetInertias),
    ]
}

fn frame_of(r: &Request) -> Vec<u8> {
    wire::encode(r).expect("fits a frame").to_vec()
}

fn frame_of_msg(m: &DeviceMsg) -> Vec<u8> {
    wire::encode(m).expect("fits a frame").to_vec()
}

/// The payload inside a frame.
fn payload_of(frame: &[u8]) -> Vec<u8> {
    let mut d = Decoder::new();
    for &b in frame {
        if let Some(r) = d.push(b) {
            return r.expect("own frame is good").to_vec();
        }
    }
    panic!("no frame")
}

fn request(seq: u32, command: Command) -> Request {
    Request { seq, command }
}

/// Every target's seeds, by file name.
fn generate() -> BTreeMap<&'static str, Vec<(String, Vec<u8>)>> {
    let mut all = BTreeMap::new();
    let cmds = commands();

    // frame_decoder: good frames, two in a row, a flipped bit, a cut frame, a run past
    // the frame limit.
    let ping = frame_of(&request(1, Command::Ping { nonce: 7 }));
    let state = frame_of(&request(2, Command::GetState));
    let mut two = vec![0u8];
    two.extend_from_slice(&ping);
    two.extend_from_slice(&state);
    let mut flipped = ping.clone();
    flipped[3] ^= 0x10;
    let cut = ping[..ping.len() / 2].to_vec();
    let mut long = vec![0x55u8; 600];
    long.push(0);
    long.extend_from_slice(&ping);
    let model_frame = frame_of(&request(3, cmds[3].1.clone()));
    all.insert(
        "frame_decoder",
        vec![
            ("ping".into(), ping.clone()),
            ("two_frames".into(), two),
            ("bad_crc".into(), flipped),
            ("truncated".into(), [cut, vec![0]].concat()),
            ("oversized_then_ping".into(), long),
            ("set_model".into(), model_frame),
        ],
    );

    // message_decoder: request payloads of each command, and device messages.
    let mut msgs: Vec<(String, Vec<u8>)> = cmds
        .iter()
        .enumerate()
        .map(|(i, (name, c))| {
            (
                format!("request_{name}"),
                payload_of(&frame_of(&request(100 + i as u32, c.clone()))),
            )
        })
        .collect();
    let device: Vec<(&str, DeviceMsg)> = vec![
        (
            "response_pong",
            DeviceMsg::Response(Response {
                seq: 5,
                result: Ok(Reply::Pong { nonce: 7 }),
            }),
        ),
        (
            "response_refused",
            DeviceMsg::Response(Response {
                seq: 6,
                result: Err(Refusal::JointOutOfLimits { joint: 4 }),
            }),
        ),
        (
            "event_move_finished",
            DeviceMsg::Event(Event::MoveFinished {
                move_id: 3,
                status: MoveStatus::Reached,
            }),
        ),
        (
            "event_faulted",
            DeviceMsg::Event(Event::Faulted {
                fault: Fault::LinkLost,
            }),
        ),
        (
            "frame_error",
            DeviceMsg::FrameDropped(wire::ChannelError::BadCrc),
        ),
    ];
    for (name, m) in device {
        msgs.push((format!("device_{name}"), payload_of(&frame_of_msg(&m))));
    }
    all.insert("message_decoder", msgs);

    // controller_commands: a mode byte, then ops — even: a postcard command applied
    // with `handle`; odd: `op >> 1` raw link bytes served by a tick (and `op >> 4`
    // ticks after each op).
    let mut ctl = Vec::new();
    for (mode, picks) in [
        (0u8, &[0usize, 5, 8][..]),
        (1, &[6, 2][..]),
        (2, &[9, 12, 8][..]),
        (3, &[7, 16][..]),
        (4, &[11, 13, 14][..]),
        (5, &[15, 5][..]),
        (6, &[3, 10][..]),
    ] {
        let mut input = vec![mode];
        for &p in picks {
            let (_, c) = &cmds[p];
            // The command's postcard bytes are the request payload after its seq (a
            // one-byte varint here).
            let payload = payload_of(&frame_of(&request(1, c.clone())));
            input.push(0x20); // even: a command; then 2 ticks
            input.extend_from_slice(&payload[1..]);
        }
        // And a ping through the link.
        let f = frame_of(&request(9, Command::Ping { nonce: 1 }));
        let n = u8::try_from(f.len()).expect("short frame");
        input.push((n << 1) | 1);
        input.extend_from_slice(&f);
        ctl.push((format!("mode{mode}"), input));
    }
    all.insert("controller_commands", ctl);

    // model_validation: the built-in model's postcard bytes, and patch words (index,
    // f32) on the built-in model: a moved home, a narrower limit, a slower joint.
    let m = payload_of(
        &wire::encode(&Model::from_chain(&model::ur5().expect("built-in"))).expect("fits a frame"),
    );
    let mut patches = Vec::new();
    for (i, x) in [
        (3u8, 0.25f32),
        (1 + 4 * 2, -1.5),
        (1 + 4 * 2 + 24, 1.5),
        (1 + 48, 2.0),
    ] {
        patches.push(i);
        patches.extend_from_slice(&x.to_le_bytes());
    }
    all.insert(
        "model_validation",
        vec![("ur5_model".into(), m), ("patches".into(), patches)],
    );

    // urdf_import: the host tests' small URDFs.
    let data = root().join("host").join("tests").join("data");
    let mut urdfs = Vec::new();
    for name in [
        "planar_2r.urdf",
        "prismatic.urdf",
        "general_6r.urdf",
        "fixed_middle.urdf",
        "planar_2r_inertial.urdf",
    ] {
        let bytes = std::fs::read(data.join(name)).expect("test URDF");
        urdfs.push((name.to_owned(), bytes));
    }
    all.insert("urdf_import", urdfs);
    all
}

/// What each seed must still be for its target.
fn check_meaning(target: &str, name: &str, bytes: &[u8]) {
    let what = format!("fuzz/seeds/{target}/{name}");
    match target {
        "frame_decoder" => {
            let mut d = Decoder::new();
            for &b in bytes {
                let _ = d.push(b);
            }
            let s = d.stats();
            assert!(
                s.ok + s.bad_crc + s.truncated + s.oversized > 0,
                "{what}: no frame in it"
            );
        }
        "message_decoder" => {
            let ok = if name.starts_with("request_") {
                wire::decode_request(bytes).is_ok()
            } else {
                wire::decode::<DeviceMsg>(bytes).is_ok()
            };
            assert!(ok, "{what}: no longer decodes");
        }
        "controller_commands" => {
            assert!(bytes.len() > 2, "{what}: empty");
            // The last op: `(k << 1) | 1` followed by a k-byte request frame.
            let n = bytes.len();
            let ok = (1..n.min(128)).any(|k| {
                bytes[n - k - 1] == ((k as u8) << 1) | 1 && {
                    let mut d = Decoder::new();
                    bytes[n - k..]
                        .iter()
                        .filter_map(|&b| d.push(b).map(|r| r.map(<[u8]>::to_vec)))
                        .any(|r| r.is_ok_and(|p| wire::decode_request(&p).is_ok()))
                }
            });
            assert!(ok, "{what}: its link frame no longer decodes");
        }
        "model_validation" => {
            if name == "ur5_model" {
                let m: Model = wire::decode(bytes).expect("decodes as a Model");
                assert!(m.to_chain::<f32, 6>().is_ok(), "{what}: not a valid model");
            } else {
                assert_eq!(bytes.len() % 5, 0, "{what}: patch words are 5 bytes");
            }
        }
        "urdf_import" => {
            let text = std::str::from_utf8(bytes).expect("UTF-8");
            assert!(text.contains("<robot"), "{what}: not a URDF");
        }
        other => panic!("unknown target {other}"),
    }
}

#[test]
fn every_fuzz_target_has_seeds_that_still_mean_what_they_were_written_for() {
    let generated = generate();
    let write = std::env::var("CHASLES_WRITE_SEEDS").is_ok_and(|v| v == "1");
    let targets_dir = root().join("fuzz").join("fuzz_targets");
    let mut on_disk: Vec<String> = std::fs::read_dir(&targets_dir)
        .expect("fuzz/fuzz_targets")
        .filter_map(Result::ok)
        .filter_map(|e| {
            e.file_name()
                .to_str()
                .and_then(|n| n.strip_suffix(".rs"))
                .map(str::to_owned)
        })
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = TARGETS.iter().map(|s| (*s).to_owned()).collect();
    listed.sort();
    assert_eq!(
        on_disk, listed,
        "a fuzz target without seeds (or the reverse)"
    );
    let mut total = 0usize;
    for (target, seeds) in &generated {
        let dir = seeds_dir(target);
        if write {
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).expect("seeds dir");
            for (name, bytes) in seeds {
                std::fs::write(dir.join(name), bytes).expect("write seed");
            }
        }
        let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| {
                panic!(
                    "{}: {e}; generate them with CHASLES_WRITE_SEEDS=1 cargo test -p \
                     chasles-tests --test fuzz_seeds",
                    dir.display()
                )
            })
            .filter_map(Result::ok)
            .map(|e| {
                (
                    e.file_name().to_string_lossy().into_owned(),
                    std::fs::read(e.path()).expect("read seed"),
                )
            })
            .collect();
        files.sort();
        let mut want = seeds.clone();
        want.sort();
        assert_eq!(
            files.iter().map(|f| &f.0).collect::<Vec<_>>(),
            want.iter().map(|f| &f.0).collect::<Vec<_>>(),
            "{target}: seed files differ from the generated set (CHASLES_WRITE_SEEDS=1 \
             rewrites them)"
        );
        for ((name, bytes), (_, fresh)) in files.iter().zip(want.iter()) {
            assert_eq!(
                bytes, fresh,
                "fuzz/seeds/{target}/{name} is stale: the wire encoding changed \
                 (CHASLES_WRITE_SEEDS=1 rewrites it)"
            );
            check_meaning(target, name, bytes);
            total += bytes.len();
        }
    }
    // Small: the corpora are committed.
    assert!(total < 64 * 1024, "{total} bytes of seeds");
}
