//! Waypoint programs on the controller with the simulated plant, recorded at the
//! control rate (1 kHz): random programs of 3 to 10 joint waypoints on the UR5 and on
//! the 7-joint Panda stay within the velocity, acceleration and jerk limits on every
//! tick, pass every via point within its blend tolerance without stopping there, and
//! take less time than the same program stop-and-go (every blend 0). Programs with
//! lines stop before each line; the queue's bounds, its order and its name are
//! enforced; stop and e-stop end a program as they end a move.

mod rig;

use chasles_core::{robots, Chain, JointLimits};
use chasles_firmware::plant::TrueJoints;
use chasles_firmware::{board, model, Config, Controller, Identity, Plant};
use chasles_testkit::rng::Rng;
use chasles_wire::{self as wire, *};
use rig::{Channel, Clock, DT};

/// The real controller of an `N`-joint arm on the simulated plant, driven by frames.
struct Arm<const N: usize> {
    ctl: Controller<N>,
    plant: Plant<N>,
    channel: Channel,
    now: u32,
    rx: Decoder,
    seq: u32,
    responses: Vec<Response>,
    events: Vec<(u32, Event)>,
    /// A first-order lag of the joints' velocity behind the command (time constant,
    /// s) and the velocity it has reached: a drive that is not ideal.
    lag: Option<(f32, [f32; N])>,
}

impl<const N: usize> Arm<N> {
    fn new(chain: Chain<f32, N>, q0: [f32; N]) -> Self {
        let lim = *chain.limits();
        let cfg = Config::default();
        let plant = Plant::new(
            q0,
            lim.map(|l| l.lower - board::PLANT_END_STOP_MARGIN),
            lim.map(|l| l.upper + board::PLANT_END_STOP_MARGIN),
            board::PLANT_MAX_SPEED,
            1.0 / f32::from(cfg.tick_hz),
        );
        let ctl = Controller::try_new(chain, cfg, Identity::new("test", CostUnit::Cycles)).unwrap();
        let mut a = Self {
            ctl,
            plant,
            channel: Channel {
                write_cap: usize::MAX,
                ..Channel::default()
            },
            now: 0,
            rx: Decoder::new(),
            seq: 0,
            responses: Vec::new(),
            events: Vec::new(),
            lag: None,
        };
        a.step();
        a
    }

    fn step(&mut self) {
        if let Some((tau, v)) = &mut self.lag {
            // The command the controller sent last tick, followed with a lag.
            let cmd = self.plant.velocities();
            for (v, c) in v.iter_mut().zip(cmd) {
                *v += (c - *v) * DT / *tau;
            }
            self.plant.command(v);
            self.plant.advance();
            self.plant.command(&cmd);
        } else {
            self.plant.advance();
        }
        self.now += 1;
        self.ctl
            .tick(&mut self.plant, &mut self.channel, &Clock(self.now));
        for b in std::mem::take(&mut self.channel.outbox) {
            if let Some(r) = self.rx.push(b) {
                match wire::decode::<DeviceMsg>(r.unwrap()).unwrap() {
                    DeviceMsg::Response(r) => self.responses.push(r),
                    DeviceMsg::Event(e) => self.events.push((self.now, e)),
                    _ => {}
                }
            }
        }
    }

    fn send(&mut self, command: Command) -> u32 {
        self.seq += 1;
        let f = wire::encode(&Request {
            seq: self.seq,
            command,
        })
        .unwrap();
        self.channel.inbox.extend(f.iter());
        self.seq
    }

    fn request(&mut self, command: Command) -> Result<Reply, Refusal> {
        let seq = self.send(command);
        self.step();
        let i = self.responses.iter().position(|x| x.seq == seq).unwrap();
        self.responses.remove(i).result
    }

    /// Opens a program and appends `segments`; its name.
    fn upload(&mut self, segments: &[ProgramSegment]) -> u32 {
        let Ok(Reply::ProgramOpened { program }) = self.request(Command::ProgramClear) else {
            panic!("ProgramClear refused");
        };
        for (i, s) in segments.iter().enumerate() {
            let r = self.request(Command::ProgramAppend {
                program,
                index: i as u8,
                segment: s.clone(),
            });
            assert_eq!(r, Ok(Reply::ProgramAppended { count: i as u8 + 1 }));
        }
        program
    }
}

