//! NOR flash emulated over a byte medium that can be read and written at any offset (a
//! host file, through `std` or ARM semihosting): erase fills with `0xFF`, a write
//! stores `old & new` (it can only clear bits, as real NOR does). Each operation goes
//! straight to the medium, nothing is buffered, so whatever completed before the
//! process died (SIGKILL, QEMU killed) is in the file.
//!
//! [`EmulatedNor`] holds the NOR semantics, bounds and alignment checks once; the
//! backends (`super::file`, `super::semihosting`) only move bytes.

use embedded_storage::nor_flash::{
    check_erase, check_read, check_write, ErrorType, NorFlash, NorFlashError, NorFlashErrorKind,
    ReadNorFlash,
};

use super::Layout;

/// Write granularity of the emulated flash (bytes): 4, so the store's padding to
/// `WRITE_SIZE` is exercised on the host and under QEMU (the F4's is 1).
pub const WRITE_SIZE: usize = 4;
/// Erase granularity of the emulated flash (bytes).
pub const ERASE_SIZE: usize = 4096;
/// Size of the emulated flash (bytes): two one-sector slots.
pub const CAPACITY: usize = 2 * ERASE_SIZE;
/// The slots in the emulated flash: A at 0, B at 4096, 4096 bytes each.
pub const LAYOUT: Layout = Layout {
    slot_a: 0,
    slot_b: ERASE_SIZE as u32,
    slot_size: ERASE_SIZE as u32,
};

/// Bytes moved per medium call.
const CHUNK: usize = 256;

/// Byte storage at arbitrary offsets, what [`EmulatedNor`] runs on.
pub trait Medium {
    /// The medium's error.
    type Error: core::fmt::Debug;
    /// Reads `buf.len()` bytes at `offset` (all of them, or an error).
    ///
    /// # Errors
    /// The medium failed or was short.
    fn read_at(&mut self, offset: u32, buf: &mut [u8]) -> Result<(), Self::Error>;
    /// Writes all of `bytes` at `offset`, through to the medium.
    ///
    /// # Errors
    /// The medium failed or was short.
    fn write_at(&mut self, offset: u32, bytes: &[u8]) -> Result<(), Self::Error>;
}

/// An error of [`EmulatedNor`].
#[derive(Debug)]
pub enum EmulatedError<E> {
    /// An offset or length not aligned to the flash's sizes.
    NotAligned,
    /// Beyond the capacity.
    OutOfBounds,
    /// The medium failed.
    Medium(E),
}

impl<E: core::fmt::Debug> NorFlashError for EmulatedError<E> {
    fn kind(&self) -> NorFlashErrorKind {
        match self {
            Self::NotAligned => NorFlashErrorKind::NotAligned,
            Self::OutOfBounds => NorFlashErrorKind::OutOfBounds,
            Self::Medium(_) => NorFlashErrorKind::Other,
        }
    }
}

impl<E> From<NorFlashErrorKind> for EmulatedError<E> {
    fn from(k: NorFlashErrorKind) -> Self {
        match k {
            NorFlashErrorKind::NotAligned => Self::NotAligned,
            _ => Self::OutOfBounds,
        }
    }
}

/// NOR flash over a [`Medium`] of [`CAPACITY`] bytes (see the module docs).
pub struct EmulatedNor<M> {
    medium: M,
}

impl<M: Medium> EmulatedNor<M> {
    /// The flash over `medium`, which must already be [`CAPACITY`] bytes long (the
    /// backends' `open` makes it so).
    pub fn new(medium: M) -> Self {
        Self { medium }
    }

    /// The medium back.
    pub fn into_inner(self) -> M {
        self.medium
    }
}

impl<M: Medium> ErrorType for EmulatedNor<M> {
    type Error = EmulatedError<M::Error>;
}

impl<M: Medium> ReadNorFlash for EmulatedNor<M> {
    const READ_SIZE: usize = 1;

    fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), Self::Error> {
        check_read(self, offset, bytes.len())?;
        self.medium
            .read_at(offset, bytes)
            .map_err(EmulatedError::Medium)
    }

    fn capacity(&self) -> usize {
        CAPACITY
    }
}

impl<M: Medium> NorFlash for EmulatedNor<M> {
    const WRITE_SIZE: usize = WRITE_SIZE;
    const ERASE_SIZE: usize = ERASE_SIZE;

    fn erase(&mut self, from: u32, to: u32) -> Result<(), Self::Error> {
        check_erase(self, from, to)?;
        let ones = [0xFF; CHUNK];
        let mut at = from;
        while at < to {
            let n = (to - at).min(CHUNK as u32);
            let part = ones.get(..n as usize).unwrap_or(&[]);
            self.medium
                .write_at(at, part)
                .map_err(EmulatedError::Medium)?;
            at += n;
        }
        Ok(())
    }

    fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), Self::Error> {
        check_write(self, offset, bytes.len())?;
        let mut old = [0u8; CHUNK];
        let mut at = offset;
        for new in bytes.chunks(CHUNK) {
            let cur = old.get_mut(..new.len()).unwrap_or(&mut []);
            self.medium
                .read_at(at, cur)
                .map_err(EmulatedError::Medium)?;
            for (o, n) in cur.iter_mut().zip(new) {
                *o &= *n;
            }
            self.medium
                .write_at(at, cur)
                .map_err(EmulatedError::Medium)?;
            at += new.len() as u32;
        }
        Ok(())
    }
}

