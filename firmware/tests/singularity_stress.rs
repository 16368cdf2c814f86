//! Singularity and limit stress on the UR5-class built-in model: pose moves and jogs
//! driven through and near the wrist (θ₅ = 0), elbow (θ₃ = 0, arm stretched) and
//! shoulder (wrist centre over axis 1) singularities. At every tick the commanded joint
//! speeds stay within their limits, positions within theirs, nothing goes non-finite,
//! the tool error stays bounded, and every move ends (reached, stalled or stopped)
//! instead of faulting or running away.

mod rig;

use chasles_core::{Joints, Pose};
use chasles_firmware::model;
use chasles_wire::*;
use rig::*;

/// Runs the current move to its end (with heartbeats, as a host would), checking the invariants
/// at every tick. Returns (final status, largest joint speed seen, largest tool
/// position error seen in telemetry).
fn run_checked(r: &mut Rig, id: u32, max_ticks: u32) -> (Option<MoveStatus>, f32, f32) {
    let vmax = model::UR5_VELOCITY_LIMIT;
    let (mut speed, mut err) = (0.0f32, 0.0f32);
    for i in 0..max_ticks {
        if i % 50 == 0 {
            r.ok(Command::Heartbeat);
        }
        r.step();
        let v = r.plant.velocities();
        let q = r.plant.positions();
        assert!(
            v.iter().chain(q.iter()).all(|x| x.is_finite()),
            "non-finite at tick {i}: {q:?} {v:?}"
        );
        let s = r.speed();
        assert!(
            s <= vmax * 1.0001,
            "speed {s} over the limit at tick {i}, q = {q:?}"
        );
        assert!(
            q.iter().all(|x| x.abs() <= model::UR5_POSITION_LIMIT),
            "position limit at tick {i}"
        );
        speed = speed.max(s);
        if let Some(t) = r.telemetry.last() {
            if let Some(e) = t.position_error {
                assert!(e.is_finite());
                err = err.max(e);
            }
            assert!(t.fault.is_none(), "fault {:?} at tick {i}", t.fault);
        }
        if let Some(status) = r.finished(id) {
            return (Some(status), speed, err);
        }
    }
    (r.finished(id), speed, err)
}

/// Lets a finished move decelerate into Hold, checking the invariants meanwhile.
fn settle(r: &mut Rig) {
    for _ in 0..2000 {
        if matches!(r.ctl.mode(), Mode::Hold | Mode::Idle) {
            return;
        }
        r.step();
        assert!(r.speed() <= model::UR5_VELOCITY_LIMIT * 1.0001);
    }
    panic!("did not settle: {:?}", r.ctl.mode());
}

fn start_at(r: &mut Rig, q: [f32; DOF]) {
    let id = r.move_id(Command::MoveJoints { target: jv(&q) });
    let (status, _, _) = run_checked(r, id, 20_000);
    assert_eq!(
        status,
        Some(MoveStatus::Reached),
        "could not reach the start {q:?}"
    );
}

fn pose_move(r: &mut Rig, goal: &Pose<f32>) -> u32 {
    r.move_id(Command::MoveToPose {
        target: WirePose::from_pose(goal),
        tolerance: tol(),
    })
}

#[test]
fn a_line_through_the_wrist_singularity_is_refused_and_one_near_it_is_slowed() {
    let mut r = Rig::new();
    // θ₅ from +0.25 to −0.25 with the rest fixed: the straight line in twist
    // coordinates passes through θ₅ = 0, where axes 4 and 6 align.
    let mut a = model::READY;
    a[4] = 0.25;
    let mut b = a;
    b[4] = -0.25;
    b[3] += 0.3;
    start_at(&mut r, a);
    let goal = pose_of(b);
    // The straight line from a to b crosses the singularity, where the tool cannot
    // follow it within the joint limits: refused before it starts.
    assert_eq!(
        r.request(Command::MoveToPose {
            target: WirePose::from_pose(&goal),
            tolerance: tol(),
        }),
        Err(Refusal::PathUnreachable)
    );
    assert_eq!(r.ctl.mode(), Mode::Hold);
    // Toward it, stopping 0.05 rad (3°) short: accepted, slowed where the wrist joints
    // would exceed their limits, and reached.
    let mut c = a;
    c[4] = 0.05;
    c[3] += 0.3;
    let near = pose_of(c);
    let e0 = (pose_of(a).translation - near.translation).norm();
    let id = pose_move(&mut r, &near);
    let (status, speed, err) = run_checked(&mut r, id, 20_000);
    println!("figure: singularity, wrist (straight line to θ5 = 0.05, 3° off the wrist singularity; the line through it is refused): {status:?}, max joint speed {speed:.3} rad/s (limit 3.15), max position error {err:.4} m (start {e0:.4})");
    assert_eq!(status, Some(MoveStatus::Reached));
    assert!(err <= e0 + 0.02, "tool error grew to {err} from {e0}");
}

