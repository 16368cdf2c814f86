//! Feetech STS/SCS serial bus servos (SO-100/SO-101 arms) over a half-duplex UART.
//!
//! The protocol (Feetech's "FT-SCS" packets, Dynamixel-1.0-like): an instruction is
//! `FF FF id len instr params… chk`, a status reply `FF FF id len err params… chk`,
//! where `len` counts the bytes after it (params + 2) and `chk` is the inverted low
//! byte of the sum of `id` through the last parameter. Broadcast id `FE`.
//!
//! - The bus is read once a tick: [`JointIo::read_raw`] reads it, and the
//!   [`JointIo::read_positions`] that follows before the tick's command uses that
//!   sample.
//! - [`FeetechBus::read_positions`] sends one SYNC READ (`0x82`) of the 2-byte
//!   present position (address 56) of every servo; each answers in turn with a status
//!   packet. A reply that does not arrive within the timeout is
//!   [`JointFault::NoReply`]; a bad checksum [`JointFault::Checksum`]; a wrong header,
//!   id or length [`JointFault::Malformed`]; a non-zero error byte
//!   [`JointFault::Device`] — each naming the servo's joint.
//! - [`FeetechBus::command_velocities`] integrates the commanded velocities into goal
//!   positions (kept within [`BusConfig::max_lead`] of the last reading, so a stalled
//!   servo is not wound up) and sends them in one SYNC WRITE (`0x83`) to the goal
//!   position (address 42). Servos do not answer a broadcast.
//! - Joint ↔ raw: `raw = zero + sign · q · counts_per_rad`, per servo ([`ServoCal`]),
//!   through the firmware's one raw↔joint mapping ([`Calibration`]): an STS encoder's
//!   count wraps every 4096 counts, and a joint whose raw range crosses the wrap
//!   (…, 4095, 0, …) reads continuously in the turn centred on its
//!   [`ServoCal::centre`]. (A goal across the wrap is sent wrapped: a servo in
//!   single-turn position mode then turns the long way; such a joint needs the servo's
//!   own offset register moved, which this driver does not write.) The controller
//!   installs its joint setups with [`JointIo::set_calibration`]; [`JointIo::read_raw`]
//!   returns the servos' raw counts. STS servos send 16-bit values low byte first
//!   with bit 15 as the sign; SCS servos high byte first ([`Series`]).
//! - A reply lost to line noise (a bad checksum, a missing or misplaced reply) is
//!   counted in [`ServoStats`] and, for up to [`BusConfig::max_missed`] consecutive
//!   reads of that servo, answered with its last good reading; one more, or any
//!   device error, is the joint's error. The replies after a bad one are still read.
//! - On a single-wire bus whose adapter echoes what is sent (`echo`), the echo is read
//!   back and discarded before the replies.
//!
//! Timeouts are counted with an `embedded_hal::delay::DelayNs` between polls of
//! `ReadReady`, so the driver needs no clock of its own.

use embedded_hal::delay::DelayNs;
use embedded_io::{Read, ReadReady, Write};

use crate::calibration::Calibration;
use crate::hardware::{JointError, JointFault, JointIo};
use crate::wire::{DriveCal, DriveKind};

/// Instruction: read registers.
pub const READ: u8 = 0x02;
/// Instruction: write registers.
pub const WRITE: u8 = 0x03;
/// Instruction: synchronous read of several servos.
pub const SYNC_READ: u8 = 0x82;
/// Instruction: synchronous write to several servos.
pub const SYNC_WRITE: u8 = 0x83;
/// The broadcast id.
pub const BROADCAST: u8 = 0xFE;
/// Register: torque enable (1 byte).
pub const TORQUE_ENABLE: u8 = 40;
/// Register: goal position (2 bytes).
pub const GOAL_POSITION: u8 = 42;
/// Register: present position (2 bytes).
pub const PRESENT_POSITION: u8 = 56;
/// Counts per turn of an STS3215's magnetic encoder.
pub const STS_COUNTS_PER_TURN: f32 = 4096.0;

/// Byte order and sign convention of the servo family.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Series {
    /// STS/SMS: little-endian, bit 15 is the sign of a negative value.
    Sts,
    /// SCS: big-endian.
    Scs,
}

