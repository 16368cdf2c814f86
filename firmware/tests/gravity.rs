//! Link inertias on the device: the upload (validated, refused per cause, cleared by a
//! model upload), the gravity torques in telemetry, and the torque feed-forward a
//! torque-capable drive receives (RNEA of the commanded state; zeros after an e-stop).

mod rig;

use chasles_core::{DynamicChain, Joints, LinkInertia, Mat3, Vec3};
use chasles_firmware::hardware::{JointError, JointIo};
use chasles_firmware::{model, Plant};
use chasles_wire::*;
use rig::*;

/// A UR5-like set of link inertias in base coordinates at home: UR's published masses
/// and centres of mass with cylinder-like tensors, and off-diagonal terms so the test
/// exercises the whole tensor.
fn inertias() -> WireInertias {
    const LINKS: [(f32, [f32; 3], [f32; 6]); DOF] = [
        (
            3.7,
            [0.0, -0.0019, 0.0635],
            [0.0103, 0.0, 0.0, 0.0103, 0.0, 0.0067],
        ),
        (
            8.393,
            [-0.2125, -0.1134, 0.0892],
            [0.0151, 0.001, 0.0, 0.1339, 0.0, 0.1339],
        ),
        (
            2.275,
            [-0.6672, -0.0265, 0.0892],
            [0.0041, 0.0, 0.0005, 0.0312, 0.0, 0.0312],
        ),
        (
            1.219,
            [-0.8172, -0.1073, 0.0728],
            [0.0026, 0.0, 0.0, 0.0022, 0.0002, 0.0026],
        ),
        (
            1.219,
            [-0.8172, -0.1255, -0.0037],
            [0.0026, 0.0, 0.0, 0.0026, 0.0, 0.0022],
        ),
        (
            0.1879,
            [-0.8172, -0.1903, -0.0055],
            [0.0001, 0.0, 0.0, 0.00013, 0.0, 0.0001],
        ),
    ];
    LINKS
        .iter()
        .map(|(m, c, i)| WireInertia {
            mass: *m,
            com: *c,
            inertia: *i,
        })
        .collect()
}

/// The same model in f64, built independently of the wire conversion.
fn reference(links: &WireInertias) -> DynamicChain<f64, DOF> {
    let chain = model::ur5().unwrap().cast::<f64>();
    let mut l = [LinkInertia::<f64>::zero(); DOF];
    for (o, w) in l.iter_mut().zip(links.iter()) {
        let i = w.inertia.map(f64::from);
        let tensor = Mat3::new(i[0], i[1], i[2], i[1], i[3], i[4], i[2], i[4], i[5]);
        let c = Vec3::new(w.com[0].into(), w.com[1].into(), w.com[2].into());
        *o = LinkInertia::new(f64::from(w.mass), c, tensor).unwrap();
    }
    DynamicChain::from_base_inertias(chain, &l).unwrap()
}

fn f64s(v: &[f32]) -> Joints<f64, DOF> {
    Joints::from_iterator(v.iter().map(|x| f64::from(*x)))
}

#[track_caller]
fn assert_rel(got: &[f32], want: &Joints<f64, DOF>, rel: f64) {
    assert_eq!(got.len(), DOF);
    let err = (f64s(got) - want).amax();
    assert!(
        err <= rel * want.amax(),
        "got {got:?}, want {want:?}: error {err:e} > {rel:e} x {:e}",
        want.amax()
    );
}

/// The plant, recording the torque feed-forward of every tick.
struct TorqueDrive<'a> {
    plant: &'a mut Plant<DOF>,
    log: &'a mut Vec<[f32; DOF]>,
}

impl JointIo<DOF> for TorqueDrive<'_> {
    fn read_positions(&mut self) -> Result<[f32; DOF], JointError> {
        self.plant.read_positions()
    }
    fn command_velocities(&mut self, v: &[f32; DOF]) -> Result<(), JointError> {
        self.plant.command_velocities(v)
    }
    fn feed_forward_torques(&mut self, tau: &[f32; DOF]) {
        self.log.push(*tau);
    }
}