/// What a program run recorded at every tick.
struct Run<const N: usize> {
    /// The commanded velocities.
    rows: Vec<[f32; N]>,
    /// The measured positions.
    q: Vec<[f32; N]>,
    /// The ticks from `ProgramRun` to the program's end.
    ticks: usize,
    /// Each `SegmentFinished` as (row, segment, blended).
    ends: Vec<(usize, u8, bool)>,
    status: MoveStatus,
}

/// Uploads and runs `segments`, recording until the program ends (at most `max`
/// seconds), with a heartbeat every 100 ms as a host sends.
fn run<const N: usize>(arm: &mut Arm<N>, segments: &[ProgramSegment], max: f32) -> Run<N> {
    let program = arm.upload(segments);
    arm.events.clear();
    let mut rows = vec![arm.ctl.commanded()];
    let mut q = vec![arm.ctl.positions()];
    let Ok(Reply::ProgramStarted {
        move_id,
        segments: n,
        duration,
    }) = arm.request(Command::ProgramRun { program })
    else {
        panic!("ProgramRun refused");
    };
    assert_eq!(usize::from(n), segments.len());
    assert!(duration > 0.0);
    rows.push(arm.ctl.commanded());
    q.push(arm.ctl.positions());
    let start = arm.now;
    let mut status = None;
    let mut k = 0;
    while status.is_none() {
        assert!(
            k < (max * 1000.0) as usize,
            "the program did not end in {max} s"
        );
        if k % 100 == 0 {
            arm.send(Command::Heartbeat);
        }
        arm.step();
        rows.push(arm.ctl.commanded());
        q.push(arm.ctl.positions());
        status = arm.events.iter().find_map(|(_, e)| match e {
            Event::MoveFinished { move_id: m, status } if *m == move_id => Some(*status),
            _ => None,
        });
        k += 1;
    }
    let ends = arm
        .events
        .iter()
        .filter_map(|(t, e)| match e {
            Event::SegmentFinished {
                move_id: m,
                segment,
                blended,
            } if *m == move_id => Some(((t - start) as usize + 1, *segment, *blended)),
            _ => None,
        })
        .collect();
    // Let the hold settle before the next program.
    for _ in 0..50 {
        arm.step();
    }
    Run {
        rows,
        q,
        ticks: (arm.now - start) as usize - 50,
        ends,
        status: status.unwrap(),
    }
}

/// The largest ratio to its limit of each joint's commanded speed, acceleration and
/// jerk (first and second differences of the command over the tick).
fn worst_ratios<const N: usize>(lim: &[JointLimits<f32>; N], rows: &[[f32; N]]) -> [f32; 3] {
    let mut w = [0f32; 3];
    for (k, v) in rows.iter().enumerate() {
        for i in 0..N {
            w[0] = w[0].max(v[i].abs() / lim[i].velocity);
            if k >= 1 {
                let a = (v[i] - rows[k - 1][i]) / DT;
                w[1] = w[1].max(a.abs() / lim[i].acceleration);
            }
            if k >= 2 {
                let d2 = (v[i] - rows[k - 1][i]) - (rows[k - 1][i] - rows[k - 2][i]);
                w[2] = w[2].max(d2.abs() / (DT * DT) / lim[i].jerk);
            }
        }
    }
    w
}

fn joint_segment<const N: usize>(q: &[f32; N], speed: f32, blend: f32) -> ProgramSegment {
    ProgramSegment {
        target: SegmentTarget::Joints(JointVec::from_slice(q).unwrap()),
        scale: MotionScale { speed, accel: 1.0 },
        blend,
    }
}

/// A random program of 3 to 10 waypoints around `home` (each joint within `reach`,
/// inside the limits), random speed fractions, and blend tolerances between 5 % and
/// 30 % of the shorter of the two hops at each via point (a few via points stop: 0).
fn random_program<const N: usize>(
    g: &mut Rng,
    home: &[f32; N],
    lim: &[JointLimits<f32>; N],
    reach: f32,
) -> Vec<([f32; N], f32, f32)> {
    let n = 3 + (g.unit() * 8.0) as usize;
    let mut pts: Vec<[f32; N]> = Vec::new();
    while pts.len() < n {
        let p: [f32; N] = core::array::from_fn(|i| {
            let x = home[i] + reach * (2.0 * g.unit() as f32 - 1.0);
            x.clamp(lim[i].lower + 0.05, lim[i].upper - 0.05)
        });
        // Hops of at least 0.2 rad (max-norm).
        let prev = pts.last().unwrap_or(home);
        let hop = (0..N).fold(0f32, |m, i| m.max((p[i] - prev[i]).abs()));
        if hop >= 0.2 {
            pts.push(p);
        }
    }
    let hop = |a: &[f32; N], b: &[f32; N]| (0..N).fold(0f32, |m, i| m.max((a[i] - b[i]).abs()));
    (0..n)
        .map(|k| {
            let speed = 0.4 + 0.6 * g.unit() as f32;
            let blend = if k + 1 == n || g.unit() < 0.15 {
                0.0
            } else {
                let prev = if k == 0 { home } else { &pts[k - 1] };
                let shorter = hop(prev, &pts[k]).min(hop(&pts[k], &pts[k + 1]));
                shorter * (0.05 + 0.25 * g.unit() as f32)
            };
            (pts[k], speed, blend)
        })
        .collect()
}

