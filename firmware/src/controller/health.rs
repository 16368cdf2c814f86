//! The controller's health: the loop's timing (the tick, ticks missed, the step's
//! cost) and the joint sensor (the last good reading, and whether the last one was
//! good).

use chasles_core::{JointLimits, Joints};
use chasles_wire::Counters;

/// The loop's timing and the sensor's state (see the module docs).
#[derive(Clone, Debug)]
pub(super) struct Health<const N: usize> {
    /// The first tick has run (before it no reading exists to plan from).
    started: bool,
    /// The tick of the last control period.
    now: u32,
    /// Ticks missed in a row (reset by a tick on time).
    missed_run: u32,
    /// Ticks missed in all.
    loop_overruns: u32,
    /// The last control step's cost, in the board's unit.
    last_step_cost: u32,
    /// The most expensive control step so far.
    worst_step_cost: u32,
    /// The last reading was good (finite, no impossible jump, the driver answered).
    sensor_ok: bool,
    /// Measured positions (the last good reading).
    q: Joints<f32, N>,
    /// The position estimate the feedback of joint moves acts on (see
    /// [`Health::observe`]).
    estimate: Joints<f32, N>,
}

/// The bandwidth of the position observer (1/s): the estimate follows the commanded
/// velocity, corrected toward the readings at this rate.
///
/// An encoder reading moves in steps of a count (1.5 mrad on a 4096-count servo). A
/// joint move's feedback on the raw reading steps its velocity request by `K·count`
/// (7.7 mrad/s at K = 5/s) every time the count changes — an acceleration change 75x
/// the jerk limit's per tick; the guard smooths each such jump and lags the trajectory
/// into a tracking fault (measured: 37 mrad behind, 250 ms into a move). Corrected at
/// this bandwidth, a count step moves the request by `K·L·dt·count`, inside the jerk
/// limit for L ≤ 13/s at 1 kHz (j = 100 rad/s³). A joint that moves exactly as
/// commanded (the ideal plant) has an estimate equal to its reading.
pub const OBSERVER_BANDWIDTH: f32 = 4.0;

impl<const N: usize> Health<N> {
    /// Before the first tick: positions 0, the sensor presumed good.
    pub(super) fn new() -> Self {
        Self {
            started: false,
            now: 0,
            missed_run: 0,
            loop_overruns: 0,
            last_step_cost: 0,
            worst_step_cost: 0,
            sensor_ok: true,
            q: Joints::zeros(),
            estimate: Joints::zeros(),
        }
    }

    /// Starts the period of tick `now`: the ticks elapsed since the last one (1 on
    /// the first tick) and whether this is the first. Every tick beyond one is
    /// counted as missed.
    pub(super) fn begin_tick(&mut self, now: u32) -> (u32, bool) {
        let first = !self.started;
        let elapsed = if self.started {
            now.wrapping_sub(self.now)
        } else {
            self.started = true;
            1
        };
        if elapsed > 1 {
            let missed = elapsed - 1;
            self.loop_overruns = self.loop_overruns.wrapping_add(missed);
            self.missed_run = self.missed_run.saturating_add(missed);
        } else {
            self.missed_run = 0;
        }
        self.now = now;
        (elapsed, first)
    }

    /// True (once, the run then restarts) when `max` or more ticks were missed in a
    /// row.
    /// The loop resumes at `tick` after a deliberate block: no tick counts as missed.
    pub(super) fn resume_at(&mut self, tick: u32) {
        if self.started {
            self.now = tick;
            self.missed_run = 0;
        }
    }

    pub(super) fn overran(&mut self, max: u16) -> bool {
        if self.missed_run >= u32::from(max) {
            self.missed_run = 0;
            true
        } else {
            false
        }
    }

    /// Records the cost of the step just run.
    pub(super) fn record_cost(&mut self, cost: u32) {
        self.last_step_cost = cost;
        self.worst_step_cost = self.worst_step_cost.max(cost);
    }

    /// The first tick has run.
    pub(super) fn started(&self) -> bool {
        self.started
    }

    /// The tick of the last control period.
    pub(super) fn now(&self) -> u32 {
        self.now
    }

    /// The measured positions.
    pub(super) fn positions(&self) -> &Joints<f32, N> {
        &self.q
    }

