//! The rigid-body arm: the core's dynamics in `f64`, integrated at a fixed sub-step.
//!
//! ```text
//!   M(q) q̈ = τ_act − C(q, q̇) q̇ − g(q) + τ_stop + τ_obstacle + τ_friction
//! ```
//!
//! Each control tick is [`SUBSTEPS`] sub-steps of Störmer–Verlet (leapfrog):
//! `q_m = q + ½h q̇`, `q̇ ← q̇ + h q̈(q_m, q̇ + ½h q̈_prev)`, friction on the new
//! velocity, `q ← q_m + ½h q̇` (second order; a free UR5 keeps its energy to
//! 4·10⁻⁵ of its swing over 10 s at 1 kHz × 8, see the tests).
//!
//! - **Dynamics**: the core's [`DynamicChain`]: the recursive Newton–Euler bias
//!   `C q̇ + g` ([`DynamicChain::inverse_dynamics`] at `q̈ = 0`), the
//!   composite-rigid-body mass matrix plus the armature, a Cholesky solve (the same
//!   steps as [`DynamicChain::forward_dynamics`]), with the arm's link inertias and, when
//!   asked for, a payload point mass at the tool frame's origin added to the last link.
//! - **End stops**: a spring–damper beyond each hard stop, `τ = −k (q − q_stop) − c q̇`
//!   while past it (the damper only pushes outward, never pulls the joint in), with
//!   `k = I_j ω_s²`, `c = 2 ζ_s ω_s I_j` from the joint's own inertia `I_j = M_jj` at
//!   the start configuration, `ω_s = 2π·`[`STOP_HZ`], `ζ_s = `[`STOP_DAMPING`].
//!   Obstacles ([`Arm::add_obstacle`]) are the same contact, at any position.
//! - **Friction**: viscous `b q̇` and Coulomb `τ_c sign(q̇)`, each joint on its own
//!   diagonal inertia `M_jj(q)`, applied after the rest of the sub-step as an impulse
//!   that never reverses the velocity: viscous implicitly (`q̇ ← q̇ / (1 + h b / M_jj)`,
//!   stable at any `b`), Coulomb by removing up to `h τ_c / M_jj` of speed. A joint at
//!   rest therefore stays at rest while the net torque on it is below `τ_c` (stiction),
//!   with no smoothing band.
//!
//! - **Armature**: each joint's reflected rotor inertia on the mass matrix's diagonal
//!   ([`Arm::with_armature`]; then `q̈ = (M + A)⁻¹(τ − C q̇ − g)` by the core's RNEA
//!   and mass matrix and a Cholesky solve).
//!
//! Not modelled: joint elasticity, backlash, a base that moves, contact of the links with each other or the world
//! other than the per-joint obstacles.

use std::vec::Vec;

use chasles_core::dynamics::DynamicsError;
use chasles_core::{Chain, DynamicChain, Joints, LinkInertia, Vec3};

use super::Actuator;

/// Sub-steps of the physics per control tick.
pub const SUBSTEPS: u32 = 8;

/// The end stops' (and obstacles') natural frequency on the joint's own inertia (Hz).
pub const STOP_HZ: f64 = 200.0;

/// The end stops' damping ratio.
pub const STOP_DAMPING: f64 = 0.7;

/// Standard gravity (m/s²), along −z of the base frame.
pub const GRAVITY: f64 = 9.81;

/// A joint's friction: `τ_f = −(viscous q̇ + coulomb sign(q̇))`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Friction {
    /// Viscous coefficient (N·m·s/rad, or N·s/m).
    pub viscous: f64,
    /// Coulomb (dry) friction level (N·m, or N).
    pub coulomb: f64,
}

/// A stiff contact on one joint: it pushes back while the joint is past `position`
/// on the `above` side (above: `q > position`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Contact {
    joint: usize,
    position: f64,
    above: bool,
}

