//! The core's one pseudo-random generator: Marsaglia's xorshift32 (shifts 13, 17, 5),
//! for the deterministic sampling some algorithms need (the generic rank's probe
//! configurations, numeric IK restarts). Not for anything that must be unpredictable.

use crate::scalar::{lit, Real};

/// xorshift32 state; a fixed seed gives a fixed sequence on every target.
pub(crate) struct XorShift32(u32);

impl XorShift32 {
    /// A generator starting from `seed` (0 is replaced by 1: zero is xorshift's one
    /// fixed point).
    pub(crate) const fn new(seed: u32) -> Self {
        Self(if seed == 0 { 1 } else { seed })
    }

    /// The next 32-bit output.
    pub(crate) fn next_u32(&mut self) -> u32 {
        let mut s = self.0;
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        self.0 = s;
        s
    }

    /// The next output as a number in `[0, 1]`.
    pub(crate) fn unit<T: Real>(&mut self) -> T {
        lit(f64::from(self.next_u32()) / f64::from(u32::MAX))
    }
}

#[cfg(test)]
mod tests {
    use super::XorShift32;

    /// xorshift32 from seed 1: its first outputs (as a reference implementation in
    /// Python computes them).
    #[test]
    fn the_sequence_is_xorshift32() {
        let mut r = XorShift32::new(1);
        assert_eq!(
            [r.next_u32(), r.next_u32(), r.next_u32()],
            [270_369, 67_634_689, 2_647_435_461]
        );
        assert_eq!(XorShift32::new(0).next_u32(), 270_369);
        let u: f64 = XorShift32::new(7).unit();
        assert!((0.0..=1.0).contains(&u));
    }
}
