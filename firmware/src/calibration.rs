//! Raw drive counts ↔ joint positions, one joint at a time: the one place the firmware
//! maps a drive's reading with its [`DriveCal`] (every driver and the simulator's
//! drives use it).
//!
//! `q = s · (r − zero) / counts_per_unit`, `s = −1` for a reversed drive. An absolute
//! encoder wraps every `counts_per_turn` counts, so `r − zero` is only known modulo a
//! turn: it is taken in the one turn centred on the middle of the joint's position
//! limits (the [`Calibration::centre`]). A joint whose raw range crosses the wrap
//! (…, 4094, 4095, 0, 1, … on a Feetech STS) therefore reads continuously, as long as
//! its whole range spans less than one encoder turn ([`Calibration::fits`]).

use crate::wire::{DriveCal, DriveKind};

/// A drive's calibration and the joint-position window its raw count is read in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    /// The drive's calibration.
    pub cal: DriveCal,
    /// The middle of the joint's position limits (0 for unlimited joints): an absolute
    /// encoder's count is read in the turn centred here.
    pub centre: f32,
}

impl Default for Calibration {
    fn default() -> Self {
        Self {
            cal: DriveCal::DIRECT,
            centre: 0.0,
        }
    }
}

fn sign(reversed: bool) -> f32 {
    if reversed {
        -1.0
    } else {
        1.0
    }
}

/// `x` wrapped into `[-turn/2, turn/2)`.
fn wrap_centred(x: f32, turn: f32) -> f32 {
    let half = 0.5 * turn;
    let y = libm::fmodf(x + half, turn);
    let y = if y < 0.0 { y + turn } else { y };
    y - half
}

impl Calibration {
    /// The calibration of a joint whose position limits are `[lower, upper]`.
    #[must_use]
    pub fn new(cal: DriveCal, lower: f32, upper: f32) -> Self {
        let centre = if lower.is_finite() && upper.is_finite() {
            0.5 * (lower + upper)
        } else {
            0.0
        };
        Self { cal, centre }
    }

    /// True when the drive can read the joint's range `[lower, upper]` unambiguously and
    /// its scale is usable: a positive, finite `counts_per_unit`, and for an absolute
    /// encoder a range shorter than one encoder turn.
    #[must_use]
    pub fn fits(cal: &DriveCal, lower: f32, upper: f32) -> bool {
        let scale_ok = cal.counts_per_unit.is_finite() && cal.counts_per_unit > 0.0;
        match cal.kind {
            DriveKind::Direct => true,
            DriveKind::Stepper => scale_ok,
            DriveKind::AbsoluteEncoder => {
                #[allow(clippy::cast_precision_loss)]
                let turn = cal.counts_per_turn as f32;
                scale_ok
                    && cal.counts_per_turn >= 2
                    && lower.is_finite()
                    && upper.is_finite()
                    && (upper - lower) * cal.counts_per_unit < turn
            }
        }
    }

    /// The joint position of raw count `raw` (a [`DriveKind::Direct`] drive's `raw` is
    /// not used: its reading is already the position).
    #[must_use]
    pub fn to_joint(&self, raw: i32) -> f32 {
        let c = &self.cal;
        let s = sign(c.reversed);
        #[allow(clippy::cast_precision_loss)]
        let d = raw.wrapping_sub(c.zero) as f32;
        match c.kind {
            DriveKind::Direct => 0.0,
            DriveKind::Stepper => s * d / c.counts_per_unit,
            DriveKind::AbsoluteEncoder => {
                #[allow(clippy::cast_precision_loss)]
                let turn = c.counts_per_turn as f32;
                // Counts from the window's centre, within one turn of it.
                let from_centre = wrap_centred(d - s * self.centre * c.counts_per_unit, turn);
                self.centre + s * from_centre / c.counts_per_unit
            }
        }
    }

    /// The raw count at joint position `q` (rounded; for an absolute encoder, in
    /// `[0, counts_per_turn)`). Non-finite positions give the zero.
    #[must_use]
    pub fn to_raw(&self, q: f32) -> i32 {
        let c = &self.cal;
        let x = sign(c.reversed) * q * c.counts_per_unit;
        let x = if x.is_finite() {
            x.clamp(-1e9, 1e9)
        } else {
            0.0
        };
        #[allow(clippy::cast_possible_truncation)]
        let r = c.zero.wrapping_add(libm::roundf(x) as i32);
        match c.kind {
            DriveKind::AbsoluteEncoder => {
                let turn = i32::try_from(c.counts_per_turn).unwrap_or(i32::MAX).max(1);
                r.rem_euclid(turn)
            }
            DriveKind::Direct | DriveKind::Stepper => r,
        }
    }