/// The physical arm: state, model, end stops, obstacles, friction.
#[derive(Clone, Debug)]
pub struct Arm<const N: usize> {
    dynamics: DynamicChain<f64, N>,
    q: Joints<f64, N>,
    qd: Joints<f64, N>,
    /// The last sub-step's acceleration (extrapolates the midpoint velocity).
    qdd: Joints<f64, N>,
    lower: [f64; N],
    upper: [f64; N],
    stiffness: [f64; N],
    damping: [f64; N],
    friction: [Friction; N],
    /// Each joint's reflected rotor inertia (added to `M_jj`).
    armature: [f64; N],
    obstacles: Vec<Contact>,
    /// Simulated time (s).
    time: f64,
    /// Every obstacle contact so far: (joint, time of first contact).
    contacts: Vec<(usize, f64)>,
}

/// Why an arm cannot be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ArmError {
    /// The dynamics: the core's error.
    Dynamics(DynamicsError),
    /// The payload is not a finite mass ≥ 0.
    Payload,
}

impl<const N: usize> Arm<N> {
    /// The arm of `chain` with `links` (base coordinates at home, as
    /// [`DynamicChain::from_base_inertias`]), a payload of `payload_kg` at the tool,
    /// gravity on or off, end stops at `[lower, upper]`, at rest at `q0`.
    ///
    /// # Errors
    /// [`ArmError::Dynamics`] for inertias the core refuses or a mass matrix singular
    /// at `q0`; [`ArmError::Payload`].
    pub fn new(
        chain: Chain<f64, N>,
        links: &[LinkInertia<f64>; N],
        payload_kg: f64,
        gravity: bool,
        stops: ([f64; N], [f64; N]),
        q0: [f64; N],
    ) -> Result<Self, ArmError> {
        if !(payload_kg.is_finite() && payload_kg >= 0.0) {
            return Err(ArmError::Payload);
        }
        let mut links = *links;
        if payload_kg > 0.0 && N > 0 {
            let tool = chain.home().translation;
            let mass = LinkInertia::point_mass(payload_kg, tool)
                .map_err(|error| ArmError::Dynamics(DynamicsError::Inertia { link: 0, error }))?;
            if let Some(last) = links.last_mut() {
                *last = last.combined(&mass);
            }
        }
        let g = if gravity {
            Vec3::new(0.0, 0.0, -GRAVITY)
        } else {
            Vec3::zeros()
        };
        let dynamics = DynamicChain::from_base_inertias(chain, &links)
            .and_then(|d| d.with_gravity(g))
            .map_err(ArmError::Dynamics)?;
        let q = Joints::<f64, N>::from(q0);
        let m = dynamics.mass_matrix(&q);
        let w = 2.0 * core::f64::consts::PI * STOP_HZ;
        let mut stiffness = [0.0; N];
        let mut damping = [0.0; N];
        for (j, (k, c)) in stiffness.iter_mut().zip(damping.iter_mut()).enumerate() {
            let i = diag(&m, j);
            if !(i.is_finite() && i > 0.0) {
                return Err(ArmError::Dynamics(DynamicsError::SingularMassMatrix));
            }
            *k = i * w * w;
            *c = 2.0 * STOP_DAMPING * w * i;
        }
        Ok(Self {
            dynamics,
            q,
            qd: Joints::zeros(),
            qdd: Joints::zeros(),
            lower: stops.0,
            upper: stops.1,
            stiffness,
            damping,
            friction: [Friction::default(); N],
            armature: [0.0; N],
            obstacles: Vec::new(),
            time: 0.0,
            contacts: Vec::new(),
        })
    }

    /// The same arm with these joint frictions.
    #[must_use]
    pub fn with_friction(mut self, friction: [Friction; N]) -> Self {
        self.friction = friction;
        self
    }