/// What one random program showed: its time blended and stop-and-go, the worst limit
/// ratios, the largest miss of a via point beyond its tolerance, and the slowest
/// commanded speed around a blended via point.
struct Checked {
    blended: f32,
    stop_and_go: f32,
    ratios: [f32; 3],
    /// The largest closest approach to a blended via point over its tolerance.
    blend_ratio: f32,
    /// The largest closest approach to a stop (rad).
    stop_miss: f32,
    slowest: f32,
    blends: usize,
}

fn check_program<const N: usize>(arm: &mut Arm<N>, wps: &[([f32; N], f32, f32)]) -> Checked {
    let lim = *arm.ctl.chain().limits();
    let segs: Vec<_> = wps
        .iter()
        .map(|(q, s, b)| joint_segment(q, *s, *b))
        .collect();
    let r = run(arm, &segs, 60.0);
    assert_eq!(r.status, MoveStatus::Reached);
    // Every segment reported its end once, in order; the blended ones as blended.
    assert_eq!(r.ends.len(), wps.len());
    for (k, (row, seg, blended)) in r.ends.iter().enumerate() {
        assert_eq!(usize::from(*seg), k);
        assert_eq!(*blended, wps[k].2 > 0.0, "segment {k}");
        assert!(*row < r.rows.len());
    }
    let ratios = worst_ratios(&lim, &r.rows);
    let (mut blend_ratio, mut stop_miss) = (0f32, 0f32);
    let (mut slowest, mut blends) = (f32::INFINITY, 0);
    let mut from = 0;
    for (k, (w, _, blend)) in wps.iter().enumerate() {
        // The closest the measured arm came to the via point while its segment ran.
        let until = r.ends[k].0.min(r.q.len() - 1);
        let closest = r.q[from..=until]
            .iter()
            .map(|q| (0..N).fold(0f32, |m, i| m.max((q[i] - w[i]).abs())))
            .fold(f32::INFINITY, f32::min);
        if *blend == 0.0 {
            stop_miss = stop_miss.max(closest);
        } else {
            blend_ratio = blend_ratio.max(closest / blend);
            blends += 1;
            // Never stopped around the blend: the fastest joint's commanded speed over
            // the 20 ms either side of it.
            let (a, b) = (until.saturating_sub(20), (until + 20).min(r.rows.len() - 1));
            for row in &r.rows[a..=b] {
                slowest = slowest.min(row.iter().fold(0f32, |m, v| m.max(v.abs())));
            }
        }
        from = until;
    }
    let stops: Vec<_> = wps
        .iter()
        .map(|(q, s, _)| joint_segment(q, *s, 0.0))
        .collect();
    let s = run(arm, &stops, 60.0);
    assert_eq!(s.status, MoveStatus::Reached);
    assert!(s.ends.iter().all(|(_, _, b)| !b));
    let stop_ratios = worst_ratios(&lim, &s.rows);
    Checked {
        blended: r.ticks as f32 * DT,
        stop_and_go: s.ticks as f32 * DT,
        ratios: core::array::from_fn(|i| ratios[i].max(stop_ratios[i])),
        blend_ratio,
        stop_miss,
        slowest,
        blends,
    }
}

