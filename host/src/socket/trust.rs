//! Who may use a broker's socket: the user who runs the broker, no one else. The
//! broker's directory is private (created `0700`; one that belongs to another user, is
//! writable by group or others, or is a symbolic link is refused, checked with `lstat`
//! so a link is never followed), the socket is `0600` whatever the umask, and each end
//! checks the other's user id (`SO_PEERCRED`) when a session connects.

use std::fmt;
use std::fs;
use std::io;
use std::os::unix::fs::{DirBuilderExt, MetadataExt};
use std::os::unix::io::AsRawFd;
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};

/// Why a socket, its directory or its peer is not trusted (carried in an
/// [`io::Error`] of kind `PermissionDenied`).
#[derive(Debug)]
pub struct Untrusted(String);

impl fmt::Display for Untrusted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Untrusted {}

fn untrusted(why: String) -> io::Error {
    io::Error::new(io::ErrorKind::PermissionDenied, Untrusted(why))
}

/// This process's user id.
#[must_use]
pub fn my_uid() -> u32 {
    nix::unistd::getuid().as_raw()
}

/// The directory a socket path lives in (`.` for a bare file name).
#[must_use]
pub fn dir_of(socket: &Path) -> PathBuf {
    match socket.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
        _ => PathBuf::from("."),
    }
}

/// Checks the directory `dir` itself, without following it if it is a symbolic link: a
/// directory, owned by `uid`, not writable by its group or by others.
///
/// # Errors
/// `PermissionDenied` saying what is wrong, or the OS error of `lstat` (`NotFound`).
pub fn check_dir(dir: &Path, uid: u32) -> io::Result<()> {
    let m = fs::symlink_metadata(dir)?;
    let d = dir.display();
    if m.file_type().is_symlink() {
        return Err(untrusted(format!(
            "{d} is a symbolic link (a socket directory must be a real one)"
        )));
    }
    if !m.is_dir() {
        return Err(untrusted(format!("{d} is not a directory")));
    }
    if m.uid() != uid {
        return Err(untrusted(format!(
            "{d} belongs to uid {}, not to this user (uid {uid})",
            m.uid()
        )));
    }
    let mode = m.mode() & 0o7777;
    let who = match (mode & 0o020 != 0, mode & 0o002 != 0) {
        (false, false) => return Ok(()),
        (true, false) => "its group",
        (false, true) => "others",
        (true, true) => "its group and others",
    };
    Err(untrusted(format!(
        "{d} is writable by {who} (mode {mode:04o}; it must be private, e.g. 0700)"
    )))
}

/// The broker's side: creates `dir` (and its missing parents) with mode `0700` when it
/// does not exist, then checks it ([`check_dir`]).
///
/// # Errors
/// The OS error of creating it, or why it is not trusted.
pub fn private_dir(dir: &Path) -> io::Result<()> {
    match fs::symlink_metadata(dir) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            // Mode 0700 less the umask: never more open than 0700.
            fs::DirBuilder::new()
                .recursive(true)
                .mode(0o700)
                .create(dir)?;
        }
        _ => {}
    }
    check_dir(dir, my_uid())
}

/// The user id of the process at the other end of `stream` (`SO_PEERCRED`).
///
/// # Errors
/// The OS error.
pub fn peer_uid(stream: &UnixStream) -> io::Result<u32> {
    use nix::sys::socket::{getsockopt, sockopt::PeerCredentials};
    getsockopt(stream.as_raw_fd(), PeerCredentials)
        .map(|c| c.uid())
        .map_err(io::Error::from)
}

/// Whether a peer running as `peer` may be talked to by a process running as `me`:
/// only the same user (root included: root talks to root's broker only).
///
/// # Errors
/// Why not, for a message.
pub fn same_user(peer: u32, me: u32) -> Result<(), Untrusted> {
    if peer == me {
        Ok(())
    } else {
        Err(Untrusted(format!(
            "the process on it runs as uid {peer}, not as this user (uid {me})"
        )))
    }
}

