//! The simulator's drives: a physical truth the firmware does not know.
//!
//! [`SimDrives`] implements [`JointIo`] over a plant's *true* joint positions (the ideal
//! [`Plant`], or any [`TrueJoints`]: the physical arm). Each
//! joint's hardware ([`TrueDrive`]) is one of:
//! - [`TrueDrive::Direct`]: an ideal joint that reports joint units (what the simulator
//!   always had);
//! - [`TrueDrive::Encoder`]: an absolute encoder of [`ENCODER_COUNTS`] counts per turn,
//!   `raw = (offset + s_true · round(q_true · 4096 / 2π)) mod 4096`;
//! - [`TrueDrive::Stepper`]: a stepper counted in steps from an arbitrary start count,
//!   `raw = start + s_true · round(q_true · steps_per_rad)`, with a home switch pressed
//!   while `q_true` is at or beyond its physical position toward one end.
//!
//! The firmware reads and drives them through the [`Calibration`] it installs with
//! [`JointIo::set_calibration`] (default: [`DriveKind::Direct`] for every joint): a
//! reading is `cal.to_joint(raw)`, and a commanded joint velocity `v` becomes the raw
//! rate `s_fw · v · counts_per_unit_fw`, which moves the true joint at
//! `s_true · raw_rate / counts_per_unit_true`. A firmware with the wrong zero or
//! direction therefore sees, and moves, the arm the way a real one would.
//!
//! A joint the firmware calls [`DriveKind::Direct`] is read as a drive with its own
//! calibration (its reading is the true position, its command the true velocity),
//! whatever the hardware: that is what `Direct` means, and what a firmware that has not
//! been given its joint setups yet does. A [`TrueDrive::Direct`] joint has no raw count
//! and always reads its true position.

use crate::calibration::Calibration;
use crate::hardware::{JointError, JointIo};
use crate::plant::{Plant, TrueJoints};
use crate::wire::DriveKind;

/// Counts per turn of the simulated absolute encoders (a Feetech STS).
pub const ENCODER_COUNTS: u32 = 4096;

/// Counts per radian of the simulated absolute encoders: `4096 / 2π`.
pub const ENCODER_COUNTS_PER_RAD: f32 = 4096.0 / core::f32::consts::TAU;

/// Steps per radian of a nominal simulated stepper: 200 full steps × 16 microsteps per
/// turn, no gearing (`3200 / 2π`).
pub const NOMINAL_STEPS_PER_RAD: f32 = 3200.0 / core::f32::consts::TAU;

/// One joint's physical hardware.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TrueDrive {
    /// An ideal joint: the reading is the true position.
    Direct,
    /// An absolute encoder, [`ENCODER_COUNTS`] per turn.
    Encoder {
        /// The raw count at true position 0 (`0..4096`).
        offset: i32,
        /// The count runs against the joint.
        reversed: bool,
    },
    /// A stepper with a home switch.
    Stepper {
        /// The step count at true position 0.
        start: i32,
        /// The count runs against the joint.
        reversed: bool,
        /// Steps per radian (or metre), > 0.
        steps_per_rad: f32,
        /// The true position at which the home switch triggers.
        switch: f32,
        /// The switch is pressed at and beyond `switch` toward the upper end (else the
        /// lower end).
        toward_upper: bool,
    },
}

fn sign(reversed: bool) -> f32 {
    if reversed {
        -1.0
    } else {
        1.0
    }
}

#[allow(clippy::cast_possible_truncation)]
fn round_counts(x: f32) -> i32 {
    if x.is_finite() {
        libm::roundf(x.clamp(-1e9, 1e9)) as i32
    } else {
        0
    }
}

impl TrueDrive {
    /// The raw count at true position `q` (0 for a direct joint).
    #[must_use]
    pub fn raw(&self, q: f32) -> i32 {
        match *self {
            Self::Direct => 0,
            Self::Encoder { offset, reversed } => {
                let c = round_counts(sign(reversed) * q * ENCODER_COUNTS_PER_RAD);
                #[allow(clippy::cast_possible_wrap)]
                offset.wrapping_add(c).rem_euclid(ENCODER_COUNTS as i32)
            }
            Self::Stepper {
                start,
                reversed,
                steps_per_rad,
                ..
            } => start.wrapping_add(round_counts(sign(reversed) * q * steps_per_rad)),
        }
    }

