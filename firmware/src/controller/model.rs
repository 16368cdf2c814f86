//! The arm model and the settings in force: the active chain and its optional
//! dynamics, the firmware's hard limits, the [`Config`] (gains included, held here
//! once) and the control-law settings derived from the gains.
//!
//! Every change of the model or of the gains goes through a method of [`ArmModel`],
//! so the derived settings can never disagree with the gains they come from.

use chasles_core::control::{DlsConfig, JogConfig, JointPConfig};
use chasles_core::dynamics::DynamicChain;
use chasles_core::trajectory::{AxisLimits, AxisState};
use chasles_core::{Chain, ChainError, JointKind, JointLimits, Joints};
use chasles_wire::{self as wire, Gains, ModelError, MotionScale};

use super::commissioning::REDUCED_SPEED;
use super::config::{self, all_finite, check_bounds, check_gains, Config, ConfigError};
use super::index_u8;

/// The model the controller runs (see the module docs).
#[derive(Clone, Debug)]
pub(super) struct ArmModel<const N: usize> {
    /// The active chain (the built-in one, or the last model uploaded).
    chain: Chain<f32, N>,
    /// The active chain with the uploaded link inertias (`SetInertias`); cleared by a
    /// model upload.
    dynamics: Option<DynamicChain<f32, N>>,
    /// `g(q)` at the positions of the last [`ArmModel::update_gravity`], when the
    /// inertias are set (and the result is finite).
    gravity: Option<Joints<f32, N>>,
    /// The limits of the model the controller was built with: an uploaded model may
    /// narrow them, never widen them.
    hard: [JointLimits<f32>; N],
    /// The limits the output guard, the limit check and jogs use: the chain's, with the
    /// joints not ready (not homed or calibrated) at [`REDUCED_SPEED`] of their rates
    /// and without position limits (their positions are not known yet).
    guard: [JointLimits<f32>; N],
    /// Bit per joint: its position is known ([`ArmModel::set_ready`]).
    ready: u16,
    /// The settings in force; `cfg.gains` is the only copy of the gains.
    cfg: Config,
    /// The jog law's settings, derived from the gains (its DLS settings are also the
    /// ones straight lines solve with).
    jog: JogConfig<f32>,
    /// The hold law's settings, derived from the gains.
    joint: JointPConfig<f32>,
}

/// The rules every joint's limits keep on this firmware, hard or uploaded: a prismatic
/// joint's position limits finite, acceleration and jerk at or above the floors.
fn check_floors(l: &JointLimits<f32>, kind: JointKind, joint: u8) -> Result<(), ModelError> {
    if kind == JointKind::Prismatic && !(l.lower.is_finite() && l.upper.is_finite()) {
        return Err(ModelError::PositionLimitInfinite { joint });
    }
    if !(l.acceleration >= wire::MIN_ACCELERATION && l.jerk >= wire::MIN_JERK) {
        return Err(ModelError::LimitBelowFloor { joint });
    }
    Ok(())
}

impl<const N: usize> ArmModel<N> {
    /// The model for `chain` with the settings `cfg`, after checking both (see
    /// [`Controller::try_new`](super::Controller::try_new)).
    pub(super) fn try_new(chain: Chain<f32, N>, cfg: Config) -> Result<Self, ConfigError> {
        if cfg.tick_hz == 0 {
            return Err(ConfigError::TickRate);
        }
        check_gains(&cfg.gains).map_err(ConfigError::Gains)?;
        if !config::telemetry_period_ok(cfg.telemetry_period)
            || !config::watchdog_ok(cfg.watchdog_ms)
        {
            return Err(ConfigError::OutOfRange);
        }
        check_bounds(&cfg)?;
        for (i, (l, k)) in chain.limits().iter().zip(chain.kinds()).enumerate() {
            let rates = [l.velocity, l.acceleration, l.jerk];
            let prismatic = *k == JointKind::Prismatic;
            let floors = l.acceleration >= wire::MIN_ACCELERATION && l.jerk >= wire::MIN_JERK;
            if !all_finite(&rates) || !floors || (prismatic && !all_finite(&[l.lower, l.upper])) {
                return Err(ConfigError::HardLimits { joint: index_u8(i) });
            }
        }
        let mut m = Self {
            hard: *chain.limits(),
            guard: *chain.limits(),
            ready: u16::MAX,
            chain,
            dynamics: None,
            gravity: None,
            cfg,
            jog: JogConfig::default(),
            joint: JointPConfig::default(),
        };
        m.set_gains(cfg.gains);
        Ok(m)
    }