    /// The same arm with each joint's reflected rotor inertia (kg·m², or kg): the
    /// motor's rotor seen through its gearbox, `I_rotor · ratio²`, added to the mass
    /// matrix's diagonal. The end stops keep the stiffness of the joint's link inertia
    /// plus its armature.
    #[must_use]
    pub fn with_armature(mut self, armature: [f64; N]) -> Self {
        let m = self.dynamics.mass_matrix(&self.q);
        let w = 2.0 * core::f64::consts::PI * STOP_HZ;
        for (j, ((mine, given), (k, c))) in self
            .armature
            .iter_mut()
            .zip(armature)
            .zip(self.stiffness.iter_mut().zip(self.damping.iter_mut()))
            .enumerate()
        {
            let a = if given.is_finite() {
                given.max(0.0)
            } else {
                0.0
            };
            *mine = a;
            let i = diag(&m, j) + a;
            *k = i * w * w;
            *c = 2.0 * STOP_DAMPING * w * i;
        }
        self
    }

    /// Joint `j`'s own inertia at the present configuration, `M_jj(q)` plus its
    /// armature (kg·m², or kg).
    #[must_use]
    pub fn joint_inertia(&self, j: usize) -> f64 {
        diag(&self.dynamics.mass_matrix(&self.q), j) + self.armature.get(j).copied().unwrap_or(0.0)
    }

    /// `M(q)` plus the armature on its diagonal.
    fn inertia_matrix(&self, q: &Joints<f64, N>) -> chasles_core::MassMatrix<f64, N> {
        let mut m = self.dynamics.mass_matrix(q);
        for (j, a) in self.armature.iter().enumerate() {
            if let Some(x) = m.get_mut((j, j)) {
                *x += a;
            }
        }
        m
    }

    /// Forward dynamics with the armature: `q̈ = (M + A)⁻¹ (τ − C q̇ − g)`, and the
    /// `M + A` it used.
    fn accelerations(
        &self,
        q: &Joints<f64, N>,
        qd: &Joints<f64, N>,
        tau: &Joints<f64, N>,
    ) -> Result<(Joints<f64, N>, chasles_core::MassMatrix<f64, N>), DynamicsError> {
        let bias = self
            .dynamics
            .inverse_dynamics(q, qd, &Joints::zeros(), None);
        let m = self.inertia_matrix(q);
        let chol = m.cholesky().ok_or(DynamicsError::SingularMassMatrix)?;
        let x = chol.solve(&(tau - bias));
        if x.iter().all(|v| v.is_finite()) {
            Ok((x, m))
        } else {
            Err(DynamicsError::SingularMassMatrix)
        }
    }

    /// Sets the joint frictions.
    pub fn set_friction(&mut self, friction: [Friction; N]) {
        self.friction = friction;
    }

    /// The joint frictions.
    #[must_use]
    pub fn friction(&self) -> &[Friction; N] {
        &self.friction
    }

    /// The dynamic model the arm integrates (payload and gravity included).
    #[must_use]
    pub fn dynamics(&self) -> &DynamicChain<f64, N> {
        &self.dynamics
    }

    /// The true joint positions.
    #[must_use]
    pub fn positions(&self) -> [f64; N] {
        self.q.into()
    }

    /// The true joint velocities.
    #[must_use]
    pub fn velocities(&self) -> [f64; N] {
        self.qd.into()
    }

    /// Places the arm (test set-up).
    pub fn set_state(&mut self, q: [f64; N], qd: [f64; N]) {
        self.q = q.into();
        self.qd = qd.into();
        self.qdd = Joints::zeros();
    }

    /// Simulated time since the start (s).
    #[must_use]
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The end-stop stiffness of joint `j` (N·m/rad): obstacles have the same.
    #[must_use]
    pub fn stop_stiffness(&self, j: usize) -> f64 {
        self.stiffness.get(j).copied().unwrap_or(0.0)
    }

    /// A stiff obstacle on joint `j` at `position`, on the side the joint is not on
    /// now: it is met when the joint moves onto it.
    pub fn add_obstacle(&mut self, j: usize, position: f64) {
        if let Some(&q) = self.q.get(j) {
            let above = q <= position;
            self.obstacles.push(Contact {
                joint: j,
                position,
                above,
            });
        }
    }

