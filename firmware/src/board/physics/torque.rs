//! A current-controlled joint drive (moteus-, ODrive-class): a position/velocity PD
//! with the firmware's torque feed-forward, saturating, behind a current loop.
//!
//! ```text
//!   q_ref ← q_ref + h · v_cmd                     (the firmware's commanded velocity)
//!   τ_set = sat_L( Kp (q_ref − q) + Kd (v_cmd − q̇) + τ_ff )
//!   τ     ← τ + (1 − e^{−h ω_c}) (τ_set − τ),  then |τ| ≤ L   (current loop, ω_c = 2π f_c)
//! ```
//!
//! `τ_ff` is what the firmware sends with [`JointIo::feed_forward_torques`](crate::hardware::JointIo::feed_forward_torques) (zeros
//! when it has no inertias). The reference never leads the joint by more than the error
//! that saturates the PD (`L / Kp`): a drive's following-error clamp, so a blocked joint
//! pushes with the torque limit and no more, and does not lunge when freed. `L` is the
//! torque limit times the supply's fraction ([`TorqueDrive::set_supply`], a brown-out).

use super::Actuator;

/// The current loop's bandwidth (Hz): a first-order lag of time constant
/// `1 / (2π · 1 kHz)` ≈ 0.16 ms.
pub const CURRENT_LOOP_HZ: f64 = 1000.0;

/// The position loop's bandwidth (Hz) the gains are set for by [`TorqueDrive::tuned`].
pub const POSITION_LOOP_HZ: f64 = 20.0;

/// One joint's current-controlled drive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueDrive {
    /// Position gain (N·m/rad).
    pub kp: f64,
    /// Velocity gain (N·m·s/rad).
    pub kd: f64,
    /// Torque limit at full supply (N·m).
    pub limit: f64,
    /// Current-loop bandwidth (Hz; 0 or less: no lag).
    pub current_hz: f64,
    supply: f64,
    q_ref: Option<f64>,
    v_cmd: f64,
    tau_ff: f64,
    tau: f64,
}

impl TorqueDrive {
    /// A drive with these gains and limit, the current loop at [`CURRENT_LOOP_HZ`].
    #[must_use]
    pub fn new(kp: f64, kd: f64, limit: f64) -> Self {
        Self {
            kp,
            kd,
            limit,
            current_hz: CURRENT_LOOP_HZ,
            supply: 1.0,
            q_ref: None,
            v_cmd: 0.0,
            tau_ff: 0.0,
            tau: 0.0,
        }
    }

    /// Gains for a critically damped position loop of [`POSITION_LOOP_HZ`] on a joint
    /// of inertia `inertia` (kg·m²): `Kp = I ω²`, `Kd = 2 I ω`.
    #[must_use]
    pub fn tuned(inertia: f64, limit: f64) -> Self {
        let w = 2.0 * core::f64::consts::PI * POSITION_LOOP_HZ;
        Self::new(inertia * w * w, 2.0 * inertia * w, limit)
    }

    /// The firmware's commanded velocity (rad/s), held until the next command.
    pub fn command(&mut self, v: f64) {
        self.v_cmd = if v.is_finite() { v } else { 0.0 };
    }

    /// The firmware's torque feed-forward (N·m), held until the next.
    pub fn feed_forward(&mut self, tau: f64) {
        self.tau_ff = if tau.is_finite() { tau } else { 0.0 };
    }

    /// The supply's fraction of the full torque limit (1: full; a brown-out lowers it).
    pub fn set_supply(&mut self, fraction: f64) {
        self.supply = if fraction.is_finite() {
            fraction.clamp(0.0, 1.0)
        } else {
            0.0
        };
    }

    /// The torque limit now (N·m).
    #[must_use]
    pub fn effective_limit(&self) -> f64 {
        (self.limit * self.supply).max(0.0)
    }

    /// The torque the drive applies now (N·m).
    #[must_use]
    pub fn applied(&self) -> f64 {
        self.tau
    }

    /// Where the drive's reference is (None before its first sub-step).
    #[must_use]
    pub fn reference(&self) -> Option<f64> {
        self.q_ref
    }

    /// Starts the reference afresh at the joint's position (the joint was moved).
    pub fn reset(&mut self) {
        self.q_ref = None;
    }
}