impl Series {
    /// Encodes a register value.
    #[must_use]
    pub fn encode(self, v: i32) -> [u8; 2] {
        match self {
            Self::Sts => {
                let mag = u16::try_from(v.unsigned_abs().min(0x7FFF)).unwrap_or(0x7FFF);
                let raw = if v < 0 { mag | 0x8000 } else { mag };
                raw.to_le_bytes()
            }
            Self::Scs => u16::try_from(v.clamp(0, 0xFFFF)).unwrap_or(0).to_be_bytes(),
        }
    }

    /// Decodes a register value.
    #[must_use]
    pub fn decode(self, b: [u8; 2]) -> i32 {
        match self {
            Self::Sts => {
                let raw = u16::from_le_bytes(b);
                let mag = i32::from(raw & 0x7FFF);
                if raw & 0x8000 != 0 {
                    -mag
                } else {
                    mag
                }
            }
            Self::Scs => i32::from(u16::from_be_bytes(b)),
        }
    }
}

/// The checksum of a packet body (`id` through the last parameter).
#[must_use]
pub fn checksum(body: &[u8]) -> u8 {
    !body.iter().fold(0u8, |s, b| s.wrapping_add(*b))
}

/// One servo's calibration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoCal {
    /// Its bus id (0–253).
    pub id: u8,
    /// Raw position at joint position 0.
    pub zero: i32,
    /// The servo counts the other way.
    pub reversed: bool,
    /// Raw counts per radian (4096 / 2π for an STS3215).
    pub counts_per_rad: f32,
    /// Raw goal range the servo accepts.
    pub min_raw: i32,
    /// Raw goal range the servo accepts.
    pub max_raw: i32,
    /// Counts per turn of its encoder, where the reading wraps (4096 on an STS3215; 0:
    /// the count does not wrap).
    pub counts_per_turn: u32,
    /// The joint position the raw count is read around (the middle of the joint's
    /// limits): a reading is taken in the encoder turn centred here.
    pub centre: f32,
}

impl ServoCal {
    /// An STS3215 with id `id`, zero at mid-travel (2048), not reversed.
    #[must_use]
    pub fn sts3215(id: u8) -> Self {
        Self {
            id,
            zero: 2048,
            reversed: false,
            counts_per_rad: STS_COUNTS_PER_TURN / core::f32::consts::TAU,
            min_raw: 0,
            max_raw: 4095,
            counts_per_turn: 4096,
            centre: 0.0,
        }
    }

    /// The servo's calibration as the firmware's raw↔joint mapping.
    #[must_use]
    pub fn calibration(&self) -> Calibration {
        Calibration {
            cal: DriveCal {
                kind: if self.counts_per_turn >= 2 {
                    DriveKind::AbsoluteEncoder
                } else {
                    // A count that does not wrap is linear, as a stepper's.
                    DriveKind::Stepper
                },
                id: self.id,
                counts_per_unit: self.counts_per_rad,
                counts_per_turn: self.counts_per_turn,
                reversed: self.reversed,
                zero: self.zero,
            },
            centre: self.centre,
        }
    }

    /// Joint position of a raw reading (across the encoder's wrap, in the turn centred
    /// on [`centre`](Self::centre)).
    #[must_use]
    pub fn to_joint(&self, raw: i32) -> f32 {
        self.calibration().to_joint(raw)
    }

    /// Raw goal of a joint position (rounded, wrapped into the encoder's turn, clamped
    /// to the servo's range).
    #[must_use]
    pub fn to_raw(&self, q: f32) -> i32 {
        self.calibration()
            .to_raw(q)
            .max(self.min_raw)
            .min(self.max_raw)
    }

    /// This servo with the drive calibration `c` (its id when `c` names one, its zero,
    /// direction, scale, encoder turn and window; the goal range stays), or `None` when
    /// `c` is not an absolute encoder's usable calibration.
    #[must_use]
    pub fn with_calibration(&self, c: &Calibration) -> Option<Self> {
        let d = &c.cal;
        let usable = d.kind == DriveKind::AbsoluteEncoder
            && d.counts_per_unit.is_finite()
            && d.counts_per_unit > 0.0
            && d.counts_per_turn >= 2
            && c.centre.is_finite();
        usable.then_some(Self {
            id: if d.id == 0 { self.id } else { d.id },
            zero: d.zero,
            reversed: d.reversed,
            counts_per_rad: d.counts_per_unit,
            counts_per_turn: d.counts_per_turn,
            centre: c.centre,
            ..*self
        })
    }
}

