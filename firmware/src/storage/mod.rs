//! Persistent device configuration: one opaque record (at most [`MAX_RECORD`] bytes,
//! the controller's postcard encoding; this module never looks inside) kept in NOR
//! flash so that **a power cut at any point of a save leaves either the old or the new
//! record, never a mix and never nothing**, and a stored copy whose bits flipped is
//! caught (CRC-32C) and the previous copy used instead.
//!
//! # Design: an A/B pair of slots with sequence numbers
//!
//! Two slots, each a whole number of erase sectors. Each slot holds at most one
//! record:
//!
//! ```text
//!  slot + 0                  slot + H (H = 20 rounded up to WRITE_SIZE)
//!  ┌───────────────────────┐ ┌──────────────────────────────────────┬──────────┐
//!  │ header (written LAST) │ │ payload (written FIRST), `len` bytes │ 0xFF pad │ (to WRITE_SIZE)
//!  └───────────────────────┘ └──────────────────────────────────────┴──────────┘
//!  header, little-endian: magic u32 "CHCF" | format version u16 | 0 u16 |
//!                         len u32 | sequence u32 | CRC-32C u32 over the
//!                         16 bytes before it and the payload
//! ```
//!
//! - **Boot** ([`ConfigStore::new`], [`ConfigStore::load`]) reads both slots and takes
//!   the valid one (magic, version, `len` ≤ [`MAX_RECORD`], CRC) with the newest
//!   sequence number, compared wrapping (`a` is newer than `b` when
//!   `a.wrapping_sub(b)` is in `1..2³¹`), so the counter may roll over.
//! - **Save** ([`ConfigStore::save`]) re-reads both slots, then writes the slot that
//!   does NOT hold the newest valid record: erase it (only the sectors the record
//!   needs), write the payload, write the header (sequence = newest + 1) last, and
//!   read both back to check them.
//!
//! Why a cut leaves old or new: until the last word of the header is programmed, the
//! target slot is either partly erased (garbage: bad magic or bad CRC), erased (bad
//! magic), or has a payload under an erased or half-written header (bad magic or bad
//! CRC), so it is invalid and boot takes the other slot, untouched, which holds the
//! old record. Once the header is complete the new record is valid and newer. A
//! half-written header could pass by chance only if the CRC-32C of a mix happened to
//! match: odds 2⁻³². A save never touches the slot of the newest valid record, so
//! there is always one intact copy; a slot whose copy is corrupt (bits flipped, a
//! torn write) is simply the one the next save overwrites.
//!
//! A factory reset ([`ConfigStore::erase`]) erases the older slot first and the newest
//! last: a cut in between leaves the newest record (as if no reset had happened),
//! never a roll-back to the older one.
//!
//! # Why not `sequential-storage`
//!
//! `sequential-storage` (a key-value map or queue over a ring of flash pages, with
//! wear levelling and power-fail safety) is the right tool for many small, often
//! updated items. Here there is one record of ≤ 2 KiB written rarely (an operator
//! saves a configuration; the F4 sectors endure ≥ 10 000 erases, so 20 000 saves),
//! and the guarantee must be easy to prove: two slots, one write order, one rule
//! at boot, a few hundred lines that the torn-write tests in `tests.rs` cover at every
//! operation of a save. `sequential-storage`'s API is async
//! (`embedded-storage-async`), so the polled loop would need a blocking adaptor and an
//! executor shim, and its page bookkeeping (partial-page states, item headers, cache)
//! is far more than this needs: more to trust for no gain.
//!
//! # Flash requirements
//!
//! Generic over [`embedded_storage::nor_flash::NorFlash`]: `WRITE_SIZE` and
//! `READ_SIZE` at most 64 and dividing `ERASE_SIZE`. Every word is programmed at most
//! once between erases (the payload's tail and the header are padded with `0xFF` to
//! `WRITE_SIZE`). The store is heap-free; its buffers (two of 64 bytes) are on the
//! stack.
//!
//! # Backends
//!
//! - `file::FileFlash` (feature `sim`): a file on the host, written through at every
//!   operation.
//! - `semihosting::SemihostingFlash` (feature `qemu`): a host file through ARM
//!   semihosting, so persistence survives a restart of QEMU.
//! - `stm32f4::Stm32f4Flash` (feature `nucleo-f446re`): the STM32F446RE's sectors 6
//!   and 7 (see `board::nucleo_f446re::nucleo_store`).

