//! QEMU's `mps2-an386` (Cortex-M4F, `thumbv7em-none-eabihf`): the only file besides
//! `sim.rs` that names hardware.
//!
//! - UART0 is a CMSDK APB UART at `0x4000_4000` (DATA +0x00, STATE +0x04 bit0 TX full /
//!   bit1 RX full, CTRL +0x08 bit0 TX enable / bit1 RX enable / bit3 RX interrupt
//!   enable, INTSTATUS +0x0C write-1-to-clear, BAUDDIV +0x10 ≥ 16). Its RX interrupt
//!   (IRQ 0) moves each byte into a ring buffer the controller drains once per tick
//!   (bytes lost to a full ring are counted and reported as `rx_overruns`); transmit
//!   is polled (a byte per free TX slot, never waiting). The UART is an
//!   `embedded-io` port behind [`IoChannel`], as any board's would be.
//! - The loop is [`run::run`], with interrupts masked around its idle check and `wfi`.
//! - SysTick at 1 kHz from the 25 MHz core clock is the control tick; its current
//!   value gives the step cost in core cycles.
//! - Joints are a [`Plant`](crate::Plant) inside the firmware (QEMU has no motors).
//! - Semihosting reports boot, panics and HardFaults on the host's console, and a
//!   panic or HardFault ends QEMU with a failure exit code.

use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m::interrupt::InterruptNumber;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::{NVIC, SYST};
use cortex_m_rt::{exception, ExceptionFrame};
use cortex_m_semihosting::debug;

use super::console::{self, Part};

use crate::board;
use crate::controller::Controller;
use crate::hardware::{ConfigStorage, TickSource};
use crate::io::{IoChannel, IsrRing};
use crate::model::DOF;
use crate::plant::Plant;
use crate::run::{self, Platform};
use crate::storage::{self, emulated::EmulatedNor, semihosting::HostFile, ConfigStore};
use crate::wire::CostUnit;
use crate::Identity;

/// The board's name in `Info`.
pub const BOARD: &str = "qemu-mps2-an386";
/// Core (and SysTick) clock of the MPS2 FPGA images.
pub const SYSCLK_HZ: u32 = 25_000_000;
/// Serial line rate the UART is set up for (QEMU does not pace by it).
pub const BAUD: u32 = 115_200;

const UART0: usize = 0x4000_4000;
const DATA: usize = 0x00;
const STATE: usize = 0x04;
const CTRL: usize = 0x08;
const INTSTATUS: usize = 0x0C;
const BAUDDIV: usize = 0x10;
const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;
/// RX overrun (write 1 to clear).
const STATE_RX_OVERRUN: u32 = 1 << 3;
const CTRL_TX_EN: u32 = 1 << 0;
const CTRL_RX_EN: u32 = 1 << 1;
const CTRL_RX_INTEN: u32 = 1 << 3;
const INT_RX: u32 = 1 << 1;
/// UART0's receive interrupt line on the NVIC (its transmit line is 1).
const UART0_RX_IRQ: u16 = 0;

fn reg_read(off: usize) -> u32 {
    // SAFETY: a documented, always-mapped device register of this board.
    unsafe { core::ptr::read_volatile((UART0 + off) as *const u32) }
}

fn reg_write(off: usize, v: u32) {
    // SAFETY: a documented, always-mapped device register of this board.
    unsafe { core::ptr::write_volatile((UART0 + off) as *mut u32, v) }
}

#[derive(Clone, Copy)]
struct Irq(u16);

// SAFETY: the number is a valid NVIC line of this device.
unsafe impl InterruptNumber for Irq {
    fn number(self) -> u16 {
        self.0
    }
}

/// Capacity of the interrupt-to-loop receive ring (bytes).
pub const RING: usize = 1024;

static RX: IsrRing<RING> = IsrRing::new();
/// Received bytes dropped because the ring was full (or the UART overran); reported
/// in telemetry as `rx_overruns`.
static RX_DROPPED: AtomicU32 = AtomicU32::new(0);
static TICKS: AtomicU32 = AtomicU32::new(0);

/// UART0 behind `embedded-io`: reads drain the interrupt-fed ring, writes go straight
/// to the transmit register. `read`/`write` block (as embedded-io specifies) only when
/// nothing is ready; [`IoChannel`] asks `read_ready`/`write_ready` first, so the control
/// loop never does.
pub struct Uart0 {
    _private: (),
}