/// One tick through the recording drive.
fn step_recording(r: &mut Rig, log: &mut Vec<[f32; DOF]>) {
    r.plant.advance();
    r.now += 1;
    let mut drive = TorqueDrive {
        plant: &mut r.plant,
        log,
    };
    r.ctl.tick(&mut drive, &mut r.channel, &rig::Clock(r.now));
    r.drain();
}

fn get_inertias(r: &mut Rig) -> WireInertias {
    match r.ok(Command::GetInertias) {
        Reply::Inertias { links } => links,
        other => panic!("{other:?}"),
    }
}

/// The rig with a long watchdog (these tests send nothing while the arm moves).
fn rig() -> Rig {
    let mut r = Rig::new();
    r.ok(Command::SetWatchdog { timeout_ms: 10_000 });
    r
}

fn set(r: &mut Rig, links: WireInertias) -> Result<Reply, Refusal> {
    r.request(Command::SetInertias { links })
}

#[test]
fn telemetry_reports_gravity_torques_at_the_measured_positions() {
    let mut r = rig();
    assert_eq!(r.state().gravity_torque, None, "no inertias: no g(q)");
    assert_eq!(get_inertias(&mut r).len(), 0);
    assert_eq!(set(&mut r, inertias()), Ok(Reply::Done));
    assert_eq!(get_inertias(&mut r), inertias());
    let d = reference(&inertias());

    // At rest, and along a joint move (the state reply and periodic telemetry).
    let t = r.state();
    assert_rel(
        t.gravity_torque.as_ref().unwrap(),
        &d.gravity_torques(&f64s(&t.positions)),
        1e-4,
    );
    r.ok(Command::SetTelemetry { period_ticks: 7 });
    let id = r.move_id(Command::MoveJoints {
        target: jv(&near_ready([0.4, -0.3, 0.5, 0.2, -0.4, 0.3])),
    });
    r.run_until(20_000, |r| r.finished(id).is_some()).unwrap();
    assert_eq!(r.finished(id), Some(MoveStatus::Reached));
    assert!(r.telemetry.len() > 20, "{} frames", r.telemetry.len());
    let mut spread = 0f64;
    let first = f64s(r.telemetry[0].gravity_torque.as_ref().unwrap());
    for t in &r.telemetry {
        let g = t.gravity_torque.as_ref().expect("g(q) in every frame");
        let want = d.gravity_torques(&f64s(&t.positions));
        assert_rel(g, &want, 1e-4);
        spread = spread.max((f64s(g) - first).amax());
    }
    assert!(spread > 0.5, "g(q) changed along the move by {spread} N m");
    assert!(d.gravity_torques(&f64s(&t.positions)).amax() > 5.0);
}

#[test]
fn a_torque_drive_gets_the_inverse_dynamics_of_the_commanded_state_and_zeros_after_an_estop() {
    let mut r = rig();
    let mut log = Vec::new();
    // Without inertias: zeros every tick.
    step_recording(&mut r, &mut log);
    assert_eq!(log, vec![[0.0; DOF]]);

    assert_eq!(set(&mut r, inertias()), Ok(Reply::Done));
    let d = reference(&inertias());
    log.clear();
    step_recording(&mut r, &mut log);
    // At rest (idle): the feed-forward is g(q).
    assert_rel(&log[0], &d.gravity_torques(&f64s(&r.ctl.positions())), 1e-4);

    r.send(Command::MoveJoints {
        target: jv(&near_ready([0.8, -0.6, 0.9, 0.7, -0.8, 0.9])),
    });
    let mut dynamic = 0f64;
    for _ in 0..600 {
        log.clear();
        step_recording(&mut r, &mut log);
        assert_eq!(log.len(), 1, "one feed-forward per tick");
        let q = f64s(&r.ctl.positions());
        let cmd = r.ctl.commanded_state();
        let qd = Joints::from_iterator(cmd.iter().map(|c| f64::from(c.velocity)));
        let qdd = Joints::from_iterator(cmd.iter().map(|c| f64::from(c.acceleration)));
        let want = d.inverse_dynamics(&q, &qd, &qdd, None);
        assert_rel(&log[0], &want, 1e-4);
        dynamic = dynamic.max((want - d.gravity_torques(&q)).amax());
    }
    assert_eq!(r.ctl.mode(), Mode::JointMove);
    assert!(
        dynamic > 0.1,
        "the move's inertial torques are visible ({dynamic} N m)"
    );

    // The e-stop tick and every tick after it: zeros (g(q) is still reported).
    r.send(Command::EStop);
    log.clear();
    for _ in 0..50 {
        step_recording(&mut r, &mut log);
    }
    assert_eq!(r.ctl.fault(), Some(Fault::EStop));
    assert!(log.iter().all(|t| *t == [0.0; DOF]), "{:?}", log[0]);
    assert!(r.state().gravity_torque.is_some());
}