use crc::{Crc, CRC_32_ISCSI};
use embedded_storage::nor_flash::NorFlash;

use crate::hardware::ConfigStorage;

pub mod emulated;
#[cfg(feature = "sim")]
pub mod file;
#[cfg(all(feature = "qemu", target_arch = "arm"))]
pub mod semihosting;
#[cfg(all(feature = "nucleo-f446re", target_arch = "arm"))]
pub mod stm32f4;
#[cfg(test)]
mod tests;

/// The longest record a store keeps (bytes).
pub const MAX_RECORD: usize = 2048;
/// The header's magic number, "CHCF" in flash order.
pub const MAGIC: u32 = u32::from_le_bytes(*b"CHCF");
/// The slot format's version.
pub const FORMAT_VERSION: u16 = 1;
/// Bytes of the header (before its padding to `WRITE_SIZE`).
pub const HEADER_LEN: usize = 20;
/// The largest `WRITE_SIZE` / `READ_SIZE` a flash may have.
pub const MAX_WORD: usize = 64;

const CRC: Crc<u32> = Crc::<u32>::new(&CRC_32_ISCSI);
/// Bytes of the header the CRC covers (all but the CRC itself).
const CRC_FIELDS: usize = 16;

/// Where the two slots lie: offsets in the flash (as its `NorFlash` numbers them) and
/// the size of each slot, all multiples of the flash's `ERASE_SIZE`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Offset of slot A.
    pub slot_a: u32,
    /// Offset of slot B.
    pub slot_b: u32,
    /// Bytes of each slot.
    pub slot_size: u32,
}

/// Why the store refused or failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StoreError {
    /// The flash driver refused or failed an operation (read, erase, write).
    Flash,
    /// The [`Layout`] does not fit the flash: a slot not erase-aligned, the slots
    /// overlapping or beyond the flash, a slot too small for a [`MAX_RECORD`]-byte
    /// record, or a flash word over [`MAX_WORD`] bytes.
    Layout,
    /// The record is longer than [`MAX_RECORD`].
    TooLong,
    /// The buffer given to `load` is shorter than the stored record.
    BufferTooSmall,
    /// A save read back something other than what it wrote (worn or failing flash).
    Verify,
    /// This board has no configuration storage.
    Unavailable,
}

impl core::fmt::Display for StoreError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Flash => "configuration flash: an erase, write or read failed; retry, or reset the device",
            Self::Layout => "configuration flash: the slot layout does not fit the flash (alignment, overlap, size); fix the board's layout",
            Self::TooLong => "configuration record longer than 2048 bytes; shorten the configuration",
            Self::BufferTooSmall => "configuration record longer than the buffer given to load; pass a 2048-byte buffer",
            Self::Verify => "configuration flash: read-back after a save did not match (failing flash); the previous record is still valid",
            Self::Unavailable => "this board has no configuration storage; the built-in configuration is used",
        })
    }
}

/// One of the two slots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Slot {
    A,
    B,
}

impl Slot {
    fn other(self) -> Self {
        match self {
            Self::A => Self::B,
            Self::B => Self::A,
        }
    }
}

/// A slot holding a valid record.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Found {
    slot: Slot,
    seq: u32,
    len: u32,
    crc: u32,
}

/// `a` is newer than `b`, wrapping.
fn newer(a: u32, b: u32) -> bool {
    let d = a.wrapping_sub(b);
    d != 0 && d < 1 << 31
}

fn round_up(n: usize, to: usize) -> usize {
    n.div_ceil(to) * to
}