    /// The active chain.
    pub(super) fn chain(&self) -> &Chain<f32, N> {
        &self.chain
    }

    /// The active chain's joint limits.
    pub(super) fn limits(&self) -> &[JointLimits<f32>; N] {
        self.chain.limits()
    }

    /// The firmware's hard limits.
    pub(super) fn hard_limits(&self) -> &[JointLimits<f32>; N] {
        &self.hard
    }

    /// The limits the guard enforces (see the field).
    pub(super) fn guard_limits(&self) -> &[JointLimits<f32>; N] {
        &self.guard
    }

    /// Which joints' positions are known (bit per joint): the guard limits follow.
    pub(super) fn set_ready(&mut self, ready: u16) {
        self.ready = ready;
        self.update_guard();
    }

    fn update_guard(&mut self) {
        let ready = self.ready;
        self.guard = core::array::from_fn(|j| {
            let l = self
                .chain
                .limits()
                .get(j)
                .copied()
                .unwrap_or(JointLimits::unlimited());
            if ready & (1 << j) != 0 {
                l
            } else {
                JointLimits {
                    lower: f32::NEG_INFINITY,
                    upper: f32::INFINITY,
                    velocity: l.velocity * REDUCED_SPEED,
                    acceleration: l.acceleration * REDUCED_SPEED,
                    jerk: l.jerk * REDUCED_SPEED,
                }
            }
        });
    }

    /// Checks hard limits for the chain's joint kinds: finite rates above the floors,
    /// ordered positions (finite on prismatic joints), as the core's chain validates
    /// them. The first joint that fails.
    pub(super) fn check_hard(&self, hard: &[JointLimits<f32>; N]) -> Result<(), ModelError> {
        for (i, (l, k)) in hard.iter().zip(self.chain.kinds()).enumerate() {
            let joint = index_u8(i);
            if !all_finite(&[l.velocity, l.acceleration, l.jerk]) {
                return Err(ChainError::NonFinite { joint: Some(joint) }.into());
            }
            check_floors(l, *k, joint)?;
        }
        self.chain
            .with_limits(*hard)
            .map(|_| ())
            .map_err(ModelError::from)
    }

    /// Installs hard limits (checked by [`ArmModel::check_hard`]) and narrows the
    /// chain's limits to fit inside them.
    pub(super) fn set_hard_limits(&mut self, hard: [JointLimits<f32>; N]) {
        let mut narrowed = *self.chain.limits();
        for (l, h) in narrowed.iter_mut().zip(hard.iter()) {
            let (lower, upper) = (l.lower.max(h.lower), l.upper.min(h.upper));
            // A model range outside the new hard range entirely: the hard range.
            (l.lower, l.upper) = if lower <= upper {
                (lower, upper)
            } else {
                (h.lower, h.upper)
            };
            l.velocity = l.velocity.min(h.velocity);
            l.acceleration = l.acceleration.min(h.acceleration);
            l.jerk = l.jerk.min(h.jerk);
        }
        if let Ok(c) = self.chain.with_limits(narrowed) {
            self.chain = c;
        }
        self.hard = hard;
        self.update_guard();
    }

    /// The settings in force.
    pub(super) fn config(&self) -> &Config {
        &self.cfg
    }

    /// The gains in force.
    pub(super) fn gains(&self) -> Gains {
        self.cfg.gains
    }

    /// The jog law's settings.
    pub(super) fn jog_config(&self) -> &JogConfig<f32> {
        &self.jog
    }

    /// The hold law's settings.
    pub(super) fn joint_config(&self) -> &JointPConfig<f32> {
        &self.joint
    }

    /// The DLS settings straight lines (planning and following) solve with.
    pub(super) fn dls(&self) -> &DlsConfig<f32> {
        &self.jog.dls
    }

