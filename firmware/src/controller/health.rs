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
}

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
