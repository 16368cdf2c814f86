//! `chasles dashboard`: a live view of the arm in a browser, served from this process.
//!
//! ```text
//!   browser ── GET /, /app.js, /vendor/three..  ──▶ assets (embedded in the binary)
//!           ── GET /events (server-sent events) ──▶ hub ◀── bridge (device: Client)
//!           ── POST /api/command (JSON)         ──▶ job ──▶    or viewer (URDF, offline FK)
//! ```
//!
//! - [`http`]: the HTTP/1.1 subset the page needs, and the checks that keep other
//!   sites' pages from commanding the arm;
//! - [`protocol`]: the typed JSON messages; [`hub`]: fan-out to open pages;
//! - [`bridge`]: the thread that owns the device's [`Client`](crate::client::Client);
//!   [`viewer`]: the same for a URDF without a device;
//! - [`geometry`]: joint frames, tool frame and manipulability ellipsoid;
//! - [`rate_limit`]: the rate limit on commands; [`assets`]: the page's files.
//!
//! The server binds to loopback unless told otherwise, serves each connection on its
//! own thread (a page holds two or three), and stops when `stop` is set. Every request
//! must carry the access token made at launch ([`Dashboard::url`] holds it; see
//! [`http`]): anything else is refused with 403, the page itself included.

pub mod assets;
pub mod bridge;
pub mod geometry;
pub mod http;
pub mod hub;
pub mod protocol;
pub mod rate_limit;
pub mod viewer;

use std::io::{BufReader, BufWriter};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::time::Duration;

use crate::client::ClientError;
use crate::urdf::UrdfChain;

use bridge::{Bridge, DeviceSpec, Job};
use hub::Hub;
use protocol::{CommandReply, PageCommand};
use viewer::Viewer;

/// How long a command's HTTP request waits for the bridge's answer.
const COMMAND_TIMEOUT: Duration = Duration::from_secs(3);

/// What the dashboard shows.
#[derive(Clone, Debug)]
pub enum Source {
    /// A controller.
    Device(DeviceSpec),
    /// A URDF chain with joint sliders, no device.
    Viewer {
        /// The chain.
        arm: Box<UrdfChain>,
        /// The file it came from.
        urdf: String,
    },
}

