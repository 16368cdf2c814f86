//! ST Nucleo-F446RE (STM32F446RE, Cortex-M4F at 180 MHz, `thumbv7em-none-eabihf`) on
//! `stm32f4xx-hal`: the first real board.
//!
//! | what | peripheral | pins (Nucleo label) |
//! |---|---|---|
//! | host link, 115 200 Bd, RXNE interrupt → ring | USART2 | PA2 TX / PA3 RX (ST-LINK virtual COM port, `/dev/ttyACM0`) |
//! | control tick (1 kHz) | TIM2 update interrupt | — |
//! | step generator (200 kHz) | TIM3 update interrupt | — |
//! | step cost | DWT cycle counter | — |
//! | watchdog (50 ms) | IWDG, fed once per loop step | — |
//! | configuration store (two 128 KiB slots) | flash sectors 6, 7 | — ([`nucleo_store`]) |
//! | e-stop, active low, pull-up, debounced | EXTI15_10 | PC13 (blue button B1; wire an external button to GND in parallel) |
//! | stepper J1 step / dir | GPIO | PA10 (D2) / PB4 (D5) |
//! | stepper J2 step / dir | GPIO | PB3 (D3) / PB10 (D6) |
//! | stepper J3 step / dir | GPIO | PB5 (D4) / PA8 (D7) |
//! | stepper J4 step / dir | GPIO | PA6 (D12) / PA7 (D11) |
//! | stepper J5 step / dir | GPIO | PC7 (D9) / PB6 (D10) |
//! | stepper J6 step / dir | GPIO | PC8 (CN10-2) / PC6 (CN10-4) |
//! | stepper enable (all), active low | GPIO | PA9 (D8) |
//! | Feetech bus (feature `feetech`), 1 Mbaud | UART4 | PA0 TX (A0) / PA1 RX (A1), through a half-duplex adapter |
//!
//! J1–J3 and the enable pin are where an Arduino CNC shield V3 puts X, Y, Z and EN.
//!
//! The drive type is chosen by the cargo feature `feetech` (Feetech STS bus servos, as
//! on the SO-100/SO-101); without it the joints are step/dir steppers.
//!
//! Safety: a panic or HardFault stops the step timer and disables the stepper drivers
//! (enable pin inactive) before halting; the IWDG then resets the MCU, which boots
//! with the e-stop latched (positions of steppers are lost across a reset: re-home).
//! The e-stop's EXTI handler disables the stepper drivers at once, without waiting for
//! the loop, and the loop latches `Fault::EStop` in the controller.

use core::cell::{Cell, RefCell};
use core::sync::atomic::{AtomicBool, AtomicU32, Ordering};

use cortex_m::peripheral::DWT;
use cortex_m_rt::{exception, ExceptionFrame};
use critical_section::Mutex;
use stm32f4xx_hal::gpio::{self, Edge, ExtiPin, Input, Output, PushPull};
use stm32f4xx_hal::pac::{self, interrupt, Interrupt, NVIC};
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::rcc::Config as RccConfig;
use stm32f4xx_hal::serial::{self, RxISR, RxListen, TxISR};
use stm32f4xx_hal::timer::{CounterHz, Event};
use stm32f4xx_hal::watchdog::IndependentWatchdog;

use crate::controller::{Config, Controller};
use crate::hardware::{ConfigStorage, JointIo, TickSource};
use crate::io::{IoChannel, IsrRing};
use crate::model::{self, DOF};
use crate::run::{self, Debounce, Platform};
use crate::storage::stm32f4::Stm32f4Flash;
use crate::storage::{ConfigStore, Layout, StoreError};
use crate::wire::{Command, CostUnit};
use crate::Identity;

/// The board's name in `Info`.
pub const BOARD: &str = "nucleo-f446re";
/// Core clock (HSE 8 MHz from the ST-LINK's MCO, PLL to 180 MHz).
pub const SYSCLK_HZ: u32 = 180_000_000;
/// Host link rate.
pub const BAUD: u32 = 115_200;
/// Step interrupt rate.
pub const STEP_ISR_HZ: u32 = 200_000;
/// Watchdog timeout (ms).
pub const WATCHDOG_MS: u32 = 50;
/// Ticks the e-stop input must read active before it counts (debounce).
pub const ESTOP_DEBOUNCE_TICKS: u8 = 3;
/// Receive ring (bytes).
pub const RING: usize = 1024;