    /// The obstacle contacts so far: (joint, simulated time of first contact).
    #[must_use]
    pub fn contacts(&self) -> &[(usize, f64)] {
        &self.contacts
    }

    /// Kinetic energy `½ q̇ᵀ M q̇` (J).
    #[must_use]
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.qd.dot(&(self.inertia_matrix(&self.q) * self.qd))
    }

    /// Potential energy of gravity, `−Σ m_i g·c_i(q)` (J, zero at the base origin).
    #[must_use]
    pub fn potential_energy(&self) -> f64 {
        let g = self.dynamics.gravity();
        let screws = self.dynamics.chain().space_screws();
        let mut pose = chasles_core::Pose::identity();
        let mut e = 0.0;
        for ((l, s), q) in self
            .dynamics
            .home_inertias()
            .iter()
            .zip(screws.iter())
            .zip(self.q.iter())
        {
            pose = pose.compose(&chasles_core::twist::exp_joint(s, *q));
            e -= l.mass() * g.dot(&pose.transform_point(&l.com()));
        }
        e
    }

    /// The contact torque of the end stops and obstacles at the current state.
    fn contact_torques(&mut self) -> Joints<f64, N> {
        let mut tau = Joints::<f64, N>::zeros();
        for (j, t) in tau.iter_mut().enumerate() {
            let (q, v) = (get(self.q.as_slice(), j), get(self.qd.as_slice(), j));
            let (k, c) = (get(&self.stiffness, j), get(&self.damping, j));
            *t += spring(q, v, get(&self.upper, j), true, k, c);
            *t += spring(q, v, get(&self.lower, j), false, k, c);
        }
        for o in &self.obstacles {
            let j = o.joint;
            let t = spring(
                get(self.q.as_slice(), j),
                get(self.qd.as_slice(), j),
                o.position,
                o.above,
                get(&self.stiffness, j),
                get(&self.damping, j),
            );
            if t != 0.0 && !self.contacts.iter().any(|&(k, _)| k == j) {
                self.contacts.push((j, self.time));
            }
            if let Some(x) = tau.get_mut(j) {
                *x += t;
            }
        }
        tau
    }

    /// One sub-step of `h` seconds, the actuators' torques taken at its start.
    ///
    /// # Errors
    /// [`DynamicsError::SingularMassMatrix`] (the state is then left as it was).
    pub fn substep<A: Actuator + ?Sized>(
        &mut self,
        actuators: &mut [&mut A],
        h: f64,
    ) -> Result<(), DynamicsError> {
        // Störmer–Verlet (leapfrog): half a step of position, the whole step of
        // velocity with the forces at the midpoint, the other half of position. The
        // midpoint velocity is extrapolated with the last acceleration, so the
        // velocity-dependent forces are second order too.
        let (q0, v0) = (self.q, self.qd);
        let qm = q0 + v0 * (0.5 * h);
        let vm = v0 + self.qdd * (0.5 * h);
        self.q = qm;
        self.qd = vm;
        let mut tau = self.contact_torques();
        for (((a, x), q), v) in actuators
            .iter_mut()
            .zip(tau.iter_mut())
            .zip(qm.iter())
            .zip(vm.iter())
        {
            let t = a.torque(*q, *v, h);
            *x += if t.is_finite() { t } else { 0.0 };
        }
        let (qdd, m) = match self.accelerations(&qm, &vm, &tau) {
            Ok(a) => a,
            Err(e) => {
                self.q = q0;
                self.qd = v0;
                return Err(e);
            }
        };
        let mut qd = v0 + qdd * h;
        let any_friction = self
            .friction
            .iter()
            .any(|f| f.viscous > 0.0 || f.coulomb > 0.0);
        if any_friction {
            for (j, (v_j, f)) in qd.iter_mut().zip(self.friction.iter()).enumerate() {
                let i = diag(&m, j);
                let mut v = *v_j / (1.0 + h * f.viscous.max(0.0) / i);
                let dv = h * f.coulomb.max(0.0) / i;
                v = if v > dv {
                    v - dv
                } else if v < -dv {
                    v + dv
                } else {
                    0.0
                };
                *v_j = v;
            }
        }
        self.qdd = qdd;
        self.qd = qd;
        self.q = qm + qd * (0.5 * h);
        self.time += h;
        Ok(())
    }

    /// One control tick of `dt` seconds: [`SUBSTEPS`] sub-steps.
    ///
    /// # Errors
    /// As [`Arm::substep`].
    pub fn advance<A: Actuator + ?Sized>(
        &mut self,
        actuators: &mut [&mut A],
        dt: f64,
    ) -> Result<(), DynamicsError> {
        let h = dt / f64::from(SUBSTEPS);
        for _ in 0..SUBSTEPS {
            self.substep(actuators, h)?;
        }
        Ok(())
    }
}

