//! `chasles.Device`: the device client of the `chasles` CLI (a serial port, or the
//! `chasles serve` broker that holds it), with the CLI's messages in its exceptions.

use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::{Mutex, TryLockError};
use std::time::{Duration, Instant};

use chasles_host::client::{
    check_schedule, flag_names, Cancel, Client, ClientConfig, ClientError, Halt, PosePath,
    StreamOptions, StreamReport, Update, WaitOptions, CANCEL_POLL,
};
use chasles_host::motion::{self, MoveOptions, Target};
use chasles_host::text::{self, JointNames};
use chasles_wire::{
    Fault, Mode, MotionScale, MoveStatus, ProgramSegment, ReferenceFrame, SegmentTarget, Telemetry,
    Tolerance, WireInertia, WirePose, MAX_BLEND, PROGRAM_CAPACITY,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{check_finite, fixed, floats, output, shape_text};
use crate::errors::{Fail, Kind};
use crate::robot::{target_pose, Robot};

/// Largest read-back difference accepted after an upload (as `chasles model upload`).
const READBACK_TOLERANCE: f32 = 1e-6;

/// A connection to one controller, through `chasles serve` when a broker serves the
/// port (as the CLI does), else the port itself. `port` is a serial port or
/// pseudo-terminal path, or `unix:SOCKET` for a broker.
///
/// Every call blocks without holding the GIL. Errors are `chasles.Error`s with the
/// CLI's messages: `LinkError`, `DeviceTimeout`, `DeviceRefused`, `ProtocolError`,
/// `UnreachableError`, `MoveError`, `InputError`.
///
/// `stop()` and `estop()` reach the device from any thread within milliseconds, also
/// while another thread is inside a blocking call (a move's wait, a stream, a program,
/// a jog, telemetry): that call sends them for it. Ctrl-C during a blocking call that
/// moves the arm stops it with a ramp, waits for the stop, then raises
/// `KeyboardInterrupt`.
#[pyclass(module = "chasles", frozen)]
pub struct Device {
    client: Mutex<Option<Client>>,
    port: String,
    names: Mutex<Option<Vec<String>>>,
    asked: Asked,
}

/// Where a stop or e-stop asked by a thread that found the link busy stands.
const IDLE: u8 = 0;
const WANTED: u8 = 1;
const SENT: u8 = 2;
const FAILED: u8 = 3;

/// The longest `stop()` and `estop()` wait for the thread holding the link to send
/// them.
const ASK_WAIT: Duration = Duration::from_secs(1);

/// The longest a call interrupted by Ctrl-C waits for the arm to come to rest.
const REST_WAIT: Duration = Duration::from_secs(10);

/// A stop and an e-stop other threads asked for while the link was busy: the thread
/// holding it sends them (in its blocking loop, or when its call ends).
#[derive(Debug, Default)]
struct Asked {
    stop: AtomicU8,
    estop: AtomicU8,
}

impl Asked {
    fn flag(&self, halt: Halt) -> &AtomicU8 {
        match halt {
            Halt::Stop => &self.stop,
            Halt::EStop => &self.estop,
        }
    }

    /// Records that `halt` went out (or failed) for whoever asked; an e-stop also
    /// answers a stop.
    fn answer(&self, halt: Halt, ok: bool) {
        let to = if ok { SENT } else { FAILED };
        let _ = self
            .flag(halt)
            .compare_exchange(WANTED, to, Ordering::SeqCst, Ordering::SeqCst);
        if halt == Halt::EStop && ok {
            let _ = self
                .stop
                .compare_exchange(WANTED, SENT, Ordering::SeqCst, Ordering::SeqCst);
        }
    }

    /// Sends what is asked and not yet sent, on the link this thread holds.
    fn serve(&self, c: &mut Client) {
        for halt in [Halt::EStop, Halt::Stop] {
            if self.flag(halt).load(Ordering::SeqCst) == WANTED {
                let ok = send_halt(c, halt).is_ok();
                self.answer(halt, ok);
            }
        }
    }
}

fn send_halt(c: &mut Client, halt: Halt) -> Result<(), ClientError> {
    match halt {
        Halt::Stop => c.stop(),
        Halt::EStop => c.estop(),
    }
}

fn halt_words(halt: Halt) -> &'static str {
    match halt {
        Halt::Stop => "stop",
        Halt::EStop => "e-stop",
    }
}

/// The [`Cancel`] of a blocking call: passes on the stop and e-stop other threads
/// ask for, and (in the main thread) Ctrl-C, seen by re-entering Python every
/// [`CANCEL_POLL`].
#[derive(Debug)]
struct Watch<'a> {
    asked: &'a Asked,
    /// Only the main thread sees signals.
    main: bool,
    last_signals: Mutex<Instant>,
    /// What Python's signal handler raised (KeyboardInterrupt for Ctrl-C).
    interrupt: Mutex<Option<PyErr>>,
    /// A halt went out for this call.
    halted: AtomicBool,
}

impl<'a> Watch<'a> {
    /// # Errors
    /// What Python raised meanwhile: a Ctrl-C just before the call is raised here,
    /// before anything is sent.
    fn new(py: Python<'_>, asked: &'a Asked) -> PyResult<Self> {
        let threading = py.import("threading")?;
        let main = threading
            .call_method0("main_thread")?
            .is(&threading.call_method0("current_thread")?);
        Ok(Self {
            asked,
            main,
            last_signals: Mutex::new(Instant::now()),
            interrupt: Mutex::new(None),
            halted: AtomicBool::new(false),
        })
    }

    fn interrupted(&self) -> bool {
        self.interrupt.lock().map_or(true, |i| i.is_some())
    }