impl Uart0 {
    /// Sets the baud divider, enables TX, RX and the RX interrupt, and unmasks it.
    #[must_use]
    pub fn init() -> Self {
        reg_write(BAUDDIV, (SYSCLK_HZ / BAUD).max(16));
        reg_write(CTRL, CTRL_TX_EN | CTRL_RX_EN | CTRL_RX_INTEN);
        // SAFETY: the handler (DefaultHandler below) only touches the RX ring's
        // producer side, which nothing else uses.
        unsafe { NVIC::unmask(Irq(UART0_RX_IRQ)) };
        Self { _private: () }
    }

    /// Bytes dropped because the receive ring was full.
    #[must_use]
    pub fn rx_dropped(&self) -> u32 {
        RX_DROPPED.load(Ordering::Relaxed)
    }
}

impl embedded_io::ErrorType for Uart0 {
    type Error = core::convert::Infallible;
}

impl embedded_io::ReadReady for Uart0 {
    fn read_ready(&mut self) -> Result<bool, Self::Error> {
        Ok(!RX.is_empty())
    }
}

impl embedded_io::Read for Uart0 {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        // embedded-io: block until at least one byte.
        Ok(super::read_ring_blocking(&RX, buf))
    }
}

impl embedded_io::WriteReady for Uart0 {
    fn write_ready(&mut self) -> Result<bool, Self::Error> {
        Ok(reg_read(STATE) & STATE_TX_FULL == 0)
    }
}

impl embedded_io::Write for Uart0 {
    fn write(&mut self, bytes: &[u8]) -> Result<usize, Self::Error> {
        let mut n = 0;
        for &b in bytes {
            if reg_read(STATE) & STATE_TX_FULL != 0 {
                if n > 0 {
                    break;
                }
                // embedded-io: block until at least one byte is taken.
                while reg_read(STATE) & STATE_TX_FULL != 0 {}
            }
            reg_write(DATA, u32::from(b));
            n += 1;
        }
        Ok(n)
    }

    fn flush(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
}

fn drain_uart_rx() {
    // Clear first, then drain: a byte landing after the last check raises the
    // interrupt again instead of sitting unseen in a full RX register.
    reg_write(INTSTATUS, INT_RX);
    if reg_read(STATE) & STATE_RX_OVERRUN != 0 {
        // The hardware lost a byte (QEMU applies back-pressure instead, but a real
        // CMSDK UART does not): count it with the ring's drops.
        reg_write(STATE, STATE_RX_OVERRUN);
        RX_DROPPED.fetch_add(1, Ordering::Relaxed);
    }
    while reg_read(STATE) & STATE_RX_FULL != 0 {
        // The low byte of DATA is the received character.
        #[allow(clippy::cast_possible_truncation)]
        let b = reg_read(DATA) as u8;
        RX.push_or_count(b, &RX_DROPPED);
    }
}

/// The SysTick-driven tick: `now` counts SysTick interrupts; the cost is the core
/// cycles since the tick the current step started in.
pub struct SysTickClock {
    reload: u32,
    step_start: u32,
}

impl SysTickClock {
    /// Starts SysTick at `hz` from the core clock, with its interrupt.
    #[must_use]
    pub fn start(mut syst: SYST, hz: u32) -> Self {
        let reload = (SYSCLK_HZ / hz.max(1)).saturating_sub(1).min(0x00FF_FFFF);
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(reload);
        syst.clear_current();
        syst.enable_interrupt();
        syst.enable_counter();
        Self {
            reload,
            step_start: 0,
        }
    }
}

impl TickSource for SysTickClock {
    fn now(&self) -> u32 {
        TICKS.load(Ordering::Relaxed)
    }

    fn step_cost(&self) -> u32 {
        // Read the tick count around the counter so a wrap in between is seen.
        let (t, v) = loop {
            let t0 = TICKS.load(Ordering::Relaxed);
            let v = SYST::get_current();
            if TICKS.load(Ordering::Relaxed) == t0 {
                break (t0, v);
            }
        };
        let whole = t.wrapping_sub(self.step_start);
        whole
            .saturating_mul(self.reload + 1)
            .saturating_add(self.reload.saturating_sub(v))
    }