/// `m[(j, j)]` (0 outside).
fn diag<const N: usize>(m: &chasles_core::MassMatrix<f64, N>, j: usize) -> f64 {
    m.get((j, j)).copied().unwrap_or(0.0)
}

/// `x[j]` (0 outside).
fn get(x: &[f64], j: usize) -> f64 {
    x.get(j).copied().unwrap_or(0.0)
}

/// A contact spring–damper at `at`, active while `q` is past it (`above`: `q > at`);
/// the damper only pushes back out.
fn spring(q: f64, v: f64, at: f64, above: bool, k: f64, c: f64) -> f64 {
    if !at.is_finite() {
        return 0.0;
    }
    let depth = if above { q - at } else { at - q };
    if depth <= 0.0 {
        return 0.0;
    }
    let inward = if above { v } else { -v };
    let push = k * depth + c * inward.max(0.0);
    if above {
        -push
    } else {
        push
    }
}

/// No drive at all: a joint that swings freely.
#[derive(Clone, Copy, Debug, Default)]
pub struct Free;

impl Actuator for Free {
    fn torque(&mut self, _q: f64, _qd: f64, _dt: f64) -> f64 {
        0.0
    }
}

/// A constant torque.
#[derive(Clone, Copy, Debug, Default)]
pub struct Constant(pub f64);

impl Actuator for Constant {
    fn torque(&mut self, _q: f64, _qd: f64, _dt: f64) -> f64 {
        self.0
    }
}

/// The built-in UR5-class arm's link inertias, base coordinates at home (kg, m,
/// kg·m²): Universal Robots' published masses and centres of mass, cylinder-like
/// tensors about each centre of mass.
pub const UR5_LINKS: [(f64, [f64; 3], [f64; 6]); 6] = [
    (
        3.7,
        [0.0, -0.0019, 0.0635],
        [0.0103, 0.0, 0.0, 0.0103, 0.0, 0.0067],
    ),
    (
        8.393,
        [-0.2125, -0.1134, 0.0892],
        [0.0151, 0.001, 0.0, 0.1339, 0.0, 0.1339],
    ),
    (
        2.275,
        [-0.6672, -0.0265, 0.0892],
        [0.0041, 0.0, 0.0005, 0.0312, 0.0, 0.0312],
    ),
    (
        1.219,
        [-0.8172, -0.1073, 0.0728],
        [0.0026, 0.0, 0.0, 0.0022, 0.0002, 0.0026],
    ),
    (
        1.219,
        [-0.8172, -0.1255, -0.0037],
        [0.0026, 0.0, 0.0, 0.0026, 0.0, 0.0022],
    ),
    (
        0.1879,
        [-0.8172, -0.1903, -0.0055],
        [0.0001, 0.0, 0.0, 0.00013, 0.0, 0.0001],
    ),
];

/// [`UR5_LINKS`] as the wire's inertias (what `SetInertias` uploads).
#[must_use]
pub fn ur5_wire_inertias() -> crate::wire::WireInertias {
    #[allow(clippy::cast_possible_truncation)]
    UR5_LINKS
        .iter()
        .map(|(m, c, i)| crate::wire::WireInertia {
            mass: *m as f32,
            com: c.map(|x| x as f32),
            inertia: i.map(|x| x as f32),
        })
        .collect()
}