/// Runs `count` random programs and checks each; prints the figures.
fn random_programs<const N: usize>(
    name: &str,
    chain: Chain<f32, N>,
    home: [f32; N],
    seed: u64,
    count: usize,
) {
    let lim = *chain.limits();
    let mut arm = Arm::new(chain, home);
    let mut g = Rng(seed);
    let (mut worst, mut saved, mut total_blends) = ([0f32; 3], Vec::new(), 0);
    for p in 0..count {
        let wps = random_program(&mut g, &home, &lim, 0.8);
        let c = check_program(&mut arm, &wps);
        assert!(
            c.ratios.iter().all(|x| *x <= 1.01),
            "{name} program {p}: speed/accel/jerk {:?} of the limits",
            c.ratios
        );
        // A blended via point is passed within its tolerance; a stop is reached
        // within the joint tolerance (1 mrad).
        assert!(
            c.blend_ratio <= 1.0 && c.stop_miss <= 1e-3,
            "{name} program {p}: a via point passed at {} of its blend tolerance, \
             a stop at {} rad",
            c.blend_ratio,
            c.stop_miss
        );
        if c.blends > 0 {
            assert!(
                c.slowest > 1e-2,
                "{name} program {p}: the arm slowed to {} rad/s at a blended via point",
                c.slowest
            );
            assert!(
                c.blended < c.stop_and_go,
                "{name} program {p}: blended {} s, stop-and-go {} s",
                c.blended,
                c.stop_and_go
            );
        }
        println!(
            "{name} program {p}: {} waypoints, {} blended: {:.3} s (stop-and-go {:.3} s), \
             via points passed at <= {:.2} of their tolerance, slowest at a blend \
             {:.3} rad/s",
            wps.len(),
            c.blends,
            c.blended,
            c.stop_and_go,
            c.blend_ratio,
            c.slowest
        );
        for (w, x) in worst.iter_mut().zip(c.ratios) {
            *w = w.max(x);
        }
        total_blends += c.blends;
        saved.push(1.0 - c.blended / c.stop_and_go);
        // Back home for the next program.
        let back = run(&mut arm, &[joint_segment(&home, 1.0, 0.0)], 30.0);
        assert_eq!(back.status, MoveStatus::Reached);
    }
    let mean = saved.iter().sum::<f32>() / saved.len() as f32;
    println!(
        "{name}: {count} programs, {total_blends} blended via points; worst speed/accel/jerk \
         {:.3}/{:.3}/{:.3} of the limits; blended programs {:.0} % faster than stop-and-go \
         on average",
        worst[0],
        worst[1],
        worst[2],
        mean * 100.0
    );
}

#[test]
fn random_programs_on_the_ur5_blend_within_the_limits_and_beat_stop_and_go() {
    random_programs("UR5", model::ur5().unwrap(), model::READY, 26, 20);
}

fn panda() -> Chain<f32, 7> {
    let chain = robots::panda::<f32>().unwrap();
    let limits = robots::PANDA_LIMITS.map(|(lo, hi)| JointLimits::new(lo as f32, hi as f32, 2.0));
    chain.with_limits(limits).unwrap()
}

/// A Panda configuration away from its limits and singularities.
const PANDA_READY: [f32; 7] = [0.0, -0.6, 0.0, -2.2, 0.0, 1.8, 0.8];

#[test]
fn random_programs_on_a_7_joint_arm_blend_within_the_limits_and_beat_stop_and_go() {
    random_programs("Panda", panda(), PANDA_READY, 7, 15);
}

fn ur5_arm() -> Arm<6> {
    Arm::new(model::ur5().unwrap(), model::READY)
}

fn near_ready(dq: [f32; 6]) -> [f32; 6] {
    core::array::from_fn(|i| model::READY[i] + dq[i])
}

fn line_segment(q: [f32; 6], blend: f32) -> ProgramSegment {
    let pose = model::ur5().unwrap().fk(&q.into());
    ProgramSegment {
        target: SegmentTarget::Line {
            target: WirePose::from_pose(&pose),
            tolerance: Tolerance {
                position: 1e-3,
                orientation: 5e-3,
            },
        },
        scale: MotionScale {
            speed: 0.5,
            accel: 1.0,
        },
        blend,
    }
}

