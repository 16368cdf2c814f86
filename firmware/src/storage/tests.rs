//! The store against a fake NOR flash in RAM that can cut the power in the middle of
//! any word write or sector erase: every cut point of a save, from several starting
//! states, record sizes and flash geometries; random saves with random cuts; bit flips
//! at every bit of the newest copy.

use std::format;
use std::vec;
use std::vec::Vec;

use chasles_testkit::rng::XorShift32;
use embedded_storage::nor_flash::{
    check_erase, check_read, check_write, ErrorType, NorFlash, NorFlashError, NorFlashErrorKind,
    ReadNorFlash,
};

use super::*;

/// Why the fake refused an operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FakeError {
    /// The power was cut (during this operation or before it).
    PowerCut,
    Kind(NorFlashErrorKind),
}

impl NorFlashError for FakeError {
    fn kind(&self) -> NorFlashErrorKind {
        match self {
            Self::PowerCut => NorFlashErrorKind::Other,
            Self::Kind(k) => *k,
        }
    }
}

/// NOR flash in RAM with `W`-byte words and `E`-byte sectors. Counts operations (one
/// per word written, one per sector erased); with `cut_at = Some(k)`, operation `k`
/// (0-based) is left partial and every later one fails, as after a power cut:
/// - a word write: each byte of the word is written (`old & new`), left as it was, or
///   left as garbage (`old & random`: programming only clears bits);
/// - a sector erase: a prefix erased (`0xFF`), then a band of random garbage, the
///   rest as it was.
///
/// It also checks the NOR rule the store must keep: a word is written only when it is
/// erased (all `0xFF`), once between erases.
struct Fake<const W: usize, const E: usize> {
    mem: Vec<u8>,
    ops: u32,
    cut_at: Option<u32>,
    dead: bool,
    rng: XorShift32,
}

impl<const W: usize, const E: usize> Fake<W, E> {
    fn erased(capacity: usize) -> Self {
        Self::over(vec![0xFF; capacity], None, 1)
    }
    fn over(mem: Vec<u8>, cut_at: Option<u32>, seed: u32) -> Self {
        Self {
            mem,
            ops: 0,
            cut_at,
            dead: false,
            rng: XorShift32(seed.max(1)),
        }
    }
    /// Whether this operation is the one the power is cut in (and marks the fake dead).
    fn cut_now(&mut self) -> bool {
        if self.cut_at == Some(self.ops) {
            self.dead = true;
            true
        } else {
            self.ops += 1;
            false
        }
    }
}

impl<const W: usize, const E: usize> ErrorType for Fake<W, E> {
    type Error = FakeError;
}

impl<const W: usize, const E: usize> ReadNorFlash for Fake<W, E> {
    const READ_SIZE: usize = 1;
    fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), FakeError> {
        check_read(self, offset, bytes.len()).map_err(FakeError::Kind)?;
        if self.dead {
            return Err(FakeError::PowerCut);
        }
        let o = offset as usize;
        bytes.copy_from_slice(&self.mem[o..o + bytes.len()]);
        Ok(())
    }
    fn capacity(&self) -> usize {
        self.mem.len()
    }
}

impl<const W: usize, const E: usize> NorFlash for Fake<W, E> {
    const WRITE_SIZE: usize = W;
    const ERASE_SIZE: usize = E;

    fn erase(&mut self, from: u32, to: u32) -> Result<(), FakeError> {
        check_erase(self, from, to).map_err(FakeError::Kind)?;
        if self.dead {
            return Err(FakeError::PowerCut);
        }
        for s in (from as usize..to as usize).step_by(E) {
            if self.cut_now() {
                let erased = self.rng.next_u32() as usize % (E + 1);
                let band = (self.rng.next_u32() as usize % 64).min(E - erased);
                self.mem[s..s + erased].fill(0xFF);
                for b in &mut self.mem[s + erased..s + erased + band] {
                    *b = self.rng.byte();
                }
                return Err(FakeError::PowerCut);
            }
            self.mem[s..s + E].fill(0xFF);
        }
        Ok(())
    }

    fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), FakeError> {
        check_write(self, offset, bytes.len()).map_err(FakeError::Kind)?;
        if self.dead {
            return Err(FakeError::PowerCut);
        }
        for (i, word) in bytes.chunks(W).enumerate() {
            let at = offset as usize + i * W;
            assert!(
                self.mem[at..at + W].iter().all(|b| *b == 0xFF),
                "the store wrote the word at {at} twice without an erase"
            );
            if self.cut_now() {
                for (j, n) in word.iter().enumerate() {
                    match self.rng.next_u32() % 3 {
                        0 => self.mem[at + j] &= n,
                        1 => {}
                        _ => self.mem[at + j] &= self.rng.byte(),
                    }
                }
                return Err(FakeError::PowerCut);
            }
            for (j, n) in word.iter().enumerate() {
                self.mem[at + j] &= n;
            }
        }
        Ok(())
    }
}