/// Fills `[from, CAPACITY)` of `medium` with `0xFF` (a new or short backing file).
///
/// # Errors
/// The medium failed.
pub fn fill_erased<M: Medium>(medium: &mut M, from: u32) -> Result<(), M::Error> {
    let ones = [0xFF; CHUNK];
    let mut at = from;
    while (at as usize) < CAPACITY {
        let n = (CAPACITY - at as usize).min(CHUNK);
        medium.write_at(at, ones.get(..n).unwrap_or(&[]))?;
        at += n as u32;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::storage::ConfigStore;
    use std::vec;
    use std::vec::Vec;

    /// A medium in RAM that counts its calls.
    struct Ram {
        bytes: Vec<u8>,
        calls: usize,
    }

    impl Medium for Ram {
        type Error = ();
        fn read_at(&mut self, offset: u32, buf: &mut [u8]) -> Result<(), ()> {
            let o = offset as usize;
            buf.copy_from_slice(self.bytes.get(o..o + buf.len()).ok_or(())?);
            Ok(())
        }
        fn write_at(&mut self, offset: u32, bytes: &[u8]) -> Result<(), ()> {
            self.calls += 1;
            let o = offset as usize;
            self.bytes
                .get_mut(o..o + bytes.len())
                .ok_or(())?
                .copy_from_slice(bytes);
            Ok(())
        }
    }

    fn ram() -> EmulatedNor<Ram> {
        let mut r = Ram {
            bytes: Vec::new(),
            calls: 0,
        };
        r.bytes.resize(CAPACITY, 0);
        fill_erased(&mut r, 0).expect("ram");
        r.calls = 0;
        EmulatedNor::new(r)
    }

    #[test]
    fn a_write_only_clears_bits_and_an_erase_sets_them_all() {
        let mut f = ram();
        f.write(4, &[0b1010_1010, 0x0F, 0xFF, 0x00]).expect("write");
        f.write(4, &[0b1100_1100, 0xF0, 0x3C, 0xFF]).expect("write");
        let mut b = [0u8; 8];
        f.read(0, &mut b).expect("read");
        assert_eq!(b, [0xFF, 0xFF, 0xFF, 0xFF, 0b1000_1000, 0x00, 0x3C, 0x00]);
        f.erase(0, ERASE_SIZE as u32).expect("erase");
        f.read(0, &mut b).expect("read");
        assert_eq!(b, [0xFF; 8]);
        // The other sector is untouched by an erase of the first.
        f.write(ERASE_SIZE as u32, &[1, 2, 3, 4]).expect("write");
        f.erase(0, ERASE_SIZE as u32).expect("erase");
        f.read(ERASE_SIZE as u32, &mut b[..4]).expect("read");
        assert_eq!(b[..4], [1, 2, 3, 4]);
    }

    #[test]
    fn misaligned_or_out_of_range_operations_are_refused_untouched() {
        let mut f = ram();
        assert!(matches!(
            f.write(2, &[0; 4]),
            Err(EmulatedError::NotAligned)
        ));
        assert!(matches!(
            f.write(0, &[0; 3]),
            Err(EmulatedError::NotAligned)
        ));
        assert!(matches!(f.erase(100, 4096), Err(EmulatedError::NotAligned)));
        assert!(matches!(
            f.erase(0, 3 * ERASE_SIZE as u32),
            Err(EmulatedError::OutOfBounds)
        ));
        assert!(matches!(
            f.write(CAPACITY as u32, &[0; 4]),
            Err(EmulatedError::OutOfBounds)
        ));
        let mut b = [0u8; 2];
        assert!(matches!(
            f.read(CAPACITY as u32 - 1, &mut b),
            Err(EmulatedError::OutOfBounds)
        ));
        let m = f.into_inner();
        assert_eq!(m.calls, 0, "a refused operation wrote to the medium");
        assert!(m.bytes.iter().all(|b| *b == 0xFF));
    }

    #[test]
    fn a_store_over_the_emulated_layout_round_trips_and_spans_chunks() {
        let mut store = ConfigStore::new(ram(), LAYOUT).expect("layout fits");
        // 2047 bytes: not a multiple of WRITE_SIZE, several CHUNKs.
        let rec: Vec<u8> = (0..2047u32).map(|i| (i * 7 + 3) as u8).collect();
        store.save(&rec).expect("save");
        store.save(b"second").expect("save");
        let mut buf = vec![0u8; 2048];
        assert_eq!(store.load(&mut buf).expect("load"), Some(&b"second"[..]));
        let flash = store.release();
        let m = flash.into_inner();
        // Slot A holds the long record after its 20-byte header, padded with 0xFF.
        assert_eq!(&m.bytes[20..20 + 2047], &rec[..]);
        assert_eq!(m.bytes[20 + 2047], 0xFF);
        assert_eq!(&m.bytes[ERASE_SIZE + 20..ERASE_SIZE + 26], b"second");
    }
}