/// The header's bytes.
fn encode_header(len: u32, seq: u32, payload: &[u8]) -> [u8; HEADER_LEN] {
    let mut h = [0u8; HEADER_LEN];
    let (fields, crc_out) = h.split_at_mut(CRC_FIELDS);
    let mut w = fields.chunks_exact_mut(4);
    for (dst, v) in w.by_ref().zip([
        MAGIC.to_le_bytes(),
        u32::from(FORMAT_VERSION).to_le_bytes(),
        len.to_le_bytes(),
        seq.to_le_bytes(),
    ]) {
        dst.copy_from_slice(&v);
    }
    let mut d = CRC.digest();
    d.update(fields);
    d.update(payload);
    crc_out.copy_from_slice(&d.finalize().to_le_bytes());
    h
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    let mut w = [0u8; 4];
    if let Some(s) = b.get(at..at + 4) {
        w.copy_from_slice(s);
    }
    u32::from_le_bytes(w)
}

/// A plausible header (magic, version, length): `(len, seq, crc)`; the CRC is not
/// checked here.
fn decode_header(h: &[u8; HEADER_LEN]) -> Option<(u32, u32, u32)> {
    let len = u32_at(h, 8);
    let ok = u32_at(h, 0) == MAGIC
        && u32_at(h, 4) == u32::from(FORMAT_VERSION)
        && len as usize <= MAX_RECORD;
    ok.then(|| (len, u32_at(h, 12), u32_at(h, 16)))
}

/// The configuration record in an A/B pair of flash slots (see the module docs).
pub struct ConfigStore<F> {
    flash: F,
    layout: Layout,
    /// The newest valid record at the last scan or save.
    newest: Option<Found>,
}

impl<F: NorFlash> ConfigStore<F> {
    /// Bytes of the header area (the header padded to `WRITE_SIZE`).
    const HEADER_AREA: usize = if F::WRITE_SIZE == 0 {
        HEADER_LEN
    } else {
        HEADER_LEN.div_ceil(F::WRITE_SIZE) * F::WRITE_SIZE
    };

    /// A store over `flash` with the slots of `layout`; reads both slots to find the
    /// newest valid record.
    ///
    /// # Errors
    /// [`StoreError::Layout`] if `layout` does not fit `flash` (see the variant);
    /// [`StoreError::Flash`] if reading the slots failed.
    pub fn new(flash: F, layout: Layout) -> Result<Self, StoreError> {
        Self::check(&flash, layout)?;
        let mut store = Self {
            flash,
            layout,
            newest: None,
        };
        store.scan()?;
        Ok(store)
    }

    fn check(flash: &F, l: Layout) -> Result<(), StoreError> {
        let (w, r, e) = (F::WRITE_SIZE, F::READ_SIZE, F::ERASE_SIZE);
        let words_ok = (1..=MAX_WORD).contains(&w)
            && (1..=MAX_WORD).contains(&r)
            && e > 0
            && e.is_multiple_of(w)
            && e.is_multiple_of(r);
        if !words_ok {
            return Err(StoreError::Layout);
        }
        let size = l.slot_size as usize;
        let aligned = size > 0
            && size.is_multiple_of(e)
            && (l.slot_a as usize).is_multiple_of(e)
            && (l.slot_b as usize).is_multiple_of(e);
        let end = |s: u32| (s as usize).checked_add(size);
        let (Some(end_a), Some(end_b)) = (end(l.slot_a), end(l.slot_b)) else {
            return Err(StoreError::Layout);
        };
        let disjoint = end_a <= l.slot_b as usize || end_b <= l.slot_a as usize;
        let inside = end_a <= flash.capacity() && end_b <= flash.capacity();
        let fits = Self::HEADER_AREA + round_up(MAX_RECORD, w) <= size;
        if aligned && disjoint && inside && fits {
            Ok(())
        } else {
            Err(StoreError::Layout)
        }
    }

    /// Gives the flash back.
    pub fn release(self) -> F {
        self.flash
    }

