//! The kinematics viewer: without a device, the page's joint sliders drive the
//! offline forward kinematics of a URDF chain, drawn with its manipulability ellipsoid.
//! Device commands are refused (there is nothing to command).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::offline;
use crate::urdf::UrdfChain;

use super::bridge::Job;
use super::geometry::Skeleton;
use super::hub::Hub;
use super::protocol::{CommandReply, PageCommand, ServerMsg, StateMsg};
use super::rate_limit::RateLimiter;

/// The state is sent again this often even when nothing moves (a page that opens
/// sees the arm at once; the page's counter shows the stream is alive).
const REFRESH: Duration = Duration::from_millis(33);

/// Serves the viewer until `stop` is set.
pub struct Viewer {
    arm: UrdfChain,
    urdf: String,
    skeleton: Skeleton,
    q: Vec<f64>,
    hub: Arc<Hub>,
    jobs: Receiver<Job>,
    stop: Arc<AtomicBool>,
    limiter: RateLimiter,
    seq: u64,
}

impl Viewer {
    /// A viewer of `arm` (read from the file `urdf`), starting at the zero
    /// configuration clamped into the joint limits.
    pub fn new(
        arm: UrdfChain,
        urdf: String,
        hub: Arc<Hub>,
        jobs: Receiver<Job>,
        stop: Arc<AtomicBool>,
    ) -> Self {
        let q = arm
            .chain
            .limits()
            .iter()
            .map(|l| 0f64.clamp(l.lower.min(l.upper), l.upper.max(l.lower)))
            .collect();
        Self {
            skeleton: Skeleton::new(arm.chain),
            arm,
            urdf,
            q,
            hub,
            jobs,
            stop,
            limiter: RateLimiter::new(),
            seq: 0,
        }
    }

    fn hello(&self) -> ServerMsg {
        ServerMsg::Hello {
            source: "viewer",
            joint_names: self.arm.joint_names.clone(),
            limits: self
                .arm
                .chain
                .limits()
                .iter()
                .map(|l| {
                    let f = |x: f64| x.is_finite().then_some(x);
                    [f(l.lower), f(l.upper)]
                })
                .collect(),
            device: None,
            urdf: Some(self.urdf.clone()),
        }
    }

    fn execute(&mut self, cmd: &PageCommand) -> CommandReply {
        if let Err(e) = self.limiter.check(cmd, Instant::now()) {
            return CommandReply::refused(e);
        }
        match cmd {
            PageCommand::SetJoints { q } => {
                if let Err(e) = offline::check_joints(&self.arm, q) {
                    return CommandReply::refused(e.to_string());
                }
                let out = offline::outside_limits(&self.arm, q);
                if let Some(i) = out.first() {
                    let name = self.arm.joint_names.get(*i).map_or("?", String::as_str);
                    return CommandReply::refused(format!("joint {name} is outside its limits"));
                }
                self.q.clone_from(q);
                CommandReply::ok("joints set")
            }
            other => CommandReply::refused(format!(
                "{}: no device connected (start the dashboard with --port PATH to drive one)",
                other.name()
            )),
        }
    }

    fn state(&mut self, t0: Instant) -> ServerMsg {
        self.seq += 1;
        let frames = self.skeleton.frames(&self.q);
        let sigma_min = frames.as_ref().map(|f| f.sigma_min);
        let tool = frames.as_ref().map(|f| super::geometry::xyz_rpy(&f.tool));
        ServerMsg::State(Box::new(StateMsg {
            seq: self.seq,
            time_s: t0.elapsed().as_secs_f64(),
            tick: 0,
            mode: "Viewer".into(),
            mode_text: "viewer (no device)".into(),
            fault: None,
            fault_text: None,
            flags: Vec::new(),
            positions: self.q.clone(),
            velocities: vec![0.0; self.q.len()],
            tool_xyz: tool.map(|t| t.0),
            tool_rpy: tool.map(|t| t.1),
            position_error: None,
            orientation_error: None,
            joint_error: None,
            tracking_error: None,
            sigma_min,
            last_move: None,
            counters: None,
            frames,
            target: None,
            link: None,
        }))
    }

    /// Answers the page's commands and streams the arm until `stop` is set.
    pub fn run(mut self) {
        let t0 = Instant::now();
        self.hub.publish(&self.hello());
        let mut next = Instant::now();
        while !self.stop.load(Ordering::SeqCst) {
            let now = Instant::now();
            if now >= next {
                let m = self.state(t0);
                self.hub.publish(&m);
                next = now + REFRESH;
            }
            match self
                .jobs
                .recv_timeout(next.saturating_duration_since(Instant::now()))
            {
                Ok(job) => {
                    let r = self.execute(&job.command);
                    if r.ok {
                        next = Instant::now();
                    }
                    let _ = job.reply.send(r);
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
        }
    }
}
