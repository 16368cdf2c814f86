//! Model validation on arbitrary models (postcard-decoded from the input, or the
//! built-in model with fuzzed entries patched in): never panics, and a model that is
//! accepted is usable everywhere inside its limits, not only at q = 0.
//!
//! Two acceptances are checked:
//! - the device's: `SetModel` on a controller built with the built-in model (the wire
//!   model's `to_chain::<f32>` plus the firmware's hard limits, ±2π here). Over the
//!   whole limit box — both corners, the centre and 16 configurations drawn inside it
//!   from the input — forward kinematics in `f32` must be finite and rigid, the space
//!   form (the fast local-frame pass) must agree with the body form
//!   `g_st(0) e^{B̂₁θ₁} ⋯ e^{B̂ₙθₙ}`, the Jacobians must be finite, and the installed
//!   model must be accepted again after its wire round trip;
//! - the core's `to_chain::<f64>` (no hard limits; infinite bounds clipped to ±1000):
//!   the same checks in `f64`, with tighter tolerances.
#![no_main]

use chasles_wire::{Command, CostUnit, WireJointLimits, Model};
use chasles_core::{Chain, Joints, Real};
use chasles_firmware::{model, Config, Controller, Identity};
use libfuzzer_sys::fuzz_target;

/// Where an infinite bound is clipped for sampling.
const CLIP: f64 = 1000.0;

/// A small deterministic generator seeded from the input (so libFuzzer can steer the
/// sampled configurations too).
struct Lcg(u64);
impl Lcg {
    fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn seed_of(data: &[u8]) -> u64 {
    data.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The sampled configurations: all-lower, all-upper, the centre, and 16 inside.
fn samples<T: Real>(c: &Chain<T, 6>, seed: u64) -> Vec<[f64; 6]> {
    let bounds: Vec<(f64, f64)> = c
        .limits()
        .iter()
        .map(|l| {
            let lo = chasles_core::scalar::cast::<T, f64>(l.lower).max(-CLIP);
            let hi = chasles_core::scalar::cast::<T, f64>(l.upper).min(CLIP);
            (lo.min(hi), hi.max(lo))
        })
        .collect();
    let mut out = vec![
        core::array::from_fn(|i| bounds[i].0),
        core::array::from_fn(|i| bounds[i].1),
        core::array::from_fn(|i| 0.5 * (bounds[i].0 + bounds[i].1)),
    ];
    let mut rng = Lcg(seed);
    for _ in 0..16 {
        out.push(core::array::from_fn(|i| {
            let (lo, hi) = bounds[i];
            lo + (hi - lo) * rng.unit()
        }));
    }
    out
}

/// The size of what FK adds up at `q`: translations grow with the screws' moments and
/// the home offset (the body screws carry both), times the joint travel, so tolerances
/// are relative to it.
fn scale<T: Real>(c: &Chain<T, 6>, q: &[f64; 6]) -> f64 {
    let f = |x: T| chasles_core::scalar::cast::<T, f64>(x).abs();
    let home = c.home().translation.iter().map(|x| f(*x)).sum::<f64>();
    let screws: f64 = c
        .space_screws()
        .iter()
        .zip(q)
        .map(|(s, qi)| (f(s[0]) + f(s[1]) + f(s[2]) + home) * (1.0 + qi.abs()))
        .sum();
    1.0 + screws + home
}

/// FK and the Jacobians over the box: finite, rigid, space form = body form.
fn usable<T: Real>(c: &Chain<T, 6>, seed: u64, eps: f64, what: &str) {
    for l in c.limits() {
        assert!(
            l.lower <= l.upper && l.velocity > T::zero(),
            "{what}: limits"
        );
    }
    for q64 in samples(c, seed) {
        let q = Joints::<T, 6>::from_fn(|i, _| chasles_core::scalar::cast::<f64, T>(q64[i]));
        let g = c.fk(&q);
        let finite = g
            .translation
            .iter()
            .chain(g.rotation.iter())
            .all(|x| x.is_finite());
        assert!(finite, "{what}: non-finite FK at q = {q64:?}: {g:?}");
        let r = g.rotation.map(chasles_core::scalar::cast::<T, f64>);
        let ortho = (r.transpose() * r - chasles_core::Mat3::<f64>::identity())
            .abs()
            .max();
        assert!(
            ortho <= 60.0 * eps,
            "{what}: FK rotation not orthonormal ({ortho:e}) at {q64:?}"
        );
        assert!(
            r.determinant() > 0.0,
            "{what}: FK rotation a reflection at {q64:?}"
        );
        let b = c.fk_body(&q);
        let d = chasles_core::scalar::cast::<T, f64>(g.max_abs_diff(&b));
        let tol = 200.0 * eps * scale(c, &q64);
        assert!(
            d <= tol,
            "{what}: space FK ≠ body FK by {d:e} (tol {tol:e}) at {q64:?}"
        );
        let k = c.kinematics(&q);
        assert!(
            k.jacobian_space
                .iter()
                .chain(k.jacobian_body.iter())
                .all(|x| x.is_finite()),
            "{what}: non-finite Jacobian at {q64:?}"
        );
        let kd = chasles_core::scalar::cast::<T, f64>(k.pose.max_abs_diff(&g));
        assert!(
            kd <= tol,
            "{what}: kinematics() pose ≠ fk() by {kd:e} at {q64:?}"
        );
    }
}

fn controller() -> Controller<6> {
    let chain = model::ur5().expect("built-in model");
    Controller::try_new(
        chain,
        Config::default(),
        Identity::new("fuzz", CostUnit::Cycles),
    )
    .expect("config")
}

fn check(m: &Model, seed: u64) {
    // The device's acceptance.
    let mut ctl = controller();
    if ctl.handle(Command::SetModel(m.clone())).is_ok() {
        let installed = *ctl.chain();
        usable(&installed, seed, f64::from(f32::EPSILON), "device (f32)");
        let again = Model::from_chain(&installed);
        let mut fresh = controller();
        let r = fresh.handle(Command::SetModel(again));
        assert!(
            r.is_ok(),
            "accepted model refused after its wire round trip: {r:?}"
        );
    }
    // The core's, in f64.
    if let Ok(c) = m.to_chain::<f64, 6>() {
        usable(&c, seed, f64::EPSILON, "core (f64)");
    }
}

fuzz_target!(|data: &[u8]| {
    let seed = seed_of(data);
    if let Ok(m) = chasles_wire::decode::<Model>(data) {
        check(&m, seed);
    }
    // Patch fuzzed f32s into the built-in model: near-valid models reach the deep
    // checks (unit axes, rigid home, limit order) far more often than random ones.
    let base = model::ur5().expect("built-in");
    let mut m = Model::from_chain(&base);
    for w in data.chunks_exact(5) {
        let x = f32::from_le_bytes([w[1], w[2], w[3], w[4]]);
        let i = usize::from(w[0]);
        match i % 4 {
            0 => m.screws[(i / 4) % 6][(i / 24) % 6] = x,
            1 => {
                let l: &mut WireJointLimits = &mut m.limits[(i / 4) % 6];
                match (i / 24) % 5 {
                    0 => l.lower = x,
                    1 => l.upper = x,
                    2 => l.velocity = x,
                    3 => l.acceleration = x,
                    _ => l.jerk = x,
                }
            }
            2 => m.home.rotation[(i / 4) % 3][(i / 12) % 3] = x,
            _ => m.home.translation[(i / 4) % 3] = x,
        }
    }
    check(&m, seed);
});
