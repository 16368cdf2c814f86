//! The byte link under the client: a serial port (or pseudo-terminal) through the
//! `serialport` crate, or anything else that moves bytes with a read timeout — the
//! client's unit tests run it over an in-memory fake device.

use std::io::{self, Read, Write};
use std::time::Duration;

use serialport::{ClearBuffer, SerialPort, TTYPort};

use super::BrokerChannel;
use crate::socket::{socket_for, SOCKET_PREFIX};

/// A full-duplex byte stream with a read timeout.
pub trait Channel {
    /// Writes all of `bytes`.
    ///
    /// # Errors
    /// The OS error (a hang-up when the other end is gone).
    fn send(&mut self, bytes: &[u8]) -> io::Result<()>;

    /// Waits up to `timeout` for bytes and copies what arrived into `buf`; `Ok(0)` when
    /// nothing came in time.
    ///
    /// # Errors
    /// The OS error (a hang-up when the other end is gone).
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize>;

    /// Where the link goes (a port path), for messages.
    fn name(&self) -> &str;

    /// Closes and opens the link again (after the device went away).
    ///
    /// # Errors
    /// `Unsupported` for links that cannot, else the OS error.
    fn reopen(&mut self) -> io::Result<()> {
        Err(io::ErrorKind::Unsupported.into())
    }

    /// Drops bytes received but not read yet (stale output from before we opened).
    ///
    /// # Errors
    /// The OS error.
    fn discard_input(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl<L: Channel + ?Sized> Channel for Box<L> {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        (**self).send(bytes)
    }
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        (**self).recv(buf, timeout)
    }
    fn name(&self) -> &str {
        (**self).name()
    }
    fn reopen(&mut self) -> io::Result<()> {
        (**self).reopen()
    }
    fn discard_input(&mut self) -> io::Result<()> {
        (**self).discard_input()
    }
}

/// Baud rate used when none is given (the QEMU board's and a typical MCU's UART; a
/// pseudo-terminal ignores it).
pub const DEFAULT_BAUD: u32 = 115_200;

/// A serial port or pseudo-terminal, opened raw (8N1, no flow control, exclusive).
pub struct SerialChannel {
    /// `None` between closing and reopening (the old descriptor must be closed first:
    /// it holds the port's lock).
    port: Option<TTYPort>,
    path: String,
    baud: u32,
    timeout: Duration,
}

impl std::fmt::Debug for SerialChannel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SerialChannel")
            .field("path", &self.path)
            .field("baud", &self.baud)
            .finish_non_exhaustive()
    }
}

fn open_port(path: &str, baud: u32, timeout: Duration) -> io::Result<TTYPort> {
    if !std::path::Path::new(path).exists() {
        return Err(io::Error::new(
            io::ErrorKind::NotFound,
            "no such port (run `chasles ports` to list serial ports, or `chasles sim` to start an emulated controller)",
        ));
    }
    let port = serialport::new(path, baud)
        .timeout(timeout)
        .open_native()
        .map_err(io::Error::from)?;
    // Output the device queued before we opened (telemetry into a closed pty) is stale.
    let _ = port.clear(ClearBuffer::Input);
    Ok(port)
}

impl SerialChannel {
    /// Opens `path` at `baud`.
    ///
    /// # Errors
    /// `NotFound` when there is no such path, else the OS error (e.g. busy: another
    /// program holds the port).
    pub fn open(path: &str, baud: u32) -> io::Result<Self> {
        let timeout = Duration::from_millis(100);
        Ok(Self {
            port: Some(open_port(path, baud, timeout)?),
            path: path.to_owned(),
            baud,
            timeout,
        })
    }
}

/// One read from a stream whose read timeout is set, as [`Link::recv`] reports it:
/// `Ok(0)` when nothing came in time (a timeout, or a signal), and a hang-up (a read
/// of 0 bytes after poll said readable: the other end is gone) as `UnexpectedEof`.
///
/// # Errors
/// `UnexpectedEof` on a hang-up, else the OS error.
pub(crate) fn read_within_timeout(stream: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    match stream.read(buf) {
        Ok(0) => Err(io::ErrorKind::UnexpectedEof.into()),
        Ok(n) => Ok(n),
        Err(e)
            if matches!(
                e.kind(),
                io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
            ) =>
        {
            Ok(0)
        }
        Err(e) => Err(e),
    }
}

fn closed() -> io::Error {
    io::Error::new(io::ErrorKind::NotConnected, "the port is closed")
}

impl SerialChannel {
    /// The open port's file descriptor (for the broker's `poll` loop).
    pub(crate) fn raw_fd(&self) -> io::Result<std::os::unix::io::RawFd> {
        use std::os::unix::io::AsRawFd;
        self.port
            .as_ref()
            .map(AsRawFd::as_raw_fd)
            .ok_or_else(closed)
    }

    fn port_with_timeout(&mut self, t: Duration) -> io::Result<&mut TTYPort> {
        let port = self.port.as_mut().ok_or_else(closed)?;
        if self.timeout != t {
            port.set_timeout(t).map_err(io::Error::from)?;
            self.timeout = t;
        }
        Ok(port)
    }
}