/// Bus settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BusConfig {
    /// Servo family.
    pub series: Series,
    /// How long to wait for a reply (µs), from the end of the request or the previous
    /// reply.
    pub timeout_us: u32,
    /// Poll interval while waiting (µs).
    pub poll_us: u32,
    /// The adapter echoes sent bytes back to the receiver.
    pub echo: bool,
    /// Seconds between two `command_velocities` (the control period).
    pub dt: f32,
    /// Most the goal may run ahead of the last reading (rad).
    pub max_lead: f32,
    /// Consecutive lost replies of one servo (bad checksum, none, malformed) that
    /// still read as its last good position; the next one is the joint's error. At
    /// 1 % lost replies, 2 makes a false fault a 10⁻⁶ event per servo and read; a
    /// silent servo is reported on its third read.
    pub max_missed: u8,
}

impl Default for BusConfig {
    fn default() -> Self {
        Self {
            series: Series::Sts,
            timeout_us: 1000,
            poll_us: 10,
            echo: false,
            dt: 1e-3,
            max_lead: 0.2,
            max_missed: 2,
        }
    }
}

/// Most servos on one bus this driver addresses (its packets are fixed-size).
pub const MAX_SERVOS: usize = 10;
/// Longest packet: header, id, len, instr, addr, dlen, 10 × (id + 2 data), chk.
const MAX_PACKET: usize = 64;

/// Per-servo error counts (wrapping), for diagnostics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ServoStats {
    /// Replies that never came.
    pub no_reply: u32,
    /// Replies with a bad checksum.
    pub checksum: u32,
    /// Malformed replies.
    pub malformed: u32,
    /// Replies with error bits set.
    pub device: u32,
}

/// `N` bus servos as the controller's [`JointIo`].
#[derive(Debug)]
pub struct FeetechBus<U, T, const N: usize> {
    uart: U,
    delay: T,
    servos: [ServoCal; N],
    cfg: BusConfig,
    measured: Option<[f32; N]>,
    goal: [f32; N],
    stats: [ServoStats; N],
    /// Each servo's last good raw reading.
    last_raw: [Option<i32>; N],
    /// Each servo's consecutive lost replies.
    missed: [u8; N],
    /// The raw counts [`JointIo::read_raw`] read this tick, for the position reading
    /// that follows it (one bus read a tick).
    sample: Option<[i32; N]>,
}

/// A packet's parameters, written into a caller's buffer; bytes past its end are
/// dropped (the buffers are sized for the largest bus).
struct Params<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl<'a> Params<'a> {
    fn new(buf: &'a mut [u8]) -> Self {
        Self { buf, len: 0 }
    }

    fn push(&mut self, bytes: &[u8]) {
        for &b in bytes {
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = b;
                self.len += 1;
            }
        }
    }

    fn bytes(&self) -> &[u8] {
        self.buf.get(..self.len).unwrap_or(&[])
    }
}

/// The packet `FF FF id len instr params… chk` in `buf`; its length (0 when too long).
fn packet(buf: &mut [u8; MAX_PACKET], id: u8, instr: u8, params: &[u8]) -> usize {
    let n = params.len() + 6;
    let Ok(len) = u8::try_from(params.len() + 2) else {
        return 0;
    };
    if n > MAX_PACKET {
        return 0;
    }
    let (head, rest) = buf.split_at_mut(4);
    head.copy_from_slice(&[0xFF, 0xFF, id, len]);
    let Some((first, tail)) = rest.split_first_mut() else {
        return 0;
    };
    *first = instr;
    let Some(p) = tail.get_mut(..params.len()) else {
        return 0;
    };
    p.copy_from_slice(params);
    let chk = checksum(buf.get(2..n - 1).unwrap_or(&[]));
    if let Some(c) = buf.get_mut(n - 1) {
        *c = chk;
    }
    n
}

