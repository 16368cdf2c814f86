//! Instruction-count probe for valgrind/callgrind of the dynamics of the bundled UR5:
//! `dyn_count <rnea|gravity|mass|coriolis|forward|fk> <iterations>`; the count per call
//! is the difference of two runs divided by the difference of their iterations.
use std::hint::black_box;

use chasles_bench::{configs, ur5_dynamics};
use chasles_core::Joints;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map_or("rnea", String::as_str);
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let m = ur5_dynamics();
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
            "coriolis" => m.coriolis_torques(q, qd)[0],
            "forward" => m.forward_dynamics(q, qd, qdd, None).map_or(0.0, |a| a[0]),
            "fk" => m.chain().fk(q).translation.x,
            _ => 0.0,
        };
    }
    println!("{acc}");
}
