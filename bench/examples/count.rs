//! Instruction-count probe for valgrind/callgrind: `count <what> <iterations>`.
use std::hint::black_box;

use chasles_bench::{configs, k_ur5, ur5};
use chasles_core::{Joints, Manipulability};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map_or("kin", String::as_str);
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let c = ur5::<f64>();
    let qs: Vec<Joints<f64, 6>> = configs(64)
        .iter()
        .map(|q| Joints::from_column_slice(q))
        .collect();
    let kc = k_ur5();
    let raw = configs(64);
    let mut acc = 0.0;
    for i in 0..n {
        let q = black_box(&qs[i % 64]);
        acc += match what {
            // The whole result is kept (black_box), so no part of the pass is dropped.
            "fk" => black_box(c.fk(q)).translation.x,
            "kin" => black_box(c.kinematics(q)).jacobian_body[(0, 0)],
            "manip" => Manipulability::of(&c.jacobian_space(q)).sigma_min,
            // The peer, same arm (from the same URDF), same configurations.
            "kfk" => {
                kc.set_joint_positions_unchecked(black_box(&raw[i % 64]));
                black_box(kc.end_transform()).translation.vector.x
            }
            "kkin" => {
                kc.set_joint_positions_unchecked(black_box(&raw[i % 64]));
                kc.update_transforms();
                black_box(k::jacobian(&kc))[(0, 0)]
            }
            _ => 0.0,
        };
    }
    println!("{acc}");
}
