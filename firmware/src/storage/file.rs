//! The host simulator's configuration flash: [`FileFlash`], NOR flash over a file of
//! [`CAPACITY`] bytes (two 4 KiB slots, `WRITE_SIZE` 4).
//! Every erase and write is one `pwrite` through to the file, so a SIGKILL of the
//! simulator keeps every completed operation, and a kill in the middle of a save
//! leaves the old or the new record (the store's guarantee).

use std::format;
use std::fs::{File, OpenOptions};
use std::io;
use std::os::unix::fs::FileExt;
use std::path::Path;

use super::emulated::{self, EmulatedNor, Medium, CAPACITY, LAYOUT};
use super::ConfigStore;

impl Medium for File {
    type Error = io::ErrorKind;
    fn read_at(&mut self, offset: u32, buf: &mut [u8]) -> Result<(), io::ErrorKind> {
        self.read_exact_at(buf, u64::from(offset))
            .map_err(|e| e.kind())
    }
    fn write_at(&mut self, offset: u32, bytes: &[u8]) -> Result<(), io::ErrorKind> {
        self.write_all_at(bytes, u64::from(offset))
            .map_err(|e| e.kind())
    }
}

/// NOR flash in a file (see the module docs).
pub type FileFlash = EmulatedNor<File>;

impl EmulatedNor<File> {
    /// Opens the flash file `path` for reading and writing; creates it, erased
    /// (`0xFF`), if it is absent or empty.
    ///
    /// # Errors
    /// The file could not be opened, created or filled, or it has another size than
    /// [`CAPACITY`] (it is then left as it is).
    pub fn open(path: &Path) -> io::Result<Self> {
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(|e| {
                io::Error::new(
                    e.kind(),
                    format!("flash file {}: cannot open it ({e})", path.display()),
                )
            })?;
        let len = file.metadata()?.len();
        if len == 0 {
            emulated::fill_erased(&mut file, 0).map_err(|k| {
                io::Error::new(
                    k,
                    format!("flash file {}: cannot fill it with 0xFF", path.display()),
                )
            })?;
        } else if len != CAPACITY as u64 {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!(
                    "flash file {} is {len} bytes, a flash file is {CAPACITY}: remove it or name another file",
                    path.display()
                ),
            ));
        }
        Ok(Self::new(file))
    }
}