impl<U, T, const N: usize> FeetechBus<U, T, N>
where
    U: Read + ReadReady + Write,
    T: DelayNs,
{
    const FITS: () = assert!(N <= MAX_SERVOS, "too many servos on one bus");

    /// Servos `servos[j]` for joints `j` on `uart` (at most [`MAX_SERVOS`], checked at
    /// compile time).
    pub fn new(uart: U, delay: T, servos: [ServoCal; N], cfg: BusConfig) -> Self {
        let () = Self::FITS;
        Self {
            uart,
            delay,
            servos,
            cfg,
            measured: None,
            goal: [0.0; N],
            stats: [ServoStats::default(); N],
            last_raw: [None; N],
            missed: [0; N],
            sample: None,
        }
    }

    /// Error counts of joint `j`'s servo.
    #[must_use]
    pub fn stats(&self, j: usize) -> ServoStats {
        self.stats.get(j).copied().unwrap_or_default()
    }

    /// The goal positions last sent (rad).
    #[must_use]
    pub fn goals(&self) -> [f32; N] {
        self.goal
    }

    /// The delay.
    pub fn delay(&self) -> &T {
        &self.delay
    }

    /// The UART.
    pub fn uart_mut(&mut self) -> &mut U {
        &mut self.uart
    }

    fn bus_error(&self) -> JointError {
        JointError::new(0, JointFault::Bus)
    }

    /// Throws away whatever is waiting (a late reply, line noise).
    fn drain(&mut self) -> Result<(), JointError> {
        let mut junk = [0u8; 16];
        for _ in 0..64 {
            match self.uart.read_ready() {
                Ok(true) => {
                    if self.uart.read(&mut junk).map_err(|_| self.bus_error())? == 0 {
                        return Ok(());
                    }
                }
                Ok(false) => return Ok(()),
                Err(_) => return Err(self.bus_error()),
            }
        }
        Ok(())
    }

    fn send(&mut self, bytes: &[u8]) -> Result<(), JointError> {
        self.uart
            .write_all(bytes)
            .map_err(|_| JointError::new(0, JointFault::Bus))?;
        self.uart
            .flush()
            .map_err(|_| JointError::new(0, JointFault::Bus))?;
        if self.cfg.echo {
            // Read back (and discard) our own bytes.
            for _ in bytes {
                if self.byte(0)?.is_none() {
                    return Err(JointError::new(0, JointFault::Bus));
                }
            }
        }
        Ok(())
    }

    /// The next byte within the timeout (`None`: timed out). `joint` names the error.
    fn byte(&mut self, joint: usize) -> Result<Option<u8>, JointError> {
        let mut waited = 0u32;
        loop {
            match self.uart.read_ready() {
                Ok(true) => {
                    let mut b = [0u8];
                    let n = self
                        .uart
                        .read(&mut b)
                        .map_err(|_| JointError::new(joint, JointFault::Bus))?;
                    if n == 1 {
                        return Ok(Some(b[0]));
                    }
                }
                Ok(false) => {}
                Err(_) => return Err(JointError::new(joint, JointFault::Bus)),
            }
            if waited >= self.cfg.timeout_us {
                return Ok(None);
            }
            let step = self.cfg.poll_us.max(1);
            self.delay.delay_us(step);
            waited = waited.saturating_add(step);
        }
    }

    /// Reads the 5 header bytes of a status packet (`FF FF id len err`) for joint `j`.
    fn head(&mut self, j: usize) -> Result<[u8; 5], JointFault> {
        let mut head = [0u8; 5];
        for slot in &mut head {
            *slot = self
                .byte(j)
                .map_err(|e| e.cause)?
                .ok_or(JointFault::NoReply)?;
        }
        Ok(head)
    }

    /// The rest of servo `id`'s (joint `j`) status packet with `P` parameter bytes,
    /// after its header `head`.
    fn body<const P: usize>(
        &mut self,
        j: usize,
        id: u8,
        head: [u8; 5],
    ) -> Result<[u8; P], JointFault> {
        let [h0, h1, rid, len, err] = head;
        if h0 != 0xFF || h1 != 0xFF || rid != id || usize::from(len) != P + 2 {
            return Err(JointFault::Malformed);
        }
        let mut params = [0u8; P];
        for slot in &mut params {
            *slot = self
                .byte(j)
                .map_err(|e| e.cause)?
                .ok_or(JointFault::NoReply)?;
        }
        let chk = self
            .byte(j)
            .map_err(|e| e.cause)?
            .ok_or(JointFault::NoReply)?;
        let sum = params
            .iter()
            .fold(rid.wrapping_add(len).wrapping_add(err), |s, b| {
                s.wrapping_add(*b)
            });
        if !sum != chk {
            return Err(JointFault::Checksum);
        }
        if err != 0 {
            return Err(JointFault::Device(err));
        }
        Ok(params)
    }

    fn count(&mut self, j: usize, f: JointFault) {
        if let Some(s) = self.stats.get_mut(j) {
            let c = match f {
                JointFault::NoReply => &mut s.no_reply,
                JointFault::Checksum => &mut s.checksum,
                JointFault::Device(_) => &mut s.device,
                _ => &mut s.malformed,
            };
            *c = c.wrapping_add(1);
        }
    }

    /// Writes `value` (1 byte) to register `addr` of every servo (SYNC WRITE).
    ///
    /// # Errors
    /// [`JointFault::Bus`] when the UART fails.
    pub fn sync_write_u8(&mut self, addr: u8, value: u8) -> Result<(), JointError> {
        let mut buf = [0u8; 2 + 2 * 8];
        let mut params = Params::new(&mut buf);
        params.push(&[addr, 1]);
        for s in self.servos.iter().take(8) {
            params.push(&[s.id, value]);
        }
        self.broadcast(SYNC_WRITE, params.bytes())
    }

    /// Sends instruction `instr` with `params` to every servo.
    fn broadcast(&mut self, instr: u8, params: &[u8]) -> Result<(), JointError> {
        let mut buf = [0u8; MAX_PACKET];
        let len = packet(&mut buf, BROADCAST, instr, params);
        self.send(buf.get(..len).unwrap_or(&[]))
    }

    /// The joint of a later servo (after joint `j`) with bus id `id`.
    fn later_joint(&self, j: usize, id: u8) -> Option<usize> {
        self.servos
            .iter()
            .enumerate()
            .skip(j + 1)
            .find_map(|(k, s)| (s.id == id).then_some(k))
    }

    /// Joint `j`'s reply was lost (`cause`): counted; its last good reading while
    /// within [`BusConfig::max_missed`], else its error.
    fn lost(&mut self, j: usize, cause: JointFault) -> Result<i32, JointError> {
        self.count(j, cause);
        let missed = self
            .missed
            .get(j)
            .copied()
            .unwrap_or(u8::MAX)
            .saturating_add(1);
        if let Some(m) = self.missed.get_mut(j) {
            *m = missed;
        }
        match self.last_raw.get(j).copied().flatten() {
            Some(raw) if missed <= self.cfg.max_missed => Ok(raw),
            _ => Err(JointError::new(j, cause)),
        }
    }

    /// Every servo's raw present position, in one SYNC READ.
    fn sync_read_raw(&mut self) -> Result<[i32; N], JointError> {
        self.drain()?;
        let mut buf = [0u8; 2 + 32];
        let mut params = Params::new(&mut buf);
        params.push(&[PRESENT_POSITION, 2]);
        for s in &self.servos {
            params.push(&[s.id]);
        }
        self.broadcast(SYNC_READ, params.bytes())?;
        let mut raw = [0; N];
        let mut first_error = None;
        // A header already read for joint `j` (a later servo's reply in an earlier
        // servo's slot).
        let mut carried: Option<[u8; 5]> = None;
        let mut j = 0;
        while let Some(id) = self.servos.get(j).map(|s| s.id) {
            let head = match carried.take() {
                Some(h) => Ok(h),
                None => self.head(j),
            };
            let reply = match head {
                Ok(h) => {
                    let [h0, h1, rid, ..] = h;
                    match (h0 == 0xFF && h1 == 0xFF && rid != id)
                        .then(|| self.later_joint(j, rid))
                        .flatten()
                    {
                        // A later servo's reply in this one's slot: this one (and
                        // any in between) stayed silent; the reply is the later one's.
                        Some(k) => {
                            carried = Some(h);
                            Err((k, JointFault::NoReply))
                        }
                        None => self.body::<2>(j, id, h).map_err(|c| (j + 1, c)),
                    }
                }
                // Nothing more is coming: this one and every later one is lost.
                Err(c) => Err((N, c)),
            };
            let next = match reply {
                Ok(p) => {
                    let v = self.cfg.series.decode(p);
                    if let Some(s) = self.last_raw.get_mut(j) {
                        *s = Some(v);
                    }
                    if let Some(m) = self.missed.get_mut(j) {
                        *m = 0;
                    }
                    if let Some(out) = raw.get_mut(j) {
                        *out = v;
                    }
                    j + 1
                }
                Err((_, JointFault::Device(bits))) => {
                    // The servo answered with its error bits: a condition, not noise.
                    self.count(j, JointFault::Device(bits));
                    return Err(JointError::new(j, JointFault::Device(bits)));
                }
                Err((resume, cause)) => {
                    // Framing lost (malformed): the rest of this read is not trusted.
                    let resume = if cause == JointFault::Malformed {
                        N
                    } else {
                        resume
                    };
                    for k in j..resume.min(N) {
                        match self.lost(k, cause) {
                            Ok(v) => {
                                if let Some(out) = raw.get_mut(k) {
                                    *out = v;
                                }
                            }
                            Err(e) => {
                                first_error = first_error.or(Some(e));
                            }
                        }
                    }
                    resume
                }
            };
            j = next;
        }
        match first_error {
            Some(e) => Err(e),
            None => Ok(raw),
        }
    }

    /// The servos' calibrations.
    #[must_use]
    pub fn servos(&self) -> &[ServoCal; N] {
        &self.servos
    }

    /// Switches every servo's torque on or off.
    ///
    /// # Errors
    /// [`JointFault::Bus`] when the UART fails.
    pub fn set_torque(&mut self, on: bool) -> Result<(), JointError> {
        self.sync_write_u8(TORQUE_ENABLE, u8::from(on))
    }
}