    fn begin_step(&mut self, tick: u32) {
        self.step_start = tick;
    }
}

#[exception]
fn SysTick() {
    TICKS.fetch_add(1, Ordering::Relaxed);
}

#[exception]
unsafe fn DefaultHandler(irqn: i16) {
    if irqn == UART0_RX_IRQ as i16 {
        drain_uart_rx();
    } else if irqn < 0 {
        console::line(&[
            Part::Str("chasles-qemu: unexpected exception "),
            Part::Int(i32::from(irqn)),
        ]);
        fail();
    } else if let Ok(n) = u16::try_from(irqn) {
        // An interrupt nobody asked for: silence it.
        NVIC::mask(Irq(n));
    }
}

#[exception]
unsafe fn HardFault(ef: &ExceptionFrame) -> ! {
    console::line(&[
        Part::Str("chasles-qemu: HardFault at pc="),
        Part::Hex(ef.pc()),
        Part::Str(" lr="),
        Part::Hex(ef.lr()),
    ]);
    fail()
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    // Without `core::fmt` (it would be most of the image's formatting code): the
    // location and a literal message; a formatted message is reported as such.
    let (file, line) = info.location().map_or(("?", 0), |l| (l.file(), l.line()));
    console::line(&[
        Part::Str("chasles-qemu: panic at "),
        Part::Str(file),
        Part::Str(":"),
        Part::Dec(line),
        Part::Str(": "),
        Part::Str(info.message().as_str().unwrap_or("(formatted message)")),
    ]);
    fail()
}

/// Ends the QEMU run with a failure exit code (semihosting); halts on real hardware.
pub fn fail() -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}

/// Ends the QEMU run successfully (semihosting).
pub fn succeed() -> ! {
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::wfi();
    }
}

type Arm = (Controller<DOF>, Plant<DOF>);

/// Builds the controller and plant straight into a static (`.bss`), in a frame of its
/// own that is gone before the loop starts: the loop's stack then holds no copy.
#[inline(never)]
fn start_arm() -> Option<&'static mut Arm> {
    let arm = board::simulated_arm(Identity::new(BOARD, CostUnit::Cycles)).ok()?;
    cortex_m::singleton!(ARM: Arm = arm)
}

/// A test hook for the receive path (the `chasles-qemu-stall` image only): the loop
/// stops — busy, interrupts enabled — for `ms` milliseconds once every `every_ticks`
/// ticks, so the UART interrupt keeps filling the receive ring and nothing drains it.
/// A host writing through a stall overflows the ring; the bytes it loses must show in
/// `rx_overruns` (and the stall itself in `loop_overruns`).
#[derive(Clone, Copy, Debug)]
pub struct Stall {
    /// Ticks between the starts of two stalls.
    pub every_ticks: u32,
    /// How long the loop stops, in ticks (ms).
    pub ms: u32,
}

/// The firmware: the built-in controller and simulated plant, ticked by SysTick,
/// served on UART0. Never returns.
pub fn run() -> ! {
    serve::<SLEEP>(None)
}

/// [`run`] with the loop stalled as `stall` says: the receive-ring overrun test's image.
pub fn run_stalling(stall: Stall) -> ! {
    serve::<SLEEP>(Some(stall))
}

/// [`run`] with a loop that spins, interrupts enabled, until a tick is due or a byte
/// is received, instead of sleeping: the `-icount` flood test's image
/// (`chasles-qemu-spin`). Under QEMU's `-icount` a sleeping guest's clock follows the
/// host's, so a host that wakes QEMU late shows in the guest as a late tick — a missed
/// tick no MCU would have. A guest that never sleeps has a clock that is exactly its
/// instruction count, whatever the host's load.
pub fn run_spinning() -> ! {
    serve::<SPIN>(None)
}

/// How the loop waits for an interrupt ([`Mps2`]'s parameter): `wfi`, as on a board.
const SLEEP: bool = false;
/// … or a spin (the `chasles-qemu-spin` test image).
const SPIN: bool = true;