    /// Runs Python's signal handlers (at most every [`CANCEL_POLL`]); true once one
    /// raised.
    fn signalled(&self) -> bool {
        if self.interrupted() {
            return true;
        }
        if !self.main {
            return false;
        }
        let Ok(mut last) = self.last_signals.lock() else {
            return false;
        };
        if last.elapsed() < CANCEL_POLL {
            return false;
        }
        *last = Instant::now();
        drop(last);
        match Python::attach(|py| py.check_signals()) {
            Ok(()) => false,
            Err(e) => {
                if let Ok(mut i) = self.interrupt.lock() {
                    *i = Some(e);
                }
                true
            }
        }
    }

    fn take_interrupt(&self) -> Option<PyErr> {
        self.interrupt.lock().ok().and_then(|mut i| i.take())
    }
}

impl Cancel for Watch<'_> {
    fn check(&self) -> Option<Halt> {
        if self.asked.estop.load(Ordering::SeqCst) == WANTED {
            return Some(Halt::EStop);
        }
        if self.asked.stop.load(Ordering::SeqCst) == WANTED || self.signalled() {
            return Some(Halt::Stop);
        }
        None
    }

    fn halted(&self, halt: Halt, sent: Result<(), &ClientError>) {
        self.halted.store(true, Ordering::SeqCst);
        self.asked.answer(halt, sent.is_ok());
    }
}

fn f32s(v: &[f64]) -> Vec<f32> {
    #[allow(clippy::cast_possible_truncation)]
    v.iter().map(|x| *x as f32).collect()
}

fn wide(v: &[f32]) -> Vec<f64> {
    v.iter().map(|x| f64::from(*x)).collect()
}

fn pose_values(p: &WirePose) -> Vec<f64> {
    let mut o = Vec::with_capacity(16);
    for (r, t) in p.rotation.iter().zip(p.translation) {
        o.extend(r.iter().map(|x| f64::from(*x)));
        o.push(f64::from(t));
    }
    o.extend([0.0, 0.0, 0.0, 1.0]);
    o
}

fn wire_inertias(robot: &Robot) -> Option<Vec<WireInertia>> {
    let m = robot.model.as_ref().ok()?;
    Some(
        m.home_inertias
            .iter()
            .map(WireInertia::from_inertia)
            .collect(),
    )
}

fn inertia_difference(a: &[WireInertia], b: &[WireInertia]) -> f32 {
    if a.len() != b.len() {
        return f32::INFINITY;
    }
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| {
            let xs = [x.mass].into_iter().chain(x.com).chain(x.inertia);
            let ys = [y.mass].into_iter().chain(y.com).chain(y.inertia);
            xs.zip(ys).map(|(p, q)| (p - q).abs())
        })
        .fold(0.0, f32::max)
}

/// One state report of the device (a `state()` answer or a telemetry frame).
#[pyclass(module = "chasles", frozen)]
pub struct Frame {
    t: Telemetry,
    names: JointNames,
}

#[pymethods]
impl Frame {
    /// Control ticks since boot.
    #[getter]
    fn tick(&self) -> u32 {
        self.t.tick
    }
    /// The mode in words: `idle`, `holding`, `joint move`, `pose move`, `jogging`,
    /// `stopping`, `faulted`.
    #[getter]
    fn mode(&self) -> &'static str {
        text::mode(self.t.mode)
    }
    /// The active fault in words (`e-stop`, `tracking error on j2`, ...), or None;
    /// what `Device.clear` takes.
    #[getter]
    fn fault(&self) -> Option<String> {
        self.t.fault.map(|f| text::fault_short(f, &self.names))
    }
    /// The status flags by name.
    #[getter]
    fn flags(&self) -> Vec<&'static str> {
        flag_names(self.t.flags)
    }
    /// Measured joint positions, `(N,)`.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        output(py, &[self.t.positions.len()], wide(&self.t.positions))
    }
    /// Commanded joint velocities, `(N,)`.
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        output(py, &[self.t.velocities.len()], wide(&self.t.velocities))
    }
    /// The tool pose at the measured positions, `(4, 4)`.
    #[getter]
    fn tool<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        output(py, &[4, 4], pose_values(&self.t.tool))
    }
    /// Gravity torques at the measured positions (when inertias are set), or None.
    #[getter]
    fn gravity_torque<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.t
            .gravity_torque
            .as_ref()
            .map(|g| output(py, &[g.len()], wide(g)))
            .transpose()
    }
    /// Pose move: distance to the target (m), or None.
    #[getter]
    fn position_error(&self) -> Option<f32> {
        self.t.position_error
    }
    /// Pose move: rotation angle to the target (rad), or None.
    #[getter]
    fn orientation_error(&self) -> Option<f32> {
        self.t.orientation_error
    }
    /// Joint move / hold: `‖θ_d − θ‖`, or None.
    #[getter]
    fn joint_error(&self) -> Option<f32> {
        self.t.joint_error
    }
    /// Largest tracking error while following a trajectory, or None.
    #[getter]
    fn tracking_error(&self) -> Option<f32> {
        self.t.tracking_error
    }
    /// Estimated smallest singular value of the Jacobian in use, or None.
    #[getter]
    fn sigma_min(&self) -> Option<f32> {
        self.t.sigma_min
    }
    /// The latest move's id (0 before the first).
    #[getter]
    fn move_id(&self) -> u32 {
        self.t.last_move.id
    }
    /// The latest move's status in words: `running`, `reached`, `stopped`, ...
    #[getter]
    fn move_status(&self) -> &'static str {
        text::move_status(self.t.last_move.status)
    }
    /// Loop overruns counted by the device.
    #[getter]
    fn loop_overruns(&self) -> u32 {
        self.t.counters.loop_overruns
    }
    fn __repr__(&self) -> String {
        format!(
            "Frame(tick={}, mode='{}', positions={:?})",
            self.t.tick,
            text::mode(self.t.mode),
            self.t.positions.as_slice()
        )
    }
}

