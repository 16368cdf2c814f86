//! The review's harness kept as a property: random streams of motion commands (joint
//! moves, scaled moves, lines, jogs, stops), non-finite and extreme values, narrowed
//! models uploaded at random, e-stops and clears, and stalls of the loop, at 1 kHz.
//! On every tick that is not an e-stop's, what the drives are sent stays within each
//! joint's velocity, acceleration and jerk limits, and no joint is driven further past
//! a position limit than it was when that limit was set.

// Joint indices read the rows, the limits and the positions in step.
#![allow(clippy::needless_range_loop)]

mod rig;

use chasles_firmware::model;
use chasles_wire::*;
use proptest::prelude::*;
use rig::*;

#[derive(Clone, Debug)]
// A test's step list: the size of a command does not matter here.
#[allow(clippy::large_enum_variant)]
enum Step {
    Send(Command),
    /// A narrowed model: each joint's range shrunk by the fractions (of the distance
    /// to the arm's position, so the arm may end up outside), rates scaled.
    Narrow([f32; DOF], f32),
    /// The loop misses this many ticks (the plant moves on with the held command).
    Stall(u32),
    Run(u32),
}

fn value() -> impl Strategy<Value = f32> {
    prop_oneof![
        8 => -1.0f32..1.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(-1e30f32),
    ]
}

fn command() -> impl Strategy<Value = Command> {
    let target = proptest::array::uniform6(-1.0f32..1.0).prop_map(|d| jv(&near_ready(d)));
    prop_oneof![
        3 => target.clone().prop_map(|target| Command::MoveJoints { target }),
        2 => (target, 0.01f32..1.0, 0.01f32..1.0).prop_map(|(target, s, a)| {
            Command::MoveJointsScaled {
                target,
                scale: MotionScale { speed: s, accel: a },
            }
        }),
        1 => proptest::array::uniform6(value()).prop_map(|d| Command::MoveJoints {
            target: jv(&d),
        }),
        2 => (proptest::array::uniform3(-0.1f32..0.1), 0.1f32..1.0).prop_map(|(dp, s)| {
            let g = pose_of(model::READY);
            let mut w = WirePose::from_pose(&g);
            for (t, d) in w.translation.iter_mut().zip(dp) {
                *t += d;
            }
            Command::MoveLine {
                target: w,
                tolerance: tol(),
                scale: MotionScale { speed: s, accel: s },
            }
        }),
        3 => (proptest::array::uniform6(value()), any::<bool>(), 1u16..400).prop_map(
            |(t, body, d)| Command::Jog {
                twist: [t[0] * 0.25, t[1] * 0.25, t[2] * 0.25, t[3], t[4], t[5]],
                frame: if body { ReferenceFrame::Body } else { ReferenceFrame::WorldAligned },
                duration_ms: d,
            }
        ),
        2 => Just(Command::Stop),
        1 => Just(Command::EStop),
        1 => Just(Command::ClearFault { fault: Fault::EStop }),
        1 => Just(Command::Heartbeat),
    ]
}

fn step() -> impl Strategy<Value = Step> {
    prop_oneof![
        6 => command().prop_map(Step::Send),
        1 => (proptest::array::uniform6(0.0f32..1.2), 0.05f32..1.0)
            .prop_map(|(f, s)| Step::Narrow(f, s)),
        1 => prop_oneof![Just(1u32), Just(4), Just(20), Just(300), 1u32..10]
            .prop_map(Step::Stall),
        4 => (1u32..600).prop_map(Step::Run),
    ]
}

/// What was sent, tick by tick, with the limits in force and whether the tick was an
/// e-stop's (a latched e-stop: zero at once is its point).
struct Watch {
    rows: Vec<Row>,
    /// Per joint, the furthest past a limit the joint may be (where it was when the
    /// limit was set, or the limit itself).
    allowed: [(f32, f32); DOF],
}

