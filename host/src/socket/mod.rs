//! Where a port's broker listens, and who may use its socket: what the broker
//! ([`crate::broker`], `chasles serve`) and its clients ([`crate::client`]) both need,
//! kept here so that neither imports the other for it.
//!
//! [`socket_for`] names the socket of a port (`unix:PATH` names one directly);
//! `trust` holds the checks both ends make (a private directory of this user's, a
//! peer of the same user).

pub(crate) mod trust;

use std::path::{Path, PathBuf};

/// The prefix of a port argument that names a broker's socket directly.
pub const SOCKET_PREFIX: &str = "unix:";

/// The directory brokers put their sockets in: `$CHASLES_BROKER_DIR`, else
/// `$XDG_RUNTIME_DIR/chasles`, else `chasles-$USER` in the temporary directory
/// (`chasles-<uid>` when `USER` is unset). Whichever it is, it is used only when it is
/// this user's and private (see [`crate::broker`]).
#[must_use]
pub fn socket_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("CHASLES_BROKER_DIR") {
        return PathBuf::from(d);
    }
    if let Some(d) = std::env::var_os("XDG_RUNTIME_DIR") {
        return PathBuf::from(d).join("chasles");
    }
    let user = match std::env::var("USER") {
        Ok(u) if !u.is_empty() && !u.contains('/') => u,
        _ => trust::my_uid().to_string(),
    };
    std::env::temp_dir().join(format!("chasles-{user}"))
}

/// The socket a broker serving `port` listens on: one per port (its canonical path,
/// so `/dev/serial/by-id/…` and the `/dev/ttyACM0` it links to share one).
#[must_use]
pub fn socket_for(port: &str) -> PathBuf {
    if let Some(p) = port.strip_prefix(SOCKET_PREFIX) {
        return PathBuf::from(p);
    }
    let canonical = std::fs::canonicalize(port).unwrap_or_else(|_| PathBuf::from(port));
    let name: String = canonical
        .to_string_lossy()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    socket_dir().join(format!("{}.sock", name.trim_start_matches('_')))
}

/// True when `path` is a socket a broker answers on.
#[must_use]
pub fn answers(path: &Path) -> bool {
    std::os::unix::net::UnixStream::connect(path).is_ok()
}