    /// One control period (s).
    pub(super) fn dt(&self) -> f32 {
        1.0 / f32::from(self.cfg.tick_hz)
    }

    /// `ms` in control ticks, rounded up.
    pub(super) fn ms_to_ticks(&self, ms: u16) -> u32 {
        self.ms_to_ticks_u32(u32::from(ms))
    }

    /// `ms` in control ticks, rounded up (saturating).
    pub(super) fn ms_to_ticks_u32(&self, ms: u32) -> u32 {
        ms.saturating_mul(u32::from(self.cfg.tick_hz))
            .div_ceil(1000)
    }

    /// Installs checked gains and the settings derived from them.
    pub(super) fn set_gains(&mut self, g: Gains) {
        let lookahead = self.dt();
        self.cfg.gains = g;
        self.jog.dls.max_damping = g.damping;
        self.jog.dls.sigma_threshold = g.sigma_threshold;
        self.jog.limits.lookahead = lookahead;
        self.joint.gain = g.joint;
        self.joint.limits.lookahead = lookahead;
    }

    /// Sets the telemetry period (checked by the caller).
    pub(super) fn set_telemetry_period(&mut self, ticks: u16) {
        self.cfg.telemetry_period = ticks;
    }

    /// Sets the command watchdog's timeout (checked by the caller).
    pub(super) fn set_watchdog(&mut self, ms: u16) {
        self.cfg.watchdog_ms = ms;
    }

    /// Each joint's limits as a trajectory's (the guard's: reduced on joints not ready),
    /// velocity and acceleration scaled.
    pub(super) fn axis_limits(&self, scale: &MotionScale) -> [AxisLimits<f32>; N] {
        self.guard.map(|l| AxisLimits {
            velocity: l.velocity * scale.speed,
            acceleration: l.acceleration * scale.accel,
            ..AxisLimits::from(&l)
        })
    }

    /// The first joint whose uploaded limits are not allowed: infinite position limits
    /// on a prismatic joint, limits below the floors, or any limit wider than the
    /// firmware's hard limit.
    pub(super) fn check_against_hard(&self, chain: &Chain<f32, N>) -> Result<(), ModelError> {
        for (i, ((l, h), k)) in chain
            .limits()
            .iter()
            .zip(self.hard.iter())
            .zip(chain.kinds())
            .enumerate()
        {
            let joint = index_u8(i);
            check_floors(l, *k, joint)?;
            let wider = l.lower < h.lower
                || l.upper > h.upper
                || l.velocity > h.velocity
                || l.acceleration > h.acceleration
                || l.jerk > h.jerk;
            if wider {
                return Err(ModelError::WiderThanHardLimits { joint });
            }
        }
        Ok(())
    }

    /// Installs an uploaded chain (checked by [`ArmModel::check_against_hard`]): the
    /// inertias given for the old one no longer apply and are cleared.
    pub(super) fn set_chain(&mut self, chain: Chain<f32, N>) {
        self.chain = chain;
        self.dynamics = None;
        self.gravity = None;
        self.update_guard();
    }

    /// The active dynamic model, when the links' inertias are set.
    pub(super) fn dynamics(&self) -> Option<&DynamicChain<f32, N>> {
        self.dynamics.as_ref()
    }

    /// Installs (or, with `None`, clears) the links' inertias, and `g(q)` at `q`.
    pub(super) fn set_dynamics(&mut self, d: Option<DynamicChain<f32, N>>, q: &Joints<f32, N>) {
        self.dynamics = d;
        self.update_gravity(q);
    }

    /// `g(q)` of the last [`ArmModel::update_gravity`].
    pub(super) fn gravity(&self) -> Option<&Joints<f32, N>> {
        self.gravity.as_ref()
    }

    /// `g(q)` at `q`, kept for telemetry (`None` without inertias or for a non-finite
    /// result).
    #[inline(never)]
    pub(super) fn update_gravity(&mut self, q: &Joints<f32, N>) {
        self.gravity = self.dynamics.as_ref().and_then(|d| {
            let g = d.gravity_torques(q);
            all_finite(g.as_slice()).then_some(g)
        });
    }

