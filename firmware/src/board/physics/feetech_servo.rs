//! One Feetech STS bus servo as an [`Actuator`]: its own position loop on its own
//! encoder, a DC motor's torque–speed curve, deadband and gear backlash.
//!
//! # The model
//! - **Encoder**: the output shaft's angle `q`, read as `counts = zero + round(q · 4096
//!   / 2π)` wrapped into `0..4096` ([`FeetechServo::present_counts`], what the bus
//!   answers for the present position).
//! - **Position loop**: the error `e = goal − counts` (counts, the goal as the bus
//!   wrote it, single-turn: a goal across the wrap turns the long way, as on a real
//!   STS in position mode). Within the deadband (`|e| ≤ deadband`) the motor is off;
//!   outside, the loop asks for `u = kp · e_rad − kd · q̇` (N·m).
//! - **Motor** (voltage-driven DC motor behind the gear, speeds and torques at the
//!   output): the duty `d = clamp(u / τ_stall, −L, L)` (`L` the torque limit, a
//!   fraction of full), torque `τ = τ_stall · (d − ω / ω_no_load)`. So at full duty
//!   the torque falls linearly with speed, `τ_max(ω) = τ_stall · (1 − ω / ω_no_load)`,
//!   and the servo cannot turn faster than `L · ω_no_load`; below saturation the back
//!   EMF adds `τ_stall / ω_no_load` to the loop's damping.
//! - **Backlash**: the gear's motor side `θ_m` and the output are `δ = θ_m − q` apart,
//!   `|δ| ≤ backlash / 2`. The motor side is massless: inside the band it runs at its
//!   no-load speed at duty `d` (`δ̇ = d · ω_no_load − q̇`) and transmits nothing, so the
//!   output moves freely; at an edge, pushing into it, it transmits the motor torque
//!   at the output's speed. With no backlash the gear is rigid.
//! - **Torque off** (register 40 cleared): no torque at all; the gear follows the
//!   output.
//!
//! # Defaults ([`ServoParams::sts3215`])
//! The 7.4 V STS3215 (SO-100/SO-101 arms), from Feetech's and its distributors'
//! specification: stall torque 19.5 kg·cm = 1.91 N·m at 7.4 V (the 12 V variant:
//! 30 kg·cm), no-load speed 0.222 s/60° = 4.72 rad/s, 12-bit magnetic encoder (4096
//! counts per turn), gear backlash ≤ 0.5° = 8.7 mrad (datasheet; independent
//! measurements find up to 1°), deadband 1 count (the servo's factory dead zone
//! registers). The loop gains are not published (registers P = 32, D = 32 in
//! unspecified units); `kp = 10 N·m/rad` (full torque at 0.19 rad of error) and
//! `kd = 0.05 N·m·s/rad` are chosen to give the visibly stiff, slightly soft-under-
//! load behaviour of an SO-101 joint (tens of counts of error under a 1.5 N·m load).

use core::f64::consts::TAU;
use std::cell::RefCell;
use std::rc::Rc;

use super::Actuator;

/// Counts per turn of the STS encoder.
pub const COUNTS_PER_TURN: i32 = 4096;

/// Counts per radian of the STS encoder.
pub const COUNTS_PER_RAD: f64 = 4096.0 / TAU;

/// A servo's physical parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoParams {
    /// Stall torque at full duty (N·m, at the output).
    pub stall_torque: f64,
    /// No-load speed at full duty (rad/s, at the output).
    pub no_load_speed: f64,
    /// Position-loop proportional gain (N·m per rad of error).
    pub kp: f64,
    /// Position-loop damping gain (N·m·s/rad).
    pub kd: f64,
    /// The motor is off while the error is at most this many counts.
    pub deadband: i32,
    /// Total free play of the gear (rad).
    pub backlash: f64,
    /// The count at output angle 0 (`0..4096`).
    pub zero: i32,
}

impl ServoParams {
    /// A 7.4 V STS3215 (see the module's documentation for the sources).
    #[must_use]
    pub fn sts3215() -> Self {
        Self {
            stall_torque: 19.5 * 9.80665 / 100.0,
            no_load_speed: (60.0f64).to_radians() / 0.222,
            kp: 10.0,
            kd: 0.05,
            deadband: 1,
            backlash: (0.5f64).to_radians(),
            zero: 2048,
        }
    }

    /// The same servo, ideal: no deadband, no backlash (for closed-form checks).
    #[must_use]
    pub fn ideal(self) -> Self {
        Self {
            deadband: 0,
            backlash: 0.0,
            ..self
        }
    }
}

impl Default for ServoParams {
    fn default() -> Self {
        Self::sts3215()
    }
}