/// One tick's command, whether it was an e-stop's, and the acceleration and jerk
/// limits it was computed under (a model taken at rest changes them between ticks:
/// the ticks before the change are held to the limits of their time).
#[derive(Clone, Copy)]
struct Row {
    v: [f32; DOF],
    estop: bool,
    rates: [(f32, f32); DOF],
}

impl Row {
    fn of(r: &Rig) -> Self {
        let lim = r.ctl.chain().limits();
        Self {
            v: r.ctl.commanded(),
            estop: r.ctl.fault() == Some(Fault::EStop),
            rates: core::array::from_fn(|i| (lim[i].acceleration, lim[i].jerk)),
        }
    }
}

impl Watch {
    fn new(r: &Rig) -> Self {
        let lim = r.ctl.chain().limits();
        Self {
            rows: vec![Row::of(r)],
            allowed: core::array::from_fn(|i| (lim[i].lower, lim[i].upper)),
        }
    }

    fn tick(&mut self, r: &Rig) -> Result<(), TestCaseError> {
        let v = r.ctl.commanded();
        self.rows.push(Row::of(r));
        let lim = r.ctl.chain().limits();
        let q = r.plant.positions();
        prop_assert!(
            r.ctl.fault() != Some(Fault::StopTimeout),
            "a stop timed out"
        );
        for i in 0..DOF {
            prop_assert!(v[i].is_finite());
            prop_assert!(
                v[i].abs() <= lim[i].velocity * 1.0001,
                "joint {i}: speed {} > {}",
                v[i],
                lim[i].velocity
            );
            let (lo, hi) = self.allowed[i];
            prop_assert!(
                q[i] >= lo - 2e-3 && q[i] <= hi + 2e-3,
                "joint {i} at {} driven past [{lo}, {hi}]",
                q[i]
            );
        }
        let n = self.rows.len();
        if n >= 2 {
            let (a, b) = (self.rows[n - 2], self.rows[n - 1]);
            if !a.estop && !b.estop {
                for i in 0..DOF {
                    let acc = (b.v[i] - a.v[i]).abs() / DT;
                    let most = b.rates[i].0;
                    prop_assert!(
                        acc <= most * 1.001 + 1e-3,
                        "joint {i}: acceleration {acc} > {most}"
                    );
                }
            }
        }
        if n >= 3 {
            let (a, b, c) = (self.rows[n - 3], self.rows[n - 2], self.rows[n - 1]);
            if !a.estop && !b.estop && !c.estop {
                for i in 0..DOF {
                    let j = ((c.v[i] - b.v[i]) - (b.v[i] - a.v[i])).abs() / (DT * DT);
                    let most = b.rates[i].1.max(c.rates[i].1);
                    prop_assert!(
                        j <= most * 1.01 + 1.0,
                        "joint {i}: jerk {j} > {most} at tick {} in {:?} ({:?}), v {} {} {}",
                        n,
                        r.ctl.mode(),
                        r.ctl.fault(),
                        a.v[i],
                        b.v[i],
                        c.v[i]
                    );
                }
            }
        }
        Ok(())
    }
}

