//! The QEMU image's configuration flash: [`SemihostingFlash`], NOR flash over the host
//! file `chasles-flash.bin` in QEMU's working directory, through ARM semihosting
//! (`-semihosting-config enable=on,target=native`), so a record saved by one QEMU run
//! is there for the next.
//!
//! Semihosting has no environment, so the name is fixed ([`FILE_NAME`]) and the file
//! is opened `"r+b"`: **if it does not exist there is no storage** ([`open`] gives
//! `None`) and the image runs on its built-in configuration, as it does without this
//! module. An empty file is filled with `0xFF` (an erased flash of
//! [`CAPACITY`] bytes); a file of another size is not
//! used. Each erase and write goes to the host file at once (`SYS_SEEK` + `SYS_WRITE`),
//! so killing QEMU keeps every completed operation.
//!
//! [`open`]: SemihostingFlash::open

use cortex_m_semihosting::{nr, syscall};

use super::emulated::{self, EmulatedNor, Medium, CAPACITY};

/// The flash file, relative to QEMU's working directory.
pub const FILE_NAME: &str = "chasles-flash.bin";
/// The same, NUL-terminated, for `SYS_OPEN`.
const FILE_NAME_C: &[u8] = b"chasles-flash.bin\0";

/// A host file opened through semihosting (its handle).
pub struct HostFile {
    handle: usize,
}

/// A semihosting call that failed (the call's number).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SemihostingError(pub usize);

impl HostFile {
    fn seek(&mut self, offset: u32) -> Result<(), SemihostingError> {
        // SAFETY: SYS_SEEK takes the handle and an absolute position by value.
        let r = unsafe { syscall!(SEEK, self.handle, offset as usize) };
        if r == 0 {
            Ok(())
        } else {
            Err(SemihostingError(nr::SEEK))
        }
    }

    fn len(&mut self) -> Result<usize, SemihostingError> {
        // SAFETY: SYS_FLEN takes the handle by value.
        let r = unsafe { syscall!(FLEN, self.handle) };
        // -1 on error.
        if r == usize::MAX {
            Err(SemihostingError(nr::FLEN))
        } else {
            Ok(r)
        }
    }
}

impl Medium for HostFile {
    type Error = SemihostingError;

    fn read_at(&mut self, offset: u32, buf: &mut [u8]) -> Result<(), SemihostingError> {
        self.seek(offset)?;
        // SAFETY: SYS_READ writes at most `buf.len()` bytes to `buf`, which is valid
        // and exclusively borrowed for the call.
        let left = unsafe { syscall!(READ, self.handle, buf.as_mut_ptr(), buf.len()) };
        // The number of bytes NOT read: 0 when all were.
        if left == 0 {
            Ok(())
        } else {
            Err(SemihostingError(nr::READ))
        }
    }

    fn write_at(&mut self, offset: u32, bytes: &[u8]) -> Result<(), SemihostingError> {
        self.seek(offset)?;
        // SAFETY: SYS_WRITE reads `bytes.len()` bytes from `bytes`, valid for the call.
        let left = unsafe { syscall!(WRITE, self.handle, bytes.as_ptr(), bytes.len()) };
        if left == 0 {
            Ok(())
        } else {
            Err(SemihostingError(nr::WRITE))
        }
    }
}

impl Drop for HostFile {
    fn drop(&mut self) {
        // SAFETY: SYS_CLOSE takes the handle by value; it is not used after this.
        let _ = unsafe { syscall!(CLOSE, self.handle) };
    }
}

/// NOR flash in the host file [`FILE_NAME`] (see the module docs).
pub type SemihostingFlash = EmulatedNor<HostFile>;

impl EmulatedNor<HostFile> {
    /// Opens [`FILE_NAME`] in QEMU's working directory; `None` when it does not exist
    /// (no storage), has a size other than 0 or [`CAPACITY`], or cannot be filled.
    /// Semihosting must be on (it is in every QEMU run of the image).
    #[must_use]
    pub fn open() -> Option<Self> {
        let name = FILE_NAME_C;
        // SAFETY: SYS_OPEN reads the NUL-terminated name (length without the NUL).
        let handle = unsafe { syscall!(OPEN, name.as_ptr(), nr::open::RW_BINARY, FILE_NAME.len()) };
        if handle == usize::MAX {
            return None;
        }
        let mut file = HostFile { handle };
        match file.len().ok()? {
            0 => emulated::fill_erased(&mut file, 0).ok()?,
            n if n == CAPACITY => {}
            _ => return None,
        }
        Some(Self::new(file))
    }
}