#[test]
fn lines_start_at_rest_and_blend_out_of_their_end_into_a_joint_segment() {
    let mut arm = ur5_arm();
    let a = near_ready([0.3, -0.2, 0.2, 0.1, 0.2, 0.1]);
    let b = near_ready([0.3, -0.25, 0.3, 0.1, 0.2, 0.1]);
    let c = near_ready([0.2, -0.3, 0.3, 0.2, 0.1, 0.1]);
    let d = near_ready([-0.2, 0.0, 0.1, 0.0, 0.0, 0.0]);
    // A blend asked for before a line is a stop (the line starts at rest); a line's
    // end blends into the joint segment after it within 5 mm of the tool's origin.
    let segs = [
        joint_segment(&a, 1.0, 0.1),
        line_segment(b, 0.005),
        line_segment(c, 0.005),
        joint_segment(&d, 1.0, 0.0),
    ];
    let r = run(&mut arm, &segs, 30.0);
    assert_eq!(r.status, MoveStatus::Reached);
    let ends: Vec<_> = r.ends.iter().map(|(_, s, b)| (*s, *b)).collect();
    assert_eq!(ends, [(0, false), (1, false), (2, true), (3, false)]);
    // Where the line blended, the tool was within 5 mm of the line's end and moving.
    let chain = model::ur5().unwrap();
    let (row, _, _) = r.ends[2];
    let end = chain.fk(&c.into()).translation;
    let closest = r.q[r.ends[1].0..=row]
        .iter()
        .map(|q| (chain.fk(&(*q).into()).translation - end).norm())
        .fold(f32::INFINITY, f32::min);
    assert!(closest <= 0.005, "{closest} m from the line's end");
    let speed = r.rows[row].iter().fold(0f32, |m, v| m.max(v.abs()));
    assert!(
        speed > 1e-2,
        "the arm stopped at the blended line end: {speed}"
    );
    // At rest where each line starts (the arm within the joint tolerance of a, at
    // the end of the first line's ramp).
    for (row, seg, _) in &r.ends[..2] {
        let q = r.q[*row];
        let w = if *seg == 0 { a } else { b };
        let off = (0..6).fold(0f32, |m, i| m.max((q[i] - w[i]).abs()));
        assert!(
            off < 5e-3,
            "segment {seg} ended {off} rad from its end point"
        );
    }
    let ratios = worst_ratios(arm.ctl.chain().limits(), &r.rows);
    assert!(ratios.iter().all(|x| *x <= 1.01), "{ratios:?}");
    assert!((arm.ctl.positions().iter().zip(d.iter())).all(|(x, y)| (x - y).abs() < 2e-3));
}

/// Two lines back to back on drives whose velocity lags the command by 80 ms: the first
/// line's profile ends with the tool inside its (loose) tolerance but the feedback
/// still moving the arm. A line starts at rest, so the controller ramps the command to
/// a stop first (the mode is `Stopping` between the lines) instead of starting the
/// second line while the output guard still brakes the first one's motion: the
/// second line stays straight, and the command within the limits throughout.
#[test]
fn a_line_that_ends_moving_ramps_to_a_stop_before_the_next_line() {
    let mut arm = ur5_arm();
    let lag = 0.08;
    let a = near_ready([0.3, -0.2, 0.2, 0.1, 0.2, 0.1]);
    let b = near_ready([0.3, -0.3, 0.35, 0.1, 0.2, 0.1]);
    let c = near_ready([0.1, -0.3, 0.35, 0.2, 0.1, 0.1]);
    let mut first = line_segment(b, 0.0);
    first.scale = MotionScale::FULL;
    if let SegmentTarget::Line { tolerance, .. } = &mut first.target {
        // Loose enough that the line is done while the lag is still taken up.
        *tolerance = Tolerance {
            position: 2e-2,
            orientation: 0.2,
        };
    }
    let segs = [joint_segment(&a, 1.0, 0.0), first, line_segment(c, 0.0)];
    let program = arm.upload(&segs);
    arm.lag = None;
    let Ok(Reply::ProgramStarted { move_id, .. }) = arm.request(Command::ProgramRun { program })
    else {
        panic!("ProgramRun refused");
    };
    let mut rows = vec![arm.ctl.commanded()];
    let mut modes = Vec::new();
    let mut tools = Vec::new();
    let chain = model::ur5().unwrap();
    let mut status = None;
    for k in 0..30_000 {
        if k % 100 == 0 {
            arm.send(Command::Heartbeat);
        }
        arm.step();
        rows.push(arm.ctl.commanded());
        if arm.lag.is_none()
            && arm
                .events
                .iter()
                .any(|(_, e)| matches!(e, Event::SegmentFinished { .. }))
        {
            // The drives lag from the first line on.
            arm.lag = Some((lag, arm.ctl.commanded()));
        }
        let segment = arm
            .events
            .iter()
            .filter(|(_, e)| matches!(e, Event::SegmentFinished { .. }))
            .count();
        modes.push((segment, arm.ctl.mode()));
        if segment == 2 && arm.ctl.mode() == Mode::Program {
            // The second line runs: the tool, where the drives took it.
            tools.push(chain.fk(&arm.ctl.positions().into()).translation);
        }
        status = arm.events.iter().find_map(|(_, e)| match e {
            Event::MoveFinished { move_id: m, status } if *m == move_id => Some(*status),
            _ => None,
        });
        if status.is_some() {
            break;
        }
    }
    assert_eq!(status, Some(MoveStatus::Reached), "{:?}", arm.ctl.fault());
    let ratios = worst_ratios(arm.ctl.chain().limits(), &rows);
    eprintln!("limits used: {ratios:?}");
    assert!(ratios.iter().all(|x| *x <= 1.01), "{ratios:?}");
    // The second line is straight: from where it started to its end.
    let (p0, p1) = (tools[0], chain.fk(&c.into()).translation);
    let u = (p1 - p0).normalize();
    let off = tools
        .iter()
        .map(|p| ((p - p0) - u * (p - p0).dot(&u)).norm())
        .fold(0f32, f32::max);
    eprintln!(
        "second line: {} ticks, {off:.2e} m off its line",
        tools.len()
    );
    // Measured 0.80 mm (the drives' lag on the line's curved joint path); 1.52 mm when
    // the second line started while the guard still braked the first one's motion.
    assert!(off < 1.1e-3, "{off} m off the line");
    // After the first line ended (two segments finished), the arm ramped to a stop
    // before the second line started.
    assert!(
        modes
            .iter()
            .any(|(seg, m)| *seg == 2 && *m == Mode::Stopping),
        "no ramp between the lines"
    );
}