/// How a move or a jog ended.
#[pyclass(module = "chasles", frozen, get_all)]
pub struct MoveResult {
    /// The device's move id.
    move_id: u32,
    /// How it ended, in words (`reached`, `stopped`, ...).
    status: &'static str,
    /// Whether it reached its target (always False for a jog, which runs out).
    reached: bool,
    /// Final tool position error against the target pose (m; 0 for a jog).
    position_error: f64,
    /// Final tool orientation error (rad; 0 for a jog).
    orientation_error: f64,
    /// Final largest joint error against the joint target, or None.
    joint_error: Option<f64>,
    /// The duration the device planned (s), or None.
    planned_duration: Option<f64>,
    /// Seconds from start to end.
    seconds: f64,
    /// The state at the end.
    state: Py<Frame>,
}

#[pymethods]
impl MoveResult {
    fn __repr__(&self) -> String {
        format!(
            "MoveResult(move_id={}, status='{}', seconds={:.3})",
            self.move_id, self.status, self.seconds
        )
    }
}

impl Device {
    fn names(&self) -> JointNames {
        match self.names.lock().ok().and_then(|n| n.clone()) {
            Some(v) => JointNames::new(v),
            None => JointNames::numbered(),
        }
    }

    /// Runs `f` on the client without the GIL; a device error becomes its exception.
    fn with<T: Send>(
        &self,
        py: Python<'_>,
        f: impl Send + FnOnce(&mut Client) -> Result<T, ClientError>,
    ) -> Result<T, Fail> {
        let names = self.names();
        py.detach(|| {
            let mut guard = self.client.lock().map_err(|_| self.broken())?;
            let client = guard.as_mut().ok_or_else(|| self.closed())?;
            let r = f(client).map_err(|e| Fail::client(&e, &names));
            // A stop or e-stop asked meanwhile goes out before the link is let go.
            self.asked.serve(client);
            r
        })
    }

    fn broken(&self) -> Fail {
        Fail::new(
            Kind::Link,
            format!("the link to {} broke in another thread", self.port),
        )
    }

    fn closed(&self) -> Fail {
        Fail::new(
            Kind::Link,
            format!(
                "the connection to {} is closed; open a new Device",
                self.port
            ),
        )
    }