    /// The first joint whose reading is not finite, or moved further since the last
    /// good reading than its velocity limit allows over `dt` (times `margin`, plus
    /// `slack`): an encoder glitch. The jump is not checked on the first reading or
    /// while the sensor is failing.
    #[inline(never)]
    pub(super) fn check_reading(
        &self,
        reading: &[f32; N],
        limits: &[JointLimits<f32>; N],
        dt: f32,
        (margin, slack): (f32, f32),
        first: bool,
    ) -> Option<usize> {
        reading
            .iter()
            .zip(self.q.iter().zip(limits.iter()))
            .position(|(x, (prev, lim))| {
                if !x.is_finite() {
                    return true;
                }
                if first || !self.sensor_ok {
                    return false;
                }
                (x - prev).abs() > lim.velocity * margin * dt + slack
            })
    }

    /// Takes a good reading as the measured positions.
    pub(super) fn accept(&mut self, reading: [f32; N]) {
        self.q = Joints::from(reading);
    }

    /// Updates the position estimate with this tick's reading: predicted by the
    /// velocity `sent` over `dt`, corrected toward the reading at
    /// [`OBSERVER_BANDWIDTH`]; reset to the reading when `reset` (the first reading, a
    /// calibration change) or when the two disagree by more than `bound` (an arm that
    /// does not follow its command is never hidden for long).
    pub(super) fn observe(&mut self, sent: &Joints<f32, N>, dt: f32, reset: bool, bound: f32) {
        let g = (OBSERVER_BANDWIDTH * dt).clamp(0.0, 1.0);
        for ((e, q), v) in self.estimate.iter_mut().zip(self.q.iter()).zip(sent.iter()) {
            let predicted = *e + v * dt;
            let next = predicted + g * (q - predicted);
            *e = if reset || !next.is_finite() || (next - q).abs() > bound {
                *q
            } else {
                next
            };
        }
    }

    /// The position estimate (see [`Health::observe`]).
    pub(super) fn estimate(&self) -> &Joints<f32, N> {
        &self.estimate
    }

    /// Records whether this tick's reading was good.
    pub(super) fn set_sensor_ok(&mut self, ok: bool) {
        self.sensor_ok = ok;
    }

    /// `c` with the loop's counters filled in.
    pub(super) fn counters(&self, c: Counters) -> Counters {
        Counters {
            loop_overruns: self.loop_overruns,
            last_step_cost: self.last_step_cost,
            worst_step_cost: self.worst_step_cost,
            ..c
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> [JointLimits<f32>; 2] {
        [JointLimits {
            lower: -1.0,
            upper: 1.0,
            velocity: 2.0,
            acceleration: 10.0,
            jerk: 100.0,
        }; 2]
    }

    #[test]
    fn missed_ticks_are_counted_and_a_run_of_them_overruns_once() {
        let mut h = Health::<2>::new();
        assert_eq!(h.begin_tick(100), (1, true));
        assert_eq!(h.begin_tick(101), (1, false));
        assert!(!h.overran(5));
        assert_eq!(h.begin_tick(104), (3, false));
        assert!(!h.overran(5));
        h.begin_tick(108);
        assert!(h.overran(5));
        assert!(!h.overran(5));
        h.begin_tick(109);
        assert!(!h.overran(1));
        assert_eq!(h.counters(Counters::default()).loop_overruns, 5);
    }

    #[test]
    fn a_jump_beyond_the_velocity_limit_is_a_bad_reading() {
        let mut h = Health::<2>::new();
        let l = limits();
        h.accept([0.0, 0.0]);
        let within = [0.0, 2.0 * 2.0 * 1e-3];
        assert_eq!(h.check_reading(&within, &l, 1e-3, (2.0, 1e-3), false), None);
        let jump = [0.0, 0.1];
        assert_eq!(
            h.check_reading(&jump, &l, 1e-3, (2.0, 1e-3), false),
            Some(1)
        );
        // Not on the first reading, nor while the sensor is failing; a NaN always.
        assert_eq!(h.check_reading(&jump, &l, 1e-3, (2.0, 1e-3), true), None);
        h.set_sensor_ok(false);
        assert_eq!(h.check_reading(&jump, &l, 1e-3, (2.0, 1e-3), false), None);
        let nan = [f32::NAN, 0.0];
        assert_eq!(h.check_reading(&nan, &l, 1e-3, (2.0, 1e-3), true), Some(0));
    }

    #[test]
    fn the_worst_step_cost_is_kept() {
        let mut h = Health::<1>::new();
        for c in [5, 9, 3] {
            h.record_cost(c);
        }
        let c = h.counters(Counters::default());
        assert_eq!((c.last_step_cost, c.worst_step_cost), (3, 9));
    }
}