#[test]
fn a_program_is_refused_out_of_order_beyond_its_capacity_or_by_another_name() {
    let mut arm = ur5_arm();
    let seg = joint_segment(&near_ready([0.1; 6]), 1.0, 0.0);
    // Nothing opened yet.
    assert_eq!(
        arm.request(Command::ProgramRun { program: 0 }),
        Err(Refusal::ProgramMismatch { current: 0 })
    );
    let Ok(Reply::ProgramOpened { program }) = arm.request(Command::ProgramClear) else {
        panic!()
    };
    assert_eq!(
        arm.request(Command::ProgramRun { program }),
        Err(Refusal::ProgramEmpty)
    );
    let append = |index: u8, segment: ProgramSegment| Command::ProgramAppend {
        program,
        index,
        segment,
    };
    assert_eq!(
        arm.request(append(1, seg.clone())),
        Err(Refusal::ProgramOrder { expected: 0 })
    );
    for i in 0..PROGRAM_CAPACITY as u8 {
        assert_eq!(
            arm.request(append(i, seg.clone())),
            Ok(Reply::ProgramAppended { count: i + 1 })
        );
    }
    // A repeated append (a lost reply's resend under a new number) is out of order.
    assert_eq!(
        arm.request(append(3, seg.clone())),
        Err(Refusal::ProgramOrder { expected: 16 })
    );
    assert_eq!(
        arm.request(append(16, seg.clone())),
        Err(Refusal::ProgramFull { capacity: 16 })
    );
    // Bad segments are refused and add nothing.
    let mut bad = seg.clone();
    bad.blend = f32::NAN;
    assert_eq!(arm.request(append(16, bad)), Err(Refusal::NotFinite));
    for b in [-0.1, MAX_BLEND + 0.1] {
        let mut bad = seg.clone();
        bad.blend = b;
        assert_eq!(
            arm.request(append(16, bad)),
            Err(Refusal::OutOfRange {
                param: Param::BlendTolerance
            })
        );
    }
    let mut bad = seg.clone();
    bad.scale.speed = 0.0;
    assert!(matches!(
        arm.request(append(16, bad)),
        Err(Refusal::OutOfRange { .. })
    ));
    let mut far = near_ready([0.0; 6]);
    far[2] = 7.0;
    assert_eq!(
        arm.request(append(16, joint_segment(&far, 1.0, 0.0))),
        Err(Refusal::JointOutOfLimits { joint: 2 })
    );
    assert!(matches!(
        arm.request(append(16, joint_segment(&[0.0; 5], 1.0, 0.0))),
        Err(Refusal::WrongJointCount { .. })
    ));
    let mut not_rotation = line_segment(model::READY, 0.0);
    if let SegmentTarget::Line { target, .. } = &mut not_rotation.target {
        target.rotation[0][0] = 2.0;
    }
    assert_eq!(
        arm.request(append(16, not_rotation)),
        Err(Refusal::InvalidPose)
    );
    // Another upload opens another program: the first one's name no longer runs.
    let Ok(Reply::ProgramOpened { program: other }) = arm.request(Command::ProgramClear) else {
        panic!()
    };
    assert_ne!(other, program);
    assert_eq!(
        arm.request(Command::ProgramRun { program }),
        Err(Refusal::ProgramMismatch { current: other })
    );
    assert_eq!(
        arm.request(append(0, seg.clone())),
        Err(Refusal::ProgramMismatch { current: other })
    );
    assert_eq!(arm.ctl.mode(), Mode::Idle);
}