impl<U, T, const N: usize> JointIo<N> for FeetechBus<U, T, N>
where
    U: Read + ReadReady + Write,
    T: DelayNs,
{
    /// The positions of the raw counts [`read_raw`](JointIo::read_raw) read this tick
    /// (before this tick's [`command_velocities`](JointIo::command_velocities)), else
    /// of a new SYNC READ: the controller reads both every tick, and two reads of six
    /// servos (740 µs each at 1 Mbaud) and the goal write would not fit a 1 ms tick.
    fn read_positions(&mut self) -> Result<[f32; N], JointError> {
        let raw = match self.sample.take() {
            Some(raw) => raw,
            None => self.sync_read_raw()?,
        };
        let mut q = [0.0; N];
        for ((out, r), cal) in q.iter_mut().zip(raw).zip(self.servos.iter()) {
            *out = cal.to_joint(r);
        }
        if self.measured.is_none() {
            self.goal = q;
        }
        self.measured = Some(q);
        Ok(q)
    }

    /// Each servo takes its joint's calibration; all or none (a joint whose
    /// calibration is not an absolute encoder's, other than `Direct` which is ignored,
    /// refuses them all with [`JointFault::Calibration`]). The goals restart from the
    /// next reading.
    fn set_calibration(&mut self, cal: &[Calibration; N]) -> Result<(), JointError> {
        let mut next = self.servos;
        for (j, (s, c)) in next.iter_mut().zip(cal.iter()).enumerate() {
            if c.cal.kind == DriveKind::Direct {
                continue;
            }
            *s = s
                .with_calibration(c)
                .ok_or(JointError::new(j, JointFault::Calibration))?;
        }
        self.servos = next;
        self.measured = None;
        self.sample = None;
        Ok(())
    }

    /// Every servo's raw count, in one SYNC READ (kept for this tick's
    /// [`read_positions`](JointIo::read_positions)).
    fn read_raw(&mut self) -> Result<[i32; N], JointError> {
        let raw = self.sync_read_raw();
        self.sample = raw.ok();
        raw
    }

    fn command_velocities(&mut self, velocities: &[f32; N]) -> Result<(), JointError> {
        // The tick's sample is used up: the next reading is a new one.
        self.sample = None;
        // Nothing is sent before the first good reading: the goals start there.
        let Some(q) = self.measured else {
            return Ok(());
        };
        let lead = self.cfg.max_lead;
        for ((g, v), m) in self.goal.iter_mut().zip(velocities.iter()).zip(q.iter()) {
            let next = *g + v * self.cfg.dt;
            *g = next.max(m - lead).min(m + lead);
        }
        let mut buf = [0u8; 2 + 3 * 10];
        let mut params = Params::new(&mut buf);
        params.push(&[GOAL_POSITION, 2]);
        for (s, g) in self.servos.iter().zip(self.goal.iter()) {
            let [lo, hi] = self.cfg.series.encode(s.to_raw(*g));
            params.push(&[s.id, lo, hi]);
        }
        self.broadcast(SYNC_WRITE, params.bytes())
    }
}