/// The stepper drivers' timing (DM542/TB6600-class: 100 kHz, 2.5 µs pulses, 5 µs
/// direction set-up).
pub const STEPPER: crate::drivers::stepper::StepConfig = crate::drivers::stepper::StepConfig {
    isr_hz: STEP_ISR_HZ,
    max_step_hz: 100_000,
    pulse_ns: 2_500,
    dir_setup_ns: 5_000,
};

/// Microsteps per joint radian: 200 full steps × 8 microsteps × a 10:1 reduction per
/// turn (edit for your arm).
pub const STEPS_PER_RAD: f32 = 200.0 * 8.0 * 10.0 / core::f32::consts::TAU;

static RX: IsrRing<RING> = IsrRing::new();
static RX_DROPPED: AtomicU32 = AtomicU32::new(0);
static RX_ERRORS: AtomicU32 = AtomicU32::new(0);
static TICKS: AtomicU32 = AtomicU32::new(0);
static ESTOP_EDGE: AtomicBool = AtomicBool::new(false);

type UartRx = serial::Rx<pac::USART2>;
type UartTx = serial::Tx<pac::USART2>;
static G_RX: Mutex<RefCell<Option<UartRx>>> = Mutex::new(RefCell::new(None));
static G_TICK: Mutex<RefCell<Option<CounterHz<pac::TIM2>>>> = Mutex::new(RefCell::new(None));
static G_STEP_TIM: Mutex<RefCell<Option<CounterHz<pac::TIM3>>>> = Mutex::new(RefCell::new(None));
static G_ESTOP: Mutex<RefCell<Option<gpio::PC13<Input>>>> = Mutex::new(RefCell::new(None));

type Pin = gpio::AnyPin<Output<PushPull>>;
type Gen = crate::drivers::stepper::StepGenerator<Pin, Pin, Pin, DOF>;
static G_GEN: Mutex<Cell<Option<&'static Mutex<RefCell<Gen>>>>> = Mutex::new(Cell::new(None));

/// The enable pin PA9 (active low) and TIM3, driven by raw register writes from the
/// fault paths, which cannot borrow the HAL objects.
fn disable_drives_raw() {
    // SAFETY: single writes to set/reset and control registers; BSRR is write-only
    // and atomic, CR1's CEN bit only stops the step timer.
    unsafe {
        let gpioa = &*pac::GPIOA::ptr();
        gpioa.bsrr().write(|w| w.bs9().set_bit());
        let tim3 = &*pac::TIM3::ptr();
        tim3.cr1().modify(|_, w| w.cen().clear_bit());
    }
}

// ----- configuration storage: flash sectors 6 and 7 -----

/// The configuration store's slots: sector 6 (`0x0804_0000`) is slot A, sector 7
/// (`0x0806_0000`) slot B, 128 KiB each; offsets from the flash base `0x0800_0000`.
/// `memory-nucleo-f446re.x` ends the image's FLASH region at `0x0804_0000` (256 KiB),
/// so the linker refuses an image that would reach them. A debugger's chip erase
/// (`probe-rs erase`, `--chip-erase`) wipes them; a normal download erases only the
/// image's sectors and keeps the stored configuration.
pub const STORE_LAYOUT: Layout = Layout {
    slot_a: 0x4_0000,
    slot_b: 0x6_0000,
    slot_size: 0x2_0000,
};

/// The configuration store in sectors 6 and 7 ([`STORE_LAYOUT`]) over the MCU's flash
/// (`dp.FLASH`), which it keeps locked except while it erases or writes.
///
/// **A save stalls the MCU for 1–2 s** (one 128 KiB sector erase — up to about 4 s in
/// the worst case at the HAL's x8 parallelism — plus a few ms of programming for a
/// 2 KiB record; a factory reset erases two sectors): the F446 has a
/// single flash bank, so every instruction fetch and interrupt vector waits until the
/// erase is done. The step timer does not run, the e-stop interrupt is not served and
/// the control loop misses its ticks, so **save or erase only with the drives
/// disabled** (the controller allows it only then), and widen the IWDG first — its
/// [`WATCHDOG_MS`] timeout would reset the MCU in the middle of the erase (the store
/// would then still hold the old record, but never the new one):
/// `iwdg.start(10_000.millis())` before, `iwdg.start(WATCHDOG_MS.millis())` after.
///
/// # Errors
/// [`StoreError`] if the layout does not fit this MCU's flash (it does on every
/// 512 KiB STM32F446) or reading the slots failed.
pub fn nucleo_store(flash: pac::FLASH) -> Result<ConfigStore<Stm32f4Flash>, StoreError> {
    ConfigStore::new(Stm32f4Flash::new(flash), STORE_LAYOUT)
}

