//! The STM32F4's own flash as the store's `NorFlash`: [`Stm32f4Flash`] owns the HAL's
//! [`LockedFlash`] and unlocks it for each erase or write only (the HAL's
//! `UnlockedFlash` borrows it and locks again when dropped), so the flash is locked
//! whenever the store is not writing.
//!
//! Erasing a 128 KiB sector takes about 1–2 s (RM0390: 1 s typical, 2 s max at x8
//! parallelism), and the F446 has a single bank: while it erases, every fetch from
//! flash — code, the vector table, so every interrupt — stalls the core. See
//! `board::nucleo_f446re::nucleo_store` for what that asks of the caller.

use embedded_storage::nor_flash::{
    check_erase, check_read, check_write, ErrorType, NorFlash, NorFlashError, NorFlashErrorKind,
    ReadNorFlash,
};
use stm32f4xx_hal::flash::{self, FlashExt, LockedFlash};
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
    flash: LockedFlash,
}

impl Stm32f4Flash {
    /// The flash, locked.
    #[must_use]
    pub fn new(flash: FLASH) -> Self {
        Self {
            flash: LockedFlash::new(flash),
        }
    }
}

impl ErrorType for Stm32f4Flash {
    type Error = Stm32f4FlashError;
}

impl ReadNorFlash for Stm32f4Flash {
    const READ_SIZE: usize = 1;

    fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), Self::Error> {
        // Checked here: the HAL's read slices the flash and would panic out of range.
        check_read(self, offset, bytes.len()).map_err(Stm32f4FlashError::Range)?;
        ReadNorFlash::read(&mut self.flash, offset, bytes).map_err(Stm32f4FlashError::Controller)
    }

    fn capacity(&self) -> usize {
        ReadNorFlash::capacity(&self.flash)
    }
}

impl NorFlash for Stm32f4Flash {
    const WRITE_SIZE: usize = 1;
    const ERASE_SIZE: usize = 128 * 1024;

    fn erase(&mut self, from: u32, to: u32) -> Result<(), Self::Error> {
        check_erase(self, from, to).map_err(Stm32f4FlashError::Range)?;
        let mut unlocked = self.flash.unlocked();
        NorFlash::erase(&mut unlocked, from, to).map_err(Stm32f4FlashError::Controller)
    }

    fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), Self::Error> {
        check_write(self, offset, bytes.len()).map_err(Stm32f4FlashError::Range)?;
        let mut unlocked = self.flash.unlocked();
        NorFlash::write(&mut unlocked, offset, bytes).map_err(Stm32f4FlashError::Controller)
    }
}