#[test]
fn unphysical_inertias_are_refused_per_cause_and_change_nothing() {
    let mut r = rig();
    assert_eq!(set(&mut r, inertias()), Ok(Reply::Done));
    let before = r.state().gravity_torque;
    let with = |f: fn(&mut WireInertia)| {
        let mut l = inertias();
        f(&mut l[2]);
        l
    };
    let cases = [
        (
            with(|l| l.mass = -1.0),
            ModelError::Inertia {
                link: 2,
                error: WireInertiaError::NegativeMass,
            },
        ),
        (
            // xy larger than xx, yy allow: a negative eigenvalue.
            with(|l| l.inertia[1] = 0.1),
            ModelError::Inertia {
                link: 2,
                error: WireInertiaError::NotPositiveSemiDefinite,
            },
        ),
        (
            with(|l| l.inertia = [0.01, 0.0, 0.0, 0.01, 0.0, 0.05]),
            ModelError::Inertia {
                link: 2,
                error: WireInertiaError::TriangleInequality,
            },
        ),
        (
            with(|l| l.com[0] = f32::INFINITY),
            ModelError::Inertia {
                link: 2,
                error: WireInertiaError::NonFinite,
            },
        ),
        (
            inertias().iter().take(5).copied().collect(),
            ModelError::WrongJointCount {
                expected: 6,
                got: 5,
            },
        ),
        (
            inertias()
                .iter()
                .map(|_| WireInertia {
                    mass: 0.0,
                    com: [0.0; 3],
                    inertia: [0.0; 6],
                })
                .collect(),
            ModelError::NoInertia,
        ),
    ];
    for (links, error) in cases {
        assert_eq!(set(&mut r, links), Err(Refusal::InvalidModel(error)));
        assert_eq!(get_inertias(&mut r), inertias(), "after {error:?}");
        assert_eq!(r.state().gravity_torque, before);
    }

    // Refused while moving (as a model upload), taken while holding.
    let id = r.move_id(Command::MoveJoints {
        target: jv(&near_ready([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])),
    });
    assert_eq!(
        set(&mut r, WireInertias::new()),
        Err(Refusal::WrongMode {
            mode: Mode::JointMove
        })
    );
    assert_eq!(get_inertias(&mut r), inertias());
    r.run_until(20_000, |r| r.finished(id).is_some()).unwrap();
    assert_eq!(r.ctl.mode(), Mode::Hold);
    // An empty list clears them.
    assert_eq!(set(&mut r, WireInertias::new()), Ok(Reply::Done));
    assert_eq!(get_inertias(&mut r).len(), 0);
    assert_eq!(r.state().gravity_torque, None);
}

#[test]
fn a_model_upload_clears_the_inertias() {
    let mut r = rig();
    assert_eq!(set(&mut r, inertias()), Ok(Reply::Done));
    assert!(r.state().gravity_torque.is_some());
    let m = match r.ok(Command::GetModel) {
        Reply::Model(m) => m,
        other => panic!("{other:?}"),
    };
    assert_eq!(r.ok(Command::SetModel(m)), Reply::Done);
    assert_eq!(get_inertias(&mut r).len(), 0);
    assert_eq!(r.state().gravity_torque, None);
    let mut log = Vec::new();
    step_recording(&mut r, &mut log);
    assert_eq!(log, vec![[0.0; DOF]]);
    // A refused model upload keeps them.
    assert_eq!(set(&mut r, inertias()), Ok(Reply::Done));
    let mut bad = match r.ok(Command::GetModel) {
        Reply::Model(m) => m,
        other => panic!("{other:?}"),
    };
    bad.screws[0][5] = 2.0;
    assert!(r.request(Command::SetModel(bad)).is_err());
    assert_eq!(get_inertias(&mut r), inertias());
}