    /// Runs a blocking call `f` as [`with`](Self::with), with a [`Watch`] for it to
    /// pass to the client: a stop or e-stop asked by another thread is sent by the
    /// call, and Ctrl-C stops the arm with a ramp; the call then waits for the arm to
    /// rest and raises the `KeyboardInterrupt`.
    fn blocking<T: Send>(
        &self,
        py: Python<'_>,
        f: impl Send + FnOnce(&mut Client, &Watch<'_>) -> Result<T, ClientError>,
    ) -> PyResult<T> {
        let watch = Watch::new(py, &self.asked)?;
        let r = self.with(py, |c| f(c, &watch));
        let Some(interrupt) = watch.take_interrupt() else {
            return Ok(r?);
        };
        // The call's own error first (the stop may not have gone out).
        r?;
        if watch.halted.load(Ordering::SeqCst) {
            self.with(py, |c| {
                let until = Instant::now() + REST_WAIT;
                loop {
                    // An e-stop asked while the Ctrl-C's ramp runs goes out now.
                    self.asked.serve(c);
                    c.heartbeat()?;
                    let s = c.state()?;
                    if !matches!(s.mode, Mode::Streaming | Mode::Stopping) || Instant::now() > until
                    {
                        return Ok(());
                    }
                    std::thread::sleep(CANCEL_POLL);
                }
            })?;
        }
        Err(interrupt)
    }

    /// `stop()` / `estop()`: sent at once when the link is free, else by the thread
    /// holding it (within [`ASK_WAIT`]).
    fn ask(&self, py: Python<'_>, halt: Halt) -> PyResult<()> {
        let names = self.names();
        let direct = |c: &mut Option<Client>| -> Result<(), Fail> {
            let c = c.as_mut().ok_or_else(|| self.closed())?;
            send_halt(c, halt).map_err(|e| Fail::client(&e, &names))
        };
        let flag = self.asked.flag(halt);
        Ok(py.detach(|| -> Result<(), Fail> {
            match self.client.try_lock() {
                Ok(mut g) => return direct(&mut g),
                Err(TryLockError::Poisoned(_)) => return Err(self.broken()),
                Err(TryLockError::WouldBlock) => {}
            }
            flag.store(WANTED, Ordering::SeqCst);
            let until = Instant::now() + ASK_WAIT;
            loop {
                match flag.load(Ordering::SeqCst) {
                    SENT => return Ok(()),
                    FAILED => {
                        return Err(Fail::new(
                            Kind::Link,
                            format!(
                                "the {} to {} failed in the thread holding the link; check the link with state()",
                                halt_words(halt),
                                self.port
                            ),
                        ))
                    }
                    _ => {}
                }
                // The holder let go before it saw the flag: send it here.
                if let Ok(mut g) = self.client.try_lock() {
                    if flag
                        .compare_exchange(WANTED, IDLE, Ordering::SeqCst, Ordering::SeqCst)
                        .is_ok()
                    {
                        return direct(&mut g);
                    }
                    continue;
                }
                if Instant::now() >= until {
                    let _ = flag.compare_exchange(WANTED, IDLE, Ordering::SeqCst, Ordering::SeqCst);
                    return Err(Fail::new(
                        Kind::Timeout,
                        format!(
                            "the {} did not reach {} within {:.1} s: another thread holds the link in a call that does not pass it on; stop that call, or use another connection (chasles serve)",
                            halt_words(halt),
                            self.port,
                            ASK_WAIT.as_secs_f64()
                        ),
                    ));
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        })?)
    }

    fn frame(&self, t: Telemetry) -> Frame {
        Frame {
            t,
            names: self.names(),
        }
    }

    fn dof(&self, py: Python<'_>) -> Result<usize, Fail> {
        self.with(py, |c| Ok(usize::from(c.info().dof)))
    }

    fn run(
        &self,
        py: Python<'_>,
        target: &Target,
        opts: MoveOptions<'static>,
    ) -> PyResult<MoveResult> {
        let r = self.blocking(py, |c, w| {
            let opts = MoveOptions {
                cancel: Some(w),
                ..opts
            };
            motion::run_move(c, target, &opts, None)
        })?;
        Ok(MoveResult {
            move_id: r.move_id,
            status: text::move_status(r.status),
            reached: r.reached,
            position_error: r.position_error,
            orientation_error: r.orientation_error,
            joint_error: r.joint_error,
            planned_duration: r.planned_duration,
            seconds: r.seconds,
            state: Py::new(py, self.frame(r.state))?,
        })
    }
}

fn options(speed: f64, accel: f64, timeout: f64) -> Result<MoveOptions<'static>, Fail> {
    let scale = motion::motion_scale(speed, accel).map_err(|e| {
        Fail::input(format!(
            "{e}; give speed and accel as fractions of the limits, e.g. speed=0.5"
        ))
    })?;
    if !(timeout.is_finite() && timeout > 0.0) {
        return Err(Fail::input(format!(
            "timeout {timeout} is not a duration; give a number of seconds, e.g. timeout=30"
        )));
    }
    Ok(MoveOptions {
        timeout: Duration::from_secs_f64(timeout),
        progress: false,
        scale,
        ..MoveOptions::default()
    })
}

#[pymethods]
impl Device {
    /// Connects to the controller on `port` (pings until it answers, within
    /// `timeout` seconds, and checks its protocol version).
    #[new]
    #[pyo3(signature = (port, timeout=5.0))]
    fn new(py: Python<'_>, port: String, timeout: f64) -> PyResult<Self> {
        if !(timeout.is_finite() && timeout > 0.0) {
            return Err(Fail::input(format!(
                "timeout {timeout} is not a duration; give a number of seconds, e.g. timeout=5"
            ))
            .into());
        }
        let mut cfg = ClientConfig::default();
        cfg.connect_timeout = Duration::from_secs_f64(timeout);
        let client = py
            .detach(|| Client::connect_with(&port, cfg))
            .map_err(|e| Fail::client(&e, &JointNames::numbered()))?;
        Ok(Self {
            client: Mutex::new(Some(client)),
            port,
            names: Mutex::new(None),
            asked: Asked::default(),
        })
    }

    /// The port (or `unix:SOCKET`) given.
    #[getter]
    fn port(&self) -> String {
        self.port.clone()
    }

    /// Whether the link goes through a `chasles serve` broker.
    fn brokered(&self, py: Python<'_>) -> PyResult<bool> {
        Ok(self.with(py, |c| Ok(c.channel().is_brokered()))?)
    }

    /// What the device said about itself on connecting: a dict with `firmware`,
    /// `version`, `board`, `protocol_version`, `dof`, `tick_hz`, `telemetry_period`
    /// (ticks), `watchdog_ms`, `max_payload`.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let i = self.with(py, |c| Ok(c.info().clone()))?;
        let d = PyDict::new(py);
        d.set_item("firmware", i.firmware.as_str())?;
        d.set_item(
            "version",
            format!("{}.{}.{}", i.version[0], i.version[1], i.version[2]),
        )?;
        d.set_item("board", i.board.as_str())?;
        d.set_item("protocol_version", i.protocol_version)?;
        d.set_item("dof", i.dof)?;
        d.set_item("tick_hz", i.tick_hz)?;
        d.set_item("telemetry_period", i.telemetry_period)?;
        d.set_item("watchdog_ms", i.watchdog_ms)?;
        d.set_item("max_payload", i.max_payload)?;
        Ok(d)
    }

    /// The device's state now.
    fn state(&self, py: Python<'_>) -> PyResult<Frame> {
        let t = self.with(py, Client::state)?;
        Ok(self.frame(t))
    }

    /// A jerk-limited joint move to `target` (one value per joint), all joints
    /// arriving together, at fractions `speed` and `accel` of the limits; waits for
    /// its end (stopping it after `timeout` seconds).
    #[pyo3(signature = (target, speed=1.0, accel=1.0, timeout=30.0))]
    fn move_joints(
        &self,
        py: Python<'_>,
        target: &Bound<'_, PyAny>,
        speed: f64,
        accel: f64,
        timeout: f64,
    ) -> PyResult<MoveResult> {
        let f = floats(target, "target")?;
        let dof = self.dof(py)?;
        if f.shape() != [dof] {
            return Err(Fail::input(format!(
                "target has shape {} but the device has {dof} joints; give one value per joint, in order",
                shape_text(f.shape())
            ))
            .into());
        }
        check_finite(f.values(), dof, false, "target")?;
        let opts = options(speed, accel, timeout)?;
        self.run(py, &Target::Joints(f32s(f.values())), opts)
    }

    /// A straight-line move of the tool to the 4×4 pose `target` (tool to base), done
    /// within `tolerance` (m, rad); waits for its end. `joint_space=True`: a joint
    /// move to the inverse-kinematics solution nearest the current joints instead.
    #[pyo3(signature = (target, speed=1.0, accel=1.0, tolerance=(0.001, 0.01), joint_space=false, timeout=30.0))]
    #[allow(clippy::too_many_arguments)]
    fn move_line(
        &self,
        py: Python<'_>,
        target: &Bound<'_, PyAny>,
        speed: f64,
        accel: f64,
        tolerance: (f64, f64),
        joint_space: bool,
        timeout: f64,
    ) -> PyResult<MoveResult> {
        let pose = target_pose(target, "target")?;
        let (p, o) = tolerance;
        if !(p.is_finite() && p > 0.0 && o.is_finite() && o > 0.0) {
            return Err(Fail::input(format!(
                "tolerance ({p}, {o}) is not usable; give a position (m) and an orientation (rad) tolerance, e.g. (0.001, 0.01)"
            ))
            .into());
        }
        let opts = options(speed, accel, timeout)?;
        #[allow(clippy::cast_possible_truncation)]
        let t = Target::Pose {
            pose: WirePose::from_pose(&pose),
            tolerance: Tolerance {
                position: p as f32,
                orientation: o as f32,
            },
            path: if joint_space {
                PosePath::JointSpace
            } else {
                PosePath::Line
            },
        };
        self.run(py, &t, opts)
    }

    /// Moves the tool with a constant `twist` (vx, vy, vz m/s, wx, wy, wz rad/s) in
    /// `frame` (`"world_aligned"`, `"body"` or `"space"`) for `duration` seconds, then
    /// waits for the arm to stop.
    #[pyo3(signature = (twist, frame="world_aligned", duration=1.0))]
    fn jog(
        &self,
        py: Python<'_>,
        twist: &Bound<'_, PyAny>,
        frame: &str,
        duration: f64,
    ) -> PyResult<MoveResult> {
        let v = fixed::<6>(twist, "twist")?;
        let twist = motion::jog_twist(&v).map_err(|e| {
            Fail::input(format!(
                "twist: {e}; give six: vx,vy,vz (m/s) then wx,wy,wz (rad/s)"
            ))
        })?;
        let frame = match frame {
            "world_aligned" | "base" => ReferenceFrame::WorldAligned,
            "body" | "tool" => ReferenceFrame::Body,
            "space" => ReferenceFrame::Space,
            other => {
                return Err(Fail::input(format!(
                    "frame is '{other}'; give 'world_aligned', 'body' or 'space'"
                ))
                .into())
            }
        };
        if !(duration.is_finite() && duration > 0.0 && duration <= 3600.0) {
            return Err(Fail::input(format!(
                "duration {duration} is not a duration; give a number of seconds, e.g. duration=1.5"
            ))
            .into());
        }
        let r = self.blocking(py, |c, w| {
            motion::jog_for(c, twist, frame, Duration::from_secs_f64(duration), Some(w))
        })?;
        Ok(MoveResult {
            move_id: r.move_id,
            status: text::move_status(r.status),
            reached: false,
            position_error: 0.0,
            orientation_error: 0.0,
            joint_error: None,
            planned_duration: None,
            seconds: r.seconds,
            state: Py::new(py, self.frame(r.state))?,
        })
    }

    /// Streams joint targets: row `k` of `targets` (shape `(T, N)`) is sent at
    /// `times[k]` seconds from now (non-decreasing), and the device follows the latest
    /// on jerk-limited trajectories re-planned at each, within fractions `speed` and
    /// `accel` of its limits (targets outside the position limits are clamped). The
    /// deadline (s; default three times the gap to the next target, from 50 ms to 5 s):
    /// when the next target is later, the device ramps to a stop; a gap in `times` the
    /// stream would not live through is refused before anything is sent. Returns when
    /// the last target is sent: a dict
    /// with `move_id`, `sent`, `clamped`, `unreachable`, `stale`, `worst_late` (s).
    #[pyo3(signature = (times, targets, speed=1.0, accel=1.0, deadline=None))]
    fn stream_joints<'py>(
        &self,
        py: Python<'py>,
        times: &Bound<'_, PyAny>,
        targets: &Bound<'_, PyAny>,
        speed: f64,
        accel: f64,
        deadline: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let q = floats(targets, "targets")?;
        let dof = self.dof(py)?;
        let (ts, opts) = stream_times(times, q.shape(), &[dof], speed, accel, deadline)?;
        check_finite(q.values(), dof, true, "targets")?;
        let rows: Vec<(Duration, Vec<f32>)> = ts
            .iter()
            .zip(q.values().chunks(dof))
            .map(|(t, row)| (*t, f32s(row)))
            .collect();
        let r = self.blocking(py, |c, w| {
            let opts = StreamOptions {
                cancel: Some(w),
                ..opts
            };
            c.stream_joints(rows, &opts)
        })?;
        stream_report(py, &r)
    }

