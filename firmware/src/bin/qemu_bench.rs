//! On-target bench and self-test for QEMU's `mps2-an386`, run by `cargo xtask bench-mcu`
//! under `-icount shift=0` (the virtual clock advances one nanosecond per instruction,
//! so SysTick counts are a deterministic measure of instructions executed).
//!
//! 1. Calibrates instructions per SysTick count with a loop of known length.
//! 2. Measures the 6-DoF `f32` control step — the controller's tick in a
//!    straight-line move, the costliest mode it runs — and the parts of its laws (FK,
//!    Jacobians, SE(3) log, DLS solve, limits, the line's path and profile), the idle
//!    tick, and telemetry encoding.
//! 3. Measures the 6-DoF `f32` dynamics: gravity torques, full inverse dynamics (RNEA)
//!    and the mass matrix, on the UR5 with the bundled URDF's inertias.
//! 4. Checks the results (finite, FK space = body form, g(q) = RNEA at rest) and runs a
//!    pose move of the controller against the simulated plant to completion.
//! 5. Reports the stack's high-water mark (the stack is painted at reset).
//!
//! Prints `bench: <name> <instructions>` lines and exits through semihosting: 0 when
//! every check passed, 1 otherwise (a panic or HardFault also exits 1).
//!
//! One file, ~690 lines: a standalone bench binary whose steps (calibration, benches,
//! self-tests) run in order from one `main`.
#![no_std]
#![no_main]

use core::hint::black_box;

use chasles_core::control::{
    self, apply_limits, body_twist_error, DlsConfig, JogConfig, JointPConfig,
};
use chasles_core::{DynamicChain, Joints, LinkInertia, Mat3, Pose, ReferenceFrame, Twist, Vec3};
use chasles_firmware::board::{self, qemu};
use chasles_firmware::hardware::{ByteChannel, NoChannel, TickSource};
use chasles_firmware::{model, Controller, Identity, Plant};
use chasles_wire::{self as wire, Command, CostUnit, DeviceMsg, Mode, MoveStatus, Tolerance};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_semihosting::hprintln;

const DOF: usize = model::DOF;

/// Counts elapsed on the free-running 24-bit SysTick (counting down).
fn counts(mut f: impl FnMut()) -> u32 {
    let start = SYST::get_current();
    f();
    let end = SYST::get_current();
    start.wrapping_sub(end) & 0x00FF_FFFF
}

/// `2n` instructions (plus a constant): `subs` + `bne` per iteration.
#[inline(never)]
fn spin(n: u32) {
    // SAFETY: a register-only countdown loop.
    unsafe {
        core::arch::asm!(
            "1:",
            "subs {0}, {0}, #1",
            "bne 1b",
            inout(reg) n => _,
            options(nomem, nostack),
        );
    }
}

struct Bench {
    /// Instructions per SysTick count, as the ratio num/den.
    num: u64,
    den: u64,
    /// Counts of an empty measured loop of `REPS`.
    empty: u32,
    ok: bool,
}

const REPS: u32 = 100;

impl Bench {
    fn instructions(&self, c: u32, reps: u32) -> u64 {
        let c = u64::from(c.saturating_sub(self.empty));
        (c * self.num + self.den * u64::from(reps) / 2) / (self.den * u64::from(reps))
    }

    fn measure(&mut self, name: &str, mut f: impl FnMut()) -> u64 {
        let c = counts(|| {
            for _ in 0..REPS {
                f();
            }
        });
        let n = self.instructions(c, REPS);
        hprintln!("bench: {} {}", name, n);
        n
    }

    fn check(&mut self, what: &str, ok: bool) {
        if !ok {
            hprintln!("bench: CHECK FAILED: {}", what);
            self.ok = false;
        }
    }