// ----- host link: USART2 behind embedded-io -----

/// embedded-io's `write` on a HAL transmitter: blocks until at least one byte is taken.
fn write_blocking<T: TxISR + embedded_io::Write>(
    tx: &mut T,
    bytes: &[u8],
) -> Result<usize, T::Error> {
    if bytes.is_empty() {
        return Ok(0);
    }
    while !tx.is_tx_empty() {}
    embedded_io::Write::write(tx, bytes)
}

/// USART2's receive side (the interrupt-fed ring) and transmit side (the HAL's `Tx`).
pub struct Usart2 {
    tx: UartTx,
}

impl embedded_io::ErrorType for Usart2 {
    type Error = serial::Error;
}

impl embedded_io::ReadReady for Usart2 {
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        Ok(!RX.is_empty())
    }
}

impl embedded_io::Read for Usart2 {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        Ok(super::read_ring_blocking(&RX, buf))
    }
}

impl embedded_io::WriteReady for Usart2 {
    fn write_ready(&mut self) -> Result<bool, Self::Error> {
        Ok(self.tx.is_tx_empty())
    }
}

impl embedded_io::Write for Usart2 {
    fn write(&mut self, bytes: &[u8]) -> Result<usize, Self::Error> {
        write_blocking(&mut self.tx, bytes)
    }

    fn flush(&mut self) -> Result<(), Self::Error> {
        embedded_io::Write::flush(&mut self.tx)
    }
}