    /// Streams tool poses: `poses[k]` (shape `(T, 4, 4)`, homogeneous transforms) is
    /// sent at `times[k]`, as [`stream_joints`](Self::stream_joints); each is solved on
    /// the device from the configuration the stream is heading to. A pose without a
    /// solution inside the limits is skipped (counted in `unreachable`), the last
    /// reachable target held. Returns the same dict.
    #[pyo3(signature = (times, poses, speed=1.0, accel=1.0, deadline=None))]
    fn stream_poses<'py>(
        &self,
        py: Python<'py>,
        times: &Bound<'_, PyAny>,
        poses: &Bound<'_, PyAny>,
        speed: f64,
        accel: f64,
        deadline: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let m = floats(poses, "poses")?;
        let (ts, opts) = stream_times(times, m.shape(), &[4, 4], speed, accel, deadline)?;
        let mut rows = Vec::with_capacity(ts.len());
        for (k, (t, chunk)) in ts.iter().zip(m.values().chunks(16)).enumerate() {
            let mut a = [0.0; 16];
            a.copy_from_slice(chunk);
            let pose = crate::robot::pose_from(&a, &format!("poses[{k}]"))?;
            rows.push((*t, WirePose::from_pose(&pose)));
        }
        let r = self.blocking(py, |c, w| {
            let opts = StreamOptions {
                cancel: Some(w),
                ..opts
            };
            c.stream_poses(rows, &opts)
        })?;
        stream_report(py, &r)
    }

    /// Runs a waypoint program on the device: row `k` of `waypoints` (shape `(K, N)`,
    /// at most 16 rows) is a joint target, reached on a jerk-limited trajectory at
    /// fraction `speed[k]` of the velocity limits; through a via point with
    /// `blend[k] > 0` (rad, joint-space max-norm) the next segment starts before the
    /// arm gets there, so it passes within `blend[k]` without stopping (0: stop
    /// there). `speed` and `blend` are one number for every waypoint or one per row.
    /// Waits for the end (stopping it after `timeout` seconds). Returns a dict with
    /// `move_id`, `status`, `reached`, `total` (s), and `segments`: per segment end
    /// `(segment, blended, t)` with `t` in seconds from the start.
    #[pyo3(signature = (waypoints, speed=None, blend=None, timeout=60.0))]
    fn run_program<'py>(
        &self,
        py: Python<'py>,
        waypoints: &Bound<'_, PyAny>,
        speed: Option<&Bound<'_, PyAny>>,
        blend: Option<&Bound<'_, PyAny>>,
        timeout: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let q = floats(waypoints, "waypoints")?;
        let dof = self.dof(py)?;
        let rows = q.shape().first().copied().unwrap_or(0);
        if q.shape() != [rows, dof] || rows == 0 || rows > PROGRAM_CAPACITY {
            return Err(Fail::input(format!(
                "waypoints has shape {}; give shape (K, {dof}) with 1 <= K <= {PROGRAM_CAPACITY}",
                shape_text(q.shape())
            ))
            .into());
        }
        check_finite(q.values(), dof, true, "waypoints")?;
        let per_row = |v: Option<&Bound<'_, PyAny>>, what: &str, default: f64| {
            let Some(v) = v else {
                return Ok(vec![default; rows]);
            };
            let f = floats(v, what)?;
            match f.shape() {
                [] => Ok(vec![f.values()[0]; rows]),
                [n] if *n == rows => Ok(f.values().to_vec()),
                other => Err(PyErr::from(Fail::input(format!(
                    "{what} has shape {}; give one number, or one per waypoint ({rows})",
                    shape_text(other)
                )))),
            }
        };
        let speeds = per_row(speed, "speed", 1.0)?;
        let blends = per_row(blend, "blend", 0.0)?;
        if let Some(k) = speeds
            .iter()
            .position(|s| motion::fraction("speed", *s).is_err())
        {
            return Err(Fail::input(format!(
                "speed[{k}] = {} is not a fraction of the limits; give [{}, 1]",
                speeds[k],
                chasles_wire::MIN_SCALE
            ))
            .into());
        }
        if let Some(k) = blends
            .iter()
            .position(|b| !(0.0..=f64::from(MAX_BLEND)).contains(b))
        {
            return Err(Fail::input(format!(
                "blend[{k}] = {} is not a blend tolerance; give 0 (stop) to {MAX_BLEND} rad",
                blends[k]
            ))
            .into());
        }
        if !(timeout.is_finite() && timeout > 0.0) {
            return Err(Fail::input(format!(
                "timeout {timeout} is not a duration; give a number of seconds, e.g. timeout=60"
            ))
            .into());
        }
        #[allow(clippy::cast_possible_truncation)]
        let segments: Vec<ProgramSegment> = q
            .values()
            .chunks(dof)
            .zip(speeds.iter().zip(&blends))
            .map(|(row, (s, b))| ProgramSegment {
                target: SegmentTarget::Joints(row.iter().map(|x| *x as f32).collect()),
                scale: MotionScale {
                    speed: *s as f32,
                    accel: 1.0,
                },
                blend: *b as f32,
            })
            .collect();
        let r = self.blocking(py, |c, w| {
            let uploaded = c.upload_program(&segments)?;
            let mut opts = WaitOptions::default();
            opts.timeout = Duration::from_secs_f64(timeout);
            opts.cancel = Some(w);
            c.run_program(&uploaded, &opts, |_| {})
        })?;
        let d = PyDict::new(py);
        d.set_item("move_id", r.move_id)?;
        d.set_item("status", text::move_status(r.status))?;
        d.set_item("reached", r.status == MoveStatus::Reached)?;
        d.set_item("total", r.total.as_secs_f64())?;
        let ends: Vec<(u8, bool, f64)> = r
            .segments
            .iter()
            .map(|s| (s.segment, s.blended, s.at.as_secs_f64()))
            .collect();
        d.set_item("segments", ends)?;
        Ok(d)
    }

    /// Keeps the link alive: the device's watchdog (500 ms by default) faults the arm
    /// when a moving arm's host says nothing for longer (a stream whose deadline
    /// outlasts it, after its last target).
    fn heartbeat(&self, py: Python<'_>) -> PyResult<()> {
        Ok(self.with(py, Client::heartbeat)?)
    }

    /// Stops the current motion with a jerk-limited ramp. From any thread, also while
    /// another is in a blocking call (a move, a stream, a program, a jog): that call
    /// sends the stop within milliseconds and returns as stopped (a stream's dict
    /// says `cancelled`); this returns once it has gone out (a `DeviceTimeout` after
    /// 1 s if it could not).
    fn stop(&self, py: Python<'_>) -> PyResult<()> {
        self.ask(py, Halt::Stop)
    }

    /// Emergency stop: the drives stop at once and the e-stop latches until cleared.
    /// From any thread, as `stop()`, within milliseconds.
    fn estop(&self, py: Python<'_>) -> PyResult<()> {
        self.ask(py, Halt::EStop)
    }

    /// Clears the active fault. `fault`: the fault as `state().fault` names it, which
    /// must be the active one (None: whatever is active). Returns the fault cleared,
    /// or None when none was active.
    #[pyo3(signature = (fault=None))]
    fn clear(&self, py: Python<'_>, fault: Option<String>) -> PyResult<Option<String>> {
        let names = self.names();
        let active: Option<Fault> = self.with(py, |c| Ok(c.state()?.fault))?;
        let Some(active) = active else {
            return Ok(None);
        };
        let words = text::fault_short(active, &names);
        if let Some(f) = fault {
            if f != words {
                return Err(Fail::input(format!(
                    "the active fault is '{words}', not '{f}'; give the fault state().fault names"
                ))
                .into());
            }
        }
        self.with(py, move |c| c.clear_fault(active))?;
        Ok(Some(words))
    }

    /// Uploads `robot`'s kinematic model (and its links' inertias, when it has a
    /// dynamic model) to the device, reading both back to check them, as
    /// `chasles model upload` does.
    fn upload_model(&self, py: Python<'_>, robot: &Robot) -> PyResult<()> {
        robot.independent()?;
        let arm = &robot.arm;
        let model = chasles_host::client::model_from_chain(&arm.chain).map_err(|e| {
            Fail::model(format!(
                "the chain cannot be sent to a device: {}",
                text::model_error(e, &JointNames::new(arm.joint_names.clone()))
            ))
        })?;
        let dof = self.dof(py)?;
        if dof != arm.dof() {
            return Err(Fail::input(format!(
                "the chain {} -> {} has {} joints but the device on {} has {dof}; choose base and tip spanning as many joints as the device drives",
                arm.base,
                arm.tip,
                arm.dof(),
                self.port
            ))
            .into());
        }
        let names = JointNames::new(arm.joint_names.clone());
        let inertias = wire_inertias(robot);
        let port = self.port.clone();
        let checked = py.detach(|| -> Result<(), Fail> {
            let mut guard = self
                .client
                .lock()
                .map_err(|_| Fail::new(Kind::Link, format!("the link to {port} broke in another thread")))?;
            let c = guard
                .as_mut()
                .ok_or_else(|| Fail::new(Kind::Link, format!("the connection to {port} is closed; open a new Device")))?;
            let err = |e: ClientError| Fail::client(&e, &names);
            // A stop or e-stop another thread asked meanwhile goes out first.
            self.asked.serve(c);
            c.set_model(&model).map_err(|e| match e {
                ClientError::Refused { .. } => Fail::new(
                    Kind::Refused,
                    format!("{}; fix the URDF or its limits", text::client_error(&e, &names)),
                ),
                e => err(e),
            })?;
            let back = c.model().map_err(err)?;
            let diff = chasles_host::client::model_difference(&model, &back);
            if diff > READBACK_TOLERANCE {
                return Err(Fail::new(Kind::Protocol, format!(
                    "the model read back from {port} differs from the one uploaded by {diff:e} (more than {READBACK_TOLERANCE:e})"
                )));
            }
            if let Some(links) = &inertias {
                c.set_inertias(links).map_err(err)?;
                let back = c.inertias().map_err(err)?;
                let d = inertia_difference(links, &back);
                if d > READBACK_TOLERANCE {
                    return Err(Fail::new(Kind::Protocol, format!(
                        "the inertias read back from {port} differ from the ones uploaded by {d:e} (more than {READBACK_TOLERANCE:e})"
                    )));
                }
            }
            Ok(())
        });
        checked?;
        if let Ok(mut n) = self.names.lock() {
            *n = Some(arm.joint_names.clone());
        }
        Ok(())
    }

    /// Telemetry frames as they arrive, every `period_ms` milliseconds (the device's
    /// period is set to it; None keeps the device's, as an observer through
    /// `chasles serve` must): an iterator of `Frame`s; stops after `count` frames or
    /// `duration` seconds when given. Its `lost` attribute counts the frames that
    /// never arrived (gaps in the device's tick), `received` those that did.
    #[pyo3(signature = (period_ms=Some(1.0), count=None, duration=None))]
    fn telemetry(
        slf: &Bound<'_, Self>,
        period_ms: Option<f64>,
        count: Option<u64>,
        duration: Option<f64>,
    ) -> PyResult<TelemetryStream> {
        let py = slf.py();
        let me = slf.get();
        let (hz, current) = me.with(py, |c| Ok((c.info().tick_hz, c.info().telemetry_period)))?;
        let tick_ms = 1000.0 / f64::from(hz.max(1));
        let ticks = match period_ms {
            None => None,
            Some(ms) => {
                let t = (ms / tick_ms).round();
                if !(ms.is_finite() && (1.0..=f64::from(u16::MAX)).contains(&t)) {
                    return Err(Fail::input(format!(
                        "period_ms {ms} is not a telemetry period of this device (it ticks at {hz} Hz); give a multiple of {tick_ms} ms"
                    ))
                    .into());
                }
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                Some(t as u16)
            }
        };
        if let Some(d) = duration {
            if !(d.is_finite() && d > 0.0) {
                return Err(Fail::input(format!(
                    "duration {d} is not a duration; give a number of seconds"
                ))
                .into());
            }
        }
        let period = ticks.unwrap_or(current);
        if period == 0 {
            return Err(
                Fail::input("the device's telemetry is off; give period_ms to turn it on").into(),
            );
        }
        me.with(py, move |c| {
            if let Some(t) = ticks.filter(|t| *t != current) {
                c.set_telemetry(t)?;
            }
            c.clear_updates();
            Ok(())
        })?;
        let period_s = f64::from(period) * tick_ms / 1000.0;
        Ok(TelemetryStream {
            device: slf.clone().unbind(),
            left: count,
            until: duration.map(|d| Instant::now() + Duration::from_secs_f64(d)),
            wait: Duration::from_secs_f64((period_s * 50.0).max(1.0)),
            lost: 0,
            received: 0,
        })
    }

    /// Closes the link (the device keeps running; a move in progress stops when its
    /// watchdog runs out).
    fn close(&self, py: Python<'_>) {
        // Without the GIL: a blocking call in another thread holds the link and takes
        // the GIL back every few milliseconds (for Ctrl-C); waiting for the link with
        // the GIL held would wait for each other forever.
        py.detach(|| {
            if let Ok(mut c) = self.client.lock() {
                c.take();
            }
        });
    }

    fn __enter__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(&self, py: Python<'_>, _args: &Bound<'_, pyo3::types::PyTuple>) -> bool {
        self.close(py);
        false
    }

    fn __repr__(&self) -> String {
        format!("Device('{}')", self.port)
    }
}