    /// Uploads `inertias` to `ctl` (checked, as `what`), then starts a pose move to
    /// `target` within `tolerance`: a move whose ticks run the dynamics.
    fn pose_move_with_inertias(
        &mut self,
        ctl: &mut Controller<DOF>,
        inertias: Option<wire::WireInertias>,
        what: &str,
        target: &Pose<f32>,
        tolerance: Tolerance,
    ) {
        let set = inertias.map(|links| ctl.handle(Command::SetInertias { links }));
        self.check(what, matches!(set, Some(Ok(wire::Reply::Done))));
        let _ = ctl.handle(Command::MoveToPose {
            target: wire::WirePose::from_pose(target),
            tolerance,
        });
    }
}

struct FakeClock(core::cell::Cell<u32>);
impl TickSource for FakeClock {
    fn now(&self) -> u32 {
        let t = self.0.get().wrapping_add(1);
        self.0.set(t);
        t
    }
    fn step_cost(&self) -> u32 {
        0
    }
}

/// The tolerance of the benched straight-line pose moves.
const LINE_TOLERANCE: Tolerance = Tolerance {
    position: 1e-3,
    orientation: 5e-3,
};

/// The simulated arm with telemetry off and a 10 s watchdog, after its first tick (it
/// reads the joints; motion is refused before it).
fn quiet_arm(id: Identity, clock: &FakeClock) -> (Controller<DOF>, Plant<DOF>) {
    let Ok((mut ctl, mut plant)) = board::simulated_arm(id) else {
        qemu::fail()
    };
    let _ = ctl.handle(Command::SetTelemetry { period_ticks: 0 });
    let _ = ctl.handle(Command::SetWatchdog { timeout_ms: 10_000 });
    ctl.tick(&mut plant, &mut NoChannel, clock);
    (ctl, plant)
}

extern "C" {
    static mut _stack_start: u32;
    static mut _stack_end: u32;
}

/// A link that hands out a script of bytes, then nothing; swallows output.
struct ScriptChannel<'a>(&'a [u8]);
impl ByteChannel for ScriptChannel<'_> {
    fn read(&mut self, buf: &mut [u8]) -> usize {
        let n = buf.len().min(self.0.len());
        if let (Some(dst), Some(src)) = (buf.get_mut(..n), self.0.get(..n)) {
            dst.copy_from_slice(src);
        }
        self.0 = self.0.get(n..).unwrap_or(&[]);
        n
    }
    fn write(&mut self, b: &[u8]) -> usize {
        b.len()
    }
}

/// A link that hands out one frame; swallows output. (Its own type, so the tick the
/// streaming bench measures is compiled apart from the stack probe's.)
struct OneFrame<'a>(&'a [u8]);
impl ByteChannel for OneFrame<'_> {
    fn read(&mut self, buf: &mut [u8]) -> usize {
        let n = buf.len().min(self.0.len());
        if let (Some(dst), Some(src)) = (buf.get_mut(..n), self.0.get(..n)) {
            dst.copy_from_slice(src);
        }
        self.0 = self.0.get(n..).unwrap_or(&[]);
        n
    }
    fn write(&mut self, b: &[u8]) -> usize {
        b.len()
    }
}

const PAINT: u32 = 0xCCCC_CCCC;

/// Calls `f` in a frame of its own, below the caller's: what `f` inlines (a whole
/// controller tick) lands in this frame, which [`stack_depth_of`] counts, not in its
/// own, which it cannot.
#[inline(never)]
fn call_below(f: impl FnOnce()) {
    f();
}