#[interrupt]
fn USART2() {
    critical_section::with(|cs| {
        if let Some(rx) = G_RX.borrow_ref_mut(cs).as_mut() {
            loop {
                match embedded_hal_nb::serial::Read::read(rx) {
                    Ok(b) => RX.push_or_count(b, &RX_DROPPED),
                    Err(nb::Error::WouldBlock) => break,
                    Err(nb::Error::Other(serial::Error::Overrun)) => {
                        RX_DROPPED.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(nb::Error::Other(_)) => {
                        RX_ERRORS.fetch_add(1, Ordering::Relaxed);
                    }
                }
                if !rx.is_rx_not_empty() {
                    break;
                }
            }
        }
    });
}

// ----- ticks -----

#[interrupt]
fn TIM2() {
    critical_section::with(|cs| {
        if let Some(t) = G_TICK.borrow_ref_mut(cs).as_mut() {
            let _ = t.wait();
        }
    });
    TICKS.fetch_add(1, Ordering::Relaxed);
}

#[interrupt]
fn TIM3() {
    critical_section::with(|cs| {
        if let Some(t) = G_STEP_TIM.borrow_ref_mut(cs).as_mut() {
            let _ = t.wait();
        }
        if let Some(g) = G_GEN.borrow(cs).get() {
            g.borrow_ref_mut(cs).tick();
        }
    });
}

/// The TIM2 tick; the cost is DWT cycles since the step began.
pub struct Clock {
    start: u32,
}

impl TickSource for Clock {
    fn now(&self) -> u32 {
        TICKS.load(Ordering::Relaxed)
    }
    fn step_cost(&self) -> u32 {
        DWT::cycle_count().wrapping_sub(self.start)
    }
    fn begin_step(&mut self, _tick: u32) {
        self.start = DWT::cycle_count();
    }
}

// ----- e-stop -----

#[interrupt]
fn EXTI15_10() {
    critical_section::with(|cs| {
        if let Some(p) = G_ESTOP.borrow_ref_mut(cs).as_mut() {
            p.clear_interrupt_pending_bit();
        }
    });
    // Stop first, ask questions later: the drives go off without waiting for the loop.
    disable_drives_raw();
    ESTOP_EDGE.store(true, Ordering::Release);
}

/// The loop's platform hooks: race-free sleep, the IWDG, the debounced e-stop.
struct Nucleo {
    iwdg: IndependentWatchdog,
    estop: Debounce,
    /// The configuration store (sectors 6 and 7).
    store: Option<ConfigStore<Stm32f4Flash>>,
}

/// The watchdog's timeout while the configuration flash is erased and written: a
/// 128 KiB sector erase stalls the core for 1–2 s (about 4 s at worst).
const STORAGE_WATCHDOG_MS: u32 = 10_000;

impl<J> Platform<J> for Nucleo {
    fn wait_for_interrupt(&mut self, idle: &dyn Fn() -> bool) {
        cortex_m::interrupt::free(|_| {
            if idle() {
                cortex_m::asm::wfi();
            }
        });
    }

    fn feed_watchdog(&mut self) {
        self.iwdg.feed();
    }

    /// Saves and erases run with the drives disabled (the controller asks for them
    /// only then) and the watchdog widened to [`STORAGE_WATCHDOG_MS`].
    fn with_storage(&mut self, op: &mut dyn FnMut(&mut dyn ConfigStorage)) -> bool {
        let Some(s) = self.store.as_mut() else {
            return false;
        };
        self.iwdg.start(STORAGE_WATCHDOG_MS.millis());
        op(s);
        self.iwdg.start(WATCHDOG_MS.millis());
        self.iwdg.feed();
        true
    }

    fn estop_active(&mut self) -> bool {
        let low = critical_section::with(|cs| {
            G_ESTOP.borrow_ref(cs).as_ref().is_some_and(|p| p.is_low())
        });
        // An edge seen by the interrupt counts as a first active sample.
        let edge = ESTOP_EDGE.swap(false, Ordering::AcqRel);
        self.estop.sample(low || edge)
    }
}

// ----- fault handlers -----

#[exception]
unsafe fn HardFault(_ef: &ExceptionFrame) -> ! {
    disable_drives_raw();
    loop {
        // The IWDG resets the MCU.
        cortex_m::asm::nop();
    }
}

#[panic_handler]
fn panic(_info: &core::panic::PanicInfo) -> ! {
    disable_drives_raw();
    loop {
        cortex_m::asm::nop();
    }
}

// ----- start-up -----

/// Why the board stopped at start-up.
#[derive(Clone, Copy, Debug)]
enum Halt {
    Peripherals,
    Controller,
    Drives,
}

type Arm = Controller<DOF>;

#[inline(never)]
fn start_controller() -> Option<&'static mut Arm> {
    let chain = model::ur5().ok()?;
    let ctl = Controller::try_new(
        chain,
        Config::default(),
        Identity::new(BOARD, CostUnit::Cycles),
    )
    .ok()?;
    cortex_m::singleton!(ARM: Arm = ctl)
}

fn halt(_why: Halt) -> ! {
    disable_drives_raw();
    loop {
        cortex_m::asm::wfi();
    }
}

