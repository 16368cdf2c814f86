//! The motion on its own: a model, a link session for its events, and positions that
//! follow the command exactly (a perfect plant).

use chasles_core::control::ReferenceFrame;
use chasles_core::{Joints, Twist};
use chasles_wire::{self as wire, DeviceMsg, Event, Fault, Mode, MotionScale, MoveStatus, Refusal};

use super::{Ctx, Motion};
use crate::controller::config::Config;
use crate::controller::model::ArmModel;
use crate::controller::session::ChannelSession;
use crate::hardware::ByteChannel;

const DOF: usize = crate::model::DOF;

struct Rig {
    motion: Motion<DOF>,
    model: ArmModel<DOF>,
    out: ChannelSession,
    q: Joints<f32, DOF>,
    now: u32,
}

/// Collects what the session hands to the link.
struct Sink(std::vec::Vec<u8>);

impl ByteChannel for Sink {
    fn read(&mut self, _: &mut [u8]) -> usize {
        0
    }
    fn write(&mut self, b: &[u8]) -> usize {
        self.0.extend_from_slice(b);
        b.len()
    }
}

impl Rig {
    fn new() -> Self {
        let chain = crate::model::ur5().unwrap();
        let mut r = Self {
            motion: Motion::new(),
            model: ArmModel::try_new(chain, Config::default()).unwrap(),
            out: ChannelSession::new(0),
            q: Joints::from(crate::model::READY),
            now: 0,
        };
        r.motion.reset_reference(&r.q);
        r
    }

    fn with<R>(&mut self, f: impl FnOnce(&mut Motion<DOF>, &mut Ctx<'_, DOF>) -> R) -> R {
        let mut cx = Ctx {
            model: &self.model,
            q: &self.q,
            estimate: &self.q,
            now: self.now,
            out: &mut self.out,
            setups: &[chasles_wire::JointSetup::DIRECT; DOF],
            switches: 0,
            raw: &[0; DOF],
        };
        f(&mut self.motion, &mut cx)
    }

    /// One period: the host stays in touch, the motion steps, the arm follows.
    fn tick(&mut self) {
        self.now += 1;
        self.out.feed_watchdog(self.now);
        let dt = self.model.dt();
        self.with(|m, cx| m.tick(cx, dt));
        self.q += *self.motion.commanded() * dt;
    }

    /// The events queued so far.
    fn events(&mut self) -> std::vec::Vec<Event> {
        let mut sink = Sink(std::vec::Vec::new());
        self.out.flush(&mut sink);
        let mut d = wire::Decoder::new();
        sink.0
            .iter()
            .filter_map(|b| match d.push(*b) {
                Some(Ok(p)) => match wire::decode::<DeviceMsg>(p) {
                    Ok(DeviceMsg::Event(e)) => Some(e),
                    _ => None,
                },
                _ => None,
            })
            .collect()
    }
}

#[test]
fn no_move_before_the_first_reading() {
    let r = Rig::new();
    assert_eq!(r.motion.motion_allowed(false), Err(Refusal::Busy));
    assert_eq!(r.motion.motion_allowed(true), Ok(()));
}

#[test]
fn a_joint_move_reaches_its_target_and_reports_it() {
    let mut r = Rig::new();
    let mut goal = r.q;
    goal[1] += 0.2;
    let (id, duration) = r
        .with(|m, cx| m.move_joints(cx, goal, &MotionScale::FULL))
        .unwrap();
    assert_eq!(r.motion.mode(), Mode::JointMove);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let ticks = (duration * 1000.0) as u32 + 200;
    for _ in 0..ticks {
        r.tick();
    }
    assert_eq!(r.motion.mode(), Mode::Hold);
    assert_eq!(r.motion.last_move().status, MoveStatus::Reached);
    assert!((r.q - goal).amax() < 2e-3, "{}", (r.q - goal).amax());
    let finished = Event::MoveFinished {
        move_id: id,
        status: MoveStatus::Reached,
    };
    assert_eq!(r.events(), [finished]);
}

#[test]
fn a_stop_ramps_into_hold() {
    let mut r = Rig::new();
    let mut goal = r.q;
    goal[0] += 1.0;
    r.with(|m, cx| m.move_joints(cx, goal, &MotionScale::FULL))
        .unwrap();
    for _ in 0..300 {
        r.tick();
    }
    assert!(r.motion.commanded().amax() > 0.1);
    r.with(|m, cx| m.stop(cx));
    assert_eq!(r.motion.mode(), Mode::Stopping);
    assert_eq!(r.motion.last_move().status, MoveStatus::Stopped);
    for _ in 0..2000 {
        r.tick();
    }
    assert_eq!(r.motion.mode(), Mode::Hold);
    assert!(r.motion.commanded().amax() < 1e-3);
}

#[test]
fn an_estop_zeroes_at_once_and_clears_only_by_name() {
    let mut r = Rig::new();
    r.with(|m, cx| {
        let until = cx.now + 500;
        m.jog(
            cx,
            Twist::new(0.05, 0.0, 0.0, 0.0, 0.0, 0.0),
            ReferenceFrame::WorldAligned,
            until,
        )
    });
    for _ in 0..100 {
        r.tick();
    }
    assert!(r.motion.commanded().amax() > 0.0);
    r.with(|m, cx| m.enter_fault(cx, Fault::EStop));
    assert_eq!(r.motion.fault(), Some(Fault::EStop));
    assert_eq!(r.motion.commanded().amax(), 0.0);
    assert!(r.events().contains(&Event::Faulted {
        fault: Fault::EStop
    }));
    assert_eq!(
        r.motion.clear_fault(Fault::Overrun),
        Err(Refusal::FaultMismatch {
            active: Some(Fault::EStop)
        })
    );
    assert!(r.motion.clear_fault(Fault::EStop).is_ok());
    assert_eq!(r.motion.mode(), Mode::Idle);
}

#[test]
fn a_silent_host_stops_the_move_and_faults_link_lost() {
    let mut r = Rig::new();
    let mut goal = r.q;
    goal[2] -= 0.5;
    r.with(|m, cx| m.move_joints(cx, goal, &MotionScale::FULL))
        .unwrap();
    r.out.feed_watchdog(r.now);
    let dt = r.model.dt();
    // No frame from the host for longer than the watchdog allows.
    let timeout = r.model.ms_to_ticks(r.model.config().watchdog_ms);
    for _ in 0..timeout + 3000 {
        r.now += 1;
        r.with(|m, cx| m.tick(cx, dt));
        r.q += *r.motion.commanded() * dt;
    }
    assert_eq!(r.motion.fault(), Some(Fault::LinkLost));
    assert!(r.motion.gains_change_allowed().is_ok());
}