    /// The true joint velocity of a raw rate (counts per second); a direct joint takes
    /// the rate as a joint velocity.
    #[must_use]
    pub fn velocity_of_raw_rate(&self, rate: f32) -> f32 {
        match *self {
            Self::Direct => rate,
            Self::Encoder { reversed, .. } => sign(reversed) * rate / ENCODER_COUNTS_PER_RAD,
            Self::Stepper {
                reversed,
                steps_per_rad,
                ..
            } => sign(reversed) * rate / steps_per_rad,
        }
    }

    /// Whether the home switch is pressed at true position `q` (never without one).
    #[must_use]
    pub fn switch_pressed(&self, q: f32) -> bool {
        match *self {
            Self::Stepper {
                switch,
                toward_upper,
                ..
            } => {
                if toward_upper {
                    q >= switch
                } else {
                    q <= switch
                }
            }
            Self::Direct | Self::Encoder { .. } => false,
        }
    }
}

/// `N` simulated drives over a plant's true positions (see the module documentation):
/// the ideal [`Plant`] by default, or any [`TrueJoints`] (the physical arm).
#[derive(Clone, Debug)]
pub struct SimDrives<const N: usize, P = Plant<N>> {
    plant: P,
    truth: [TrueDrive; N],
    cal: [Calibration; N],
}

impl<const N: usize, P: TrueJoints<N>> SimDrives<N, P> {
    /// Drives `truth` on `plant`, read by a firmware that assumes direct drives until it
    /// installs a calibration.
    #[must_use]
    pub fn new(plant: P, truth: [TrueDrive; N]) -> Self {
        Self {
            plant,
            truth,
            cal: [Calibration::default(); N],
        }
    }

    /// Ideal joints (today's simulator).
    #[must_use]
    pub fn direct(plant: P) -> Self {
        Self::new(plant, [TrueDrive::Direct; N])
    }

    /// The plant (true positions, the velocities it was last commanded).
    #[must_use]
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// The plant, to advance it or move it (test set-up).
    pub fn plant_mut(&mut self) -> &mut P {
        &mut self.plant
    }

    /// The joints' hardware.
    #[must_use]
    pub fn truth(&self) -> &[TrueDrive; N] {
        &self.truth
    }

    /// The calibration the firmware installed.
    #[must_use]
    pub fn calibration(&self) -> &[Calibration; N] {
        &self.cal
    }
}

/// The firmware reads a joint of hardware `truth` through calibration `cal`, or (a
/// direct joint, or a direct calibration) as joint units.
fn reads_raw(truth: &TrueDrive, cal: &Calibration) -> bool {
    *truth != TrueDrive::Direct && cal.cal.kind != DriveKind::Direct
}

impl<const N: usize, P: TrueJoints<N>> JointIo<N> for SimDrives<N, P> {
    fn read_positions(&mut self) -> Result<[f32; N], JointError> {
        let mut q = self.plant.measured_positions();
        for ((q, t), c) in q.iter_mut().zip(self.truth.iter()).zip(self.cal.iter()) {
            if reads_raw(t, c) {
                *q = c.to_joint(t.raw(*q));
            }
        }
        Ok(q)
    }

    fn command_velocities(&mut self, velocities: &[f32; N]) -> Result<(), JointError> {
        let mut v = *velocities;
        for ((v, t), c) in v.iter_mut().zip(self.truth.iter()).zip(self.cal.iter()) {
            if reads_raw(t, c) {
                let rate = sign(c.cal.reversed) * *v * c.cal.counts_per_unit;
                *v = t.velocity_of_raw_rate(rate);
            }
        }
        self.plant.command(&v);
        Ok(())
    }

    /// A torque in the firmware's joint direction: reversed onto the true joint when
    /// the firmware's direction and the hardware's disagree.
    fn feed_forward_torques(&mut self, tau: &[f32; N]) {
        let mut t = *tau;
        for ((t, d), c) in t.iter_mut().zip(self.truth.iter()).zip(self.cal.iter()) {
            if reads_raw(d, c) {
                let reversed = match *d {
                    TrueDrive::Encoder { reversed, .. } | TrueDrive::Stepper { reversed, .. } => {
                        reversed
                    }
                    TrueDrive::Direct => false,
                };
                *t *= sign(c.cal.reversed) * sign(reversed);
            }
        }
        self.plant.feed_forward(&t);
    }

    fn set_calibration(&mut self, cal: &[Calibration; N]) -> Result<(), JointError> {
        self.cal = *cal;
        Ok(())
    }

    fn read_raw(&mut self) -> Result<[i32; N], JointError> {
        let q = self.plant.measured_positions();
        let mut out = [0; N];
        for ((o, t), q) in out.iter_mut().zip(self.truth.iter()).zip(q) {
            *o = t.raw(q);
        }
        Ok(out)
    }