/// Bytes of stack `f` uses below the caller's stack pointer: the 16 KiB below it are
/// painted first (leaving this function's own frame alone), then scanned after.
#[inline(never)]
fn stack_depth_of(f: impl FnOnce()) -> usize {
    const WINDOW: usize = 16 * 1024;
    const OWN: usize = 256;
    let sp = cortex_m::register::msp::read() as usize;
    let floor = core::ptr::addr_of_mut!(_stack_end) as usize;
    let lo = sp.saturating_sub(WINDOW).max(floor) & !3;
    let mut p = lo;
    while p < sp - OWN {
        // SAFETY: free stack below our own frame, word aligned.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
    call_below(f);
    let mut p = lo;
    // SAFETY: the same region, read back.
    while p < sp && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    sp - p
}

/// Bytes of stack used so far: the paint (0xCCCC_CCCC from reset) left untouched
/// between the bottom of the stack region and the deepest write.
fn stack_high_water() -> usize {
    let bottom = core::ptr::addr_of_mut!(_stack_end) as usize;
    let top = core::ptr::addr_of_mut!(_stack_start) as usize;
    let mut p = bottom;
    while p < top {
        // SAFETY: inside the stack region, word aligned; reading our own RAM.
        let w = unsafe { core::ptr::read_volatile(p as *const u32) };
        if w != 0xCCCC_CCCC {
            break;
        }
        p += 4;
    }
    top - p
}

/// The built-in UR5 with the bundled URDF's link inertias (host/data/ur5.urdf: UR's
/// published masses and centres of mass, cylinder tensors), moved into base coordinates
/// at the home configuration: `(m, c, [Ixx, Iyy, Izz, Ixy, Ixz, Iyz])` per link.
fn ur5_dynamics(chain: chasles_core::Chain<f32, DOF>) -> Option<DynamicChain<f32, DOF>> {
    const LINKS: [(f32, [f32; 3], [f32; 6]); DOF] = [
        (
            3.7,
            [0.0, -0.001_93, 0.063_549],
            [0.010_267_5, 0.010_267_5, 0.006_66, 0.0, 0.0, 0.0],
        ),
        (
            8.393,
            [-0.2125, -0.113_36, 0.089_159],
            [0.015_107_4, 0.133_885_8, 0.133_885_8, 0.0, 0.0, 0.0],
        ),
        (
            2.275,
            [-0.667_25, -0.0265, 0.089_159],
            [0.004_095, 0.031_216_8, 0.031_216_8, 0.0, 0.0, 0.0],
        ),
        (
            1.219,
            [-0.817_25, -0.107_35, 0.072_819],
            [0.002_559_9, 0.002_194_2, 0.002_559_9, 0.0, 0.0, 0.0],
        ),
        (
            1.219,
            [-0.817_25, -0.125_49, -0.003_691],
            [0.002_559_9, 0.002_559_9, 0.002_194_2, 0.0, 0.0, 0.0],
        ),
        (
            0.1879,
            [-0.817_25, -0.190_291, -0.005_491],
            [0.000_084_7, 0.000_132_1, 0.000_084_7, 0.0, 0.0, 0.0],
        ),
    ];
    let mut links = [LinkInertia::zero(); DOF];
    for (l, (m, c, i)) in links.iter_mut().zip(LINKS) {
        let tensor = Mat3::new(i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2]);
        *l = LinkInertia::new(m, Vec3::from(c), tensor).ok()?;
    }
    DynamicChain::from_base_inertias(chain, &links).ok()
}

