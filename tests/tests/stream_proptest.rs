//! Random and mutated byte streams through the host simulator's real link (its
//! pseudo-terminal), a few hundred deterministic proptest cases against one simulator:
//! after every case the device still answers a ping, and its counters account for
//! exactly the bad frames in the case — the same [`Decoder`] run on the host over the
//! same bytes says how many of each kind there were.
//!
//! Streams are pure noise (with and without delimiters, long runs past the frame limit)
//! and valid frames of read-only requests mutated by bit flips, byte insertions and
//! deletions, truncation, duplication and splicing. Valid frames that survive a
//! mutation unchanged are served, so only requests that change nothing are used.
//! `CHASLES_STREAM_CASES` overrides the number of cases (default 300).

use std::cell::RefCell;
use std::path::Path;
use std::time::Duration;

use chasles_core::wire::{self, Command, Counters, Decoder, JointVec, Reply, Request};
use chasles_tests::board::{Board, Client};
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

/// What the device's decoder will make of `bytes` (followed by the ping's leading
/// delimiter), starting clean: (bad frames by kind, good-CRC payloads by whether they
/// decode as a request).
fn expected(bytes: &[u8]) -> (Counters, u32) {
    let mut d = Decoder::new();
    let (mut ok, mut undecodable) = (0u32, 0u32);
    for &b in bytes.iter().chain([0u8].iter()) {
        // Bad frames are counted in the decoder's stats.
        if let Some(Ok(p)) = d.push(b) {
            if wire::decode_request(p).is_ok() {
                ok += 1;
            } else {
                undecodable += 1;
            }
        }
    }
    let s = d.stats();
    (
        Counters {
            frames_ok: ok,
            crc_errors: s.bad_crc,
            truncated: s.truncated,
            oversized: s.oversized,
            undecodable,
            ..Counters::default()
        },
        ok,
    )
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