/// The client's side: connects to the broker on `socket` after checking its directory
/// ([`check_dir`]), then checks that the broker runs as this user.
///
/// # Errors
/// `PermissionDenied` ([`Untrusted`]) when the directory or the peer is not trusted,
/// else the OS error of connecting (no broker there: `NotFound`, `ConnectionRefused`).
pub fn connect(socket: &Path) -> io::Result<UnixStream> {
    let me = my_uid();
    check_dir(&dir_of(socket), me).map_err(|e| match e.kind() {
        io::ErrorKind::PermissionDenied => untrusted(format!("its directory {e}")),
        _ => e,
    })?;
    let stream = UnixStream::connect(socket)?;
    same_user(peer_uid(&stream)?, me).map_err(|e| untrusted(e.to_string()))?;
    Ok(stream)
}

/// True when `e` says a socket is not to be trusted (as opposed to absent or dead).
#[must_use]
pub fn is_untrusted(e: &io::Error) -> bool {
    e.kind() == io::ErrorKind::PermissionDenied
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!(
            "chasles-trust-{name}-{}-{:?}",
            std::process::id(),
            std::thread::current().id()
        ));
        let _ = fs::remove_dir_all(&d);
        fs::DirBuilder::new().mode(0o700).create(&d).unwrap();
        d
    }

    #[test]
    fn a_private_directory_of_ours_is_trusted() {
        let d = scratch("ok");
        check_dir(&d, my_uid()).unwrap();
        fs::set_permissions(&d, fs::Permissions::from_mode(0o755)).unwrap();
        check_dir(&d, my_uid()).expect("readable by others is fine, writable is not");
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_world_writable_directory_is_refused() {
        let d = scratch("0777");
        fs::set_permissions(&d, fs::Permissions::from_mode(0o777)).unwrap();
        let e = check_dir(&d, my_uid()).unwrap_err();
        assert!(is_untrusted(&e), "{e:?}");
        let s = e.to_string();
        assert!(s.contains(&d.display().to_string()), "{s}");
        assert!(
            s.contains("writable by its group and others (mode 0777"),
            "{s}"
        );
        fs::set_permissions(&d, fs::Permissions::from_mode(0o720)).unwrap();
        let s = check_dir(&d, my_uid()).unwrap_err().to_string();
        assert!(s.contains("writable by its group (mode 0720"), "{s}");
        // The broker refuses it too, and leaves it as it is.
        let e = private_dir(&d).unwrap_err();
        assert!(is_untrusted(&e), "{e}");
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_symlinked_directory_is_refused_not_followed() {
        let d = scratch("link");
        let real = d.join("real");
        fs::DirBuilder::new().mode(0o700).create(&real).unwrap();
        let link = d.join("link");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        let s = check_dir(&link, my_uid()).unwrap_err().to_string();
        assert!(s.contains("is a symbolic link"), "{s}");
        // A socket under it is refused by the client before it connects.
        let e = connect(&link.join("x.sock")).unwrap_err();
        assert!(is_untrusted(&e), "{e}");
        assert!(e.to_string().starts_with("its directory "), "{e}");
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_directory_of_another_user_is_refused() {
        let d = scratch("owner");
        let s = check_dir(&d, my_uid().wrapping_add(1))
            .unwrap_err()
            .to_string();
        assert!(s.contains("belongs to uid"), "{s}");
        assert!(s.contains("not to this user"), "{s}");
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn the_broker_makes_its_directory_private() {
        let d = scratch("made");
        let sub = d.join("a/b");
        private_dir(&sub).unwrap();
        let mode = fs::symlink_metadata(&sub).unwrap().mode() & 0o777;
        assert_eq!(mode & 0o077, 0, "mode {mode:o}");
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn peers_are_compared_by_uid() {
        same_user(1000, 1000).unwrap();
        same_user(0, 0).unwrap();
        let e = same_user(1001, 1000).unwrap_err().to_string();
        assert_eq!(
            e,
            "the process on it runs as uid 1001, not as this user (uid 1000)"
        );
        assert!(same_user(0, 1000).is_err(), "not even root's");
        assert!(same_user(1000, 0).is_err(), "root talks to root only");
        let (a, b) = UnixStream::pair().unwrap();
        assert_eq!(peer_uid(&a).unwrap(), my_uid());
        assert_eq!(peer_uid(&b).unwrap(), my_uid());
    }
}