/// Why the dashboard could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DashboardError {
    /// The address is taken or not ours.
    #[error("cannot listen on {addr}: {source}")]
    Listen {
        /// The address.
        addr: SocketAddr,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// The device could not be connected (the error names the port).
    #[error("connecting to the device")]
    Device(#[source] ClientError),
    /// A thread could not be started.
    #[error("cannot start a thread: {0}")]
    Thread(#[source] std::io::Error),
    /// The OS's random number generator failed (no access token can be made).
    #[error("cannot make the access token: the OS's random number generator failed: {0}")]
    Random(String),
}

/// Bytes of the access token (256 bits from the OS's random number generator).
const TOKEN_BYTES: usize = 32;

/// A new access token, as lower-case hex.
fn new_token() -> Result<String, DashboardError> {
    let mut b = [0u8; TOKEN_BYTES];
    getrandom::fill(&mut b).map_err(|e| DashboardError::Random(e.to_string()))?;
    Ok(b.iter().map(|x| format!("{x:02x}")).collect())
}

/// Shared by the connection threads.
struct Ctx {
    hub: Arc<Hub>,
    jobs: Sender<Job>,
    listen: SocketAddr,
    stop: Arc<AtomicBool>,
    /// The access token every request must carry.
    token: String,
}

/// A dashboard that is listening.
pub struct Dashboard {
    listener: TcpListener,
    ctx: Arc<Ctx>,
    worker: std::thread::JoinHandle<()>,
}

impl Dashboard {
    /// Binds `listen`, connects to the source (a device, or the viewer's chain) and
    /// starts its thread; [`run`](Self::run) then serves the pages.
    ///
    /// # Errors
    /// [`DashboardError`].
    pub fn start(
        listen: SocketAddr,
        source: Source,
        stop: Arc<AtomicBool>,
    ) -> Result<Self, DashboardError> {
        let token = new_token()?;
        let listener = TcpListener::bind(listen).map_err(|source| DashboardError::Listen {
            addr: listen,
            source,
        })?;
        let listen = listener.local_addr().unwrap_or(listen);
        let hub = Arc::new(Hub::new());
        let (tx, rx) = mpsc::channel();
        let worker = match source {
            Source::Device(spec) => {
                let client = bridge::open_device(&spec).map_err(DashboardError::Device)?;
                let b = Bridge::new(client, spec, hub.clone(), rx, stop.clone());
                std::thread::Builder::new()
                    .name("dashboard-bridge".into())
                    .spawn(move || b.run())
            }
            Source::Viewer { arm, urdf } => {
                let v = Viewer::new(*arm, urdf, hub.clone(), rx, stop.clone());
                std::thread::Builder::new()
                    .name("dashboard-viewer".into())
                    .spawn(move || v.run())
            }
        }
        .map_err(DashboardError::Thread)?;
        Ok(Self {
            listener,
            ctx: Arc::new(Ctx {
                hub,
                jobs: tx,
                listen,
                stop,
                token,
            }),
            worker,
        })
    }

    /// The address it listens on.
    #[must_use]
    pub fn addr(&self) -> SocketAddr {
        self.ctx.listen
    }

    /// The access token of this launch (hex), which every request must carry.
    #[must_use]
    pub fn token(&self) -> &str {
        &self.ctx.token
    }

    /// The page's address, with the access token: `http://ADDR/?token=HEX`.
    #[must_use]
    pub fn url(&self) -> String {
        format!(
            "http://{}/?{}={}",
            self.ctx.listen,
            http::TOKEN_PARAM,
            self.ctx.token
        )
    }

    /// Serves pages until `stop` is set, then stops the device thread (which stops a
    /// jog or move the page started).
    ///
    /// # Errors
    /// [`DashboardError::Listen`] when the listener fails.
    pub fn run(self) -> Result<(), DashboardError> {
        let addr = self.ctx.listen;
        self.listener
            .set_nonblocking(true)
            .map_err(|source| DashboardError::Listen { addr, source })?;
        while !self.ctx.stop.load(Ordering::SeqCst) {
            match self.listener.accept() {
                Ok((stream, _)) => {
                    let ctx = self.ctx.clone();
                    // A connection that cannot get a thread is dropped; the page retries.
                    let _ = std::thread::Builder::new()
                        .name("dashboard-http".into())
                        .spawn(move || serve_connection(stream, &ctx));
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    std::thread::sleep(Duration::from_millis(20));
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(source) => return Err(DashboardError::Listen { addr, source }),
            }
        }
        let _ = self.worker.join();
        Ok(())
    }
}

fn json_reply(
    w: &mut impl std::io::Write,
    status: u16,
    r: &CommandReply,
    close: bool,
) -> std::io::Result<()> {
    let body = serde_json::to_vec(r).unwrap_or_default();
    http::respond(w, status, "application/json", &body, close)
}

/// One connection: requests until the page closes it, or one event stream.
fn serve_connection(stream: TcpStream, ctx: &Ctx) {
    let _ = stream.set_nodelay(true);
    let _ = stream.set_nonblocking(false);
    let Ok(read_half) = stream.try_clone() else {
        return;
    };
    let mut r = BufReader::new(read_half);
    let mut w = BufWriter::new(stream);
    // Idle keep-alive connections end after a while.
    let _ = r.get_ref().set_read_timeout(Some(Duration::from_secs(30)));
    loop {
        let req = match http::read_request(&mut r) {
            Ok(Some(req)) => req,
            Ok(None) | Err(http::HttpError::Io(_)) => return,
            Err(e @ http::HttpError::TooLarge) => {
                let _ = json_reply(&mut w, 413, &CommandReply::refused(e.to_string()), true);
                return;
            }
            Err(e) => {
                let _ = json_reply(&mut w, 400, &CommandReply::refused(e.to_string()), true);
                return;
            }
        };
        let close = req.wants_close();
        if !req
            .header("host")
            .is_some_and(|h| http::host_allowed(h, ctx.listen))
        {
            let _ = json_reply(
                &mut w,
                403,
                &CommandReply::refused("this server answers only to its own address"),
                true,
            );
            return;
        }
        if !http::token_allowed(&req, &ctx.token) {
            let _ = json_reply(
                &mut w,
                403,
                &CommandReply::refused(
                    "missing or wrong access token: open the address `chasles dashboard` printed (http://ADDR/?token=...)",
                ),
                true,
            );
            return;
        }
        let done = match (req.method.as_str(), req.path.as_str()) {
            ("GET", "/events") => {
                stream_events(&mut w, ctx);
                return;
            }
            ("POST", "/api/command") => command(&mut w, &req, ctx, close),
            ("GET", "/" | "/index.html") => {
                let page = assets::page(&ctx.token);
                http::respond(&mut w, 200, page.content_type, &page.body, close)
            }
            ("GET", path) => match assets::asset(path) {
                Some(a) => http::respond(&mut w, 200, a.content_type, a.body, close),
                None => http::respond(&mut w, 404, "text/plain", b"not found\n", close),
            },
            _ => http::respond(&mut w, 405, "text/plain", b"method not allowed\n", close),
        };
        if done.is_err() || close {
            return;
        }
    }
}

/// `POST /api/command`: checks, hands the command to the device thread, answers.
fn command(
    w: &mut impl std::io::Write,
    req: &http::Request,
    ctx: &Ctx,
    close: bool,
) -> std::io::Result<()> {
    if !http::command_allowed(req) {
        return json_reply(
            w,
            403,
            &CommandReply::refused("commands must be JSON posted by the dashboard's own page"),
            close,
        );
    }
    let cmd: PageCommand = match serde_json::from_slice(&req.body) {
        Ok(c) => c,
        Err(e) => {
            return json_reply(
                w,
                400,
                &CommandReply::refused(format!("not a dashboard command: {e}")),
                close,
            )
        }
    };
    let (tx, rx) = mpsc::channel();
    if ctx
        .jobs
        .send(Job {
            command: cmd,
            reply: tx,
        })
        .is_err()
    {
        return json_reply(
            w,
            503,
            &CommandReply::refused("the dashboard is stopping"),
            close,
        );
    }
    match rx.recv_timeout(COMMAND_TIMEOUT) {
        Ok(r) => json_reply(w, 200, &r, close),
        Err(RecvTimeoutError::Timeout) => json_reply(
            w,
            504,
            &CommandReply::refused(format!(
                "no answer from the device thread within {} s",
                COMMAND_TIMEOUT.as_secs()
            )),
            close,
        ),
        Err(RecvTimeoutError::Disconnected) => json_reply(
            w,
            503,
            &CommandReply::refused("the dashboard is stopping"),
            close,
        ),
    }
}

/// `GET /events`: the hub's messages until the page goes away or the server stops.
fn stream_events(w: &mut impl std::io::Write, ctx: &Ctx) {
    let rx = ctx.hub.subscribe();
    if http::start_events(w).is_err() {
        return;
    }
    while !ctx.stop.load(Ordering::SeqCst) {
        let sent = match rx.recv_timeout(Duration::from_millis(500)) {
            Ok(m) => http::send_event(w, &m),
            Err(RecvTimeoutError::Timeout) => http::send_comment(w),
            Err(RecvTimeoutError::Disconnected) => return,
        };
        if sent.is_err() {
            return;
        }
    }
}