/// The iterator `Device.telemetry` returns.
#[pyclass(module = "chasles")]
pub struct TelemetryStream {
    device: Py<Device>,
    left: Option<u64>,
    until: Option<Instant>,
    wait: Duration,
    /// Frames that never arrived.
    #[pyo3(get)]
    lost: u64,
    /// Frames received.
    #[pyo3(get)]
    received: u64,
}

#[pymethods]
impl TelemetryStream {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__(&mut self, py: Python<'_>) -> PyResult<Option<Frame>> {
        if self.left == Some(0) || self.until.is_some_and(|u| Instant::now() >= u) {
            return Ok(None);
        }
        let device = self.device.get();
        loop {
            let wait = self.wait;
            // Read in slices: a stop or e-stop asked by another thread goes out between
            // them, and Ctrl-C ends the wait (the arm is left as it is: iterating
            // telemetry does not move it).
            let update = device.blocking(py, move |c, w| {
                let until = Instant::now() + wait;
                loop {
                    w.asked.serve(c);
                    if w.signalled() {
                        return Ok(None);
                    }
                    let left = until.saturating_duration_since(Instant::now());
                    if let Some(u) = c.next_update(left.min(CANCEL_POLL))? {
                        return Ok(Some(u));
                    }
                    if left.is_zero() {
                        return Ok(None);
                    }
                }
            })?;
            match update {
                Some(Update::Telemetry(t)) => {
                    self.received += 1;
                    if let Some(n) = self.left.as_mut() {
                        *n -= 1;
                    }
                    return Ok(Some(device.frame(t)));
                }
                Some(Update::Gap(g)) => self.lost += u64::from(g.missed),
                Some(Update::Restarted { from, to }) => {
                    let e = ClientError::DeviceRestarted {
                        port: device.port.clone(),
                        from,
                        to,
                    };
                    return Err(Fail::client(&e, &device.names()).into());
                }
                Some(_) => {}
                None => {
                    return Err(Fail::new(
                        Kind::Timeout,
                        format!(
                            "no telemetry from {} within {:.1} s; check that the device is running and its telemetry is on",
                            device.port,
                            wait.as_secs_f64()
                        ),
                    )
                    .into())
                }
            }
            py.check_signals()?;
        }
    }
}