/// One servo's state and registers.
#[derive(Clone, Debug)]
pub struct FeetechServo {
    params: ServoParams,
    /// Goal position register (counts).
    goal: i32,
    /// Torque enable register.
    torque_on: bool,
    /// Torque limit, a fraction of full duty (0..=1).
    limit: f64,
    /// Gear side offset from the output (rad), within ±backlash/2.
    gap: f64,
    /// The output's angle at the last sub-step (rad).
    q: f64,
    /// The output's speed at the last sub-step (rad/s).
    qd: f64,
    /// The torque of the last sub-step (N·m).
    tau: f64,
}

impl FeetechServo {
    /// A servo at output angle `q0`, torque on, its goal where it stands.
    #[must_use]
    pub fn new(params: ServoParams, q0: f64) -> Self {
        let mut s = Self {
            params,
            goal: 0,
            torque_on: true,
            limit: 1.0,
            gap: 0.0,
            q: q0,
            qd: 0.0,
            tau: 0.0,
        };
        s.goal = s.present_counts();
        s
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &ServoParams {
        &self.params
    }

    /// The encoder reading of the output (counts, `0..4096`): what the servo reports
    /// as its present position.
    #[must_use]
    pub fn present_counts(&self) -> i32 {
        let c = counts_of(self.q) + self.params.zero;
        c.rem_euclid(COUNTS_PER_TURN)
    }

    /// The output's speed as the servo reports it (counts/s, rounded).
    #[must_use]
    pub fn present_speed(&self) -> i32 {
        counts_of(self.qd)
    }

    /// The goal position register (counts).
    #[must_use]
    pub fn goal(&self) -> i32 {
        self.goal
    }

    /// Writes the goal position register (counts; clamped to one turn).
    pub fn set_goal(&mut self, counts: i32) {
        self.goal = counts.clamp(0, COUNTS_PER_TURN - 1);
    }

    /// The goal as an output angle (rad).
    #[must_use]
    pub fn goal_angle(&self) -> f64 {
        f64::from(self.goal - self.params.zero) / COUNTS_PER_RAD
    }

    /// Whether the torque is on.
    #[must_use]
    pub fn torque_enabled(&self) -> bool {
        self.torque_on
    }

    /// Writes the torque enable register.
    pub fn set_torque_enabled(&mut self, on: bool) {
        self.torque_on = on;
    }

    /// Sets the torque limit, a fraction of full duty (clamped to 0..=1; a brown-out
    /// lowers it).
    pub fn set_torque_limit(&mut self, fraction: f64) {
        self.limit = if fraction.is_nan() {
            0.0
        } else {
            fraction.clamp(0.0, 1.0)
        };
    }

    /// The torque limit (fraction of full duty).
    #[must_use]
    pub fn torque_limit(&self) -> f64 {
        self.limit
    }

    /// The torque the servo applied over the last sub-step (N·m).
    #[must_use]
    pub fn last_torque(&self) -> f64 {
        self.tau
    }

    /// The output angle the servo last saw (rad).
    #[must_use]
    pub fn position(&self) -> f64 {
        self.q
    }

    /// The duty the position loop asks for, in −limit..=limit.
    fn duty(&self, qd: f64) -> f64 {
        if !self.torque_on {
            return 0.0;
        }
        let e = self.goal - self.present_counts();
        if e.abs() <= self.params.deadband {
            return 0.0;
        }
        let u = self.params.kp * f64::from(e) / COUNTS_PER_RAD - self.params.kd * qd;
        let d = u / self.params.stall_torque.max(f64::MIN_POSITIVE);
        d.clamp(-self.limit, self.limit)
    }
}

fn counts_of(rad: f64) -> i32 {
    let c = (rad * COUNTS_PER_RAD).round();
    if c.is_finite() {
        // Within ±2^31 for any angle a joint reaches.
        #[allow(clippy::cast_possible_truncation)]
        let i = c.clamp(-1e9, 1e9) as i32;
        i
    } else {
        0
    }
}

impl Actuator for FeetechServo {
    fn torque(&mut self, q: f64, qd: f64, dt: f64) -> f64 {
        self.q = q;
        self.qd = qd;
        let p = self.params;
        let half = 0.5 * p.backlash.max(0.0);
        if !self.torque_on {
            // Free: the gear is dragged along by the output.
            self.tau = 0.0;
            return 0.0;
        }
        let d = self.duty(qd);
        let free_speed = d * p.no_load_speed;
        let motor = p.stall_torque * (d - qd / p.no_load_speed.max(f64::MIN_POSITIVE));
        let tau = if half == 0.0 {
            motor
        } else if self.gap >= half && free_speed >= qd {
            // Pushing the output forward at the upper edge.
            self.gap = half;
            motor
        } else if self.gap <= -half && free_speed <= qd {
            self.gap = -half;
            motor
        } else {
            // Inside the band: the motor side runs free, nothing is transmitted.
            self.gap = (self.gap + (free_speed - qd) * dt).clamp(-half, half);
            0.0
        };
        self.tau = tau;
        tau
    }
}

/// A servo shared between the arm (which steps it as its joint's [`Actuator`]) and the
/// emulated bus (which reads and writes its registers).
#[derive(Clone, Debug)]
pub struct SharedServo(Rc<RefCell<FeetechServo>>);

impl SharedServo {
    /// `servo`, shared.
    #[must_use]
    pub fn new(servo: FeetechServo) -> Self {
        Self(Rc::new(RefCell::new(servo)))
    }

