//! QEMU's `mps2-an386` (Cortex-M4F, `thumbv7em-none-eabihf`): the only file besides
//! `sim.rs` that names hardware.
//!
//! - UART0 is a CMSDK APB UART at `0x4000_4000` (DATA +0x00, STATE +0x04 bit0 TX full /
//!   bit1 RX full, CTRL +0x08 bit0 TX enable / bit1 RX enable / bit3 RX interrupt
//!   enable, INTSTATUS +0x0C write-1-to-clear, BAUDDIV +0x10 ≥ 16). Its RX interrupt
//!   (IRQ 0) moves each byte into a ring buffer the controller drains once per tick;
//!   transmit is polled (a byte per free TX slot, never waiting).
//! - SysTick at 1 kHz from the 25 MHz core clock is the control tick; its current
//!   value gives the step cost in core cycles.
//! - Joints are a [`Plant`](crate::Plant) inside the firmware (QEMU has no motors).
//! - Semihosting reports boot, panics and HardFaults on the host's console, and a
//!   panic or HardFault ends QEMU with a failure exit code.

use core::cell::UnsafeCell;
use core::sync::atomic::{AtomicU32, AtomicUsize, Ordering};

use cortex_m::interrupt::InterruptNumber;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::{NVIC, SYST};
use cortex_m_rt::{exception, ExceptionFrame};
use cortex_m_semihosting::{debug, hprintln};

use crate::board;
use crate::controller::Controller;
use crate::hal::{ByteLink, TickSource};
use crate::model::DOF;
use crate::plant::Plant;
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

const RING: usize = 1024;

/// Single-producer (the UART interrupt) single-consumer (the control loop) byte ring.
struct Ring {
    buf: UnsafeCell<[u8; RING]>,
    /// Next slot to write; only the producer stores it.
    head: AtomicUsize,
    /// Next slot to read; only the consumer stores it.
    tail: AtomicUsize,
}

// SAFETY: a slot is written by the producer only while it is outside [tail, head) and
// read by the consumer only while inside; the Release/Acquire pairs order the data.
unsafe impl Sync for Ring {}

impl Ring {
    const fn new() -> Self {
        Self {
            buf: UnsafeCell::new([0; RING]),
            head: AtomicUsize::new(0),
            tail: AtomicUsize::new(0),
        }
    }

    /// Producer side. False when full (the byte is dropped and counted).
    fn push(&self, b: u8) -> bool {
        let head = self.head.load(Ordering::Relaxed);
        let tail = self.tail.load(Ordering::Acquire);
        if head.wrapping_sub(tail) >= RING {
            return false;
        }
        // SAFETY: slot `head % RING` is outside [tail, head): the consumer does not
        // touch it until the store below publishes it.
        unsafe {
            if let Some(slot) = (*self.buf.get()).get_mut(head % RING) {
                *slot = b;
            }
        }
        self.head.store(head.wrapping_add(1), Ordering::Release);
        true
    }

    /// Consumer side.
    fn pop(&self) -> Option<u8> {
        let tail = self.tail.load(Ordering::Relaxed);
        let head = self.head.load(Ordering::Acquire);
        if tail == head {
            return None;
        }
        // SAFETY: slot `tail % RING` is inside [tail, head), published by the producer.
        let b = unsafe { (*self.buf.get()).get(tail % RING).copied() };
        self.tail.store(tail.wrapping_add(1), Ordering::Release);
        b
    }
}

static RX: Ring = Ring::new();
static RX_DROPPED: AtomicU32 = AtomicU32::new(0);
static TICKS: AtomicU32 = AtomicU32::new(0);

/// UART0 as the controller's [`ByteLink`].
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

impl ByteLink for Uart0 {
    fn read(&mut self, buf: &mut [u8]) -> usize {
        let mut n = 0;
        for slot in buf.iter_mut() {
            match RX.pop() {
                Some(b) => {
                    *slot = b;
                    n += 1;
                }
                None => break,
            }
        }
        n
    }

    fn write(&mut self, bytes: &[u8]) -> usize {
        let mut n = 0;
        for &b in bytes {
            if reg_read(STATE) & STATE_TX_FULL != 0 {
                break;
            }
            reg_write(DATA, u32::from(b));
            n += 1;
        }
        n
    }
}

fn drain_uart_rx() {
    // Clear first, then drain: a byte landing after the last check raises the
    // interrupt again instead of sitting unseen in a full RX register.
    reg_write(INTSTATUS, INT_RX);
    while reg_read(STATE) & STATE_RX_FULL != 0 {
        // The low byte of DATA is the received character.
        #[allow(clippy::cast_possible_truncation)]
        let b = reg_read(DATA) as u8;
        if !RX.push(b) {
            RX_DROPPED.fetch_add(1, Ordering::Relaxed);
        }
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

    /// Marks the start of a step (the tick that woke the loop).
    pub fn begin_step(&mut self, tick: u32) {
        self.step_start = tick;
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
        hprintln!("chasles-qemu: unexpected exception {}", irqn);
        fail();
    } else if let Ok(n) = u16::try_from(irqn) {
        // An interrupt nobody asked for: silence it.
        NVIC::mask(Irq(n));
    }
}

#[exception]
unsafe fn HardFault(ef: &ExceptionFrame) -> ! {
    hprintln!(
        "chasles-qemu: HardFault at pc={:#010x} lr={:#010x}",
        ef.pc(),
        ef.lr()
    );
    fail()
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("chasles-qemu: panic: {}", info);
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

/// The firmware: the built-in controller and simulated plant, ticked by SysTick,
/// served on UART0. Never returns.
pub fn run() -> ! {
    let Some(cp) = cortex_m::Peripherals::take() else {
        fail()
    };
    let Some((ctl, plant)) = start_arm().map(|a| (&mut a.0, &mut a.1)) else {
        hprintln!("chasles-qemu: the built-in controller did not start");
        fail()
    };
    let mut uart = Uart0::init();
    let hz = u32::from(ctl.config().tick_hz);
    let mut clock = SysTickClock::start(cp.SYST, hz);
    hprintln!(
        "chasles-qemu: {} v{}.{}.{} on {}, protocol v{}, {} Hz, UART0",
        crate::controller::Identity::new(BOARD, CostUnit::Cycles).firmware,
        ctl.info().version[0],
        ctl.info().version[1],
        ctl.info().version[2],
        BOARD,
        crate::wire::PROTOCOL_VERSION,
        hz
    );
    let mut last = clock.now();
    loop {
        // Sleep until SysTick (or a received byte) wakes the core.
        let now = loop {
            let t = clock.now();
            if t != last {
                break t;
            }
            // Belt and braces: a received byte with no interrupt pending re-runs
            // the handler rather than stalling the line.
            if reg_read(STATE) & STATE_RX_FULL != 0 {
                NVIC::pend(Irq(UART0_RX_IRQ));
            }
            cortex_m::asm::wfi();
        };
        for _ in 0..now.wrapping_sub(last).min(1000) {
            plant.advance();
        }
        last = now;
        clock.begin_step(now);
        ctl.tick(plant, &mut uart, &clock);
    }
}