/// The built-in arm's reflected rotor inertias (kg·m²): a rotor of about
/// 2·10⁻⁵ kg·m² (wrists: 2·10⁻⁶) through a 101:1 harmonic drive. Illustrative values
/// of the right order, not UR's data; the firmware's model does not know them (as a
/// URDF without them), so its feed-forward leaves their share of the inertial torque to
/// the drives' PD.
pub const UR5_ARMATURE: [f64; 6] = [0.2, 0.2, 0.2, 0.02, 0.02, 0.02];

/// UR's published joint torque limits (N·m): 150 for the base, shoulder and elbow, 28
/// for the wrists.
pub const UR5_TORQUE_LIMITS: [f64; 6] = [150.0, 150.0, 150.0, 28.0, 28.0, 28.0];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model;
    use chasles_core::Mat3;
    use std::vec::Vec;

    fn ur5_links() -> [LinkInertia<f64>; 6] {
        UR5_LINKS.map(|(m, c, i)| {
            let t = Mat3::new(i[0], i[1], i[2], i[1], i[3], i[4], i[2], i[4], i[5]);
            LinkInertia::new(m, Vec3::new(c[0], c[1], c[2]), t).unwrap()
        })
    }

    fn ur5(gravity: bool, q0: [f64; 6]) -> Arm<6> {
        let chain = model::ur5().unwrap().cast::<f64>();
        let inf = [f64::INFINITY; 6];
        Arm::new(
            chain,
            &ur5_links(),
            0.0,
            gravity,
            (inf.map(|x| -x), inf),
            q0,
        )
        .unwrap()
    }

    /// A free-swinging UR5 (no friction, no drives, no stops) from a configuration
    /// held out against gravity: 10 s at 8 kHz conserves energy to 10⁻⁴ of the
    /// largest kinetic energy of the swing (measured: 2.5 mJ of 70 J, 3.6·10⁻⁵).
    #[test]
    fn a_free_swinging_arm_conserves_energy() {
        let mut arm = ur5(true, [0.3, -0.6, 0.9, -0.4, 1.2, 0.2]);
        let e0 = arm.kinetic_energy() + arm.potential_energy();
        let mut free = [Free; 6];
        let mut acts: Vec<&mut Free> = free.iter_mut().collect();
        let (mut drift, mut swing) = (0f64, 0f64);
        for _ in 0..10_000 {
            arm.advance(&mut acts, 1e-3).unwrap();
            let k = arm.kinetic_energy();
            swing = swing.max(k);
            drift = drift.max((k + arm.potential_energy() - e0).abs());
        }
        assert!(swing > 10.0, "the arm barely moved: {swing} J");
        assert!(
            drift < 1e-4 * swing,
            "energy drift {drift} J against {swing} J of swing"
        );
    }

    /// Applying the core's `g(q)` as the joint torques holds the arm still.
    #[test]
    fn the_cores_gravity_torques_hold_the_arm_still() {
        let q0 = [0.3, -0.6, 0.9, -0.4, 1.2, 0.2];
        let mut arm = ur5(true, q0);
        let g = arm.dynamics().gravity_torques(&Joints::from(q0));
        assert!(g.amax() > 10.0, "{g:?}");
        let qdd = arm
            .dynamics()
            .forward_dynamics(&Joints::from(q0), &Joints::zeros(), &g, None)
            .unwrap();
        assert!(qdd.amax() < 1e-9, "q̈ = {qdd:?}");
        let mut hold = <[f64; 6]>::from(g).map(Constant);
        let mut acts: Vec<&mut Constant> = hold.iter_mut().collect();
        for _ in 0..1000 {
            arm.advance(&mut acts, 1e-3).unwrap();
        }
        let moved = arm
            .positions()
            .iter()
            .zip(q0)
            .fold(0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(moved < 1e-9, "moved {moved} rad in 1 s");
        // Without it the arm falls.
        let mut arm = ur5(true, q0);
        let mut free = [Free; 6];
        let mut acts: Vec<&mut Free> = free.iter_mut().collect();
        arm.advance(&mut acts, 1e-3).unwrap();
        assert!(arm.velocities().iter().any(|v| v.abs() > 1e-3));
    }

    #[test]
    fn an_end_stop_holds_the_joint_near_its_position() {
        let chain = model::ur5().unwrap().cast::<f64>();
        let mut arm = Arm::new(
            chain,
            &ur5_links(),
            0.0,
            false,
            ([-1.0; 6], [1.0; 6]),
            [0.0; 6],
        )
        .unwrap();
        // 100 N·m on the base against its stop at 1 rad.
        let mut push = [
            Constant(100.0),
            Constant(0.0),
            Constant(0.0),
            Constant(0.0),
            Constant(0.0),
            Constant(0.0),
        ];
        let mut acts: Vec<&mut Constant> = push.iter_mut().collect();
        for _ in 0..3000 {
            arm.advance(&mut acts, 1e-3).unwrap();
        }
        let q = arm.positions()[0];
        let want = 1.0 + 100.0 / arm.stop_stiffness(0);
        assert!((q - want).abs() < 1e-4, "{q} vs {want}");
        assert!(arm.velocities()[0].abs() < 1e-3);
    }

    #[test]
    fn coulomb_friction_holds_a_joint_below_its_level_and_yields_above() {
        let chain = model::ur5().unwrap().cast::<f64>();
        let inf = [f64::INFINITY; 6];
        let mk = || {
            Arm::new(
                chain,
                &ur5_links(),
                0.0,
                false,
                (inf.map(|x| -x), inf),
                [0.0; 6],
            )
            .unwrap()
            .with_friction(
                [Friction {
                    viscous: 0.0,
                    coulomb: 5.0,
                }; 6],
            )
        };
        for (t, moves) in [(4.9, false), (5.5, true)] {
            let mut arm = mk();
            let mut push = [Constant(0.0); 6];
            push[0] = Constant(t);
            let mut acts: Vec<&mut Constant> = push.iter_mut().collect();
            for _ in 0..500 {
                arm.advance(&mut acts, 1e-3).unwrap();
            }
            assert_eq!(arm.positions()[0].abs() > 1e-6, moves, "{t} N·m");
        }
    }

    #[test]
    fn a_payload_adds_its_weight_at_the_tool() {
        let chain = model::ur5().unwrap().cast::<f64>();
        let inf = [f64::INFINITY; 6];
        let stops = (inf.map(|x| -x), inf);
        let q = Joints::from([0.0, -0.3, 0.4, 0.0, 0.0, 0.0]);
        let bare = Arm::new(chain, &ur5_links(), 0.0, true, stops, [0.0; 6]).unwrap();
        let held = Arm::new(chain, &ur5_links(), 2.0, true, stops, [0.0; 6]).unwrap();
        let d = held.dynamics().gravity_torques(&q) - bare.dynamics().gravity_torques(&q);
        // The same as the bare arm holding 2 kg at the tool: the tool pushes it up by
        // its weight (a tip wrench in the tool frame).
        let tool = chain.fk(&q);
        let up = tool.rotation.transpose() * Vec3::new(0.0, 0.0, 2.0 * GRAVITY);
        let tip = chasles_core::Wrench::from_parts(&up, &Vec3::zeros());
        let want =
            bare.dynamics()
                .inverse_dynamics(&q, &Joints::zeros(), &Joints::zeros(), Some(&tip))
                - bare.dynamics().gravity_torques(&q);
        assert!(want.amax() > 5.0, "{want:?}");
        assert!((d - want).amax() < 1e-5 * want.amax(), "{d:?} vs {want:?}");
        assert!((held.dynamics().total_mass() - bare.dynamics().total_mass() - 2.0).abs() < 1e-12);
    }
}
