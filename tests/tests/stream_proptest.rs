//! Random and mutated byte streams through the host simulator's real link (its
//! pseudo-terminal), a few hundred deterministic proptest cases against one simulator:
//! after every case the device still answers a ping, and its counters account for
//! exactly the bad frames in the case — as counted by a reference decoder written here
//! from the frame format's definition (`docs/design.md` §8, Wire protocol), not
//! by the firmware's own [`chasles_wire::Decoder`]: split at `0x00`, a frame over
//! `MAX_FRAME` bytes (delimiter included) is oversized, COBS per its definition, a
//! payload of at least one byte behind a CRC-32C (Castagnoli, little-endian) computed
//! bit by bit here. Only the message layer (does a good payload decode as a request) is
//! the protocol's own `decode_request`.
//!
//! Streams are pure noise (with and without delimiters, long runs past the frame limit)
//! and valid frames of read-only requests mutated by bit flips, byte insertions and
//! deletions, truncation, duplication and splicing. Valid frames that survive a
//! mutation unchanged are served, so only requests that change nothing are used.
//! `CHASLES_STREAM_CASES` overrides the number of cases (default 300).

use std::cell::RefCell;
use std::path::Path;
use std::time::Duration;

use chasles_tests::board::{Board, Client};
use chasles_wire::{self as wire, Command, Counters, JointVec, Reply, Request};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};

fn harmless(seq: u32, pick: u8, x: f32) -> Vec<u8> {
    let command = match pick % 6 {
        0 => Command::Ping {
            nonce: seq ^ 0x5A5A,
        },
        1 => Command::GetInfo,
        2 => Command::GetState,
        3 => Command::GetModel,
        4 => Command::GetGains,
        _ => Command::ComputeFk {
            joints: JointVec::from_slice(&[x, -x, 0.5 * x, 0.0, x, 1.0]).expect("6"),
        },
    };
    wire::encode(&Request { seq, command })
        .expect("encodes")
        .to_vec()
}

#[derive(Clone, Debug)]
enum Mutation {
    Flip(usize, u8),
    Insert(usize, u8),
    Delete(usize),
    Truncate(usize),
    Duplicate,
    None,
}

fn mutate(mut f: Vec<u8>, muts: &[Mutation]) -> Vec<u8> {
    for m in muts {
        let n = f.len().max(1);
        match *m {
            Mutation::Flip(i, b) => {
                if let Some(x) = f.get_mut(i % n) {
                    *x ^= b | 1;
                }
            }
            Mutation::Insert(i, b) => f.insert(i % (f.len() + 1), b),
            Mutation::Delete(i) => {
                if !f.is_empty() {
                    f.remove(i % n);
                }
            }
            Mutation::Truncate(i) => f.truncate(i % n),
            Mutation::Duplicate => f.extend_from_slice(&f.clone()),
            Mutation::None => {}
        }
    }
    f
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Flip(i, b)),
        2 => (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Insert(i, b)),
        2 => any::<usize>().prop_map(Mutation::Delete),
        2 => any::<usize>().prop_map(Mutation::Truncate),
        1 => Just(Mutation::Duplicate),
        2 => Just(Mutation::None),
    ]
}

fn chunk() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        // Noise, delimiters included by chance.
        3 => proptest::collection::vec(any::<u8>(), 0..400),
        // Noise without a delimiter, sometimes past the frame limit.
        1 => proptest::collection::vec(1u8..=255, 0..1400),
        // A valid read-only request, mutated (or not).
        6 => (any::<u32>(), any::<u8>(), -3.0f32..3.0, proptest::collection::vec(mutation(), 0..4))
            .prop_map(|(seq, pick, x, muts)| mutate(harmless(seq, pick, x), &muts)),
    ]
}

/// The frame layer from its definition, independent of `chasles_wire::frame`.
mod reference {
    /// An encoded frame, delimiter included, is at most this long (`docs/design.md`
    /// §8: bounded frames; `MAX_FRAME` = COBS of 512 payload + 4 CRC bytes, + 1).
    pub const MAX_FRAME: usize = (512 + 4) + (512 + 4) / 254 + 1 + 1;
    /// Largest payload a frame carries.
    pub const MAX_PAYLOAD: usize = 512;

