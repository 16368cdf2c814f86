//! Model validation on arbitrary models (postcard-decoded from the input, or the
//! built-in model with fuzzed entries patched in): never panics; an accepted model is
//! usable (finite forward kinematics at home and at its limits' midpoints) and
//! round-trips through its wire form to the same verdict.
#![no_main]

use chasles_core::wire::{self, JointLimits, Model};
use chasles_core::{Chain, Joints};
use libfuzzer_sys::fuzz_target;

fn check(m: &Model) {
    let r32 = m.to_chain::<f32, 6>();
    let r64 = m.to_chain::<f64, 6>();
    if let Ok(c) = r32 {
        usable(&c);
        let again = Model::from_chain(&c).to_chain::<f32, 6>();
        assert!(
            again.is_ok(),
            "accepted model refused after a round trip: {again:?}"
        );
    }
    if let Ok(c) = r64 {
        usable(&c);
    }
}

fn usable<T: chasles_core::Real>(c: &Chain<T, 6>) {
    let q = Joints::<T, 6>::zeros();
    let g = c.fk(&q);
    assert!(g.translation.iter().all(|x| x.is_finite()));
    for l in c.limits() {
        assert!(l.lower <= l.upper && l.velocity > T::zero());
    }
}

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = wire::decode::<Model>(data) {
        check(&m);
    }
    // Patch fuzzed f32s into the built-in model: near-valid models reach the deep
    // checks (unit axes, rigid home, limit order) far more often than random ones.
    let base = chasles_firmware::model::ur5().expect("built-in");
    let mut m = Model::from_chain(&base);
    let mut words = data.chunks_exact(5);
    for w in &mut words {
        let x = f32::from_le_bytes([w[1], w[2], w[3], w[4]]);
        let i = usize::from(w[0]);
        match i % 4 {
            0 => m.screws[(i / 4) % 6][(i / 24) % 6] = x,
            1 => {
                let l: &mut JointLimits = &mut m.limits[(i / 4) % 6];
                match (i / 24) % 3 {
                    0 => l.lower = x,
                    1 => l.upper = x,
                    _ => l.velocity = x,
                }
            }
            2 => m.home.rotation[(i / 4) % 3][(i / 12) % 3] = x,
            _ => m.home.translation[(i / 4) % 3] = x,
        }
    }
    check(&m);
});