/// The streaming mode: a tick that receives a new target while the arm moves
/// (decode, clamp, re-plan from the moving commanded state, the step), and a tick
/// between targets (following the plan).
/// Returns the two figures (instructions).
#[inline(never)]
fn stream_ticks(b: &mut Bench, id: Identity) -> (u64, u64) {
    let sclock = FakeClock(core::cell::Cell::new(0));
    let (mut sctl, mut sp) = quiet_arm(id, &sclock);
    let mut frame = [0u8; wire::MAX_FRAME];
    let mut with_target = 0u32;
    let mut between = 0u32;
    for k in 0..REPS {
        let sign = if k % 2 == 0 { 1.0f32 } else { -1.0 };
        let target: [f32; DOF] =
            core::array::from_fn(|i| model::READY[i] + sign * (0.15 + 0.02 * i as f32));
        let req = wire::Request {
            seq: 1000 + k,
            command: Command::StreamJoints {
                stream_seq: k + 1,
                target: wire::JointVec::from_slice(&target).unwrap_or_default(),
                scale: wire::MotionScale::FULL,
                deadline_ms: 200,
            },
        };
        let n = wire::encode_to_slice(&req, &mut frame).map_or(0, |f| f.len());
        sp.advance();
        with_target = with_target.wrapping_add(counts(|| {
            let mut link = ScriptChannel(frame.get(..n).unwrap_or(&[]));
            sctl.tick(&mut sp, &mut link, &sclock);
        }));
        // 30 ms between targets at about 30 Hz: the arm is moving at the next one.
        for t in 0..30 {
            sp.advance();
            let c = counts(|| sctl.tick(&mut sp, &mut NoChannel, &sclock));
            if t == 15 {
                between = between.wrapping_add(c);
            }
        }
    }
    // The stack of a target's tick, on one more target.
    let req = wire::Request {
        seq: 1000 + REPS,
        command: Command::StreamJoints {
            stream_seq: REPS + 1,
            target: wire::JointVec::from_slice(&model::READY).unwrap_or_default(),
            scale: wire::MotionScale::FULL,
            deadline_ms: 200,
        },
    };
    let n = wire::encode_to_slice(&req, &mut frame).map_or(0, |f| f.len());
    sp.advance();
    let depth = stack_depth_of(|| {
        let mut link = OneFrame(frame.get(..n).unwrap_or(&[]));
        sctl.tick(&mut sp, &mut link, &sclock);
    });
    hprintln!(
        "bench: controller tick stack (streaming, a new joint target) {}",
        depth
    );
    let moving = sctl.mode() == Mode::Streaming
        && sctl
            .commanded_state()
            .iter()
            .any(|s| s.velocity.abs() > 0.05);
    b.check("the streaming bench ends streaming, in motion", moving);
    let (w, o) = (
        b.instructions(with_target, REPS),
        b.instructions(between, REPS),
    );
    // A new target is planned within the tick it arrives: 150,000 instructions, about
    // 0.8 ms of the 1 ms tick at 180 MHz.
    b.check(
        "a streaming tick with a new target costs under 150,000 instructions",
        w < 150_000,
    );
    hprintln!(
        "bench: controller tick (streaming, a new joint target re-planned from motion) {}",
        w
    );
    hprintln!("bench: controller tick (streaming, between targets) {}", o);
    (w, o)
}

