//! The STM32F4's own flash as the store's `NorFlash`: [`Stm32f4Flash`] owns the
//! `FLASH` peripheral, keeps it locked, and unlocks it through the HAL
//! (`FlashExt::unlocked`, whose `UnlockedFlash` erases and programs and locks again
//! when dropped) for each erase or write only.
//!
//! After every erase or write it flushes the flash interface's instruction and data
//! caches (the ART accelerator; `stm32f4xx-hal`'s clock set-up switches them on), as
//! ST's own HAL does after an erase: the data cache may still hold lines of the
//! sector as they were before, and the store reads the slots back right after a save.
//!
//! Erasing a 128 KiB sector takes about 1–2 s, and up to about 4 s in the worst case at
//! the x8 program/erase parallelism the HAL uses (not measured here), and the F446 has
//! a single bank: while it erases, every fetch from
//! flash — code, the vector table, so every interrupt — stalls the core. See
//! `board::nucleo_f446re::nucleo_store` for what that asks of the caller.

use embedded_storage::nor_flash::{
    check_erase, check_read, check_write, ErrorType, NorFlash, NorFlashError, NorFlashErrorKind,
    ReadNorFlash,
};
use stm32f4xx_hal::flash::{self, FlashExt};
use stm32f4xx_hal::pac::FLASH;

/// An error of [`Stm32f4Flash`].
#[derive(Clone, Copy, Debug)]
pub enum Stm32f4FlashError {
    /// Misaligned or out of range (refused before touching the flash).
    Range(NorFlashErrorKind),
    /// The flash controller reported an error.
    Controller(flash::Error),
}

impl NorFlashError for Stm32f4FlashError {
    fn kind(&self) -> NorFlashErrorKind {
        match self {
            Self::Range(k) => *k,
            Self::Controller(e) => e.kind(),
        }
    }
}

/// The MCU's flash, offsets from its base (`0x0800_0000`); `WRITE_SIZE` 1 and
/// `ERASE_SIZE` 128 KiB as the HAL's `UnlockedFlash` (sectors 5 to 7 of the F446).
pub struct Stm32f4Flash {
    flash: FLASH,
}

impl Stm32f4Flash {
    /// The flash, locked.
    #[must_use]
    pub fn new(flash: FLASH) -> Self {
        Self { flash }
    }

    /// Flushes the instruction and data caches of the flash interface, each only if
    /// it is on (a cache is reset while it is off), as ST's `FLASH_FlushCaches`.
    fn flush_caches(&mut self) {
        let acr = self.flash.acr();
        if acr.read().icen().bit_is_set() {
            acr.modify(|_, w| w.icen().clear_bit());
            acr.modify(|_, w| w.icrst().set_bit());
            acr.modify(|_, w| w.icrst().clear_bit());
            acr.modify(|_, w| w.icen().set_bit());
        }
        if acr.read().dcen().bit_is_set() {
            acr.modify(|_, w| w.dcen().clear_bit());
            acr.modify(|_, w| w.dcrst().set_bit());
            acr.modify(|_, w| w.dcrst().clear_bit());
            acr.modify(|_, w| w.dcen().set_bit());
        }
    }
}

impl ErrorType for Stm32f4Flash {
    type Error = Stm32f4FlashError;
}

impl ReadNorFlash for Stm32f4Flash {
    const READ_SIZE: usize = 1;

    fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), Self::Error> {
        check_read(self, offset, bytes.len()).map_err(Stm32f4FlashError::Range)?;
        let o = offset as usize;
        let src = FlashExt::read(&self.flash)
            .get(o..o + bytes.len())
            .ok_or(Stm32f4FlashError::Range(NorFlashErrorKind::OutOfBounds))?;
        bytes.copy_from_slice(src);
        Ok(())
    }

    fn capacity(&self) -> usize {
        FlashExt::len(&self.flash)
    }
}

impl NorFlash for Stm32f4Flash {
    const WRITE_SIZE: usize = 1;
    const ERASE_SIZE: usize = 128 * 1024;

    fn erase(&mut self, from: u32, to: u32) -> Result<(), Self::Error> {
        check_erase(self, from, to).map_err(Stm32f4FlashError::Range)?;
        let r = NorFlash::erase(&mut self.flash.unlocked(), from, to);
        self.flush_caches();
        r.map_err(Stm32f4FlashError::Controller)
    }

    fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), Self::Error> {
        check_write(self, offset, bytes.len()).map_err(Stm32f4FlashError::Range)?;
        let r = NorFlash::write(&mut self.flash.unlocked(), offset, bytes);
        self.flush_caches();
        r.map_err(Stm32f4FlashError::Controller)
    }
}