    /// CRC-32C (Castagnoli): reflected polynomial 0x82F63B78, init and final xor
    /// 0xFFFFFFFF — bit by bit.
    pub fn crc32c(data: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFFu32;
        for &b in data {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ 0x82F6_3B78
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    /// COBS decoding of one frame (no zero inside, no delimiter): a code byte `c`
    /// is followed by `c − 1` data bytes and, unless `c` is 255 or it is the last
    /// block, stands for a zero after them. `None` when a block runs past the end.
    pub fn cobs_decode(frame: &[u8]) -> Option<Vec<u8>> {
        let mut out = Vec::new();
        let mut i = 0;
        while i < frame.len() {
            let c = usize::from(frame[i]);
            let data = frame.get(i + 1..i + c)?;
            out.extend_from_slice(data);
            i += c;
            if c != 255 && i < frame.len() {
                out.push(0);
            }
        }
        Some(out)
    }

    /// What a receiver makes of one frame's bytes.
    #[derive(Debug, PartialEq, Eq)]
    pub enum Verdict {
        /// A good payload.
        Payload(Vec<u8>),
        /// Over the frame limit.
        Oversized,
        /// Broken COBS, or no payload byte before the CRC.
        Truncated,
        /// CRC mismatch.
        BadCrc,
    }

    /// Every frame in `stream` (split at `0x00`; empty frames are no frames; the bytes
    /// after the last delimiter are not a frame yet).
    pub fn frames(stream: &[u8]) -> Vec<Verdict> {
        let mut parts: Vec<&[u8]> = stream.split(|b| *b == 0).collect();
        parts.pop(); // not delimited yet
        parts
            .into_iter()
            .filter(|f| !f.is_empty())
            .map(|f| {
                if f.len() + 1 > MAX_FRAME {
                    return Verdict::Oversized;
                }
                let Some(raw) = cobs_decode(f) else {
                    return Verdict::Truncated;
                };
                if raw.len() <= 4 {
                    return Verdict::Truncated;
                }
                let (payload, crc) = raw.split_at(raw.len() - 4);
                let want = u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]);
                if crc32c(payload) != want {
                    Verdict::BadCrc
                } else if payload.len() > MAX_PAYLOAD {
                    Verdict::Oversized
                } else {
                    Verdict::Payload(payload.to_vec())
                }
            })
            .collect()
    }
}

/// What the device should make of `bytes` (followed by the ping's leading delimiter),
/// starting clean, by the reference decoder: (bad frames by kind, valid requests).
fn expected(bytes: &[u8]) -> (Counters, u32) {
    let mut stream = bytes.to_vec();
    stream.push(0);
    let mut k = Counters::default();
    for v in reference::frames(&stream) {
        match v {
            reference::Verdict::Payload(p) => {
                if wire::decode_request(&p).is_ok() {
                    k.frames_ok += 1;
                } else {
                    k.undecodable += 1;
                }
            }
            reference::Verdict::Oversized => k.oversized += 1,
            reference::Verdict::Truncated => k.truncated += 1,
            reference::Verdict::BadCrc => k.crc_errors += 1,
        }
    }
    let ok = k.frames_ok;
    (k, ok)
}

/// The reference decoder agrees with the format on hand-made frames (so the proptest's
/// oracle is itself checked, not just trusted): a frame the protocol encodes, the CRC
/// of the standard check string, COBS edge cases, the length limit.
#[test]
fn the_reference_decoder_follows_the_frame_format() {
    // CRC-32C check value ("123456789" → 0xE3069283).
    assert_eq!(reference::crc32c(b"123456789"), 0xE306_9283);
    // COBS examples from the definition (Cheshire & Baker): 00 → 01 01; 11 22 00 33 →
    // 03 11 22 02 33; 254 non-zero bytes → FF + them.
    assert_eq!(reference::cobs_decode(&[1, 1]), Some(vec![0]));
    assert_eq!(
        reference::cobs_decode(&[3, 0x11, 0x22, 2, 0x33]),
        Some(vec![0x11, 0x22, 0, 0x33])
    );
    let run: Vec<u8> = (1..=254).collect();
    let mut enc = vec![0xFF];
    enc.extend_from_slice(&run);
    assert_eq!(reference::cobs_decode(&enc), Some(run));
    assert_eq!(reference::cobs_decode(&[5, 1, 2]), None);
    // A frame the protocol sends is one good payload that decodes.
    let f = wire::encode(&Request {
        seq: 9,
        command: Command::GetState,
    })
    .expect("frame");
    match reference::frames(&f).as_slice() {
        [reference::Verdict::Payload(p)] => assert!(wire::decode_request(p).is_ok()),
        v => panic!("{v:?}"),
    }
    // Too long without a delimiter, right at the limit and one over.
    let mut at = vec![0x55u8; reference::MAX_FRAME - 1];
    at.push(0);
    assert_eq!(reference::frames(&at), vec![reference::Verdict::Truncated]);
    let mut over = vec![0x55u8; reference::MAX_FRAME];
    over.push(0);
    assert_eq!(
        reference::frames(&over),
        vec![reference::Verdict::Oversized]
    );
}

