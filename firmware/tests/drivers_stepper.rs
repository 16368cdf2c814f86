//! The step/dir generator against recording fake pins: for any velocity sequence within
//! the limits, the emitted steps equal the integral of the commanded rate to within one
//! step, direction changes respect the set-up time, no two steps come faster than the
//! driver's limit, at 50 kHz and more per axis.

use std::cell::RefCell;
use std::convert::Infallible;
use std::rc::Rc;

use chasles_firmware::drivers::stepper::{
    steps_per_tick_q32, AxisCal, Encoder, NoCounter, QuadratureCounter, StepConfig,
    StepConfigError, StepGenerator, StepTiming, StepperJoints,
};
use chasles_firmware::hardware::{JointFault, JointIo};
use critical_section::Mutex;
use embedded_hal::digital::{ErrorType, OutputPin};
use embedded_hal_mock::eh1::digital::{Mock as PinMock, State, Transaction};
use proptest::prelude::*;

/// (tick, level) of every change of one pin.
type Log = Rc<RefCell<Vec<(u64, bool)>>>;

/// A pin that logs its changes against a shared tick counter.
#[derive(Clone)]
struct RecPin {
    now: Rc<RefCell<u64>>,
    level: Option<bool>,
    log: Log,
}
impl ErrorType for RecPin {
    type Error = Infallible;
}
impl OutputPin for RecPin {
    fn set_low(&mut self) -> Result<(), Infallible> {
        self.set(false);
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Infallible> {
        self.set(true);
        Ok(())
    }
}
impl RecPin {
    fn set(&mut self, l: bool) {
        if self.level != Some(l) {
            self.level = Some(l);
            self.log.borrow_mut().push((*self.now.borrow(), l));
        }
    }
}

struct Rig {
    now: Rc<RefCell<u64>>,
    step: Log,
    dir: Log,
    gen: StepGenerator<RecPin, RecPin, RecPin, 1>,
}

fn rig(cfg: &StepConfig) -> Rig {
    let now = Rc::new(RefCell::new(0u64));
    let pin = |log: &Log| RecPin {
        now: now.clone(),
        level: None,
        log: log.clone(),
    };
    let (step, dir, en) = (Log::default(), Log::default(), Log::default());
    let timing = StepTiming::new(cfg).unwrap();
    let mut gen = StepGenerator::new(timing, [pin(&step)], [pin(&dir)], pin(&en), true);
    gen.set_enabled(true);
    Rig {
        now,
        step,
        dir,
        gen,
    }
}

/// 200 kHz interrupt, 100 kHz drivers, 2.5 µs pulses, 5 µs direction set-up (a
/// DM542-class driver).
const CFG: StepConfig = StepConfig {
    isr_hz: 200_000,
    max_step_hz: 100_000,
    pulse_ns: 2_500,
    dir_setup_ns: 5_000,
};

/// Runs `segments` of (rate in steps/s, ticks); checks the invariants at every
/// tick; returns (emitted, exact integral) at the end, after a settling pause.
fn drive(r: &mut Rig, segments: &[(f32, u32)]) -> Result<(i32, f64), TestCaseError> {
    let t = r.gen.timing();
    let mut integral = 0.0f64;
    let max_cmd = f64::from(t.max_command_hz());
    // Largest lag the waits can cause: a direction set-up plus one step interval.
    let lag = max_cmd * f64::from(t.dir_setup_ticks + t.min_interval_ticks) / f64::from(t.isr_hz);
    for &(rate, ticks) in segments.iter().chain([(0.0, 200)].iter()) {
        r.gen.set_rate(0, rate);
        let applied = f64::from(rate).clamp(-max_cmd, max_cmd);
        for _ in 0..ticks {
            *r.now.borrow_mut() += 1;
            r.gen.tick();
            integral += applied / f64::from(t.isr_hz);
            let err = integral - f64::from(r.gen.position(0));
            prop_assert!(
                err.abs() < 1.0 + lag + 1e-6,
                "lag {err} steps at tick {}",
                r.now.borrow()
            );
        }
    }
    Ok((r.gen.position(0), integral))
}

fn check_edges(r: &Rig) -> Result<(), TestCaseError> {
    let t = r.gen.timing();
    let rises: Vec<u64> = r
        .step
        .borrow()
        .iter()
        .filter(|e| e.1)
        .map(|e| e.0)
        .collect();
    for w in rises.windows(2) {
        prop_assert!(
            w[1] - w[0] >= u64::from(t.min_interval_ticks),
            "steps {} ticks apart: over {} Hz",
            w[1] - w[0],
            t.max_step_hz()
        );
    }
    // Every rising edge after a direction change waits the set-up time, and the
    // direction never changes while the step pin is high.
    let dirs = r.dir.borrow();
    let steps = r.step.borrow();
    for &(td, _) in dirs.iter().skip(1) {
        if let Some(&next) = rises.iter().find(|&&s| s >= td) {
            prop_assert!(
                next - td >= u64::from(t.dir_setup_ticks),
                "step {} ticks after a direction change",
                next - td
            );
        }
        let high = steps.iter().rev().find(|e| e.0 <= td).is_some_and(|e| e.1);
        prop_assert!(!high, "direction changed during a pulse at tick {td}");
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn steps_follow_the_integral_within_the_limits(
        segments in proptest::collection::vec((-80_000.0f32..80_000.0, 1u32..400), 1..40)
    ) {
        let mut r = rig(&CFG);
        let (emitted, integral) = drive(&mut r, &segments)?;
        prop_assert!(
            (f64::from(emitted) - integral).abs() < 1.0,
            "{emitted} steps for an integral of {integral}"
        );
        let rises = r.step.borrow().iter().filter(|e| e.1).count();
        let dirs = r.dir.borrow().len();
        prop_assert!(rises >= emitted.unsigned_abs() as usize);
        prop_assert!(dirs >= 1);
        check_edges(&r)?;
    }

    /// Faster than allowed is clamped to the command limit, never above the driver's.
    #[test]
    fn over_limit_commands_are_clamped(rate in 80_000.0f32..1e9, sign in any::<bool>()) {
        let mut r = rig(&CFG);
        let v = if sign { rate } else { -rate };
        let (emitted, integral) = drive(&mut r, &[(v, 2_000)])?;
        prop_assert!((f64::from(emitted) - integral).abs() < 1.0);
        check_edges(&r)?;
    }
}

#[test]
fn fifty_khz_per_axis_holds_for_a_second() {
    let mut r = rig(&CFG);
    let (emitted, integral) = drive(&mut r, &[(50_000.0, 200_000)]).unwrap();
    assert_eq!(integral.round() as i32, 50_000);
    assert!((emitted - 50_000).abs() <= 1, "{emitted}");
    check_edges(&r).unwrap();
}

#[test]
fn a_slow_interrupt_or_a_joint_beyond_the_headroom_is_refused() {
    let slow = StepConfig {
        isr_hz: 100_000,
        max_step_hz: 100_000,
        ..CFG
    };
    assert_eq!(StepTiming::new(&slow), Err(StepConfigError::TooFast));
    let r = rig(&CFG);
    let gen = Mutex::new(RefCell::new(r.gen));
    let cal = AxisCal {
        steps_per_unit: 10_000.0,
        reversed: false,
        zero: 0.0,
        velocity_limit: 9.0, // 90 kHz > 80 % of 100 kHz
        counts_per_unit: 0.0,
        max_slip: 0.0,
    };
    let e = StepperJoints::<_, _, _, NoCounter, 1>::new(&gen, [cal], [None]).err();
    assert_eq!(e, Some(StepConfigError::Scale { joint: 0 }));
}

/// The enable pin follows `set_enabled` (active low), checked with embedded-hal-mock's
/// expectations.
#[test]
fn enable_pin_is_driven_active_low() {
    let step = PinMock::new(&[Transaction::set(State::Low)]);
    let dir = PinMock::new(&[Transaction::set(State::High)]);
    let en = PinMock::new(&[
        Transaction::set(State::High), // disabled at start
        Transaction::set(State::Low),  // enabled
        Transaction::set(State::High), // disabled
    ]);
    let timing = StepTiming::new(&CFG).unwrap();
    let mut g = StepGenerator::new(timing, [step], [dir], en, true);
    g.set_enabled(true);
    g.set_enabled(false);
    // Disabled: a command emits nothing.
    g.set_rate(0, 50_000.0);
    for _ in 0..100 {
        g.tick();
    }
    assert_eq!(g.position(0), 0);
    let (mut s, mut d, mut e) = g.into_pins();
    s[0].done();
    d[0].done();
    e.done();
}

struct FakeEncoder(Rc<RefCell<u16>>);
impl QuadratureCounter for FakeEncoder {
    fn count(&mut self) -> u16 {
        *self.0.borrow()
    }
}

#[test]
fn joints_scale_reverse_offset_and_check_the_encoder() {
    let r = rig(&CFG);
    let gen = Mutex::new(RefCell::new(r.gen));
    let enc = Rc::new(RefCell::new(65_000u16));
    let cal = AxisCal {
        steps_per_unit: 1_000.0,
        reversed: true,
        zero: 0.5,
        velocity_limit: 10.0,
        counts_per_unit: 2_000.0,
        max_slip: 0.01,
    };
    let mut j =
        StepperJoints::new(&gen, [cal], [Some(Encoder::new(FakeEncoder(enc.clone())))]).unwrap();
    // +1 rad/s for 0.1 s of interrupts: 100 steps down (reversed).
    j.command_velocities(&[1.0]).unwrap();
    for _ in 0..20_000 {
        critical_section::with(|cs| gen.borrow_ref_mut(cs).tick());
    }
    j.command_velocities(&[0.0]).unwrap();
    let steps = critical_section::with(|cs| gen.borrow_ref(cs).position(0));
    assert!((steps + 100).abs() <= 1, "{steps}");
    // The encoder saw the same motion, across its 16-bit wrap: -200 counts.
    *enc.borrow_mut() = 65_000u16.wrapping_sub(200);
    let q = j.read_positions().unwrap();
    assert!((q[0] - 0.6).abs() < 2e-3, "{q:?}");
    // A slipped motor: the encoder lags the steps by 0.05 rad.
    *enc.borrow_mut() = 65_000u16.wrapping_sub(100);
    let e = j.read_positions().unwrap_err();
    assert_eq!((e.joint, e.cause), (0, JointFault::Following));
}

fn stepper_cal(
    counts_per_unit: f32,
    reversed: bool,
    zero: i32,
) -> chasles_firmware::calibration::Calibration {
    chasles_firmware::calibration::Calibration::new(
        chasles_wire::DriveCal {
            kind: chasles_wire::DriveKind::Stepper,
            id: 0,
            counts_per_unit,
            counts_per_turn: 0,
            reversed,
            zero,
        },
        -2.0,
        2.0,
    )
}

fn plain_axis() -> AxisCal {
    AxisCal {
        steps_per_unit: 100.0,
        reversed: false,
        zero: 0.0,
        velocity_limit: 10.0,
        counts_per_unit: 0.0,
        max_slip: 0.0,
    }
}

#[test]
fn joints_take_a_stepper_calibration_and_report_the_step_count() {
    let r = rig(&CFG);
    let gen = Mutex::new(RefCell::new(r.gen));
    let mut j = StepperJoints::<_, _, _, NoCounter, 1>::new(&gen, [plain_axis()], [None]).unwrap();
    // Zero at step −500, reversed, 1000 steps/rad: step 0 is joint −0.5 rad.
    j.set_calibration(&[stepper_cal(1000.0, true, -500)])
        .unwrap();
    assert_eq!(j.calibration()[0].steps_per_unit, 1000.0);
    assert!((j.read_positions().unwrap()[0] + 0.5).abs() < 1e-6);
    critical_section::with(|cs| gen.borrow_ref_mut(cs).set_position(0, 100));
    assert_eq!(j.read_raw().unwrap(), [100]);
    assert!((j.read_positions().unwrap()[0] + 0.6).abs() < 1e-6);
    // An absolute encoder's calibration, or a scale beyond the step rate, is refused
    // and the old one stays.
    let mut enc = stepper_cal(1000.0, false, 0);
    enc.cal.kind = chasles_wire::DriveKind::AbsoluteEncoder;
    let e = j.set_calibration(&[enc]).unwrap_err();
    assert_eq!((e.joint, e.cause), (0, JointFault::Calibration));
    let e = j
        .set_calibration(&[stepper_cal(1e6, false, 0)])
        .unwrap_err();
    assert_eq!(e.cause, JointFault::Calibration);
    assert_eq!(j.calibration()[0].steps_per_unit, 1000.0);
}

#[test]
fn home_switches_are_read_from_input_pins_debounced() {
    use chasles_firmware::drivers::stepper::HomeSwitches;
    let r = rig(&CFG);
    let gen = Mutex::new(RefCell::new(r.gen));
    let j = StepperJoints::<_, _, _, NoCounter, 1>::new(&gen, [plain_axis()], [None]).unwrap();
    // Active low, two samples: low, low, high, low.
    let pin = PinMock::new(&[
        Transaction::get(State::Low),
        Transaction::get(State::Low),
        Transaction::get(State::High),
        Transaction::get(State::Low),
    ]);
    let mut s = HomeSwitches::new(j, [Some(pin)], true, 2);
    assert_eq!(s.home_switches(), 0, "one sample is not enough");
    assert_eq!(s.home_switches(), 1);
    assert_eq!(s.home_switches(), 0, "released at once");
    assert_eq!(s.home_switches(), 0);
    // The joints behind it are the stepper joints.
    assert_eq!(s.read_raw().unwrap(), [0]);
    let (_, [p]) = s.into_parts();
    p.expect("the pin").done();
}

/// The f64 formula the integer rate conversion replaced.
#[allow(clippy::cast_possible_truncation)]
fn f64_rate(steps_per_s: f32, isr_hz: u32) -> i64 {
    (f64::from(steps_per_s) / f64::from(isr_hz.max(1)) * 4_294_967_296.0) as i64
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]
    /// Below 2^21 steps per second the integer Q32.32 rate is the f64 formula's, bit
    /// for bit, at any step-interrupt rate (tiny, subnormal and exact-quotient rates
    /// included).
    #[test]
    fn integer_rate_is_the_f64_formula(
        r in prop_oneof![
            -2_097_151.9f32..2_097_151.9,
            -1.0e-3f32..1.0e-3,
            (1u32..2_000_000).prop_map(|k| k as f32),
            any::<u32>().prop_map(|b| f32::from_bits(b & 0x807F_FFFF)),
        ],
        hz in prop_oneof![1u32..200_000, any::<u32>()],
    ) {
        prop_assert_eq!(steps_per_tick_q32(r, hz), f64_rate(r, hz), "r {} hz {}", r, hz);
    }
}

#[test]
fn integer_rate_edges() {
    for (r, hz) in [
        (0.0, 40_000),
        (-0.0, 40_000),
        (40_000.0, 40_000),
        (-20_000.0, 40_000),
        (1.0, 3),
        (-1.0, 3),
        (f32::MIN_POSITIVE, 1),
        (2_097_151.0, 1),
        (1.0, 0),
        (1.0, u32::MAX),
    ] {
        assert_eq!(steps_per_tick_q32(r, hz), f64_rate(r, hz), "r {r} hz {hz}");
    }
    // Past the f64 formula's exact range: the exact quotient, and saturation.
    assert_eq!(steps_per_tick_q32(4.0e9, 1_000_000_000), 4 << 32);
    assert_eq!(steps_per_tick_q32(1.0e10, 1_000_000_000), 10 << 32);
    assert_eq!(steps_per_tick_q32(-1.0e10, 1_000_000_000), -(10 << 32));
    assert_eq!(steps_per_tick_q32(f32::MAX, 1), i64::MAX);
    assert_eq!(steps_per_tick_q32(f32::INFINITY, 1), i64::MAX);
    assert_eq!(steps_per_tick_q32(f32::NEG_INFINITY, 1), i64::MIN);
    assert_eq!(steps_per_tick_q32(f32::NAN, 1), 0);
    assert_eq!(steps_per_tick_q32(1.0e15, 3), f64_rate(1.0e15, 3));
}