fn serve<const SPINS: bool>(stall: Option<Stall>) -> ! {
    let Some(cp) = cortex_m::Peripherals::take() else {
        fail()
    };
    let Some((ctl, plant)) = start_arm().map(|a| (&mut a.0, &mut a.1)) else {
        console::line(&[Part::Str(
            "chasles-qemu: the built-in controller did not start",
        )]);
        fail()
    };
    // `chasles-flash.bin` in QEMU's working directory is the configuration flash;
    // without it the image runs on its built-in configuration, as a board with none.
    let mut store = EmulatedNor::<HostFile>::open()
        .and_then(|f| ConfigStore::new(f, storage::emulated::LAYOUT).ok());
    if let Some(s) = store.as_mut() {
        let boot = run::load_configuration(ctl, s);
        console::line(&[Part::Str(match boot {
            run::Boot::Loaded { .. } => "chasles-qemu: configuration loaded from chasles-flash.bin",
            run::Boot::Empty => {
                "chasles-qemu: chasles-flash.bin holds no configuration: unconfigured"
            }
            _ => "chasles-qemu: the configuration in chasles-flash.bin does not fit: unconfigured",
        })]);
    }
    let uart = Uart0::init();
    let hz = u32::from(ctl.config().tick_hz);
    let mut clock = SysTickClock::start(cp.SYST, hz);
    let v = ctl.info().version;
    console::line(&[
        Part::Str("chasles-qemu: "),
        Part::Str(crate::controller::Identity::new(BOARD, CostUnit::Cycles).firmware),
        Part::Str(" v"),
        Part::Dec(u32::from(v[0])),
        Part::Str("."),
        Part::Dec(u32::from(v[1])),
        Part::Str("."),
        Part::Dec(u32::from(v[2])),
        Part::Str(" on "),
        Part::Str(BOARD),
        Part::Str(", protocol v"),
        Part::Dec(u32::from(crate::wire::PROTOCOL_VERSION)),
        Part::Str(", "),
        Part::Dec(hz),
        Part::Str(" Hz, UART0"),
    ]);
    let mut channel = IoChannel::new(uart).with_overrun_counter(&RX_DROPPED);
    run::run(
        ctl,
        plant,
        &mut channel,
        &mut clock,
        &mut Mps2::<SPINS> {
            stall,
            ticks: 0,
            store,
        },
    );
    // `Mps2` never stops the loop.
    fail()
}

/// The loop's platform hooks on this board: race-free sleep, the simulated plant (and
/// the stall of the overrun test's image).
struct Mps2<const SPINS: bool> {
    stall: Option<Stall>,
    /// Ticks stepped so far (for the stall's period).
    ticks: u32,
    /// The configuration flash, when `chasles-flash.bin` exists.
    store: Option<ConfigStore<EmulatedNor<HostFile>>>,
}

impl<const SPINS: bool> Platform<Plant<DOF>> for Mps2<SPINS> {
    fn wait_for_interrupt(&mut self, idle: &dyn Fn() -> bool) {
        if SPINS {
            // Interrupts stay enabled: the SysTick and UART handlers run, and the spin
            // ends on what they change (RAM only: an MMIO read each round would make
            // QEMU's `-icount` translate instruction by instruction).
            // No `spin_loop()` hint: its `yield` makes QEMU leave the translated code
            // at every round.
            while idle() && RX.is_empty() {}
            return;
        }
        // Check and sleep with interrupts masked: a SysTick (or byte) arriving after
        // the check stays pending and ends the `wfi` at once, then runs when the mask
        // is lifted. Unmasked, it could run between the check and the `wfi` and the
        // core would sleep through a whole tick.
        cortex_m::interrupt::free(|_| {
            if idle() {
                // Belt and braces: a received byte with no interrupt pending re-runs
                // the handler rather than stalling the line.
                if reg_read(STATE) & STATE_RX_FULL != 0 {
                    NVIC::pend(Irq(UART0_RX_IRQ));
                }
                cortex_m::asm::wfi();
            }
        });
    }

    fn feed_watchdog(&mut self) {
        // The emulated board runs without a watchdog.
    }

    fn before_step(&mut self, plant: &mut Plant<DOF>, elapsed: u32) {
        for _ in 0..elapsed.min(1000) {
            plant.advance();
        }
        let before = self.ticks;
        self.ticks = self.ticks.wrapping_add(elapsed);
        if let Some(s) = self.stall.filter(|s| s.every_ticks > 0) {
            // A period boundary crossed since the last step: stop here, interrupts on.
            if before / s.every_ticks != self.ticks / s.every_ticks {
                let start = TICKS.load(Ordering::Relaxed);
                while TICKS.load(Ordering::Relaxed).wrapping_sub(start) < s.ms {
                    core::hint::spin_loop();
                }
            }
        }
    }

    /// The plant is simulated: ticks a loaded host made the emulated SysTick miss
    /// are replayed, or simulated time slips (a real board's are real time). The
    /// test images are not in lockstep: the stall image's stalls are the loop's own,
    /// and the spinning image's clock under `-icount` is its instruction count, so
    /// a tick either misses is the firmware's, counted as on a real board.
    fn with_storage(&mut self, op: &mut dyn FnMut(&mut dyn ConfigStorage)) -> bool {
        match self.store.as_mut() {
            Some(s) => {
                op(s);
                true
            }
            None => false,
        }
    }

    fn lockstep(&self) -> bool {
        self.stall.is_none() && !SPINS
    }
}