#[cortex_m_rt::entry]
fn main() -> ! {
    let Some(cp) = cortex_m::Peripherals::take() else {
        qemu::fail()
    };
    let mut syst: SYST = cp.SYST;
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(0x00FF_FFFF);
    syst.clear_current();
    syst.enable_counter();

    // Calibration: the difference of two loop lengths cancels the call overhead.
    let (n1, n2) = (10_000u32, 110_000u32);
    let c1 = counts(|| spin(black_box(n1)));
    let c2 = counts(|| spin(black_box(n2)));
    let mut b = Bench {
        num: 2 * u64::from(n2 - n1),
        den: u64::from(c2.saturating_sub(c1).max(1)),
        empty: 0,
        ok: true,
    };
    b.empty = counts(|| {
        for _ in 0..REPS {
            black_box(());
        }
    });
    hprintln!(
        "bench: calibration {} instructions per 1000 SysTick counts",
        b.num * 1000 / b.den
    );

    let Ok(chain) = model::ur5() else {
        qemu::fail()
    };
    let q = Joints::<f32, DOF>::from(model::READY);
    let mut goal_q = model::READY;
    for (g, d) in goal_q.iter_mut().zip([0.2f32, 0.15, -0.2, 0.1, 0.2, -0.3]) {
        *g += d;
    }
    let target = chain.fk(&Joints::from(goal_q));
    // The laws' settings as the controller derives them from its default gains (at
    // 1 kHz: a lookahead of one period).
    let gains = chasles_firmware::Config::default().gains;
    let mut dls_cfg = DlsConfig::<f32>::default();
    dls_cfg.max_damping = gains.damping;
    dls_cfg.sigma_threshold = gains.sigma_threshold;
    let mut jog_cfg = JogConfig::<f32>::default();
    jog_cfg.dls = dls_cfg;
    jog_cfg.limits.lookahead = 1e-3;
    let mut jcfg = JointPConfig::<f32>::default();
    jcfg.gain = gains.joint;
    jcfg.limits.lookahead = 1e-3;
    let kin = chain.kinematics(&q);
    let v = body_twist_error(&kin.pose, &target) * 4.0;

    // The scalar primitives the kinematics is made of (libm through nalgebra's
    // RealField: no FPU instructions for these on the M4F).
    {
        use chasles_core::nalgebra::ComplexField;
        let x = black_box(1.234f32);
        b.measure("f32 sin_cos (libm)", || {
            black_box(black_box(x).sin_cos());
        });
        b.measure("f32 sqrt (libm)", || {
            black_box(ComplexField::sqrt(black_box(x)));
        });
        b.measure("f32 acos (libm)", || {
            black_box(ComplexField::acos(black_box(0.3f32)));
        });
        b.measure("f32 atan2 (libm)", || {
            black_box(chasles_core::nalgebra::RealField::atan2(
                black_box(x),
                black_box(0.5f32),
            ));
        });
    }
    let fk = b.measure("fk", || {
        black_box(chain.fk(black_box(&q)));
    });
    b.measure("fk_body", || {
        black_box(chain.fk_body(black_box(&q)));
    });
    b.measure("kinematics (pose + J^s + J^b, one pass)", || {
        black_box(chain.kinematics(black_box(&q)));
    });
    b.measure("jacobian_body (backward pass)", || {
        black_box(chain.jacobian_body(black_box(&q)));
    });
    b.measure("body_twist_error (SE(3) log)", || {
        black_box(body_twist_error(black_box(&kin.pose), black_box(&target)));
    });
    b.measure(
        "dls (Gram 6x6, Cholesky, sigma_min estimate, solve)",
        || {
            let _ = black_box(control::dls(
                black_box(&kin.jacobian_body),
                black_box(&v),
                &dls_cfg,
            ));
        },
    );
    let sol = control::dls(&kin.jacobian_body, &v, &dls_cfg);
    let qd0 = sol.map(|s| s.velocity).unwrap_or_else(|_| Joints::zeros());
    b.measure("apply_limits (velocity scaling + position limits)", || {
        let mut qd = black_box(qd0);
        black_box(apply_limits(chain.limits(), black_box(&q), &mut qd, 1e-3));
    });
    b.measure("law: jog (base frame; the jog mode)", || {
        let _ = black_box(control::jog(
            &chain,
            black_box(&q),
            black_box(&Twist::new(0.05, 0.0, 0.0, 0.0, 0.0, 0.1)),
            ReferenceFrame::WorldAligned,
            &jog_cfg,
        ));
    });
    b.measure("law: joint_p (the hold mode)", || {
        let _ = black_box(control::joint_p(
            &chain,
            black_box(&q),
            black_box(&Joints::from(goal_q)),
            &jcfg,
        ));
    });

    // Dynamics of the UR5 (the bundled URDF's inertias, in base coordinates at home).
    let dynamics_ok = match ur5_dynamics(chain) {
        Some(dynamics) => {
            let qd = Joints::<f32, DOF>::from([0.5, -0.3, 0.8, 1.0, -0.7, 1.2]);
            let qdd = Joints::<f32, DOF>::from([1.0, 0.5, -1.5, 2.0, 0.3, -0.8]);
            let z = Joints::<f32, DOF>::zeros();
            b.measure("dynamics: gravity torques g(q) (goal <= 3000)", || {
                black_box(dynamics.gravity_torques(black_box(&q)));
            });
            b.measure(
                "dynamics: inverse dynamics, full RNEA (goal <= 6000)",
                || {
                    black_box(dynamics.inverse_dynamics(
                        black_box(&q),
                        black_box(&qd),
                        black_box(&qdd),
                        None,
                    ));
                },
            );
            b.measure("dynamics: mass matrix (CRBA)", || {
                black_box(dynamics.mass_matrix(black_box(&q)));
            });
            let g = dynamics.gravity_torques(&q);
            let at_rest = dynamics.inverse_dynamics(&q, &z, &z, None);
            let tau = dynamics.inverse_dynamics(&q, &qd, &qdd, None);
            let back = dynamics.forward_dynamics(&q, &qd, &tau, None);
            g.iter().all(|x| x.is_finite())
                && (g - at_rest).amax() < 1e-3
                && back.is_ok_and(|a| (a - qdd).amax() < 1e-2)
        }
        None => false,
    };
    b.check(
        "dynamics: g(q) = RNEA at rest, forward inverts inverse",
        dynamics_ok,
    );

    // Checks of what was measured.
    let jog_out = control::jog(
        &chain,
        &q,
        &Twist::new(0.05, 0.0, 0.0, 0.0, 0.0, 0.1),
        ReferenceFrame::WorldAligned,
        &jog_cfg,
    );
    b.check(
        "the jog law gives a finite command",
        jog_out.is_ok_and(|c| c.velocity.iter().all(|x| x.is_finite())),
    );
    b.check(
        "fk (space form) equals fk_body",
        chain.fk(&q).max_abs_diff(&chain.fk_body(&q)) < 1e-4,
    );
    b.check("calibration is sane", (10..=100).contains(&(b.num / b.den)));

    // The boards' receive ring on the target's atomics: a burst larger than the ring
    // is kept in order up to its capacity and the rest is counted, not lost silently.
    {
        use chasles_firmware::io::IsrRing;
        use core::sync::atomic::{AtomicU32, Ordering};
        static DROPPED: AtomicU32 = AtomicU32::new(0);
        static RING: IsrRing<64> = IsrRing::new();
        for i in 0..100u8 {
            RING.push_or_count(i, &DROPPED);
        }
        b.check(
            "receive ring overrun counted on target",
            DROPPED.load(Ordering::Relaxed) == 36 && RING.len() == 64,
        );
        let mut buf = [0u8; 80];
        let n = RING.pop_into(&mut buf);
        b.check(
            "receive ring keeps what it holds in order",
            n == 64 && buf.iter().take(64).zip(0u8..).all(|(x, i)| *x == i),
        );
    }

    // A whole controller tick in a pose move (telemetry off), and a telemetry frame.
    let id = Identity::new(qemu::BOARD, CostUnit::Cycles);
    let clock = FakeClock(core::cell::Cell::new(0));
    let (mut ctl, mut plant) = quiet_arm(id, &clock);
    let _ = ctl.handle(Command::MoveToPose {
        target: wire::WirePose::from_pose(&target),
        tolerance: LINE_TOLERANCE,
    });
    ctl.tick(&mut plant, &mut NoChannel, &clock);
    b.check("controller in pose move", ctl.mode() == Mode::PoseMove);
    // The headline figure: what the controller runs each period in its costliest
    // mode (sensor read, link polled, safety checks, the line's law, the guard).
    let line_tick = b.measure(
        "control step: controller tick (straight-line pose move, link polled, no telemetry)",
        || {
            plant.advance();
            ctl.tick(&mut plant, &mut NoChannel, &clock);
        },
    );
    {
        let Ok((mut idle, mut p2)) = board::simulated_arm(id) else {
            qemu::fail()
        };
        let _ = idle.handle(Command::SetTelemetry { period_ticks: 0 });
        idle.tick(&mut p2, &mut NoChannel, &clock);
        b.measure("controller tick (idle)", || {
            p2.advance();
            idle.tick(&mut p2, &mut NoChannel, &clock);
        });
    }
    // The same straight-line tick with the links' inertias set: g(q) for telemetry and
    // the RNEA feed-forward of the commanded state on top.
    let inertias = ur5_dynamics(chain).map(|d| wire::inertias_to_wire(&d));
    let mut dyn_tick = 0;
    {
        // Its own clock: the shared one would show the other controller missed ticks.
        let dclock = FakeClock(core::cell::Cell::new(0));
        let (mut dctl, mut p3) = quiet_arm(id, &dclock);
        let what = "inertias uploaded";
        b.pose_move_with_inertias(&mut dctl, inertias.clone(), what, &target, LINE_TOLERANCE);
        dctl.tick(&mut p3, &mut NoChannel, &dclock);
        if dctl.mode() == Mode::PoseMove && dctl.gravity_torques().is_some() {
            dyn_tick = b.measure(
                "controller tick (straight-line pose move, with inertias: g(q) + RNEA feed-forward)",
                || {
                    p3.advance();
                    dctl.tick(&mut p3, &mut NoChannel, &dclock);
                },
            );
        }
        b.check(
            "the straight-line tick with inertias reports finite g(q)",
            dctl.mode() == Mode::PoseMove
                && dctl.gravity_torques().is_some_and(|g| {
                    g.iter().all(|x| x.is_finite()) && g.iter().any(|x| x.abs() > 1.0)
                }),
        );
    }
    b.check(
        "a straight-line tick with inertias costs under 20,000 instructions",
        dyn_tick > line_tick && dyn_tick < 20_000,
    );
    b.check(
        "still in the straight-line move after the measured ticks",
        ctl.mode() == Mode::PoseMove,
    );
    b.check(
        "a straight-line tick costs under 10,000 instructions",
        line_tick < 10_000,
    );

    // One straight-line step, its parts: path sample, kinematics, base Jacobian, the
    // pose error, the DLS solve.
    {
        use chasles_core::path::LinePath;
        use chasles_core::trajectory::{AxisLimits, AxisState, Profile};
        let start = chain.fk(&q);
        if let (Ok(path), Ok(prof)) = (
            LinePath::new(&start, &target),
            Profile::plan(
                AxisState {
                    position: 0.0,
                    velocity: 0.0,
                    acceleration: 0.0,
                },
                1.0,
                &AxisLimits {
                    velocity: 0.5,
                    acceleration: 2.0,
                    jerk: 20.0,
                },
            ),
        ) {
            let t = prof.duration() * 0.4;
            b.measure("path: 1-D profile sample", || {
                let _ = black_box(prof.sample(black_box(t)));
            });
            b.measure("path: pose on the line (slerp)", || {
                let _ = black_box(path.pose(black_box(0.4)));
            });
            b.measure("kinematics + base-frame Jacobian", || {
                let k = chain.kinematics(black_box(&q));
                let _ = black_box(k.jacobian_world_aligned());
            });
            b.measure(
                "law: straight line (profile + path sample + kinematics + J + log + DLS)",
                || {
                    let st = prof.sample(black_box(t));
                    let g = path.pose(st.position);
                    let k = chain.kinematics(black_box(&q));
                    let er = chasles_core::so3::log(&(g.rotation * k.pose.rotation.transpose()));
                    let ep = g.translation - k.pose.translation;
                    let v = path.rate(st.position) * st.velocity
                        + Twist::new(ep.x, ep.y, ep.z, er.x, er.y, er.z) * 4.0;
                    let _ = black_box(control::dls(&k.jacobian_world_aligned(), &v, &dls_cfg));
                },
            );
        } else {
            b.check("a straight line is planned", false);
        }
    }

    // One sample of a 6-joint jerk-limited trajectory, and its planning.
    {
        use chasles_core::trajectory::{AxisLimits, AxisState, JointTrajectory};
        let lim = [AxisLimits {
            velocity: 3.15f32,
            acceleration: 10.0,
            jerk: 100.0,
        }; DOF];
        let start = model::READY.map(|p| AxisState {
            position: p,
            velocity: 0.3,
            acceleration: -1.0,
        });
        // A re-plan from a moving state (each joint at 0.3 rad/s, −1 rad/s²), as on a
        // preemption.
        b.measure(
            "trajectory plan (6 joints, jerk-limited, synchronised, from a moving state)",
            || {
                let _ = black_box(JointTrajectory::plan(
                    black_box(&start),
                    black_box(&goal_q),
                    &lim,
                ));
            },
        );
        if let Ok(mut traj) = JointTrajectory::plan(&start, &goal_q, &lim) {
            // The controller's re-plan: in place, into the trajectory it follows
            // (every profile checked before it is written).
            b.measure(
                "trajectory re-plan in place (6 joints, from a moving state, as the controller's)",
                || {
                    let _ = black_box(traj.replan(black_box(&start), black_box(&goal_q), &lim));
                },
            );
            let t = traj.duration() * 0.37;
            b.measure("trajectory sample (6 joints)", || {
                let _ = black_box(traj.sample(black_box(t)));
            });
        } else {
            b.check("a trajectory is planned", false);
        }
    }
    b.measure("telemetry frame (FK + postcard + CRC + COBS)", || {
        let t = DeviceMsg::Telemetry(ctl.telemetry());
        let mut buf = [0u8; wire::MAX_FRAME];
        let _ = black_box(wire::encode_to_slice(&t, &mut buf));
    });
    let frame = [0x5Au8; 256];
    b.measure("crc32c of 256 bytes", || {
        black_box(wire::frame::CRC32C.checksum(black_box(&frame)));
    });

    // The pose move, run to completion against the plant (not in real time).
    let mut reached = false;
    for _ in 0..20_000 {
        plant.advance();
        ctl.tick(&mut plant, &mut NoChannel, &clock);
        if ctl.last_move().status != MoveStatus::Active {
            reached = ctl.last_move().status == MoveStatus::Reached;
            break;
        }
    }
    b.check("pose move reached on target", reached);
    let pe = (chain.fk(&Joints::from(plant.positions())).translation - target.translation).norm();
    b.check("pose move ends within 1.5 mm", pe < 1.5e-3);

    let stream_ticks = stream_ticks(&mut b, id);

    // The deepest path of the firmware's loop: a tick that serves the largest request
    // (a model upload) and the largest reply (the state), and sends telemetry.
    let mut script = [0u8; 2 * wire::MAX_FRAME];
    let mut len = 0;
    for cmd in [
        Command::SetModel(wire::Model::from_chain(ctl.chain())),
        Command::GetState,
    ] {
        let req = wire::Request {
            seq: 1,
            command: cmd,
        };
        if let Some(rest) = script.get_mut(len..) {
            if let Ok(f) = wire::encode_to_slice(&req, rest) {
                len += f.len();
            }
        }
    }
    let _ = ctl.handle(Command::SetTelemetry { period_ticks: 1 });
    // With the inertias set (holding now), so the probe tick runs the dynamics too.
    let tolerance = Tolerance {
        position: 1e-4,
        orientation: 1e-3,
    };
    let what = "inertias uploaded for the stack probe";
    b.pose_move_with_inertias(&mut ctl, inertias, what, &target, tolerance);
    let served = ctl.counters().frames_ok;
    let tick_stack = stack_depth_of(|| {
        let mut link = ScriptChannel(script.get(..len).unwrap_or(&[]));
        ctl.tick(&mut plant, &mut link, &clock);
    });
    b.check(
        "the stack probe tick served both requests",
        ctl.counters().frames_ok == served.wrapping_add(2),
    );
    hprintln!(
        "bench: controller tick stack (model upload + state reply + telemetry) {}",
        tick_stack
    );
    let stack = stack_high_water();
    hprintln!("bench: stack high-water of this bench image {}", stack);
    hprintln!(
        "bench: summary control_step={} fk={} tick_stack={} stream_tick={} result={}",
        line_tick,
        fk,
        tick_stack,
        stream_ticks.0,
        if b.ok { "ok" } else { "FAILED" }
    );
    if b.ok {
        qemu::succeed()
    } else {
        qemu::fail()
    }
}