/// Slots of three `E`-byte sectors (a 2 KiB record needs more than one of 1 KiB), with
/// a sector of something else between them.
fn layout<const E: usize>() -> (Layout, usize) {
    let size = round_up(HEADER_LEN + MAX_RECORD + 64, E) as u32;
    let l = Layout {
        slot_a: E as u32,
        slot_b: E as u32 + size + E as u32,
        slot_size: size,
    };
    (l, (l.slot_b + size) as usize + E)
}

fn store<const W: usize, const E: usize>(
    mem: Vec<u8>,
    cut_at: Option<u32>,
    seed: u32,
) -> ConfigStore<Fake<W, E>> {
    ConfigStore::new(Fake::over(mem, cut_at, seed), layout::<E>().0).expect("layout fits")
}

fn loaded<F: NorFlash>(s: &mut ConfigStore<F>) -> Option<Vec<u8>> {
    let mut buf = vec![0u8; MAX_RECORD];
    s.load(&mut buf).expect("load").map(<[u8]>::to_vec)
}

fn record(len: usize, seed: u32) -> Vec<u8> {
    XorShift32(seed).bytes(len)
}

/// A start state: its name, the flash's bytes, the record a load returns from them
/// (the "old" one).
type Start = (&'static str, Vec<u8>, Option<Vec<u8>>);

/// The starting states of the torn-write sweep.
fn start_states<const W: usize, const E: usize>() -> Vec<Start> {
    let (l, cap) = layout::<E>();
    let r0 = record(40, 0xA0);
    let r1 = record(1500, 0xA1);
    let mut out = Vec::new();
    out.push(("empty", vec![0xFF; cap], None));

    let mut s = store::<W, E>(vec![0xFF; cap], None, 1);
    s.save(&r0).expect("save");
    let one = s.release().mem;
    out.push(("one record", one.clone(), Some(r0.clone())));

    let mut s = store::<W, E>(one.clone(), None, 1);
    s.save(&r1).expect("save");
    let two = s.release().mem;
    out.push(("two records", two.clone(), Some(r1.clone())));

    // Slot B full of garbage (never erased), slot A valid.
    let mut junk = one.clone();
    let b = l.slot_b as usize;
    junk[b..b + l.slot_size as usize].copy_from_slice(&record(l.slot_size as usize, 0xA2));
    out.push(("other slot garbage", junk, Some(r0.clone())));

    // The newer copy (B) corrupt: the older one (A) is the newest valid.
    let mut flipped = two;
    flipped[b + 30] ^= 0x10;
    out.push(("newest copy corrupt", flipped, Some(r0)));
    out
}

#[derive(Default, Debug)]
struct Tally {
    saves: u32,
    cuts: u32,
    old: u32,
    new: u32,
    none: u32,
    before_header: u32,
}

/// Every cut point of a save of every size from every start state, for one geometry.
fn torn_sweep<const W: usize, const E: usize>(t: &mut Tally) {
    for (name, mem, old) in start_states::<W, E>() {
        for (i, &len) in [0usize, 1, 3, 5, 64, 333, 1021, MAX_RECORD]
            .iter()
            .enumerate()
        {
            let new = record(len, 0xB0 + i as u32);
            // The uncut save: how many operations it takes.
            let mut s = store::<W, E>(mem.clone(), None, 1);
            let seq_before = s.sequence();
            s.save(&new).expect("uncut save");
            let target = s.newest.expect("saved").slot;
            let base = s.slot_offset(target) as usize;
            let total = s.release().ops;
            let area = ConfigStore::<Fake<W, E>>::HEADER_AREA;
            let header_ops = (area / W) as u32;
            let erase_ops = (round_up(area + round_up(len, W), E) / E) as u32;
            t.saves += 1;
            for k in 0..=total {
                t.cuts += 1;
                let mut s = store::<W, E>(mem.clone(), Some(k), 7919 * k + 1);
                let r = s.save(&new);
                if k < total {
                    assert_eq!(r, Err(StoreError::Flash), "{name}, {len} B, cut at {k}");
                } else {
                    assert_eq!(r, Ok(()), "{name}, {len} B, not cut");
                }
                // Reboot on the same memory.
                let mem_after = s.release().mem;
                if k >= erase_ops && k + header_ops < total {
                    // The header is written last: until then the slot has none.
                    assert!(
                        mem_after[base..base + area].iter().all(|b| *b == 0xFF),
                        "{name}, {len} B: header written before the payload (cut at {k})"
                    );
                }
                let mut s = store::<W, E>(mem_after.clone(), None, 1);
                let got = loaded(&mut s);
                let what = format!("{name}, {len} B, W {W}, E {E}, cut at {k} of {total}");
                if got.as_deref() == Some(&new[..]) && (old.as_deref() != Some(&new[..])) {
                    t.new += 1;
                    assert!(k + header_ops >= total, "{what}: new before its header");
                    assert_eq!(
                        s.sequence(),
                        Some(seq_before.map_or(1, |q| q + 1)),
                        "{what}"
                    );
                } else if got == old {
                    if old.is_some() {
                        t.old += 1;
                    } else {
                        t.none += 1;
                    }
                    assert!(k < total, "{what}: a completed save is not loaded");
                    assert_eq!(s.sequence(), seq_before, "{what}");
                } else {
                    panic!(
                        "{what}: loaded {:?} bytes, neither the old nor the new record",
                        got.map(|g| g.len())
                    );
                }
                if k + header_ops < total {
                    t.before_header += 1;
                }
                // The store is usable after any cut: the next save wins.
                let third = record(77, (0xC0 ^ k) | 1);
                s.save(&third).expect("save after the cut");
                let mut s = store::<W, E>(s.release().mem, None, 1);
                assert_eq!(loaded(&mut s), Some(third), "{what}: save after the cut");
            }
        }
    }
}

#[test]
fn a_power_cut_at_any_operation_of_a_save_leaves_the_old_or_the_new_record() {
    let mut t = Tally::default();
    torn_sweep::<1, 1024>(&mut t);
    torn_sweep::<4, 1024>(&mut t);
    torn_sweep::<4, 4096>(&mut t);
    torn_sweep::<8, 2048>(&mut t);
    std::println!(
        "torn-write sweep: {} saves (4 geometries x 5 start states x 8 sizes), {} cut points: \
         {} old, {} new, {} none (no old record), {} mixed; {} cuts before the header",
        t.saves,
        t.cuts,
        t.old,
        t.new,
        t.none,
        t.cuts - t.old - t.new - t.none,
        t.before_header
    );
    assert_eq!(t.saves, 4 * 5 * 8);
    assert_eq!(
        t.old + t.new + t.none,
        t.cuts,
        "every outcome is old or new"
    );
    // Every size from every state is cut at every operation (one per payload word, per
    // header word, per sector erased) and once after the last: the count follows from
    // the slot format alone.
    assert_eq!(t.cuts, 29_955, "cut points");
    // A cut before the header started cannot yield the new record.
    assert!(t.old + t.none >= t.before_header);
    // Every uncut save is new; a cut in the header can be new only by luck.
    assert!(t.new >= t.saves && t.new < t.saves + t.saves / 2, "{t:?}");
    // The empty start state has no old record: 4 geometries x 8 sizes x its cuts.
    assert!(t.none > 0 && t.none < t.cuts / 4, "{t:?}");
}

#[test]
fn a_power_cut_during_a_factory_reset_never_rolls_back_to_the_older_record() {
    let (_, cap) = layout::<1024>();
    let (older, newest) = (record(100, 1), record(200, 2));
    let mut s = store::<1, 1024>(vec![0xFF; cap], None, 1);
    s.save(&older).expect("save");
    s.save(&newest).expect("save");
    let mem = s.release().mem;
    let total = {
        let mut s = store::<1, 1024>(mem.clone(), None, 1);
        s.erase().expect("erase");
        s.release().ops
    };
    assert_eq!(total, 6, "two slots of three sectors");
    for k in 0..=total {
        let mut s = store::<1, 1024>(mem.clone(), Some(k), k + 3);
        let _ = s.erase();
        let mut s = store::<1, 1024>(s.release().mem, None, 1);
        let got = loaded(&mut s);
        // The older slot's three sectors go first (cuts 0..3 keep the newest record),
        // then the newest slot's, header sector first (a cut in it may leave the
        // header intact; after it there is no record).
        match k {
            0..=2 => assert_eq!(got.as_ref(), Some(&newest), "cut at {k}"),
            3 => assert!(got.is_none() || got.as_ref() == Some(&newest), "cut at {k}"),
            _ => assert_eq!(got, None, "cut at {k}"),
        }
        assert_ne!(got.as_ref(), Some(&older), "cut at {k}: rolled back");
    }
}

#[test]
fn many_saves_with_power_cuts_at_random_points_always_load_old_or_new() {
    let (_, cap) = layout::<1024>();
    let mut rng = XorShift32(0x5703_A6E5);
    let mut mem = vec![0xFF; cap];
    let mut committed: Option<Vec<u8>> = None;
    let (mut cut, mut old, mut new) = (0, 0, 0);
    for i in 0..600u32 {
        let len = match rng.next_u32() % 4 {
            0 => rng.next_u32() as usize % 8,
            1 => MAX_RECORD - rng.next_u32() as usize % 8,
            _ => rng.next_u32() as usize % (MAX_RECORD + 1),
        };
        let rec = record(len, i.wrapping_mul(2_654_435_761) | 1);
        // Half the saves are cut somewhere in their 0..~2100 operations.
        let cut_at = rng
            .next_u32()
            .is_multiple_of(2)
            .then(|| rng.next_u32() % (len as u32 + 40));
        let mut s = store::<1, 1024>(mem, cut_at, i + 1);
        let r = s.save(&rec);
        mem = s.release().mem;
        let mut s = store::<1, 1024>(mem, None, 1);
        let got = loaded(&mut s);
        mem = s.release().mem;
        if r.is_err() {
            cut += 1;
        }
        if got.as_deref() == Some(&rec[..]) {
            new += 1;
            committed = got;
        } else {
            assert!(r.is_err(), "save {i} succeeded but is not loaded");
            assert_eq!(got, committed, "save {i} cut: neither old nor new");
            old += 1;
        }
    }
    std::println!("random cuts: 600 saves, {cut} cut, {old} loaded old, {new} loaded new");
    assert_eq!(old + new, 600);
    // Every uncut save loads new; most cut ones load old.
    assert!(new >= 600 - cut, "{cut} {old} {new}");
    assert!(cut > 200 && old > 200, "{cut} {old} {new}");
}

/// Flips every bit of the newest copy's header and payload: the older record loads.
fn bit_flips<const W: usize, const E: usize>() -> u32 {
    let (l, cap) = layout::<E>();
    let (older, newest) = (record(60, 5), record(300, 6));
    let mut s = store::<W, E>(vec![0xFF; cap], None, 1);
    s.save(&older).expect("save");
    s.save(&newest).expect("save");
    assert_eq!(s.sequence(), Some(2));
    let mem = s.release().mem;
    let b = l.slot_b as usize;
    let payload = b + ConfigStore::<Fake<W, E>>::HEADER_AREA;
    let bytes = (b..b + HEADER_LEN).chain(payload..payload + newest.len());
    let mut flips = 0;
    for at in bytes {
        for bit in 0..8 {
            let mut m = mem.clone();
            m[at] ^= 1 << bit;
            let mut s = store::<W, E>(m, None, 1);
            assert_eq!(s.sequence(), Some(1), "byte {at} bit {bit}");
            assert_eq!(loaded(&mut s), Some(older.clone()), "byte {at} bit {bit}");
            flips += 1;
        }
    }
    flips
}

#[test]
fn a_bit_flip_anywhere_in_the_newest_copy_is_caught_and_the_older_record_loads() {
    let n = bit_flips::<1, 1024>() + bit_flips::<4, 4096>();
    std::println!("bit flips: {n} single-bit flips of the newest copy, all caught");
    assert_eq!(n, 2 * (HEADER_LEN as u32 + 300) * 8);
}

#[test]
fn a_corrupt_only_copy_loads_nothing_rather_than_garbage() {
    let (l, cap) = layout::<1024>();
    let mut s = store::<4, 1024>(vec![0xFF; cap], None, 1);
    s.save(b"only copy").expect("save");
    let mut m = s.release().mem;
    m[l.slot_a as usize + HEADER_LEN + 3] ^= 0x80;
    let mut s = store::<4, 1024>(m, None, 1);
    assert_eq!(loaded(&mut s), None);
    assert_eq!(s.sequence(), None);
    // A save then goes to slot A again (nothing valid) and loads.
    s.save(b"fresh").expect("save");
    assert_eq!(s.sequence(), Some(1));
    assert_eq!(loaded(&mut s), Some(b"fresh".to_vec()));
}

#[test]
fn saves_alternate_slots_and_the_sequence_wraps_past_u32_max() {
    let (l, cap) = layout::<1024>();
    let mut s = store::<1, 1024>(vec![0xFF; cap], None, 1);
    s.write_record(Slot::A, u32::MAX - 1, b"max-1")
        .expect("write");
    let mut s = store::<1, 1024>(s.release().mem, None, 1);
    assert_eq!(s.sequence(), Some(u32::MAX - 1));
    let mut seen = Vec::new();
    for i in 0..4u8 {
        s.save(&[i; 9]).expect("save");
        let mut r = store::<1, 1024>(s.release().mem, None, 1);
        assert_eq!(loaded(&mut r), Some(vec![i; 9]));
        seen.push(r.sequence().expect("valid"));
        let f = r.newest.expect("valid");
        assert_eq!(f.slot, if i % 2 == 0 { Slot::B } else { Slot::A });
        s = r;
    }
    assert_eq!(seen, [u32::MAX, 0, 1, 2]);
    // The slot not written last still holds the previous record, intact.
    let m = s.release().mem;
    let b = l.slot_b as usize;
    assert_eq!(&m[b + HEADER_LEN..b + HEADER_LEN + 9], &[2u8; 9]);
    let a = l.slot_a as usize;
    assert_eq!(&m[a + HEADER_LEN..a + HEADER_LEN + 9], &[3u8; 9]);
    assert!(newer(0, u32::MAX) && !newer(u32::MAX, 0) && !newer(5, 5));
}

#[test]
fn a_layout_that_does_not_fit_the_flash_is_refused() {
    let (good, cap) = layout::<1024>();
    let try_layout = |l: Layout| {
        ConfigStore::new(Fake::<4, 1024>::erased(cap), l)
            .err()
            .map(|e| e == StoreError::Layout)
    };
    assert_eq!(try_layout(good), None);
    let bad = [
        Layout {
            slot_a: good.slot_a + 4,
            ..good
        },
        Layout {
            slot_b: good.slot_b + 512,
            ..good
        },
        Layout {
            slot_size: good.slot_size + 4,
            ..good
        },
        // Overlapping.
        Layout {
            slot_b: good.slot_a + 1024,
            ..good
        },
        // Beyond the flash.
        Layout {
            slot_b: cap as u32,
            ..good
        },
        Layout {
            slot_b: u32::MAX - 1023,
            ..good
        },
        // Too small for a 2 KiB record plus the header.
        Layout {
            slot_size: 2048,
            ..good
        },
        Layout {
            slot_size: 0,
            ..good
        },
    ];
    for l in bad {
        assert_eq!(try_layout(l), Some(true), "{l:?}");
    }
}

#[test]
fn too_long_records_and_short_buffers_are_refused_and_touch_nothing() {
    let (_, cap) = layout::<1024>();
    let mut s = store::<4, 1024>(vec![0xFF; cap], None, 1);
    s.save(b"kept").expect("save");
    let ops = s.flash.ops;
    assert_eq!(s.save(&[0; MAX_RECORD + 1]), Err(StoreError::TooLong));
    assert_eq!(s.flash.ops, ops, "a refused save wrote");
    let mut short = [0u8; 3];
    assert_eq!(s.load(&mut short), Err(StoreError::BufferTooSmall));
    let mut exact = [0u8; 4];
    assert_eq!(s.load(&mut exact), Ok(Some(&b"kept"[..])));
    s.save(&[0x5A; MAX_RECORD]).expect("the longest record");
    assert_eq!(loaded(&mut s), Some(vec![0x5A; MAX_RECORD]));
}

#[test]
fn a_flash_that_fails_reports_flash_and_the_trait_object_works() {
    let (_, cap) = layout::<1024>();
    let mut s = store::<4, 1024>(vec![0xFF; cap], None, 1);
    let dyn_store: &mut dyn ConfigStorage = &mut s;
    dyn_store.save(b"via the trait").expect("save");
    let mut buf = [0u8; 32];
    assert_eq!(dyn_store.load(&mut buf), Ok(Some(13)));
    assert_eq!(&buf[..13], b"via the trait");
    s.flash.dead = true;
    assert_eq!(s.save(b"x"), Err(StoreError::Flash));
    assert_eq!(s.load(&mut buf), Err(StoreError::Flash));
    s.flash.dead = false;
    ConfigStorage::erase(&mut s).expect("erase");
    assert_eq!(ConfigStorage::load(&mut s, &mut buf), Ok(None));
    let mut none = NoStorage;
    assert_eq!(none.load(&mut buf), Ok(None));
    assert_eq!(none.save(b"x"), Err(StoreError::Unavailable));
    let msg = std::format!("{}", StoreError::TooLong);
    assert!(msg.contains("2048") && !msg.contains('\n'), "{msg}");
}
