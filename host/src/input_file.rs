//! Reading the text files the user names (`--urdf`, `--joint-limits`): regular files
//! only, and at most [`MAX_INPUT_BYTES`]. A device node, a FIFO or a directory given by
//! mistake is refused before it is opened (opening a serial port can reset the board
//! behind it; reading `/dev/zero` or a FIFO never ends), and a file that is, or
//! grows, larger than the cap is refused instead of being read into memory.

use std::fs::File;
use std::io::{self, Read};
use std::path::Path;

/// Largest input file read (64 MiB; the largest robot descriptions are a few MB).
pub const MAX_INPUT_BYTES: u64 = 64 * 1024 * 1024;

/// What a path that is not a regular file is.
fn kind(t: std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

fn not_regular(t: std::fs::FileType) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("{} (only regular files are read)", kind(t)),
    )
}

/// `n` bytes for a message: whole MiB as such, else bytes.
fn size(n: u64) -> String {
    const MIB: u64 = 1024 * 1024;
    if n >= MIB && n.is_multiple_of(MIB) {
        format!("{} MiB", n / MIB)
    } else {
        format!("{n} bytes")
    }
}

fn too_large(len: Option<u64>, max: u64) -> io::Error {
    let len = len.map_or_else(String::new, |l| format!("{}, ", size(l)));
    io::Error::new(
        io::ErrorKind::InvalidData,
        format!("{len}larger than the {} limit for input files", size(max)),
    )
}

/// The text of the regular file at `path` (symbolic links followed), at most
/// `max` bytes.
///
/// # Errors
/// The I/O error; `InvalidInput` for a path that is not a regular file, `InvalidData`
/// for a file over `max` bytes or not UTF-8. Each says what was wrong in one line.
pub fn read_text_capped(path: &Path, max: u64) -> io::Result<String> {
    // Looked at before it is opened: opening a device or a FIFO has effects.
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(not_regular(meta.file_type()));
    }
    if meta.len() > max {
        return Err(too_large(Some(meta.len()), max));
    }
    // Non-blocking: if the path was replaced by a FIFO since, the open does not wait
    // for a writer (the check below then refuses it).
    let file = {
        use std::os::unix::fs::OpenOptionsExt;
        std::fs::OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
            .open(path)?
    };
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(not_regular(meta.file_type()));
    }
    read_capped(file, max)
}

/// [`read_text_capped`] with the [`MAX_INPUT_BYTES`] cap.
///
/// # Errors
/// As [`read_text_capped`].
pub fn read_text(path: &Path) -> io::Result<String> {
    read_text_capped(path, MAX_INPUT_BYTES)
}

/// Reads at most `max` bytes (a file growing while it is read is cut off there).
fn read_capped(file: File, max: u64) -> io::Result<String> {
    let mut bytes = Vec::new();
    file.take(max.saturating_add(1)).read_to_end(&mut bytes)?;
    if u64::try_from(bytes.len()).unwrap_or(u64::MAX) > max {
        return Err(too_large(None, max));
    }
    String::from_utf8(bytes).map_err(|_| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            "not UTF-8 text (stream did not contain valid UTF-8)",
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("chasles-input-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn regular_files_are_read() {
        let d = scratch("regular");
        let f = d.join("a.txt");
        std::fs::write(&f, "hello").unwrap();
        assert_eq!(read_text(&f).unwrap(), "hello");
        // Through a symbolic link too.
        let l = d.join("link");
        std::os::unix::fs::symlink(&f, &l).unwrap();
        assert_eq!(read_text(&l).unwrap(), "hello");
        std::fs::write(&f, [0xff, 0xfe]).unwrap();
        assert!(read_text(&f).unwrap_err().to_string().contains("not UTF-8"));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn devices_directories_and_large_files_are_refused() {
        let e = read_text(Path::new("/dev/zero")).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
        assert_eq!(
            e.to_string(),
            "a character device (only regular files are read)"
        );
        let d = scratch("refused");
        assert!(read_text(&d)
            .unwrap_err()
            .to_string()
            .starts_with("a directory"));
        let f = d.join("big");
        std::fs::write(&f, "0123456789").unwrap();
        let e = read_text_capped(&f, 9).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidData);
        assert_eq!(
            e.to_string(),
            "10 bytes, larger than the 9 bytes limit for input files"
        );
        assert_eq!(read_text_capped(&f, 10).unwrap(), "0123456789");
        // What the size said is checked again while reading.
        let e = read_capped(File::open(&f).unwrap(), 4).unwrap_err();
        assert_eq!(
            e.to_string(),
            "larger than the 4 bytes limit for input files"
        );
        // A sparse file over the real cap is refused from its size, without reading it.
        let huge = d.join("huge");
        File::create(&huge)
            .unwrap()
            .set_len(MAX_INPUT_BYTES + 1)
            .unwrap();
        assert_eq!(
            read_text(&huge).unwrap_err().to_string(),
            "67108865 bytes, larger than the 64 MiB limit for input files"
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