    fn home_switches(&mut self) -> u16 {
        let q = self.plant.true_positions();
        self.truth
            .iter()
            .zip(q)
            .enumerate()
            .take(16)
            .fold(0u16, |bits, (i, (t, q))| {
                if t.switch_pressed(q) {
                    bits | (1 << i)
                } else {
                    bits
                }
            })
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec::Vec;

    use super::*;
    use crate::wire::DriveCal;

    const DT: f32 = 1e-3;

    fn plant<const N: usize>(q0: [f32; N], lo: f32, hi: f32) -> Plant<N> {
        Plant::new(q0, [lo; N], [hi; N], 10.0, DT)
    }

    fn encoder_cal(zero: i32, reversed: bool) -> DriveCal {
        DriveCal {
            kind: DriveKind::AbsoluteEncoder,
            id: 0,
            counts_per_unit: ENCODER_COUNTS_PER_RAD,
            counts_per_turn: ENCODER_COUNTS,
            reversed,
            zero,
        }
    }

    /// Drives joint 0 toward `target` as the firmware sees it (P control on its
    /// reading) for `ticks` ticks.
    fn drive_to(d: &mut SimDrives<1>, target: f32, ticks: u32) {
        for _ in 0..ticks {
            let q = d.read_positions().unwrap()[0];
            let v = (10.0 * (target - q)).clamp(-2.0, 2.0);
            d.command_velocities(&[v]).unwrap();
            d.plant_mut().advance();
        }
    }

    #[test]
    fn a_matching_calibration_lands_the_true_joint_where_the_firmware_thinks_it_is() {
        for (offset, reversed) in [(1000, false), (3900, true), (17, false)] {
            let truth = TrueDrive::Encoder { offset, reversed };
            let mut d = SimDrives::new(plant([0.3], -1.5, 1.5), [truth]);
            // The firmware's zero: the raw count at true 0 — what a calibration finds.
            let cal = Calibration::new(encoder_cal(offset, reversed), -1.5, 1.5);
            d.set_calibration(&[cal]).unwrap();
            let read = d.read_positions().unwrap()[0];
            assert!(
                (read - 0.3).abs() <= 1.0 / ENCODER_COUNTS_PER_RAD,
                "{offset} {reversed}: reads {read}"
            );
            drive_to(&mut d, -0.7, 3000);
            let fw = d.read_positions().unwrap()[0];
            let q_true = d.plant().positions()[0];
            assert!((fw + 0.7).abs() < 1e-3, "the firmware reads {fw}");
            assert!(
                (q_true - fw).abs() <= 1.0 / ENCODER_COUNTS_PER_RAD,
                "{offset} {reversed}: true {q_true}, firmware {fw}"
            );
        }
    }

    #[test]
    fn a_wrong_direction_calibration_moves_the_arm_the_other_way() {
        let truth = TrueDrive::Encoder {
            offset: 2048,
            reversed: false,
        };
        let mut d = SimDrives::new(plant([0.0], -1.5, 1.5), [truth]);
        // Right zero, wrong direction.
        d.set_calibration(&[Calibration::new(encoder_cal(2048, true), -1.5, 1.5)])
            .unwrap();
        drive_to(&mut d, 0.5, 3000);
        let fw = d.read_positions().unwrap()[0];
        let q_true = d.plant().positions()[0];
        assert!((fw - 0.5).abs() < 1e-3, "the firmware reads {fw}");
        assert!((q_true + 0.5).abs() < 2e-3, "the true joint is at {q_true}");
        // A commanded +1 rad/s moves the true joint at −1 rad/s.
        d.command_velocities(&[1.0]).unwrap();
        assert!((d.plant().velocities()[0] + 1.0).abs() < 1e-5);
    }

    #[test]
    fn a_wrong_zero_offsets_the_arm_by_the_difference() {
        let truth = TrueDrive::Encoder {
            offset: 3000,
            reversed: false,
        };
        let mut d = SimDrives::new(plant([0.0], -1.5, 1.5), [truth]);
        // The nominal zero 2048: 952 counts short.
        d.set_calibration(&[Calibration::new(encoder_cal(2048, false), -1.5, 1.5)])
            .unwrap();
        let fw = d.read_positions().unwrap()[0];
        assert!((fw - 952.0 / ENCODER_COUNTS_PER_RAD).abs() < 1e-4, "{fw}");
        drive_to(&mut d, 0.0, 3000);
        let q_true = d.plant().positions()[0];
        assert!(
            (q_true + 952.0 / ENCODER_COUNTS_PER_RAD).abs() < 2e-3,
            "{q_true}"
        );
    }

    #[test]
    fn a_range_across_the_raw_wrap_reads_and_moves_continuously() {
        // Offset 4000: true 0 is at raw 4000, +0.3 rad is past the wrap (raw ~100).
        let truth = TrueDrive::Encoder {
            offset: 4000,
            reversed: false,
        };
        let mut d = SimDrives::new(plant([-0.2], -1.0, 1.0), [truth]);
        d.set_calibration(&[Calibration::new(encoder_cal(4000, false), -1.0, 1.0)])
            .unwrap();
        let mut last = d.read_positions().unwrap()[0];
        let mut raws = Vec::new();
        for _ in 0..500 {
            d.command_velocities(&[1.0]).unwrap();
            d.plant_mut().advance();
            let q = d.read_positions().unwrap()[0];
            assert!(q >= last - 1e-6 && q - last < 0.01, "{last} -> {q}");
            last = q;
            raws.push(d.read_raw().unwrap()[0]);
        }
        assert!((last - 0.3).abs() < 2.0 / ENCODER_COUNTS_PER_RAD, "{last}");
        assert!(raws.iter().any(|&r| r > 4090) && raws.iter().any(|&r| r < 10));
        assert!(raws.iter().all(|r| (0..4096).contains(r)));
    }

    #[test]
    fn a_stepper_counts_from_its_start_and_its_switch_presses_beyond_its_position() {
        let truth = TrueDrive::Stepper {
            start: -12_345,
            reversed: true,
            steps_per_rad: 1000.0,
            switch: 1.2,
            toward_upper: true,
        };
        let lower = TrueDrive::Stepper {
            start: 0,
            reversed: false,
            steps_per_rad: 500.0,
            switch: -0.5,
            toward_upper: false,
        };
        let mut d = SimDrives::new(
            plant([0.0, 0.0, 0.0], -2.0, 2.0),
            [truth, lower, TrueDrive::Direct],
        );
        assert_eq!(d.read_raw().unwrap(), [-12_345, 0, 0]);
        assert_eq!(d.home_switches(), 0);
        d.plant_mut().set_positions([1.2, -0.5, 1.9]);
        assert_eq!(d.read_raw().unwrap(), [-12_345 - 1200, -250, 0]);
        assert_eq!(d.home_switches(), 0b011);
        d.plant_mut().set_positions([1.1999, -0.4999, -1.9]);
        assert_eq!(d.home_switches(), 0);
        d.plant_mut().set_positions([2.0, -2.0, 0.0]);
        assert_eq!(d.home_switches(), 0b011);
        // Until calibrated the firmware reads joint units (a Direct calibration); with the
        // stepper's calibration it reads the count through it.
        assert_eq!(d.read_positions().unwrap(), [2.0, -2.0, 0.0]);
        let cal = DriveCal {
            kind: DriveKind::Stepper,
            id: 0,
            counts_per_unit: 1000.0,
            counts_per_turn: 0,
            reversed: true,
            zero: Calibration::zero_for(
                &DriveCal {
                    kind: DriveKind::Stepper,
                    id: 0,
                    counts_per_unit: 1000.0,
                    counts_per_turn: 0,
                    reversed: true,
                    zero: 0,
                },
                d.read_raw().unwrap()[0],
                2.0,
            ),
        };
        let cals = [
            Calibration::new(cal, -2.0, 2.0),
            Calibration::default(),
            Calibration::default(),
        ];
        d.set_calibration(&cals).unwrap();
        assert!((d.read_positions().unwrap()[0] - 2.0).abs() < 1e-3);
        d.command_velocities(&[-0.5, 0.25, 0.1]).unwrap();
        let v = d.plant().velocities();
        assert!(
            (v[0] + 0.5).abs() < 1e-6 && v[1] == 0.25 && v[2] == 0.1,
            "{v:?}"
        );
    }

    #[test]
    fn direct_joints_are_todays_plant() {
        let mut d = SimDrives::direct(plant([0.1, -0.2], -1.0, 1.0));
        assert_eq!(d.read_positions().unwrap(), [0.1, -0.2]);
        assert_eq!(d.read_raw().unwrap(), [0, 0]);
        d.command_velocities(&[1.0, -1.0]).unwrap();
        d.plant_mut().advance();
        let q = d.read_positions().unwrap();
        assert!((q[0] - 0.101).abs() < 1e-6 && (q[1] + 0.201).abs() < 1e-6);
    }
}