impl Channel for SerialChannel {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.port_with_timeout(Duration::from_millis(500))?
            .write_all(bytes)
    }

    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        read_within_timeout(self.port_with_timeout(timeout)?, buf)
    }

    fn name(&self) -> &str {
        &self.path
    }

    fn reopen(&mut self) -> io::Result<()> {
        self.port = None;
        self.port = Some(open_port(&self.path, self.baud, self.timeout)?);
        Ok(())
    }

    fn discard_input(&mut self) -> io::Result<()> {
        self.port
            .as_ref()
            .ok_or_else(closed)?
            .clear(ClearBuffer::Input)
            .map_err(io::Error::from)
    }
}

/// How `chasles` reaches a device: the serial port itself, or a session with the port
/// broker that holds it (`chasles serve`).
#[derive(Debug)]
pub enum DeviceChannel {
    /// The port, opened exclusively by this program.
    Serial(SerialChannel),
    /// A session with `chasles serve`, which holds the port.
    Broker(BrokerChannel),
}

impl DeviceChannel {
    /// `unix:PATH`: the broker on that socket. Otherwise the broker serving `path` when
    /// one answers on [`socket_for`]`(path)`, else the port
    /// itself at `baud`.
    ///
    /// A broker socket is used only when its directory is this user's and private and
    /// the broker runs as this user (see [`crate::socket`]); a socket found that fails
    /// those checks is not used: one line on stderr says why, and the port is opened
    /// directly.
    ///
    /// # Errors
    /// The OS error of connecting to the named socket (`PermissionDenied` when it is
    /// not trusted), or of opening the port.
    pub fn open(path: &str, baud: u32) -> io::Result<Self> {
        let socket = socket_for(path);
        if path.starts_with(SOCKET_PREFIX) {
            return Ok(Self::Broker(BrokerChannel::connect(&socket, path)?));
        }
        if std::fs::symlink_metadata(&socket).is_ok() {
            match BrokerChannel::connect(&socket, path) {
                Ok(b) => return Ok(Self::Broker(b)),
                Err(e) if e.kind() == io::ErrorKind::PermissionDenied => eprintln!(
                    "chasles: not using the broker socket {}: {e}; opening {path} directly",
                    socket.display()
                ),
                // A leftover socket no broker answers on.
                Err(_) => {}
            }
        }
        Ok(Self::Serial(SerialChannel::open(path, baud)?))
    }

    /// True when the link is a broker session.
    #[must_use]
    pub fn is_brokered(&self) -> bool {
        matches!(self, Self::Broker(_))
    }

    fn inner(&mut self) -> &mut dyn Channel {
        match self {
            Self::Serial(l) => l,
            Self::Broker(l) => l,
        }
    }
}

impl Channel for DeviceChannel {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.inner().send(bytes)
    }
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        self.inner().recv(buf, timeout)
    }
    fn name(&self) -> &str {
        match self {
            Self::Serial(l) => l.name(),
            Self::Broker(l) => l.name(),
        }
    }
    fn reopen(&mut self) -> io::Result<()> {
        self.inner().reopen()
    }
    fn discard_input(&mut self) -> io::Result<()> {
        self.inner().discard_input()
    }
}

/// A serial port the OS knows of.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct PortInfo {
    /// Its path, e.g. `/dev/ttyACM0`.
    pub path: String,
    /// `usb`, `pci`, `bluetooth` or `unknown`.
    pub kind: &'static str,
    /// USB vendor and product ids `vid:pid`, when it is a USB port.
    pub usb_id: Option<String>,
    /// USB manufacturer and product strings, when known.
    pub description: Option<String>,
}

/// The serial ports of this machine (from sysfs; pseudo-terminals are not listed —
/// `chasles sim` prints the one it serves).
///
/// # Errors
/// When the OS cannot be asked.
pub fn list_ports() -> io::Result<Vec<PortInfo>> {
    use serialport::SerialPortType;
    let mut ports: Vec<PortInfo> = serialport::available_ports()
        .map_err(io::Error::from)?
        .into_iter()
        .map(|p| {
            let (kind, usb_id, description) = match p.port_type {
                SerialPortType::UsbPort(u) => {
                    let d = [u.manufacturer, u.product]
                        .into_iter()
                        .flatten()
                        .collect::<Vec<_>>()
                        .join(" ");
                    (
                        "usb",
                        Some(format!("{:04x}:{:04x}", u.vid, u.pid)),
                        (!d.is_empty()).then_some(d),
                    )
                }
                SerialPortType::PciPort => ("pci", None, None),
                SerialPortType::BluetoothPort => ("bluetooth", None, None),
                SerialPortType::Unknown => ("unknown", None, None),
            };
            PortInfo {
                path: p.port_name,
                kind,
                usb_id,
                description,
            }
        })
        .collect();
    ports.sort_by(|a, b| a.path.cmp(&b.path));
    Ok(ports)
}
