//! The rigid-body [`Arm`] moved by one [`TorqueDrive`] per joint: the plant of
//! `chasles-sim --plant torque`, with the faults a test can switch on (an obstacle, a
//! brown-out, encoder noise).
//!
//! It is a [`TrueJoints`] plant, so the simulator's drive layer
//! ([`SimDrives`](crate::board::sim_drives::SimDrives)) stands on it as on the ideal
//! one: encoders and steppers keep their raw counts and calibration. Each control tick
//! the firmware's commanded velocities and torque feed-forward go to the drives, and
//! [`TrueJoints::step`] runs [`SUBSTEPS`](super::arm::SUBSTEPS) sub-steps of the
//! physics.

use std::vec::Vec;

use chasles_core::{Chain, Joints, LinkInertia};

use super::arm::{Arm, ArmError, Friction};
use super::torque::TorqueDrive;
use crate::plant::TrueJoints;

/// Coulomb friction of the default joints: this fraction of the torque limit, and no
/// more than what the drive's PD gives at [`COULOMB_DEADBAND`] of error.
pub const COULOMB_OF_LIMIT: f64 = 0.01;

/// The largest position error (rad) the default Coulomb friction holds against the
/// drive's PD: the stiction's dead band.
pub const COULOMB_DEADBAND: f64 = 2e-4;

/// Viscous friction of the default joints: this fraction of the torque limit per
/// rad/s, and no more than [`VISCOUS_OF_KD`] of the drive's velocity gain.
pub const VISCOUS_OF_LIMIT: f64 = 0.01;

/// The largest viscous friction of the default joints, as a fraction of the drive's
/// velocity gain.
pub const VISCOUS_OF_KD: f64 = 0.1;

/// A brown-out: from simulated time `at` (s) on, the drives have `fraction` of their
/// torque limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Brownout {
    /// When it starts (s of simulated time).
    pub at: f64,
    /// The fraction of the torque limit left (0..=1).
    pub fraction: f64,
}

/// Faults on demand.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Faults {
    /// Stiff obstacles: (joint, 0-based; position, rad or m). Each is met when its joint
    /// moves onto it from where it starts.
    pub obstacles: Vec<(usize, f64)>,
    /// A torque limit that drops.
    pub brownout: Option<Brownout>,
    /// Gaussian reading noise of this standard deviation (rad or m) on every joint.
    pub encoder_noise: Option<f64>,
    /// The noise's seed.
    pub seed: u64,
}

/// Seeded Gaussian draws: SplitMix64 through Box–Muller.
#[derive(Clone, Copy, Debug)]
struct Gauss {
    state: u64,
    spare: Option<f64>,
}

impl Gauss {
    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1].
    fn uniform(&mut self) -> f64 {
        #[allow(clippy::cast_precision_loss)]
        let u = ((self.next_u64() >> 11) + 1) as f64 / (1u64 << 53) as f64;
        u
    }
    fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let r = (-2.0 * self.uniform().ln()).sqrt();
        let a = 2.0 * core::f64::consts::PI * self.uniform();
        self.spare = Some(r * a.sin());
        r * a.cos()
    }
}

/// The arm on torque drives (see the module documentation).
#[derive(Clone, Debug)]
pub struct TorqueArm<const N: usize> {
    arm: Arm<N>,
    drives: [TorqueDrive; N],
    dt: f64,
    brownout: Option<Brownout>,
    noise: Option<(f64, Gauss)>,
    /// The dynamics failed (a singular mass matrix): the arm stays where it is.
    frozen: bool,
}

impl<const N: usize> TorqueArm<N> {
    /// `arm` moved by `drives`, advanced `dt` seconds per control tick.
    #[must_use]
    pub fn new(arm: Arm<N>, drives: [TorqueDrive; N], dt: f64) -> Self {
        Self {
            arm,
            drives,
            dt,
            brownout: None,
            noise: None,
            frozen: false,
        }
    }