/// A frame within `MAX_FRAME` can carry a 513- or 514-byte payload (COBS adds only one
/// byte when the data holds zeros): by the format's limits that is no good frame. The
/// device's `Decoder` used to yield it as one (found while writing the reference
/// decoder); it now counts it oversized.
#[test]
fn a_payload_over_the_maximum_is_not_a_good_frame() {
    for len in [513usize, 514] {
        let payload: Vec<u8> = (0..len)
            .map(|i| if i % 2 == 0 { 1 + (i % 200) as u8 } else { 0 })
            .collect();
        let mut raw = payload.clone();
        raw.extend_from_slice(&reference::crc32c(&payload).to_le_bytes());
        let mut enc = vec![0u8; raw.len() + raw.len() / 254 + 2];
        let n = wire::frame::cobs_encode(&raw, &mut enc).expect("room");
        enc.truncate(n);
        enc.push(0);
        assert!(enc.len() <= reference::MAX_FRAME, "{} bytes", enc.len());
        assert_eq!(reference::frames(&enc), vec![reference::Verdict::Oversized]);
        let mut d = wire::Decoder::new();
        let got: Vec<bool> = enc
            .iter()
            .filter_map(|&b| d.push(b).map(|r| r.is_ok()))
            .collect();
        assert_eq!(
            got,
            vec![false],
            "a {len}-byte payload was taken as a good frame"
        );
    }
}

fn state(c: &mut Client) -> Result<Counters, TestCaseError> {
    match c.request(Command::GetState) {
        Ok(Reply::State(t)) => Ok(t.counters),
        r => Err(TestCaseError::fail(format!("GetState: {r:?}"))),
    }
}

#[test]
fn random_and_mutated_streams_leave_the_device_responsive_and_counted() {
    let b = Board::sim(Path::new(env!("CARGO_BIN_EXE_firmware-sim")));
    let mut c = b.connect();
    // Quiet: no telemetry to sort through.
    assert_eq!(
        c.request(Command::SetTelemetry { period_ticks: 0 }).ok(),
        Some(Reply::Done)
    );
    let cases = std::env::var("CHASLES_STREAM_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300);
    let mut runner = TestRunner::new(Config {
        cases,
        rng_seed: RngSeed::Fixed(0x0C4A_51E5),
        failure_persistence: None,
        max_shrink_iters: 64,
        ..Config::default()
    });
    let c = RefCell::new(c);
    let totals = RefCell::new((0u64, 0u32, 0u32)); // bytes, bad frames, valid frames
    let result = runner.run(&proptest::collection::vec(chunk(), 1..6), |chunks| {
        let mut c = c.borrow_mut();
        let bytes: Vec<u8> = chunks.concat();
        let before = state(&mut c)?;
        c.send_raw(&bytes)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        // Responsive: a ping right after is answered (its leading 0x00 ends
        // whatever the case left in the device's decoder).
        let nonce = bytes.len() as u32;
        match c.request_with(Command::Ping { nonce }, Duration::from_secs(2)) {
            Ok(Reply::Pong { nonce: n }) if n == nonce => {}
            r => return Err(TestCaseError::fail(format!("ping after the case: {r:?}"))),
        }
        let after = state(&mut c)?;
        let _ = c.take_responses();
        let (want, valid) = expected(&bytes);
        let got = Counters {
            // Less the ping and the GetState.
            frames_ok: after
                .frames_ok
                .wrapping_sub(before.frames_ok)
                .wrapping_sub(2),
            crc_errors: after.crc_errors - before.crc_errors,
            truncated: after.truncated - before.truncated,
            oversized: after.oversized - before.oversized,
            undecodable: after.undecodable - before.undecodable,
            ..Counters::default()
        };
        prop_assert_eq!(got, want);
        prop_assert_eq!(after.tx_dropped, before.tx_dropped);
        let mut t = totals.borrow_mut();
        t.0 += bytes.len() as u64;
        t.1 += want.crc_errors + want.truncated + want.oversized + want.undecodable;
        t.2 += valid;
        Ok(())
    });
    let (bytes, bad, valid) = *totals.borrow();
    println!(
        "figure: stream proptest: {cases} cases, {bytes} bytes, {bad} bad frames all counted \
         by kind, {valid} valid frames served, a ping answered after every case"
    );
    if let Err(e) = result {
        panic!("{e}");
    }
    // The device is still itself.
    let mut c = c.into_inner();
    assert!(matches!(c.request(Command::GetInfo), Ok(Reply::Info(_))));
}