impl Actuator for TorqueDrive {
    fn torque(&mut self, q: f64, qd: f64, dt: f64) -> f64 {
        let lim = self.effective_limit();
        let lead = if self.kp > 0.0 { lim / self.kp } else { 0.0 };
        let r = self.q_ref.unwrap_or(q) + dt * self.v_cmd;
        let r = r.max(q - lead).min(q + lead);
        self.q_ref = Some(r);
        let set = (self.kp * (r - q) + self.kd * (self.v_cmd - qd) + self.tau_ff)
            .max(-lim)
            .min(lim);
        let a = if self.current_hz > 0.0 {
            1.0 - (-dt * 2.0 * core::f64::consts::PI * self.current_hz).exp()
        } else {
            1.0
        };
        self.tau = (self.tau + a * (set - self.tau)).max(-lim).min(lim);
        self.tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec::Vec;

    /// One joint of inertia `i` moved by the drive, semi-implicit Euler at `h`.
    fn simulate(d: &mut TorqueDrive, i: f64, h: f64, steps: usize) -> Vec<(f64, f64)> {
        let (mut q, mut v) = (0.0, 0.0);
        let mut out = Vec::with_capacity(steps);
        for _ in 0..steps {
            let t = d.torque(q, v, h);
            v += h * t / i;
            q += h * v;
            out.push((q, v));
        }
        out
    }

    /// A step of the reference on a known inertia follows the critically damped
    /// second-order response `1 − (1 + ω t) e^{−ω t}`, within 1 % of the step (the
    /// current loop's 0.16 ms lag and the sub-step are what is left).
    #[test]
    fn a_step_response_is_the_critically_damped_closed_form() {
        let i = 0.8;
        let mut d = TorqueDrive::tuned(i, 1e9);
        // The reference jumps by 0.1 rad: one sub-step of a huge commanded velocity.
        let h = 1.25e-4;
        d.torque(0.0, 0.0, h);
        d.command(0.1 / h);
        d.torque(0.0, 0.0, h);
        d.command(0.0);
        d.tau = 0.0;
        let w = 2.0 * core::f64::consts::PI * POSITION_LOOP_HZ;
        let trace = simulate(&mut d, i, h, 4000);
        let mut worst = 0f64;
        for (k, (q, _)) in trace.iter().enumerate() {
            #[allow(clippy::cast_precision_loss)]
            let t = (k + 1) as f64 * h;
            let want = 0.1 * (1.0 - (1.0 + w * t) * (-w * t).exp());
            worst = worst.max((q - want).abs());
        }
        assert!(
            worst < 1e-3,
            "worst deviation {worst} rad on a 0.1 rad step"
        );
        assert!((trace[3999].0 - 0.1).abs() < 1e-4);
    }

    #[test]
    fn the_torque_saturates_and_a_brownout_lowers_it() {
        let mut d = TorqueDrive::tuned(1.0, 10.0);
        d.feed_forward(1e6);
        for _ in 0..100 {
            d.torque(0.0, 0.0, 1e-4);
        }
        assert!((d.applied() - 10.0).abs() < 1e-9);
        d.set_supply(0.3);
        let t = d.torque(0.0, 0.0, 1e-4);
        assert!((t - 3.0).abs() < 1e-9, "{t}");
    }

    #[test]
    fn the_current_loop_lags_at_its_bandwidth() {
        let mut d = TorqueDrive::new(0.0, 0.0, 100.0);
        d.feed_forward(10.0);
        let h = 1e-5;
        let tc = 1.0 / (2.0 * core::f64::consts::PI * CURRENT_LOOP_HZ);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = (tc / h).round() as usize;
        let mut t = 0.0;
        for _ in 0..n {
            t = d.torque(0.0, 0.0, h);
        }
        // One time constant: 1 − 1/e of the step.
        assert!((t - 10.0 * (1.0 - (-1f64).exp())).abs() < 0.05, "{t}");
    }

    #[test]
    fn a_blocked_joint_is_pushed_with_the_limit_and_no_windup() {
        let mut d = TorqueDrive::tuned(1.0, 20.0);
        d.command(1.0);
        for _ in 0..80_000 {
            d.torque(0.0, 0.0, 1.25e-4);
        }
        assert!((d.applied() - 20.0).abs() < 1e-6);
        let lead = d.reference().unwrap();
        assert!(
            lead <= 20.0 / d.kp + 1e-12,
            "the reference ran {lead} rad ahead"
        );
    }
}
