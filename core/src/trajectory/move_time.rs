//! The time into a move, advanced one control period at a time without drift.

use crate::scalar::Real;

/// The time into a move (s), kept as the unevaluated sum `hi + lo` of two floats
/// (compensated summation): advanced by `dt` every control period it stays exact to
/// the rounding of the periods themselves, and [`super::Profile::sample`] reads it
/// with the resolution of the time into the current phase, not of the whole time.
///
/// A plain `f32` sum `t += dt` at 1 kHz runs 0.7 % fast from 128 s (each `1e-3` rounds
/// to 33 units of `2⁻¹⁵`, for 32.77), so the sampled acceleration then changes by
/// `1.007·j·dt` a tick: past the jerk limit. From 16,384 s every `+ 1e-3` rounds to
/// `2⁻⁹` (twice the period), from 32,768 s to nothing: the move never ends.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MoveTime<T> {
    hi: T,
    lo: T,
}

impl<T: Real> MoveTime<T> {
    /// The start of a move.
    #[must_use]
    pub fn zero() -> Self {
        Self {
            hi: T::zero(),
            lo: T::zero(),
        }
    }

    /// Both parts `fill` (a placeholder to be written over).
    pub(crate) fn placeholder(fill: T) -> Self {
        Self { hi: fill, lo: fill }
    }

    /// `t` seconds into a move.
    #[must_use]
    pub fn at(t: T) -> Self {
        Self {
            hi: t,
            lo: T::zero(),
        }
    }

    /// Advances by `dt` (one control period, or a warped one): `hi + dt` by Knuth's
    /// two-sum, its rounding error carried in `lo`, then renormalised so `|lo| ≤
    /// ulp(hi)/2`.
    #[inline]
    pub fn advance(&mut self, dt: T) {
        let s = self.hi + dt;
        let b = s - self.hi;
        let err = (self.hi - (s - b)) + (dt - b);
        let lo = self.lo + err;
        let hi = s + lo;
        self.lo = lo - (hi - s);
        self.hi = hi;
    }

    /// The time, rounded to one float.
    #[must_use]
    pub fn seconds(&self) -> T {
        self.hi + self.lo
    }

    /// `t − t₀` to the float's resolution of the difference (for `t₀` a phase's start
    /// time, the time into that phase).
    #[must_use]
    pub fn since(&self, t0: T) -> T {
        (self.hi - t0) + self.lo
    }

    /// Whether `t ≥ t₀`, exactly: `hi` is always `hi + lo` rounded (and rounding is
    /// monotone), so comparing `hi`, then `lo`, orders the exact sums. False if
    /// either is NaN.
    #[inline]
    #[must_use]
    pub fn is_at_or_after(&self, t0: &Self) -> bool {
        self.hi > t0.hi || (self.hi == t0.hi && self.lo >= t0.lo)
    }

    /// `t − t₀` for a compensated `t₀`, to the resolution of the difference.
    #[must_use]
    pub fn since_time(&self, t0: &Self) -> T {
        (self.hi - t0.hi) + (self.lo - t0.lo)
    }
}

/// `t` seconds into a move ([`MoveTime::at`]).
impl<T: Real> From<T> for MoveTime<T> {
    fn from(t: T) -> Self {
        Self::at(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A day of 1 ms periods in `f32`: the compensated sum ends within two periods of
    /// the exact `k·dt` (1.1 ms off, 1.3e-8 relative), where the plain sum froze at
    /// 2¹⁵ s.
    #[test]
    fn a_day_of_f32_periods_does_not_drift() {
        let dt = 1e-3f32;
        let mut t = MoveTime::<f32>::zero();
        let mut plain = 0f32;
        let n = 86_400_000u32;
        for _ in 0..n {
            t.advance(dt);
            plain += dt;
        }
        let exact = f64::from(n) * f64::from(dt);
        let got = f64::from(t.hi) + f64::from(t.lo);
        assert!((got - exact).abs() < 2e-3, "{got} vs {exact}");
        assert!(
            (f64::from(t.seconds()) - exact).abs() <= 6e-3,
            "{}",
            t.seconds()
        );
        // What the firmware summed before: stuck at 2^15 s.
        assert!(plain <= 32_768.0, "{plain}");
    }

    /// One period's worth of time between two advances, read into a phase that
    /// started late in a long move, to the resolution of the phase's own time.
    #[test]
    fn time_into_a_late_phase_is_resolved_to_the_period() {
        let dt = 1e-3f32;
        let mut t = MoveTime::at(20_000.0f32);
        let t0 = 20_000.25f32;
        for _ in 0..250 {
            t.advance(dt);
        }
        let a = t.since(t0);
        t.advance(dt);
        let b = t.since(t0);
        assert!(a.abs() <= 1e-4, "{a}");
        assert!(((b - a) - dt).abs() <= 1e-9, "{}", b - a);
    }
}