    /// Runs `f` on the servo.
    pub fn with<R>(&self, f: impl FnOnce(&mut FeetechServo) -> R) -> R {
        f(&mut self.0.borrow_mut())
    }
}

impl Actuator for SharedServo {
    fn torque(&mut self, q: f64, qd: f64, dt: f64) -> f64 {
        self.0.borrow_mut().torque(q, qd, dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1-DoF inertia `j` on the servo, semi-implicit Euler at `dt`, with a constant
    /// load torque `load`. Returns the trajectory `(t, q, qd)` every step.
    fn run(
        s: &mut FeetechServo,
        j: f64,
        load: f64,
        q0: f64,
        secs: f64,
        dt: f64,
    ) -> std::vec::Vec<(f64, f64, f64)> {
        let (mut q, mut qd) = (q0, 0.0);
        let mut out = std::vec::Vec::new();
        let n = (secs / dt).round() as usize;
        for i in 0..n {
            let tau = s.torque(q, qd, dt);
            qd += (tau + load) * dt / j;
            q += qd * dt;
            out.push(((i + 1) as f64 * dt, q, qd));
        }
        out
    }

    #[test]
    fn reading_is_quantised_and_wraps() {
        let s = FeetechServo::new(ServoParams::sts3215(), 0.0);
        assert_eq!(s.present_counts(), 2048);
        let s = FeetechServo::new(ServoParams::sts3215(), 1.4 / COUNTS_PER_RAD);
        assert_eq!(s.present_counts(), 2049);
        let s = FeetechServo::new(ServoParams::sts3215(), -2049.0 / COUNTS_PER_RAD);
        assert_eq!(s.present_counts(), 4095);
    }

    /// Below saturation the ideal servo on an inertia is `J q̈ = kp (g − q) − (kd +
    /// τ_s/ω₀) q̇`: a damped oscillator whose response to a small step is known in
    /// closed form; the quantised encoder costs at most a count of error.
    #[test]
    fn small_step_is_the_pd_closed_form() {
        let p = ServoParams::sts3215().ideal();
        let j = 0.01;
        let mut s = FeetechServo::new(p, 0.0);
        let step = 20; // counts: 20 · 10 N·m/rad / 652 = 0.31 N·m, below stall
        s.set_goal(2048 + step);
        let a = f64::from(step) / COUNTS_PER_RAD;
        let c = p.kd + p.stall_torque / p.no_load_speed;
        let (zeta, wn) = (c / (2.0 * (p.kp * j).sqrt()), (p.kp / j).sqrt());
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        assert!(zeta < 1.0, "underdamped for this inertia: ζ = {zeta}");
        let closed = |t: f64| {
            a * (1.0
                - (-zeta * wn * t).exp()
                    * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()))
        };
        let traj = run(&mut s, j, 0.0, 0.0, 0.5, 1e-5);
        let worst = traj
            .iter()
            .map(|(t, q, _)| (q - closed(*t)).abs())
            .fold(0.0, f64::max);
        // Quantisation: the error seen is off by up to half a count.
        assert!(
            worst < 1.0 / COUNTS_PER_RAD,
            "worst deviation {worst:e} rad"
        );
        assert!(s.last_torque().abs() < p.stall_torque);
    }

    /// A large step saturates the duty: `J ω̇ = τ_s (1 − ω/ω₀)`, so
    /// `ω(t) = ω₀ (1 − e^{−t/T})`, `T = J ω₀ / τ_s`, until the loop comes out of
    /// saturation near the goal.
    #[test]
    fn large_step_slews_on_the_torque_speed_curve() {
        let p = ServoParams::sts3215().ideal();
        let j = 0.02;
        let mut s = FeetechServo::new(p, 0.0);
        s.set_goal(2048 + 1500); // 2.3 rad
        let t_c = j * p.no_load_speed / p.stall_torque;
        let traj = run(&mut s, j, 0.0, 0.0, 0.2, 1e-5);
        for (t, q, qd) in &traj {
            let w = p.no_load_speed * (1.0 - (-t / t_c).exp());
            let x = p.no_load_speed * (t - t_c * (1.0 - (-t / t_c).exp()));
            assert!(
                (qd - w).abs() < 1e-3 * p.no_load_speed,
                "t {t}: ω {qd} vs {w}"
            );
            assert!((q - x).abs() < 1e-4, "t {t}: q {q} vs {x}");
        }
        // It never exceeds the no-load speed, and arrives.
        let traj = run(&mut s, j, 0.0, traj.last().map_or(0.0, |r| r.1), 1.5, 1e-5);
        assert!(traj.iter().all(|r| r.2 <= p.no_load_speed));
        let end = traj.last().map_or(0.0, |r| r.1);
        assert!(
            (end - s.goal_angle()).abs() <= 1.5 / COUNTS_PER_RAD,
            "{end}"
        );
    }

    /// A limited torque (brown-out) halves the slew speed and the torque at stall.
    #[test]
    fn torque_limit_scales_duty() {
        let p = ServoParams::sts3215().ideal();
        let mut s = FeetechServo::new(p, 0.0);
        s.set_torque_limit(0.5);
        s.set_goal(0);
        let tau = s.torque(0.0, 0.0, 1e-4);
        assert!((tau + 0.5 * p.stall_torque).abs() < 1e-12, "{tau}");
        let traj = run(&mut s, 0.02, 0.0, 0.0, 0.5, 1e-5);
        let w = traj.iter().map(|r| r.2.abs()).fold(0.0, f64::max);
        assert!(
            w <= 0.5 * p.no_load_speed + 1e-9 && w > 0.45 * p.no_load_speed,
            "{w}"
        );
    }

    /// Under a constant load the servo holds where its loop balances it:
    /// `kp · e = load` (rounded to counts), the deadband adding at most its width.
    #[test]
    fn holds_a_load_with_the_loop_error() {
        let p = ServoParams::sts3215();
        let mut s = FeetechServo::new(p, 0.0);
        let load = -1.0; // N·m, gravity pulling down
        let traj = run(&mut s, 0.01, load, 0.0, 2.0, 1e-5);
        let (_, q, qd) = *traj.last().unwrap();
        let want = load / p.kp;
        assert!(qd.abs() < 1e-3, "still moving {qd}");
        assert!(
            (q - want).abs() <= f64::from(p.deadband + 1) / COUNTS_PER_RAD,
            "sag {q} vs {want}"
        );
    }

    /// Inside the backlash band the output is free: with torque on and the goal where
    /// it stands, a small push moves the output by up to the band, unresisted.
    #[test]
    fn backlash_lets_the_output_move_freely_within_the_band() {
        let p = ServoParams {
            deadband: 3,
            ..ServoParams::sts3215()
        };
        let mut s = FeetechServo::new(p, 0.0);
        // Within the deadband (3 counts = 4.6 mrad) and the half band (4.4 mrad): no
        // torque at all as the output is moved by hand through ±4 mrad.
        for i in 0..=80 {
            let q = 0.004 * (f64::from(i) / 40.0 - 1.0);
            let tau = s.torque(q, 0.0, 1e-4);
            assert_eq!(tau, 0.0, "torque {tau} at {q}");
        }
        // Out of the deadband, pushed back: the motor side first crosses the band at
        // its free speed, transmitting nothing, then pushes.
        let mut s = FeetechServo::new(p, 0.0);
        s.set_goal(2048 + 300); // saturated: full duty
        let first = s.torque(0.0, 0.0, 1e-5);
        assert_eq!(first, 0.0, "the gap is crossed first");
        let mut t = 1e-5;
        while s.torque(0.0, 0.0, 1e-5) == 0.0 {
            t += 1e-5;
            assert!(t < 0.1, "never engaged");
        }
        // Half the band at the no-load speed of the duty asked for (saturated: 1).
        let want = 0.5 * p.backlash / p.no_load_speed;
        assert!((t - want).abs() < 2e-5, "engaged after {t} s, want {want}");
    }

    #[test]
    fn torque_off_is_free() {
        let mut s = FeetechServo::new(ServoParams::sts3215(), 0.0);
        s.set_goal(0);
        s.set_torque_enabled(false);
        assert_eq!(s.torque(0.3, 1.0, 1e-4), 0.0);
    }
}