#[test]
fn jog_across_the_wrist_singularity_in_tool_and_base_frames() {
    // Rotate about the tool's y (tool frame) or base x: both need θ₅ to swing through
    // zero.
    for (frame, twist) in [
        (ReferenceFrame::Body, [0.0, 0.0, 0.0, 0.0, 0.4, 0.0]),
        (ReferenceFrame::WorldAligned, [0.0, 0.0, 0.0, 0.4, 0.0, 0.0]),
    ] {
        let mut r = Rig::new();
        let mut a = model::READY;
        a[4] = 0.05; // 3° from the wrist singularity
        start_at(&mut r, a);
        let mut speed = 0.0f32;
        // Renewed before each deadline, as a host holding a jog key does: one move.
        let mut id = 0;
        for _ in 0..6 {
            id = r.move_id(Command::Jog {
                twist,
                frame,
                duration_ms: 400,
            });
            let (status, s, _) = run_checked(&mut r, id, 300);
            assert_eq!(status, None, "{frame:?}: the jog ended early");
            speed = speed.max(s);
        }
        r.ok(Command::Stop);
        let (status, _, _) = run_checked(&mut r, id, 2000);
        assert_eq!(status, Some(MoveStatus::Stopped));
        settle(&mut r);
        assert!(r.speed() < 1e-6, "{frame:?}: not stopped");
        println!(
            "figure: singularity, wrist (jog in the {frame:?} frame from θ5 = 0.05, 3° off the wrist singularity, 2.4 s): max joint speed {speed:.3} rad/s (limit 3.15), final q5 {:.3}",
            r.plant.positions()[4]
        );
    }
}

#[test]
fn a_line_out_of_the_workspace_is_refused_and_a_jog_stretches_the_elbow() {
    let mut r = Rig::new();
    start_at(&mut r, model::READY);
    // 1.5 m out along the current tool direction: past the UR5's ~0.95 m reach, so the
    // elbow straightens (θ₃ → 0) while the error cannot vanish.
    let g = pose_of(model::READY);
    let dir = g.translation.normalize();
    let goal = Pose::new(g.rotation, dir * 1.5);
    // A straight line out of the workspace is refused before it starts; nothing moves.
    assert_eq!(
        r.request(Command::MoveToPose {
            target: WirePose::from_pose(&goal),
            tolerance: tol(),
        }),
        Err(Refusal::PathUnreachable)
    );
    r.run(200);
    assert_eq!(r.ctl.mode(), Mode::Hold);
    assert!(r.speed() < 1e-3);
    // A jog outward stretches the elbow toward the singularity: bounded speeds, and it
    // ends at its deadline instead of running away.
    let dir = [dir.x * 0.1, dir.y * 0.1, dir.z * 0.1, 0.0, 0.0, 0.0];
    let mut speed = 0.0f32;
    let mut id = 0;
    for _ in 0..12 {
        id = r.move_id(Command::Jog {
            twist: dir,
            frame: ReferenceFrame::WorldAligned,
            duration_ms: 400,
        });
        let (status, s, _) = run_checked(&mut r, id, 300);
        assert_eq!(status, None);
        speed = speed.max(s);
    }
    r.ok(Command::Stop);
    let (status, _, _) = run_checked(&mut r, id, 3000);
    assert_eq!(status, Some(MoveStatus::Stopped));
    settle(&mut r);
    let q3 = r.plant.positions()[2];
    println!(
        "figure: singularity, elbow (the line 1.5 m out is refused; a 3.6 s outward jog instead): max joint speed {speed:.3} rad/s (limit 3.15), final θ3 {q3:.3} (from {:.3})",
        model::READY[2]
    );
    assert!(
        q3.abs() < model::READY[2].abs(),
        "the elbow should straighten"
    );
}

#[test]
fn moves_past_the_shoulder_singularity() {
    let mut r = Rig::new();
    // Wrist centre over axis 1: the target pose puts the tool above the base. Reach it
    // from both sides, then jog across it.
    let mut a = model::READY;
    a[0] = 0.6;
    start_at(&mut r, a);
    let mut over = [0.0, -1.57, 0.0, -1.57, 0.0, 0.0]; // straight up: wrist centre on z
    over[1] = -1.4;
    over[2] = 0.25;
    let goal = pose_of(over);
    let e0 = (pose_of(a).translation - goal.translation).norm();
    // A straight line onto the singularity may be refused; a joint move gets there.
    let id = match r.request(Command::MoveToPose {
        target: WirePose::from_pose(&goal),
        tolerance: tol(),
    }) {
        Ok(Reply::MoveStarted { move_id }) => move_id,
        Err(Refusal::PathUnreachable) => r.move_id(Command::MoveJoints { target: jv(&over) }),
        other => panic!("{other:?}"),
    };
    let (status, speed, err) = run_checked(&mut r, id, 30_000);
    settle(&mut r);
    println!("figure: singularity, shoulder (move over axis 1, then base jogs across): {status:?}, max joint speed {speed:.3} rad/s (limit 3.15), max error {err:.3} m");
    assert!(status.is_some(), "the move never ended");
    assert!(err <= e0 + 0.02);
    for sign in [1.0f32, -1.0] {
        let id = r.move_id(Command::Jog {
            twist: [0.08 * sign, 0.0, 0.0, 0.0, 0.0, 0.0],
            frame: ReferenceFrame::WorldAligned,
            duration_ms: 800,
        });
        let (status, s, _) = run_checked(&mut r, id, 3000);
        assert!(status.is_some() && s <= model::UR5_VELOCITY_LIMIT * 1.0001);
        settle(&mut r);
    }
    let q: Joints<f32, DOF> = Joints::from(r.plant.positions());
    assert!(q.iter().all(|x| x.is_finite()));
}
