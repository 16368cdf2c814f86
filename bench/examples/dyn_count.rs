//! Instruction-count probe for valgrind/callgrind of the dynamics of the bundled UR5:
//! `dyn_count <rnea|gravity|mass|coriolis|forward|fk> <iterations>`; the count per call
//! is the difference of two runs divided by the difference of their iterations.
use std::hint::black_box;
use std::path::Path;

use chasles_bench::configs;
use chasles_core::{DynamicChain, Joints, LinkInertia, Pose};
use chasles_host::{urdf, AnyChain};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map_or("rnea", String::as_str);
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../host/data/ur5.urdf");
    let d = urdf::load_dynamics(&path, "base_link", "tool0").expect("bundled UR5 loads");
    let AnyChain::C6(chain) = d.arm.chain else {
        panic!("the UR5 has 6 joints")
    };
    let frames: [Pose<f64>; 6] = core::array::from_fn(|i| d.frames[i]);
    let bodies: [LinkInertia<f64>; 6] = core::array::from_fn(|i| d.bodies[i]);
    let m = DynamicChain::new(chain, &frames, &bodies).expect("valid UR5 inertias");
    let qs: Vec<Joints<f64, 6>> = configs(64)
        .iter()
        .map(|q| Joints::from_column_slice(q))
        .collect();
    let mut acc = 0.0;
    for i in 0..n {
        let q = black_box(&qs[i % 64]);
        let qd = black_box(&qs[(i + 7) % 64]);
        let qdd = black_box(&qs[(i + 13) % 64]);
        acc += match what {
            "rnea" => m.inverse_dynamics(q, qd, qdd, None)[0],
            "gravity" => m.gravity_torques(q)[0],
            "mass" => m.mass_matrix(q)[(0, 0)],
            "coriolis" => m.coriolis(q, qd)[0],
            "forward" => m.forward_dynamics(q, qd, qdd, None).map_or(0.0, |a| a[0]),
            "fk" => m.chain().fk(q).translation.x,
            _ => 0.0,
        };
    }
    println!("{acc}");
}
