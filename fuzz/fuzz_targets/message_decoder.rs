//! The message decoders on arbitrary payloads (what a good-CRC frame may carry):
//! never panic; whatever decodes re-encodes stably (encode ∘ decode ∘ encode is a
//! fixed point), and a request keeps its sequence number.
#![no_main]

use chasles_wire::{self as wire, DeviceMsg, Request};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match wire::decode_request(data) {
        Ok(req) => {
            let a = postcard::to_allocvec(&req).expect("encodes");
            let back: Request = wire::decode(&a).expect("decodes its own encoding");
            assert_eq!(back.seq, req.seq);
            assert_eq!(postcard::to_allocvec(&back).expect("encodes"), a);
            // And as a frame, when it fits.
            if let Ok(f) = wire::encode(&req) {
                let mut d = wire::Decoder::new();
                let mut n = 0;
                for &b in f.iter() {
                    if let Some(r) = d.push(b) {
                        let p = r.expect("own frame is good");
                        assert!(wire::decode_request(p).is_ok());
                        n += 1;
                    }
                }
                assert_eq!(n, 1);
            }
        }
        Err((Some(seq), _)) => {
            // The sequence number that was read is the payload's leading varint.
            let (s, _) = postcard::take_from_bytes::<u32>(data).expect("seq decodes");
            assert_eq!(s, seq);
        }
        Err((None, _)) => assert!(postcard::take_from_bytes::<u32>(data).is_err()),
    }
    if let Ok(m) = wire::decode::<DeviceMsg>(data) {
        let a = postcard::to_allocvec(&m).expect("encodes");
        let back: DeviceMsg = wire::decode(&a).expect("decodes its own encoding");
        assert_eq!(postcard::to_allocvec(&back).expect("encodes"), a);
    }
});