/// The times of a stream (`(T,)`, non-decreasing seconds from 0) and its options, for
/// `T` targets of `shape` = `(T, *each)`.
fn stream_times(
    times: &Bound<'_, PyAny>,
    shape: &[usize],
    each: &[usize],
    speed: f64,
    accel: f64,
    deadline: Option<f64>,
) -> Result<(Vec<Duration>, StreamOptions<'static>), Fail> {
    let t = floats(times, "times")?;
    let rows = t.values().len();
    let want: Vec<usize> = core::iter::once(rows).chain(each.iter().copied()).collect();
    if t.shape() != [rows] || shape != want.as_slice() {
        return Err(Fail::input(format!(
            "times has shape {} and the targets {}; give times of shape (T,) and targets of shape {}",
            shape_text(t.shape()),
            shape_text(shape),
            shape_text(&want).replacen(&rows.to_string(), "T", 1)
        )));
    }
    let ts = t.values();
    if let Some(k) =
        (0..rows).find(|&k| !(ts[k].is_finite() && ts[k] >= 0.0) || (k > 0 && ts[k] < ts[k - 1]))
    {
        return Err(Fail::input(format!(
            "times[{k}] = {} is not a time after times[{}]; give non-decreasing seconds from 0",
            ts[k],
            k.saturating_sub(1)
        )));
    }
    let scale = motion::motion_scale(speed, accel).map_err(|e| {
        Fail::input(format!(
            "{e}; give speed and accel as fractions of the limits"
        ))
    })?;
    let deadline = match deadline {
        None => None,
        Some(d) if d.is_finite() && (0.02..=5.0).contains(&d) => Some(Duration::from_secs_f64(d)),
        Some(d) => {
            return Err(Fail::input(format!(
                "deadline {d} is not a stream deadline; give 0.02 to 5 seconds"
            )))
        }
    };
    let times: Vec<Duration> = ts.iter().map(|t| Duration::from_secs_f64(*t)).collect();
    // The arrays are the whole schedule: each target's deadline is three times the gap
    // to the next, and a gap the stream would not live through is refused here.
    let opts = StreamOptions {
        scale,
        deadline,
        look_ahead: true,
        ..StreamOptions::default()
    };
    check_schedule(&times, deadline).map_err(|gap| {
        Fail::input(format!(
            "{gap}; {}",
            if deadline.is_some() {
                "give a longer deadline (up to 5 s) or targets in the gap"
            } else {
                "stream the parts before and after the gap separately, or give targets in the gap"
            }
        ))
    })?;
    Ok((times, opts))
}

/// A stream's report as the Python dict.
fn stream_report<'py>(py: Python<'py>, r: &StreamReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("move_id", r.move_id)?;
    d.set_item("sent", r.sent)?;
    d.set_item("clamped", r.clamped)?;
    d.set_item("unreachable", r.unreachable)?;
    d.set_item("stale", r.stale)?;
    d.set_item("worst_late", r.worst_late.as_secs_f64())?;
    d.set_item("cancelled", r.cancelled)?;
    Ok(d)
}
