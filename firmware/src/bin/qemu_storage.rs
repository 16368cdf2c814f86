//! The configuration store's self-test under QEMU: the semihosting flash file
//! `chasles-flash.bin` in QEMU's working directory, across QEMU runs. Each run loads
//! the record (a run counter and a pattern), saves the next one, loads it back, and
//! prints `storage: loaded run N` (`none` when there was no record), then
//! `storage: saved run N+1 seq S`; it fails (exit code 1) when the file is missing or a
//! record is wrong. Run it twice in a directory holding an empty `chasles-flash.bin`:
//! the second run must load run 1. Built beside `chasles-qemu` by `cargo xtask
//! firmware`; never flashed.
#![no_std]
#![no_main]

use chasles_firmware::board::qemu;
use chasles_firmware::storage::emulated::LAYOUT;
use chasles_firmware::storage::semihosting::SemihostingFlash;
use chasles_firmware::storage::{ConfigStore, MAX_RECORD};
use cortex_m_semihosting::hprintln;

/// Bytes of the test record: the run counter (4) and a pattern, not a multiple of the
/// flash word.
const LEN: usize = 1001;

/// The record of run `n`.
fn record(n: u32) -> [u8; LEN] {
    let mut r = [0u8; LEN];
    let (head, body) = r.split_at_mut(4);
    head.copy_from_slice(&n.to_le_bytes());
    for (i, b) in body.iter_mut().enumerate() {
        *b = (i as u32).wrapping_mul(31).wrapping_add(n) as u8;
    }
    r
}

fn check(ok: bool, what: &str) {
    if !ok {
        hprintln!("storage: FAILED: {}", what);
        qemu::fail();
    }
}

#[cortex_m_rt::entry]
fn main() -> ! {
    let Some(flash) = SemihostingFlash::open() else {
        hprintln!("storage: FAILED: no usable chasles-flash.bin in QEMU's working directory");
        qemu::fail()
    };
    let Ok(mut store) = ConfigStore::new(flash, LAYOUT) else {
        hprintln!("storage: FAILED: the layout does not fit the flash file");
        qemu::fail()
    };
    let mut buf = [0u8; MAX_RECORD];
    let run = match store.load(&mut buf) {
        Ok(Some(r)) => {
            let mut n = [0u8; 4];
            n.copy_from_slice(r.get(..4).unwrap_or(&[0; 4]));
            let n = u32::from_le_bytes(n);
            check(
                r == record(n).as_slice(),
                "the loaded record is not the one saved",
            );
            hprintln!("storage: loaded run {}", n);
            n
        }
        Ok(None) => {
            hprintln!("storage: loaded none");
            0
        }
        Err(_) => {
            check(false, "load");
            0
        }
    };
    let next = record(run + 1);
    check(store.save(&next).is_ok(), "save");
    let back = store.load(&mut buf);
    check(
        back == Ok(Some(next.as_slice())),
        "the saved record does not load",
    );
    hprintln!(
        "storage: saved run {} seq {}",
        run + 1,
        store.sequence().unwrap_or(0)
    );
    qemu::succeed()
}