    /// The torque feed-forward `RNEA(q, q̇_cmd, q̈_cmd)` of the commanded state `cmd`
    /// (it includes `g(q)`); zeros without inertias or for a non-finite result.
    #[inline(never)]
    pub(super) fn feed_forward(&self, q: &Joints<f32, N>, cmd: &[AxisState<f32>; N]) -> [f32; N] {
        let Some(d) = &self.dynamics else {
            return [0.0; N];
        };
        let qd = Joints::<f32, N>::from_fn(|i, _| cmd.get(i).map_or(0.0, |c| c.velocity));
        let qdd = Joints::<f32, N>::from_fn(|i, _| cmd.get(i).map_or(0.0, |c| c.acceleration));
        let tau = d.inverse_dynamics(q, &qd, &qdd, None);
        if all_finite(tau.as_slice()) {
            tau.into()
        } else {
            [0.0; N]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use chasles_wire::Model;

    fn model() -> ArmModel<6> {
        let chain = crate::model::ur5().unwrap();
        ArmModel::try_new(chain, Config::default()).unwrap()
    }

    #[test]
    fn the_law_settings_follow_the_gains() {
        let mut m = model();
        let mut g = m.gains();
        g.joint = 7.5;
        g.damping = 0.2;
        g.sigma_threshold = 0.3;
        m.set_gains(g);
        assert_eq!(m.config().gains, g);
        assert_eq!(m.joint_config().gain, 7.5);
        assert_eq!(m.dls().max_damping, 0.2);
        assert_eq!(m.dls().sigma_threshold, 0.3);
        assert_eq!(m.jog_config().limits.lookahead, m.dt());
        assert_eq!(m.joint_config().limits.lookahead, m.dt());
    }

    #[test]
    fn milliseconds_round_up_to_ticks() {
        let cfg = Config {
            tick_hz: 300,
            ..Config::default()
        };
        let m = ArmModel::try_new(crate::model::ur5().unwrap(), cfg).unwrap();
        assert_eq!(m.ms_to_ticks(10), 3);
        assert_eq!(m.ms_to_ticks(11), 4);
        assert_eq!(m.ms_to_ticks_u32(u32::MAX), u32::MAX.div_ceil(1000));
    }

    #[test]
    fn a_zero_tick_rate_is_refused() {
        let cfg = Config {
            tick_hz: 0,
            ..Config::default()
        };
        let r = ArmModel::try_new(crate::model::ur5().unwrap(), cfg);
        assert_eq!(r.err(), Some(ConfigError::TickRate));
    }

    #[test]
    fn an_upload_may_narrow_the_hard_limits_never_widen_them() {
        let m = model();
        let mut wire = Model::from_chain(m.chain());
        wire.limits[2].velocity *= 0.5;
        let narrow = wire.to_chain::<f32, 6>().unwrap();
        assert_eq!(m.check_against_hard(&narrow), Ok(()));
        wire.limits[2].velocity *= 4.0;
        let wide = wire.to_chain::<f32, 6>().unwrap();
        assert_eq!(
            m.check_against_hard(&wide),
            Err(ModelError::WiderThanHardLimits { joint: 2 })
        );
    }

    #[test]
    fn a_new_chain_clears_the_inertias() {
        let mut m = model();
        let chain = *m.chain();
        let link =
            chasles_core::LinkInertia::point_mass(2.0, chasles_core::Vec3::new(0.1, 0.0, 0.1))
                .unwrap();
        let d = DynamicChain::from_base_inertias(chain, &[link; 6]).unwrap();
        let q = Joints::from(crate::model::READY);
        m.set_dynamics(Some(d), &q);
        assert!(m.dynamics().is_some());
        assert!(m.gravity().is_some_and(|g| g.amax() > 0.0));
        let zero = [AxisState::at_rest(0.0); 6];
        assert!(m.feed_forward(&q, &zero).iter().any(|t| *t != 0.0));
        m.set_chain(chain);
        assert!(m.dynamics().is_none() && m.gravity().is_none());
        assert_eq!(m.feed_forward(&q, &zero), [0.0; 6]);
    }
}