    /// `arm` on drives tuned to each joint's own inertia at the arm's present
    /// configuration ([`TorqueDrive::tuned`]) with these torque limits.
    #[must_use]
    pub fn tuned(arm: Arm<N>, limits: [f64; N], dt: f64) -> Self {
        let mut drives = [TorqueDrive::new(0.0, 0.0, 0.0); N];
        for (j, (d, l)) in drives.iter_mut().zip(limits).enumerate() {
            *d = TorqueDrive::tuned(arm.joint_inertia(j), l);
        }
        Self::new(arm, drives, dt)
    }

    /// The same plant with these faults.
    #[must_use]
    pub fn with_faults(mut self, faults: &Faults) -> Self {
        for &(j, p) in &faults.obstacles {
            self.arm.add_obstacle(j, p);
        }
        self.brownout = faults.brownout;
        self.noise = faults.encoder_noise.filter(|s| *s > 0.0).map(|s| {
            (
                s,
                Gauss {
                    state: faults.seed,
                    spare: None,
                },
            )
        });
        self
    }

    /// The arm.
    #[must_use]
    pub fn arm(&self) -> &Arm<N> {
        &self.arm
    }

    /// The arm, to place it or add an obstacle (test set-up).
    pub fn arm_mut(&mut self) -> &mut Arm<N> {
        &mut self.arm
    }

    /// The drives.
    #[must_use]
    pub fn drives(&self) -> &[TorqueDrive; N] {
        &self.drives
    }

    /// The drives, to retune them (test set-up).
    pub fn drives_mut(&mut self) -> &mut [TorqueDrive; N] {
        &mut self.drives
    }
}

#[allow(clippy::cast_possible_truncation)]
fn f32s<const N: usize>(x: [f64; N]) -> [f32; N] {
    x.map(|v| v as f32)
}

impl<const N: usize> TrueJoints<N> for TorqueArm<N> {
    fn true_positions(&self) -> [f32; N] {
        f32s(self.arm.positions())
    }

    fn measured_positions(&mut self) -> [f32; N] {
        let mut q = self.arm.positions();
        if let Some((s, g)) = &mut self.noise {
            for x in &mut q {
                *x += *s * g.normal();
            }
        }
        f32s(q)
    }

    fn command(&mut self, velocities: &[f32; N]) {
        for (d, v) in self.drives.iter_mut().zip(velocities) {
            d.command(f64::from(*v));
        }
    }

    fn feed_forward(&mut self, tau: &[f32; N]) {
        for (d, t) in self.drives.iter_mut().zip(tau) {
            d.feed_forward(f64::from(*t));
        }
    }

    fn step(&mut self) {
        if let Some(b) = self.brownout {
            if self.arm.time() >= b.at {
                for d in &mut self.drives {
                    d.set_supply(b.fraction);
                }
            }
        }
        if self.frozen {
            return;
        }
        let mut acts: [&mut TorqueDrive; N] = self.drives.each_mut();
        if self.arm.advance(&mut acts, self.dt).is_err() {
            self.frozen = true;
        }
    }

    fn place(&mut self, q: [f32; N]) {
        self.arm.set_state(q.map(f64::from), [0.0; N]);
        for d in &mut self.drives {
            d.reset();
        }
    }
}