/// The firmware: never returns.
pub fn run() -> ! {
    let (Some(dp), Some(mut cp)) = (pac::Peripherals::take(), cortex_m::Peripherals::take()) else {
        halt(Halt::Peripherals)
    };
    let watchdog_reset = dp.RCC.csr().read().wdgrstf().bit_is_set();
    dp.RCC.csr().modify(|_, w| w.rmvf().set_bit());
    let mut rcc = dp.RCC.freeze(
        RccConfig::hse(8.MHz())
            .bypass_hse_oscillator()
            .sysclk(SYSCLK_HZ.Hz()),
    );
    cp.DCB.enable_trace();
    cp.DWT.enable_cycle_counter();

    let gpioa = dp.GPIOA.split(&mut rcc);
    let gpiob = dp.GPIOB.split(&mut rcc);
    let gpioc = dp.GPIOC.split(&mut rcc);

    // The enable pin first, inactive (high): nothing moves until the drives are set up.
    let mut enable = gpioa.pa9.into_push_pull_output();
    enable.set_high();

    let Some(ctl) = start_controller() else {
        halt(Halt::Controller)
    };
    // The stored configuration (sectors 6 and 7); with none, or flash that cannot be
    // read, the board is unconfigured and refuses every motion until commissioned.
    let mut store = nucleo_store(dp.FLASH).ok();
    match store.as_mut() {
        Some(s) => {
            run::load_configuration(ctl, s);
        }
        None => ctl.set_unconfigured(),
    }

    // Host link.
    let Ok(serial) = dp.USART2.serial(
        (gpioa.pa2, gpioa.pa3),
        serial::Config::default().baudrate(BAUD.bps()),
        &mut rcc,
    ) else {
        halt(Halt::Peripherals)
    };
    let (tx, mut rx) = serial.split();
    rx.listen();
    critical_section::with(|cs| G_RX.borrow_ref_mut(cs).replace(rx));

    // E-stop input.
    let mut syscfg = dp.SYSCFG.constrain(&mut rcc);
    let mut exti = dp.EXTI;
    let mut estop = gpioc.pc13.into_pull_up_input();
    estop.make_interrupt_source(&mut syscfg);
    estop.trigger_on_edge(&mut exti, Edge::Falling);
    estop.enable_interrupt(&mut exti);
    critical_section::with(|cs| G_ESTOP.borrow_ref_mut(cs).replace(estop));

    // Drives.
    #[cfg(not(feature = "feetech"))]
    let mut joints = {
        use crate::drivers::stepper::{AxisCal, StepGenerator, StepTiming, StepperJoints};
        let Ok(timing) = StepTiming::new(&STEPPER) else {
            halt(Halt::Drives)
        };
        let step: [Pin; DOF] = [
            gpioa.pa10.into_push_pull_output().erase(),
            gpiob.pb3.into_push_pull_output().erase(),
            gpiob.pb5.into_push_pull_output().erase(),
            gpioa.pa6.into_push_pull_output().erase(),
            gpioc.pc7.into_push_pull_output().erase(),
            gpioc.pc8.into_push_pull_output().erase(),
        ];
        let dir: [Pin; DOF] = [
            gpiob.pb4.into_push_pull_output().erase(),
            gpiob.pb10.into_push_pull_output().erase(),
            gpioa.pa8.into_push_pull_output().erase(),
            gpioa.pa7.into_push_pull_output().erase(),
            gpiob.pb6.into_push_pull_output().erase(),
            gpioc.pc6.into_push_pull_output().erase(),
        ];
        let gen = StepGenerator::new(timing, step, dir, enable.erase(), true);
        let Some(shared) =
            cortex_m::singleton!(GEN: Mutex<RefCell<Gen>> = Mutex::new(RefCell::new(gen)))
        else {
            halt(Halt::Drives)
        };
        let shared: &'static Mutex<RefCell<Gen>> = shared;
        // The step counts start at the model's ready pose (home the arm there).
        critical_section::with(|cs| {
            let mut g = shared.borrow_ref_mut(cs);
            for (i, q) in model::READY.iter().enumerate() {
                #[allow(clippy::cast_possible_truncation)]
                g.set_position(i, (q * STEPS_PER_RAD) as i32);
            }
            G_GEN.borrow(cs).set(Some(shared));
        });
        let cal = [AxisCal {
            steps_per_unit: STEPS_PER_RAD,
            reversed: false,
            zero: 0.0,
            velocity_limit: model::UR5_VELOCITY_LIMIT,
            counts_per_unit: 0.0,
            max_slip: 0.0,
        }; DOF];
        let Ok(mut j) = StepperJoints::<_, _, _, crate::drivers::stepper::NoCounter, DOF>::new(
            shared,
            cal,
            [None, None, None, None, None, None],
        ) else {
            halt(Halt::Drives)
        };
        let mut step_tim = dp.TIM3.counter_hz(&mut rcc);
        if step_tim.start(STEP_ISR_HZ.Hz()).is_err() {
            halt(Halt::Drives)
        }
        step_tim.listen(Event::Update);
        critical_section::with(|cs| G_STEP_TIM.borrow_ref_mut(cs).replace(step_tim));
        if !watchdog_reset {
            j.set_enabled(true);
        }
        j
    };
    #[cfg(feature = "feetech")]
    let mut joints = {
        use crate::drivers::feetech::{BusConfig, FeetechBus, ServoCal};
        let _ = (enable, gpiob);
        let Ok(bus) = dp.UART4.serial(
            (gpioa.pa0, gpioa.pa1),
            serial::Config::default().baudrate(1_000_000.bps()),
            &mut rcc,
        ) else {
            halt(Halt::Drives)
        };
        let (btx, brx) = bus.split();
        let cfg = BusConfig::default();
        let mut b = FeetechBus::new(
            ServoUart { tx: btx, rx: brx },
            DwtDelay,
            core::array::from_fn(|i| ServoCal::sts3215(u8::try_from(i + 1).unwrap_or(1))),
            cfg,
        );
        if !watchdog_reset {
            let _ = b.set_torque(true);
        }
        b
    };

    // Control tick.
    let hz = u32::from(ctl.config().tick_hz);
    let mut tick = dp.TIM2.counter_hz(&mut rcc);
    if tick.start(hz.Hz()).is_err() {
        halt(Halt::Peripherals)
    }
    tick.listen(Event::Update);
    critical_section::with(|cs| G_TICK.borrow_ref_mut(cs).replace(tick));

    // Watchdog last: from here on the loop must run.
    let mut iwdg = IndependentWatchdog::new(dp.IWDG);
    // A core halted by a debugger (probe-rs) is not a hung loop.
    iwdg.stop_on_debug(&dp.DBGMCU, true);
    iwdg.start(WATCHDOG_MS.millis());

    if watchdog_reset {
        // A hung loop was reset: come up latched, the operator clears it.
        let _ = ctl.handle(Command::EStop);
    }

    // SAFETY: the handlers only touch their own statics (rings, counters, HAL objects
    // handed over above).
    unsafe {
        NVIC::unmask(Interrupt::USART2);
        NVIC::unmask(Interrupt::TIM2);
        NVIC::unmask(Interrupt::TIM3);
        NVIC::unmask(Interrupt::EXTI15_10);
    }

    let mut channel = IoChannel::new(Usart2 { tx }).with_overrun_counter(&RX_DROPPED);
    let mut clock = Clock { start: 0 };
    let mut platform = Nucleo {
        iwdg,
        estop: Debounce::new(ESTOP_DEBOUNCE_TICKS),
        store,
    };
    run_loop(ctl, &mut joints, &mut channel, &mut clock, &mut platform)
}