#[test]
fn stop_estop_and_the_watchdog_end_a_program_as_they_end_a_move() {
    let mut arm = ur5_arm();
    let segs = [
        joint_segment(&near_ready([0.8, -0.3, 0.4, 0.5, 0.6, 0.7]), 1.0, 0.2),
        joint_segment(&near_ready([-0.6, 0.2, -0.3, -0.5, -0.4, -0.7]), 1.0, 0.0),
    ];
    let program = arm.upload(&segs);
    let Ok(Reply::ProgramStarted { move_id, .. }) = arm.request(Command::ProgramRun { program })
    else {
        panic!()
    };
    let mut rows = vec![arm.ctl.commanded()];
    for _ in 0..300 {
        arm.step();
        rows.push(arm.ctl.commanded());
    }
    let t = arm.ctl.telemetry();
    assert_eq!(t.mode, Mode::Program);
    assert_eq!(
        t.program,
        Some(ProgramProgress {
            segment: 0,
            segments: 2
        })
    );
    // Uploads wait for the program to end.
    assert_eq!(
        arm.request(Command::ProgramClear),
        Err(Refusal::WrongMode {
            mode: Mode::Program
        })
    );
    rows.push(arm.ctl.commanded());
    assert_eq!(arm.request(Command::Stop), Ok(Reply::Done));
    rows.push(arm.ctl.commanded());
    let mut k = 0;
    while arm.ctl.mode() != Mode::Hold {
        arm.step();
        rows.push(arm.ctl.commanded());
        k += 1;
        assert!(k < 2000, "the stop ended");
    }
    assert!(arm.events.iter().any(|(_, e)| *e
        == Event::MoveFinished {
            move_id,
            status: MoveStatus::Stopped
        }));
    let ratios = worst_ratios(arm.ctl.chain().limits(), &rows);
    assert!(ratios.iter().all(|x| *x <= 1.01), "ramped: {ratios:?}");
    assert_eq!(arm.ctl.telemetry().program, None);

    // The same program runs again by its name; an e-stop aborts it at once.
    let Ok(Reply::ProgramStarted { move_id, .. }) = arm.request(Command::ProgramRun { program })
    else {
        panic!()
    };
    arm.step();
    assert_eq!(arm.request(Command::EStop), Ok(Reply::Done));
    assert_eq!(arm.ctl.mode(), Mode::Faulted);
    assert!(arm.events.iter().any(|(_, e)| *e
        == Event::MoveFinished {
            move_id,
            status: MoveStatus::Aborted
        }));
    assert_eq!(
        arm.request(Command::ClearFault {
            fault: Fault::EStop
        }),
        Ok(Reply::Done)
    );

    // A host that goes silent: the watchdog's ramped stop, LinkLost.
    let Ok(Reply::ProgramStarted { move_id, .. }) = arm.request(Command::ProgramRun { program })
    else {
        panic!()
    };
    let mut k = 0;
    while arm.ctl.mode() != Mode::Faulted {
        arm.step();
        k += 1;
        assert!(k < 3000, "the watchdog stopped the program");
    }
    assert_eq!(arm.ctl.fault(), Some(Fault::LinkLost));
    assert!(arm.events.iter().any(|(_, e)| *e
        == Event::MoveFinished {
            move_id,
            status: MoveStatus::Aborted
        }));
}