/// Default torque limits for an arm without published ones: per joint, twice the
/// largest gravity torque over a spread of configurations inside `[lower, upper]`
/// (with the payload), plus what accelerates the joint's own inertia at
/// `acceleration`, and at least 1 N·m.
#[must_use]
pub fn default_torque_limits<const N: usize>(
    arm: &Arm<N>,
    lower: [f64; N],
    upper: [f64; N],
    acceleration: [f64; N],
) -> [f64; N] {
    let d = arm.dynamics();
    let q0 = Joints::from(arm.positions());
    let mut worst = d.gravity_torques(&q0).map(f64::abs);
    // A fixed low-discrepancy spread: joint j at fraction (k·φ_j) mod 1 of its range.
    for k in 1..=64u32 {
        let mut q = q0;
        for (j, ((x, lo), hi)) in q.iter_mut().zip(lower).zip(upper).enumerate() {
            let (lo, hi) = (
                lo.max(-core::f64::consts::PI),
                hi.min(core::f64::consts::PI),
            );
            if lo < hi {
                #[allow(clippy::cast_precision_loss)]
                let phi = (f64::from(k) * (0.618_034 + 0.1 * j as f64)).fract();
                *x = lo + phi * (hi - lo);
            }
        }
        let g = d.gravity_torques(&q);
        for (w, g) in worst.iter_mut().zip(g.iter()) {
            *w = w.max(g.abs());
        }
    }
    let mut out = [0.0; N];
    for (j, ((o, w), a)) in out
        .iter_mut()
        .zip(worst.iter())
        .zip(acceleration)
        .enumerate()
    {
        let a = if a.is_finite() { a } else { 0.0 };
        *o = (2.0 * w + 2.0 * arm.joint_inertia(j) * a).max(1.0);
    }
    out
}

/// Each joint's default friction for its drive: [`COULOMB_OF_LIMIT`] and
/// [`VISCOUS_OF_LIMIT`] of its torque limit, capped by its gains
/// ([`COULOMB_DEADBAND`], [`VISCOUS_OF_KD`]) so that a light joint (a wrist) is not
/// held by more friction than its drive can overcome.
#[must_use]
pub fn default_friction<const N: usize>(drives: &[TorqueDrive; N]) -> [Friction; N] {
    drives.map(|d| Friction {
        viscous: (VISCOUS_OF_LIMIT * d.limit).min(VISCOUS_OF_KD * d.kd),
        coulomb: (COULOMB_OF_LIMIT * d.limit).min(COULOMB_DEADBAND * d.kp),
    })
}

/// What the torque plant is built from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorquePlantSpec {
    /// The payload at the tool (kg).
    pub payload_kg: f64,
    /// Gravity on.
    pub gravity: bool,
    /// Seconds per control tick.
    pub dt: f64,
}

/// Per joint, what the torque plant is built from besides the links.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointSpec<const N: usize> {
    /// The end stops, `(lower, upper)`.
    pub stops: ([f64; N], [f64; N]),
    /// Where the arm starts, at rest.
    pub q0: [f64; N],
    /// Each joint's reflected rotor inertia ([`Arm::with_armature`]).
    pub armature: [f64; N],
    /// The torque limits (None: [`default_torque_limits`] with `acceleration`).
    pub limits: Option<[f64; N]>,
    /// The joints' acceleration limits, for [`default_torque_limits`].
    pub acceleration: [f64; N],
}