fn run_loop<J: JointIo<DOF>>(
    ctl: &mut Arm,
    joints: &mut J,
    channel: &mut IoChannel<Usart2>,
    clock: &mut Clock,
    platform: &mut Nucleo,
) -> ! {
    run::run(ctl, joints, channel, clock, platform);
    halt(Halt::Controller)
}

// ----- Feetech bus glue -----

/// A busy-wait delay on the DWT cycle counter (the Feetech driver's timeout).
#[cfg(feature = "feetech")]
struct DwtDelay;

#[cfg(feature = "feetech")]
impl embedded_hal::delay::DelayNs for DwtDelay {
    fn delay_ns(&mut self, ns: u32) {
        let cycles = u64::from(ns) * u64::from(SYSCLK_HZ / 1_000_000) / 1000;
        let cycles = u32::try_from(cycles).unwrap_or(u32::MAX);
        let start = DWT::cycle_count();
        while DWT::cycle_count().wrapping_sub(start) < cycles {}
    }
}

/// UART4 (polled) behind embedded-io for the servo bus.
#[cfg(feature = "feetech")]
struct ServoUart {
    tx: serial::Tx<pac::UART4>,
    rx: serial::Rx<pac::UART4>,
}

#[cfg(feature = "feetech")]
impl embedded_io::ErrorType for ServoUart {
    type Error = serial::Error;
}

#[cfg(feature = "feetech")]
impl embedded_io::ReadReady for ServoUart {
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        Ok(self.rx.is_rx_not_empty())
    }
}

#[cfg(feature = "feetech")]
impl embedded_io::Read for ServoUart {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        let Some(first) = buf.first_mut() else {
            return Ok(0);
        };
        *first = nb::block!(embedded_hal_nb::serial::Read::read(&mut self.rx))?;
        Ok(1)
    }
}

#[cfg(feature = "feetech")]
impl embedded_io::Write for ServoUart {
    fn write(&mut self, bytes: &[u8]) -> Result<usize, Self::Error> {
        write_blocking(&mut self.tx, bytes)
    }
    fn flush(&mut self) -> Result<(), Self::Error> {
        embedded_io::Write::flush(&mut self.tx)
    }
}