#[test]
fn a_program_that_starts_with_a_line_stops_a_moving_arm_first() {
    let mut arm = ur5_arm();
    let far = near_ready([0.6, -0.3, 0.4, 0.3, 0.4, 0.5]);
    let moving = arm.upload(&[joint_segment(&far, 1.0, 0.0)]);
    let Ok(Reply::ProgramStarted { move_id: first, .. }) =
        arm.request(Command::ProgramRun { program: moving })
    else {
        panic!()
    };
    for _ in 0..200 {
        arm.step();
    }
    assert!(arm.ctl.commanded().iter().any(|v| v.abs() > 0.1), "moving");
    // Uploads wait for the running program; a stop ends it, then the new one uploads.
    assert_eq!(arm.request(Command::Stop), Ok(Reply::Done));
    let mut k = 0;
    while arm.ctl.mode() != Mode::Hold {
        arm.step();
        k += 1;
        assert!(k < 3000);
    }
    let line_first = arm.upload(&[
        line_segment(near_ready([0.3, -0.2, 0.2, 0.1, 0.2, 0.1]), 0.0),
        joint_segment(&model::READY, 1.0, 0.0),
    ]);
    // The first program's name no longer runs (one program on the device).
    assert_eq!(
        arm.request(Command::ProgramRun { program: moving }),
        Err(Refusal::ProgramMismatch {
            current: line_first
        })
    );
    // Moving again (a joint move), then the line-first program: a ramped stop, then
    // the line.
    assert!(matches!(
        arm.request(Command::MoveJointsScaled {
            target: JointVec::from_slice(&near_ready([-0.5, 0.2, -0.3, -0.2, -0.3, -0.4])).unwrap(),
            scale: MotionScale::FULL,
        }),
        Ok(Reply::MovePlanned { .. })
    ));
    for _ in 0..200 {
        arm.step();
    }
    let mut rows = vec![arm.ctl.commanded()];
    let Ok(Reply::ProgramStarted { move_id, .. }) = arm.request(Command::ProgramRun {
        program: line_first,
    }) else {
        panic!()
    };
    rows.push(arm.ctl.commanded());
    assert_eq!(arm.ctl.mode(), Mode::Stopping);
    assert!(arm.ctl.telemetry().program.is_some());
    let mut status = None;
    let mut k = 0;
    while status.is_none() {
        if k % 100 == 0 {
            arm.send(Command::Heartbeat);
        }
        arm.step();
        rows.push(arm.ctl.commanded());
        status = arm.events.iter().find_map(|(_, e)| match e {
            Event::MoveFinished { move_id: m, status } if *m == move_id => Some(*status),
            _ => None,
        });
        k += 1;
        assert!(k < 20_000, "the program ended");
    }
    assert_eq!(status, Some(MoveStatus::Reached));
    assert!(arm.events.iter().any(|(_, e)| *e
        == Event::MoveFinished {
            move_id: first,
            status: MoveStatus::Stopped
        }));
    // The line started from rest: its segment ended at rest, then the joint segment.
    let ends: Vec<_> = arm
        .events
        .iter()
        .filter_map(|(_, e)| match e {
            Event::SegmentFinished {
                move_id: m,
                segment,
                blended,
            } if *m == move_id => Some((*segment, *blended)),
            _ => None,
        })
        .collect();
    assert_eq!(ends, [(0, false), (1, false)]);
    let ratios = worst_ratios(arm.ctl.chain().limits(), &rows);
    assert!(ratios.iter().all(|x| *x <= 1.01), "{ratios:?}");
}

#[test]
fn a_host_silent_while_the_arm_stops_for_a_programs_first_line_never_starts_it() {
    let mut arm = ur5_arm();
    // A short watchdog, shorter than the stop from speed.
    assert_eq!(
        arm.request(Command::SetWatchdog { timeout_ms: 50 }),
        Ok(Reply::Done)
    );
    let program = arm.upload(&[line_segment(
        near_ready([0.3, -0.2, 0.2, 0.1, 0.2, 0.1]),
        0.0,
    )]);
    assert!(matches!(
        arm.request(Command::MoveJointsScaled {
            target: JointVec::from_slice(&near_ready([-1.0, 0.4, -0.6, -0.8, -0.9, -1.0])).unwrap(),
            scale: MotionScale::FULL,
        }),
        Ok(Reply::MovePlanned { .. })
    ));
    for k in 0..400 {
        if k % 20 == 0 {
            arm.send(Command::Heartbeat);
        }
        arm.step();
    }
    assert!(arm.ctl.commanded().iter().any(|v| v.abs() > 0.5), "fast");
    let Ok(Reply::ProgramStarted { move_id, .. }) = arm.request(Command::ProgramRun { program })
    else {
        panic!()
    };
    // The host goes silent: the stop goes on, ends in LinkLost, and the line never
    // starts.
    let mut k = 0;
    while arm.ctl.mode() != Mode::Faulted {
        assert_ne!(arm.ctl.mode(), Mode::Program, "the line started, tick {k}");
        arm.step();
        k += 1;
        assert!(k < 3000, "the watchdog stopped the arm");
    }
    assert_eq!(arm.ctl.fault(), Some(Fault::LinkLost));
    assert!(arm.events.iter().any(|(_, e)| *e
        == Event::MoveFinished {
            move_id,
            status: MoveStatus::Aborted
        }));
    assert!(arm.ctl.commanded().iter().all(|v| *v == 0.0));
}