/// The torque plant of `chain` with `links` and `joints`: drives tuned by
/// [`TorqueArm::tuned`], [`default_friction`] for them.
///
/// # Errors
/// As [`Arm::new`].
pub fn torque_plant<const N: usize>(
    chain: Chain<f64, N>,
    links: &[LinkInertia<f64>; N],
    joints: &JointSpec<N>,
    spec: TorquePlantSpec,
) -> Result<TorqueArm<N>, ArmError> {
    let arm = Arm::new(
        chain,
        links,
        spec.payload_kg,
        spec.gravity,
        joints.stops,
        joints.q0,
    )?
    .with_armature(joints.armature);
    let limits = joints.limits.unwrap_or_else(|| {
        default_torque_limits(&arm, joints.stops.0, joints.stops.1, joints.acceleration)
    });
    let mut p = TorqueArm::tuned(arm, limits, spec.dt);
    let friction = default_friction(&p.drives);
    p.arm.set_friction(friction);
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::board::physics::arm::{UR5_ARMATURE, UR5_LINKS, UR5_TORQUE_LIMITS};
    use crate::model;
    use chasles_core::{Mat3, Vec3};

    fn ur5(spec: TorquePlantSpec) -> TorqueArm<6> {
        let links = UR5_LINKS.map(|(m, c, i)| {
            let t = Mat3::new(i[0], i[1], i[2], i[1], i[3], i[4], i[2], i[4], i[5]);
            LinkInertia::new(m, Vec3::new(c[0], c[1], c[2]), t).unwrap()
        });
        let chain = model::ur5().unwrap().cast::<f64>();
        let joints = JointSpec {
            stops: ([-7.0; 6], [7.0; 6]),
            q0: model::READY.map(f64::from),
            armature: UR5_ARMATURE,
            limits: Some(UR5_TORQUE_LIMITS),
            acceleration: [0.0; 6],
        };
        torque_plant(chain, &links, &joints, spec).unwrap()
    }

    const SPEC: TorquePlantSpec = TorquePlantSpec {
        payload_kg: 0.0,
        gravity: true,
        dt: 1e-3,
    };

    fn sag(p: &mut TorqueArm<6>, ticks: usize) -> f64 {
        let q0 = p.true_positions();
        for _ in 0..ticks {
            p.command(&[0.0; 6]);
            p.step();
        }
        p.true_positions()
            .iter()
            .zip(q0)
            .fold(0f64, |m, (a, b)| m.max(f64::from((a - b).abs())))
    }

    #[test]
    fn the_drives_hold_the_arm_and_gravity_feed_forward_takes_the_sag_away() {
        let mut p = ur5(SPEC);
        let without = sag(&mut p, 2000);
        assert!(without > 1e-4 && without < 0.05, "sag {without} rad");
        let mut p = ur5(SPEC);
        let g = p
            .arm()
            .dynamics()
            .gravity_torques(&Joints::from(p.arm().positions()));
        #[allow(clippy::cast_possible_truncation)]
        p.feed_forward(&<[f64; 6]>::from(g).map(|x| x as f32));
        let with = sag(&mut p, 2000);
        assert!(
            with < without / 20.0,
            "sag {with} rad with g(q), {without} without"
        );
    }

    #[test]
    fn a_brownout_lets_the_arm_fall() {
        let mut p = ur5(SPEC).with_faults(&Faults {
            brownout: Some(Brownout {
                at: 0.5,
                fraction: 0.05,
            }),
            ..Faults::default()
        });
        let before = sag(&mut p, 400);
        let after = sag(&mut p, 1000);
        assert!(before < 0.05, "{before}");
        assert!(after > 0.3, "the arm held on at 5 % torque: {after} rad");
        assert!((p.drives()[1].effective_limit() - 7.5).abs() < 1e-9);
    }

    #[test]
    fn encoder_noise_has_its_standard_deviation_and_its_seed() {
        let faults = Faults {
            encoder_noise: Some(1e-3),
            seed: 9,
            ..Faults::default()
        };
        let mut a = ur5(SPEC).with_faults(&faults);
        let mut b = ur5(SPEC).with_faults(&faults);
        let truth = a.true_positions();
        let mut sum2 = 0.0;
        for _ in 0..2000 {
            let m = a.measured_positions();
            assert_eq!(m, b.measured_positions());
            sum2 += f64::from(m[0] - truth[0]).powi(2);
        }
        let sd = (sum2 / 2000.0).sqrt();
        assert!((sd - 1e-3).abs() < 1e-4, "{sd}");
        assert_eq!(a.true_positions(), truth);
    }

    #[test]
    fn default_limits_carry_the_arm_with_margin() {
        let p = ur5(SPEC);
        let lim = default_torque_limits(p.arm(), [-3.0; 6], [3.0; 6], [0.0; 6]);
        let g = p
            .arm()
            .dynamics()
            .gravity_torques(&Joints::from(p.arm().positions()));
        for j in 0..6 {
            assert!(lim[j] >= 2.0 * g[j].abs() && lim[j] >= 1.0, "{lim:?}");
        }
        // The shoulder carries the most.
        assert!(lim[1] > lim[5]);
    }
}