/// Runs `steps`, checking every tick.
fn run_steps(steps: Vec<Step>) -> Result<(), TestCaseError> {
    let mut r = Rig::new();
    let mut w = Watch::new(&r);
    for s in steps {
        match s {
            Step::Send(c) => {
                r.send(c);
                r.step();
                w.tick(&r)?;
            }
            Step::Narrow(f, s) => {
                let Reply::Model(mut m) = r.ok(Command::GetModel) else {
                    panic!("no model")
                };
                w.tick(&r)?;
                let q = r.plant.positions();
                for ((l, fi), qi) in m.limits.iter_mut().zip(f).zip(q) {
                    l.lower += fi * (qi - l.lower).max(0.0);
                    l.upper -= fi * (l.upper - qi).max(0.0);
                    l.velocity *= s;
                    l.acceleration *= s;
                    l.jerk *= s;
                }
                let before = *r.ctl.chain().limits();
                r.send(Command::SetModel(m));
                r.step();
                w.tick(&r)?;
                let lim = *r.ctl.chain().limits();
                let q = r.plant.positions();
                let v = r.ctl.commanded();
                // Where the arm is, and its braking distance when it still moves (a
                // model is taken only at rest: a refused upload leaves a move, or
                // the stop after a stall, running under the old limits, whose
                // allowance stays).
                let taken = lim != before;
                for i in 0..DOF {
                    let (sp, l) = (v[i].abs(), lim[i]);
                    let brake = sp * (sp / l.acceleration + 2.0 * l.acceleration / l.jerk);
                    let lo = if v[i] < 0.0 { q[i] - brake } else { q[i] };
                    let hi = if v[i] > 0.0 { q[i] + brake } else { q[i] };
                    let mut a = (l.lower.min(lo), l.upper.max(hi));
                    if !taken {
                        a = (a.0.min(w.allowed[i].0), a.1.max(w.allowed[i].1));
                    }
                    w.allowed[i] = a;
                }
            }
            Step::Stall(k) => {
                for _ in 0..k {
                    r.plant.advance();
                    r.now += 1;
                }
                // Where the held command took the arm meanwhile is not the
                // controller's doing, nor the braking distance from there.
                let q = r.plant.positions();
                let v = r.ctl.commanded();
                let lim = *r.ctl.chain().limits();
                for i in 0..DOF {
                    let (s, l) = (v[i].abs(), lim[i]);
                    let brake = s * (s / l.acceleration + 2.0 * l.acceleration / l.jerk);
                    let a = &mut w.allowed[i];
                    let lo = if v[i] < 0.0 { q[i] - brake } else { q[i] };
                    let hi = if v[i] > 0.0 { q[i] + brake } else { q[i] };
                    *a = (a.0.min(lo), a.1.max(hi));
                }
                r.step();
                w.tick(&r)?;
            }
            Step::Run(k) => {
                for t in 0..k {
                    if t % 100 == 0 {
                        r.send(Command::Heartbeat);
                    }
                    r.step();
                    w.tick(&r)?;
                }
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn random_streams_keep_every_tick_within_the_limits(
        steps in proptest::collection::vec(step(), 1..30),
    ) {
        run_steps(steps)?;
    }
}

/// A joint move re-sent after a missed-tick stall, whose feedback then took the
/// command into the velocity limit at 1.2 rad/s²: the clamp cut the acceleration in
/// one tick (a jerk of 220 rad/s³, twice the limit). The approach to the limit is now
/// jerk-limited.
#[test]
fn the_command_meets_the_velocity_limit_within_the_jerk_limit() {
    let pose = WirePose {
        rotation: [
            [0.454_579_3, -0.083_803_535, -0.886_755_17],
            [-0.820_856_33, 0.347_052_7, -0.453_595_94],
            [0.345_763_7, 0.934_093_95, 0.088_972_31],
        ],
        translation: [-0.587_874_5, -0.146_480_95, 0.320_492_86],
    };
    let ready = [0.0, -1.2, 1.4, -0.3, 1.1, 0.4];
    let steps = vec![
        Step::Send(Command::MoveJoints {
            target: JointVec::from_slice(&[
                0.0,
                0.961_766_24,
                0.139_712_77,
                -0.426_079_2,
                0.205_907_58,
                0.0,
            ])
            .unwrap(),
        }),
        Step::Run(413),
        Step::Run(565),
        Step::Send(Command::MoveLine {
            target: pose,
            tolerance: Tolerance {
                position: 0.001,
                orientation: 0.005,
            },
            scale: MotionScale {
                speed: 0.239_661_25,
                accel: 0.239_661_25,
            },
        }),
        Step::Run(456),
        Step::Send(Command::MoveJoints {
            target: JointVec::from_slice(&ready).unwrap(),
        }),
        Step::Stall(4),
        Step::Send(Command::MoveJoints {
            target: JointVec::from_slice(&ready).unwrap(),
        }),
        Step::Run(29),
        Step::Run(339),
    ];
    run_steps(steps).unwrap();
}