    /// The layout the store was made with.
    #[must_use]
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The sequence number of the newest valid record (at the last `new`, `load`,
    /// `save` or `erase`), `None` when there is none.
    #[must_use]
    pub fn sequence(&self) -> Option<u32> {
        self.newest.map(|f| f.seq)
    }

    /// Copies the newest valid record into `buf`; the record (a prefix of `buf`), or
    /// `None` when neither slot holds a valid record (never written, erased, or both
    /// copies corrupt).
    ///
    /// # Errors
    /// [`StoreError::BufferTooSmall`] if the record is longer than `buf` (a
    /// [`MAX_RECORD`]-byte buffer always fits); [`StoreError::Flash`] if a read failed.
    pub fn load<'b>(&mut self, buf: &'b mut [u8]) -> Result<Option<&'b [u8]>, StoreError> {
        let (first, second) = self.scan()?;
        for found in [first, second].into_iter().flatten() {
            let len = found.len as usize;
            let Some(out) = buf.get_mut(..len) else {
                return Err(StoreError::BufferTooSmall);
            };
            self.read_exact(self.payload_offset(found.slot), out)?;
            // Checked again on the copy: the bytes handed out are the ones checked.
            let header = encode_header(found.len, found.seq, out);
            if u32_at(&header, CRC_FIELDS) == found.crc {
                self.newest = Some(found);
                return Ok(buf.get(..len));
            }
        }
        self.newest = None;
        Ok(None)
    }

    /// Saves `record` as the new newest record (see the module docs for the order of
    /// operations and why a power cut leaves the old or the new record).
    ///
    /// # Errors
    /// [`StoreError::TooLong`] (nothing is touched); [`StoreError::Flash`] if an
    /// operation failed and [`StoreError::Verify`] if the read-back differed — in both
    /// cases the previous record is still the newest valid one.
    pub fn save(&mut self, record: &[u8]) -> Result<(), StoreError> {
        if record.len() > MAX_RECORD {
            return Err(StoreError::TooLong);
        }
        let (newest, _) = self.scan()?;
        let (slot, seq) = match newest {
            Some(f) => (f.slot.other(), f.seq.wrapping_add(1)),
            None => (Slot::A, 1),
        };
        self.write_record(slot, seq, record)?;
        let (after, _) = self.scan()?;
        let want = encode_header(record.len() as u32, seq, record);
        match after {
            Some(f) if f.slot == slot && f.seq == seq && f.crc == u32_at(&want, CRC_FIELDS) => {
                Ok(())
            }
            _ => Err(StoreError::Verify),
        }
    }

    /// Factory reset: erases both slots, the one without the newest record first, so
    /// that a cut in between leaves the newest record, never the older one. No valid
    /// record after it.
    ///
    /// # Errors
    /// [`StoreError::Flash`] if an erase failed.
    pub fn erase(&mut self) -> Result<(), StoreError> {
        let (newest, _) = self.scan()?;
        let last = newest.map_or(Slot::B, |f| f.slot);
        for slot in [last.other(), last] {
            let from = self.slot_offset(slot);
            self.flash
                .erase(from, from + self.layout.slot_size)
                .map_err(|_| StoreError::Flash)?;
        }
        self.newest = None;
        Ok(())
    }

    fn slot_offset(&self, slot: Slot) -> u32 {
        match slot {
            Slot::A => self.layout.slot_a,
            Slot::B => self.layout.slot_b,
        }
    }

    fn payload_offset(&self, slot: Slot) -> u32 {
        self.slot_offset(slot) + Self::HEADER_AREA as u32
    }

    /// Erases what `record` needs of `slot`, writes the payload, then the header.
    fn write_record(&mut self, slot: Slot, seq: u32, record: &[u8]) -> Result<(), StoreError> {
        let w = F::WRITE_SIZE;
        let base = self.slot_offset(slot);
        let used = Self::HEADER_AREA + round_up(record.len(), w);
        let span = round_up(used.max(1), F::ERASE_SIZE) as u32;
        let flash_err = |_| StoreError::Flash;
        self.flash.erase(base, base + span).map_err(flash_err)?;
        // The payload: its whole words straight from `record`, the tail word padded.
        let whole = record.len() - record.len() % w;
        let (body, tail) = record.split_at(whole);
        let payload = self.payload_offset(slot);
        if !body.is_empty() {
            self.flash.write(payload, body).map_err(flash_err)?;
        }
        if !tail.is_empty() {
            let mut word = [0xFF; MAX_WORD];
            let word = word.get_mut(..w).ok_or(StoreError::Layout)?;
            word.get_mut(..tail.len())
                .ok_or(StoreError::Layout)?
                .copy_from_slice(tail);
            self.flash
                .write(payload + whole as u32, word)
                .map_err(flash_err)?;
        }
        // The header last: from here on the record is valid.
        let mut area = [0xFF; MAX_WORD];
        let area = area
            .get_mut(..Self::HEADER_AREA)
            .ok_or(StoreError::Layout)?;
        let header = encode_header(record.len() as u32, seq, record);
        area.get_mut(..HEADER_LEN)
            .ok_or(StoreError::Layout)?
            .copy_from_slice(&header);
        self.flash.write(base, area).map_err(flash_err)
    }

    /// Both slots checked; the valid ones, newest first. Updates [`Self::sequence`].
    fn scan(&mut self) -> Result<(Option<Found>, Option<Found>), StoreError> {
        let a = self.check_slot(Slot::A)?;
        let b = self.check_slot(Slot::B)?;
        let ordered = match (a, b) {
            (Some(a), Some(b)) if newer(b.seq, a.seq) => (Some(b), Some(a)),
            (Some(a), b) => (Some(a), b),
            (None, b) => (b, None),
        };
        self.newest = ordered.0;
        Ok(ordered)
    }

    /// The record of `slot` if it is valid (header plausible, CRC over the flash's
    /// bytes right).
    fn check_slot(&mut self, slot: Slot) -> Result<Option<Found>, StoreError> {
        let mut h = [0u8; HEADER_LEN];
        self.read_exact(self.slot_offset(slot), &mut h)?;
        let Some((len, seq, crc)) = decode_header(&h) else {
            return Ok(None);
        };
        let mut d = CRC.digest();
        d.update(h.get(..CRC_FIELDS).unwrap_or(&[]));
        let mut chunk = [0u8; MAX_WORD];
        let mut at = self.payload_offset(slot);
        let mut left = len as usize;
        while left > 0 {
            let n = left.min(MAX_WORD);
            let part = chunk.get_mut(..n).ok_or(StoreError::Layout)?;
            self.read_exact(at, part)?;
            d.update(part);
            at += n as u32;
            left -= n;
        }
        Ok((d.finalize() == crc).then_some(Found {
            slot,
            seq,
            len,
            crc,
        }))
    }

    /// Reads `out.len()` bytes at `offset`, any alignment, through `READ_SIZE`-aligned
    /// reads.
    fn read_exact(&mut self, offset: u32, out: &mut [u8]) -> Result<(), StoreError> {
        let r = F::READ_SIZE;
        let mut scratch = [0u8; MAX_WORD];
        let chunk = (MAX_WORD / r) * r;
        let mut done = 0;
        while done < out.len() {
            let at = offset as usize + done;
            let start = at - at % r;
            let skip = at - start;
            let n = round_up(skip + (out.len() - done), r).min(chunk);
            let buf = scratch.get_mut(..n).ok_or(StoreError::Layout)?;
            self.flash
                .read(start as u32, buf)
                .map_err(|_| StoreError::Flash)?;
            let take = (n - skip).min(out.len() - done);
            out.get_mut(done..done + take)
                .ok_or(StoreError::Layout)?
                .copy_from_slice(buf.get(skip..skip + take).ok_or(StoreError::Layout)?);
            done += take;
        }
        Ok(())
    }
}

impl<F: NorFlash> ConfigStorage for ConfigStore<F> {
    fn load(&mut self, buf: &mut [u8]) -> Result<Option<usize>, StoreError> {
        ConfigStore::load(self, buf).map(|r| r.map(<[u8]>::len))
    }
    fn save(&mut self, record: &[u8]) -> Result<(), StoreError> {
        ConfigStore::save(self, record)
    }
    fn erase(&mut self) -> Result<(), StoreError> {
        ConfigStore::erase(self)
    }
}

/// No configuration storage (a board without it, or a QEMU run without a flash file):
/// nothing is ever loaded, a save is refused with [`StoreError::Unavailable`], an
/// erase succeeds (there is no record after it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoStorage;

impl ConfigStorage for NoStorage {
    fn load(&mut self, _: &mut [u8]) -> Result<Option<usize>, StoreError> {
        Ok(None)
    }
    fn save(&mut self, _: &[u8]) -> Result<(), StoreError> {
        Err(StoreError::Unavailable)
    }
    fn erase(&mut self) -> Result<(), StoreError> {
        Ok(())
    }
}
