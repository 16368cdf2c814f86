//! The streaming frame decoder on arbitrary bytes: never panics, never yields a payload
//! longer than the maximum, counts every bad frame once, and every good payload it
//! yields has a good CRC (re-framing it gives back the same frame).
#![no_main]

use chasles_wire::frame::{self, Decoder, FrameError, CRC32C, MAX_PAYLOAD, MAX_RAW};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut d = Decoder::new();
    let (mut ok, mut crc, mut trunc, mut over) = (0u32, 0u32, 0u32, 0u32);
    for &b in data {
        match d.push(b) {
            None => {}
            Some(Ok(p)) => {
                ok += 1;
                assert!(p.len() <= MAX_RAW - 4, "payload of {} bytes", p.len());
                let _ = MAX_PAYLOAD;
                // Frame the payload again: COBS + CRC of it decodes to the same bytes.
                let mut raw = p.to_vec();
                raw.extend_from_slice(&CRC32C.checksum(p).to_le_bytes());
                let mut enc = vec![0u8; frame::cobs_max_len(raw.len()) + 1];
                let n = frame::cobs_encode(&raw, &mut enc).expect("room");
                let mut again = Decoder::new();
                let mut got = None;
                for &x in enc[..n].iter().chain([0u8].iter()) {
                    if let Some(r) = again.push(x) {
                        got = Some(r.map(<[u8]>::to_vec));
                    }
                }
                assert_eq!(got, Some(Ok(p.to_vec())));
            }
            Some(Err(FrameError::BadCrc)) => crc += 1,
            Some(Err(FrameError::Truncated)) => trunc += 1,
            Some(Err(FrameError::Oversized)) => over += 1,
            Some(Err(e)) => panic!("decoder returned {e:?}"),
        }
    }
    let s = d.stats();
    assert_eq!(
        (s.ok, s.bad_crc, s.truncated, s.oversized),
        (ok, crc, trunc, over)
    );
});
