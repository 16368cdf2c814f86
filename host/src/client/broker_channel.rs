//! The client's side of a broker session: a [`Link`] over the broker's Unix socket.

use std::io::{self, Write};
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::time::Duration;

use super::channel::read_within_timeout;
use super::Channel;
use crate::socket::trust;

/// A session with a port broker (`chasles serve`), named after the port it serves.
#[derive(Debug)]
pub struct BrokerChannel {
    stream: Option<UnixStream>,
    socket: PathBuf,
    name: String,
}

impl BrokerChannel {
    /// Connects to the broker listening on `socket`; `name` is the port it serves (for
    /// messages). The socket's directory must be this user's and private, and the
    /// broker must run as this user.
    ///
    /// # Errors
    /// `PermissionDenied` saying why the socket is not trusted, else the OS error (no
    /// broker there: `NotFound` or `ConnectionRefused`).
    pub fn connect(socket: &Path, name: &str) -> io::Result<Self> {
        Ok(Self {
            stream: Some(trust::connect(socket)?),
            socket: socket.to_owned(),
            name: name.to_owned(),
        })
    }

    /// The broker's socket.
    #[must_use]
    pub fn socket(&self) -> &Path {
        &self.socket
    }

    fn stream(&mut self) -> io::Result<&mut UnixStream> {
        self.stream.as_mut().ok_or_else(|| {
            io::Error::new(io::ErrorKind::NotConnected, "the broker session is closed")
        })
    }
}

impl Channel for BrokerChannel {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.stream()?.write_all(bytes)
    }

    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let s = self.stream()?;
        // A zero timeout means "block" to the OS: poll with the shortest instead.
        s.set_read_timeout(Some(timeout.max(Duration::from_micros(1))))?;
        read_within_timeout(s, buf)
    }

    fn name(&self) -> &str {
        &self.name
    }

    fn reopen(&mut self) -> io::Result<()> {
        self.stream = None;
        self.stream = Some(trust::connect(&self.socket)?);
        Ok(())
    }
}