    /// The zero that makes raw count `raw` read joint position `q` (for an absolute
    /// encoder, in `[0, counts_per_turn)`): what calibration at a reference pose and a
    /// homing switch set.
    #[must_use]
    pub fn zero_for(cal: &DriveCal, raw: i32, q: f32) -> i32 {
        let x = sign(cal.reversed) * q * cal.counts_per_unit;
        let x = if x.is_finite() {
            x.clamp(-1e9, 1e9)
        } else {
            0.0
        };
        #[allow(clippy::cast_possible_truncation)]
        let z = raw.wrapping_sub(libm::roundf(x) as i32);
        match cal.kind {
            DriveKind::AbsoluteEncoder => {
                let turn = i32::try_from(cal.counts_per_turn)
                    .unwrap_or(i32::MAX)
                    .max(1);
                z.rem_euclid(turn)
            }
            DriveKind::Direct | DriveKind::Stepper => z,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const STS_PER_RAD: f32 = 4096.0 / core::f32::consts::TAU;

    fn sts(zero: i32, reversed: bool) -> DriveCal {
        DriveCal {
            kind: DriveKind::AbsoluteEncoder,
            id: 1,
            counts_per_unit: STS_PER_RAD,
            counts_per_turn: 4096,
            reversed,
            zero,
        }
    }

    #[test]
    fn a_joint_whose_raw_range_crosses_the_wrap_reads_continuously() {
        // Zero at raw 4000: q = 0 there; +0.5 rad is ~326 counts on, past the wrap.
        let c = Calibration::new(sts(4000, false), -1.5, 1.5);
        let before = c.to_joint(4090);
        let after = c.to_joint(5);
        assert!((before - 90.0 / STS_PER_RAD).abs() < 1e-5, "{before}");
        assert!((after - 101.0 / STS_PER_RAD).abs() < 1e-5, "{after}");
        assert!(after > before);
        assert_eq!(c.to_raw(after), 5);
        assert_eq!(c.to_raw(-0.1), 4000 - 65);
    }

    #[test]
    fn a_reversed_drive_counts_the_other_way() {
        let c = Calibration::new(sts(100, true), -1.5, 1.5);
        assert!((c.to_joint(50) - 50.0 / STS_PER_RAD).abs() < 1e-5);
        assert_eq!(c.to_raw(50.0 / STS_PER_RAD), 50);
        // Past the wrap the other way: raw 4090 is 106 counts below the zero → +q.
        assert!((c.to_joint(4090) - 106.0 / STS_PER_RAD).abs() < 1e-5);
    }

    #[test]
    fn a_range_of_a_turn_or_more_does_not_fit_an_absolute_encoder() {
        assert!(Calibration::fits(&sts(0, false), -3.0, 3.0));
        assert!(!Calibration::fits(&sts(0, false), -3.2, 3.2));
        assert!(!Calibration::fits(&sts(0, false), f32::NEG_INFINITY, 0.0));
        let mut bad = sts(0, false);
        bad.counts_per_unit = 0.0;
        assert!(!Calibration::fits(&bad, -1.0, 1.0));
        let mut step = bad;
        step.kind = DriveKind::Stepper;
        assert!(!Calibration::fits(&step, -1.0, 1.0));
        step.counts_per_unit = 3200.0;
        assert!(Calibration::fits(&step, f32::NEG_INFINITY, f32::INFINITY));
    }

    #[test]
    fn a_stepper_count_is_unbounded_and_linear() {
        let cal = DriveCal {
            kind: DriveKind::Stepper,
            id: 0,
            counts_per_unit: 3200.0,
            counts_per_turn: 0,
            reversed: true,
            zero: -5000,
        };
        let c = Calibration::new(cal, -2.0, 2.0);
        assert!((c.to_joint(-5000 - 3200) - 1.0).abs() < 1e-6);
        assert_eq!(c.to_raw(1.0), -8200);
        assert_eq!(Calibration::zero_for(&cal, -8200, 1.0), -5000);
    }

    proptest! {
        /// Any zero, direction and window: a position inside the limits survives
        /// raw and back within half a count, and the zero found from a reading
        /// reproduces it.
        #[test]
        fn raw_round_trips_inside_the_limits(
            zero in 0i32..4096,
            reversed in any::<bool>(),
            lower in -3.0f32..0.0,
            span in 0.1f32..6.0,
            t in 0.0f32..1.0,
        ) {
            let upper = (lower + span).min(lower + 6.2);
            let c = Calibration::new(sts(zero, reversed), lower, upper);
            let q = lower + t * (upper - lower);
            let raw = c.to_raw(q);
            prop_assert!((0..4096).contains(&raw));
            let back = c.to_joint(raw);
            prop_assert!((back - q).abs() <= 0.5 / STS_PER_RAD + 1e-5, "{q} -> {raw} -> {back}");
            let z = Calibration::zero_for(&c.cal, raw, back);
            prop_assert_eq!(z, zero);
        }
    }
}
