//! Straight-line moves over random reachable segments, closed loop in the controller
//! with the simulated plant, on the UR5-class built-in model and on a 7-DoF redundant
//! arm: the tool stays within 1 mm of the segment, reaches the target, no joint leaves
//! its limits, and the command never changes by more than `a_max·dt` per tick.

use chasles_core::{chain_from_dh, Chain, DhConvention, DhRow, JointLimits, Joints, Pose, Vec3};
use chasles_firmware::hardware::{JointIo, NoChannel, TickSource};
use chasles_firmware::{model, Config, Controller, Identity, Plant};
use chasles_wire::{Command, CostUnit, MotionScale, MoveStatus, Reply, Tolerance, WirePose};
use proptest::prelude::*;

struct Clock(core::cell::Cell<u32>);
impl TickSource for Clock {
    fn now(&self) -> u32 {
        self.0.get()
    }
    fn step_cost(&self) -> u32 {
        0
    }
}

/// A 7-DoF redundant arm (Panda-like modified DH), f32.
fn arm7() -> Chain<f32, 7> {
    const H: f32 = core::f32::consts::FRAC_PI_2;
    let a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088];
    let al = [0.0, -H, H, H, -H, H, H];
    let d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0];
    let rows: [DhRow<f32>; 7] = core::array::from_fn(|i| DhRow::revolute(a[i], al[i], d[i], 0.0));
    let tool = Pose::from_translation(Vec3::new(0.0, 0.0, 0.107));
    chain_from_dh(
        &rows,
        DhConvention::Modified,
        &tool,
        [JointLimits::new(-2.8, 2.8, 2.0); 7],
    )
    .unwrap()
}

const PANDA_READY: [f32; 7] = [0.0, -0.5, 0.0, -2.2, 0.0, 1.8, 0.8];

#[derive(Debug)]
enum Outcome {
    Refused,
    Done {
        status: MoveStatus,
        off_line: f32,
        end_error: f32,
        accel_ratio: f32,
        limits_ok: bool,
    },
}

fn run_line<const N: usize>(chain: Chain<f32, N>, q0: [f32; N], goal: &Pose<f32>) -> Outcome {
    let lim = *chain.limits();
    let mut plant = Plant::new(
        q0,
        lim.map(|l| l.lower - 0.2),
        lim.map(|l| l.upper + 0.2),
        10.0,
        1e-3,
    );
    let mut ctl = Controller::try_new(
        chain,
        Config::default(),
        Identity::new("t", CostUnit::Cycles),
    )
    .unwrap();
    let clock = Clock(core::cell::Cell::new(1));
    ctl.tick(&mut plant, &mut NoChannel, &clock);
    let _ = ctl.handle(Command::SetWatchdog { timeout_ms: 10_000 });
    let start = chain.fk(&Joints::from(q0));
    let reply = ctl.handle(Command::MoveLine {
        target: WirePose::from_pose(goal),
        tolerance: Tolerance {
            position: 5e-4,
            orientation: 5e-3,
        },
        scale: MotionScale::FULL,
    });
    match reply {
        Ok(Reply::MovePlanned { .. }) => {}
        Err(chasles_wire::Refusal::PathUnreachable) => return Outcome::Refused,
        other => panic!("{other:?}"),
    }
    let d = goal.translation - start.translation;
    let dn = d.norm().max(1e-9);
    let (mut off, mut ratio, mut limits_ok) = (0f32, 0f32, true);
    let mut prev = ctl.commanded();
    for _ in 0..20_000 {
        plant.advance();
        clock.0.set(clock.0.get() + 1);
        ctl.tick(&mut plant, &mut NoChannel, &clock);
        let v = ctl.commanded();
        for i in 0..N {
            ratio = ratio.max((v[i] - prev[i]).abs() / (lim[i].acceleration * 1e-3));
        }
        prev = v;
        let q = plant.read_positions().unwrap();
        limits_ok &= q.iter().zip(lim.iter()).all(|(x, l)| l.contains(*x));
        let p = chain.fk(&Joints::from(q)).translation - start.translation;
        off = off.max(p.cross(&d).norm() / dn);
        if ctl.last_move().status != MoveStatus::Active {
            break;
        }
    }
    let end = chain.fk(&Joints::from(plant.read_positions().unwrap()));
    Outcome::Done {
        status: ctl.last_move().status,
        off_line: off,
        end_error: (end.translation - goal.translation).norm(),
        accel_ratio: ratio,
        limits_ok,
    }
}

fn check(o: &Outcome) -> Result<bool, TestCaseError> {
    match o {
        Outcome::Refused => Ok(false),
        Outcome::Done {
            status,
            off_line,
            end_error,
            accel_ratio,
            limits_ok,
        } => {
            prop_assert_eq!(*status, MoveStatus::Reached, "{:?}", o);
            prop_assert!(*off_line <= 1e-3, "{:?}", o);
            prop_assert!(*end_error <= 1e-3, "{:?}", o);
            prop_assert!(*accel_ratio <= 1.0 + 1e-3, "{:?}", o);
            prop_assert!(*limits_ok, "{:?}", o);
            Ok(true)
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn random_segments_on_the_ur5(
        dq in prop::array::uniform6(-0.3f32..0.3),
        dg in prop::array::uniform6(-0.4f32..0.4),
    ) {
        let chain = model::ur5().unwrap();
        let mut q0 = model::READY;
        for (q, d) in q0.iter_mut().zip(dq) { *q += d; }
        let mut qg = q0;
        for (q, d) in qg.iter_mut().zip(dg) { *q += d; }
        let goal = chain.fk(&Joints::from(qg));
        let o = run_line(chain, q0, &goal);
        prop_assume!(check(&o)?);
    }

    #[test]
    fn random_segments_on_a_7_dof_arm(
        dq in prop::array::uniform7(-0.3f32..0.3),
        dg in prop::array::uniform7(-0.4f32..0.4),
    ) {
        let chain = arm7();
        let mut q0 = PANDA_READY;
        for (q, d) in q0.iter_mut().zip(dq) { *q += d; }
        let mut qg = q0;
        for (q, d) in qg.iter_mut().zip(dg) { *q += d; }
        let goal = chain.fk(&Joints::from(qg));
        let o = run_line(chain, q0, &goal);
        prop_assume!(check(&o)?);
    }
}

/// Most random segments between nearby configurations are feasible straight lines: the
/// check before a move does not refuse them wholesale.
#[test]
fn most_nearby_segments_are_accepted() {
    let chain = model::ur5().unwrap();
    let mut accepted = 0;
    let n = 20;
    for k in 0..n {
        let s = k as f32 / n as f32;
        let dg = [0.3 * s, -0.2, 0.25 - 0.5 * s, 0.2, -0.3 * s, 0.4];
        let mut qg = model::READY;
        for (q, d) in qg.iter_mut().zip(dg) {
            *q += d;
        }
        let goal = chain.fk(&Joints::from(qg));
        if check(&run_line(chain, model::READY, &goal)).unwrap() {
            accepted += 1;
        }
    }
    assert!(accepted >= n * 8 / 10, "{accepted}/{n}");
}