/// The configuration store in the flash file `path` (created if absent or empty),
/// with the slots of [`LAYOUT`].
///
/// # Errors
/// One line naming the file and the cause: it could not be opened or read, or it has
/// the wrong size.
pub fn open_store(path: &Path) -> io::Result<ConfigStore<FileFlash>> {
    let flash = FileFlash::open(path)?;
    ConfigStore::new(flash, LAYOUT)
        .map_err(|e| io::Error::other(format!("flash file {}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use embedded_storage::nor_flash::{NorFlash, ReadNorFlash};
    use std::string::ToString;
    use std::vec;
    use std::vec::Vec;

    fn temp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("chasles-storage-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let p = dir.join(name);
        let _ = std::fs::remove_file(&p);
        p
    }

    #[test]
    fn a_new_file_is_erased_and_a_record_persists_across_reopening() {
        let path = temp("persist.bin");
        {
            let mut store = open_store(&path).expect("create");
            assert_eq!(store.sequence(), None);
            let mut buf = [0u8; 16];
            assert_eq!(store.load(&mut buf).expect("load"), None);
            store.save(b"first").expect("save");
            store.save(b"second record").expect("save");
        }
        let bytes = std::fs::read(&path).expect("read back");
        assert_eq!(bytes.len(), CAPACITY);
        let mut store = open_store(&path).expect("reopen");
        assert_eq!(store.sequence(), Some(2));
        let mut buf = vec![0u8; 2048];
        assert_eq!(
            store.load(&mut buf).expect("load"),
            Some(&b"second record"[..])
        );
        store.erase().expect("erase");
        drop(store);
        let mut store = open_store(&path).expect("reopen");
        assert_eq!(store.load(&mut buf).expect("load"), None);
        assert!(std::fs::read(&path)
            .expect("read")
            .iter()
            .all(|b| *b == 0xFF));
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn an_empty_file_is_filled_and_a_wrong_size_is_refused_untouched() {
        let path = temp("sizes.bin");
        std::fs::write(&path, b"").expect("empty");
        let mut f = FileFlash::open(&path).expect("empty file is a new flash");
        let mut b = [0u8; 4];
        f.read(CAPACITY as u32 - 4, &mut b).expect("read");
        assert_eq!(b, [0xFF; 4]);
        // NOR semantics through the file: a second write only clears bits.
        f.write(8, &[0x0F, 0xF0, 0xFF, 0x00]).expect("write");
        f.write(8, &[0x3C, 0x3C, 0x3C, 0x3C]).expect("write");
        drop(f);
        assert_eq!(
            std::fs::read(&path).expect("read")[8..12],
            [0x0C, 0x30, 0x3C, 0x00]
        );
        std::fs::write(&path, [7u8; 100]).expect("short file");
        let err = FileFlash::open(&path).err().expect("refused");
        assert_eq!(err.kind(), io::ErrorKind::InvalidData);
        let msg = err.to_string();
        assert!(
            msg.contains("100 bytes") && msg.contains("8192") && !msg.contains('\n'),
            "{msg}"
        );
        assert_eq!(std::fs::read(&path).expect("read"), [7u8; 100]);
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn a_sigkill_in_the_middle_of_saves_leaves_a_whole_record_in_the_file() {
        // A child process saves records as fast as it can until it is killed with
        // SIGKILL at a random moment; the file must then hold one of its records,
        // whole, and a later save must work.
        use chasles_testkit::rng::XorShift32;
        let path = temp("sigkill.bin");
        let records: Vec<Vec<u8>> = (0..8u32)
            .map(|i| {
                let mut r = XorShift32(i + 1).bytes(300 + 211 * i as usize);
                r[0] = i as u8;
                r
            })
            .collect();
        let mut rng = XorShift32(0x51C0_0C1F);
        let mut last_seq = 0;
        for round in 0..6 {
            let mut store = open_store(&path).expect("open");
            let before = store.sequence().unwrap_or(0);
            // SAFETY: the child only runs the store (no allocation, no locks: file
            // I/O through pwrite/pread) and leaves with `_exit`.
            let pid = unsafe { libc::fork() };
            assert!(pid >= 0, "fork failed");
            if pid == 0 {
                let mut n = 0usize;
                loop {
                    if store.save(&records[n % records.len()]).is_err() {
                        unsafe { libc::_exit(3) };
                    }
                    n += 1;
                }
            }
            drop(store);
            let ms = 20 + u64::from(rng.next_u32() % 200);
            std::thread::sleep(std::time::Duration::from_millis(ms));
            let mut status = 0;
            unsafe {
                assert_eq!(libc::kill(pid, libc::SIGKILL), 0);
                assert_eq!(libc::waitpid(pid, &mut status, 0), pid);
            }
            assert!(
                libc::WIFSIGNALED(status) && libc::WTERMSIG(status) == libc::SIGKILL,
                "round {round}: the child ended by itself ({status})"
            );
            let mut store = open_store(&path).expect("reopen");
            let mut buf = vec![0u8; 2048];
            let got = store
                .load(&mut buf)
                .expect("load")
                .expect("a record")
                .to_vec();
            let i = usize::from(got[0]);
            assert_eq!(got, records[i], "round {round}: a mix of records");
            let seq = store.sequence().expect("valid");
            assert!(seq > before, "round {round}: no save completed in {ms} ms");
            assert!(seq > last_seq);
            last_seq = seq;
        }
        let mut store = open_store(&path).expect("reopen");
        store.save(b"after the kills").expect("save");
        let mut buf = [0u8; 32];
        assert_eq!(
            store.load(&mut buf).expect("load"),
            Some(&b"after the kills"[..])
        );
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn every_completed_operation_is_in_the_file_without_closing_it() {
        // What a SIGKILL leaves: the file as the operations wrote it, read by another
        // handle while the flash is still open (nothing buffered in the process).
        let path = temp("through.bin");
        let mut store = open_store(&path).expect("create");
        store.save(b"written through").expect("save");
        let other = std::fs::read(&path).expect("read");
        let mut again =
            ConfigStore::new(EmulatedNor::new(File::open(&path).expect("open")), LAYOUT)
                .expect("store");
        let mut buf = [0u8; 64];
        assert_eq!(
            again.load(&mut buf).expect("load"),
            Some(&b"written through"[..])
        );
        assert_eq!(&other[20..35], b"written through");
        drop(store);
        let _ = std::fs::remove_file(&path);
    }
}
