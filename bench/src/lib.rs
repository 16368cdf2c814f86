//! Shared arms for the benchmarks: the UR5 as a DH table, for chasles and for peers.

use chasles_core::{chain_from_dh, Chain, DhConvention, DhRow, Limits, Pose, Real};
use k::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// UR5 standard DH parameters `(a, α, d)`, θ offsets zero.
pub const UR5_DH: [(f64, f64, f64); 6] = [
    (0.0, core::f64::consts::FRAC_PI_2, 0.089159),
    (-0.425, 0.0, 0.0),
    (-0.39225, 0.0, 0.0),
    (0.0, core::f64::consts::FRAC_PI_2, 0.10915),
    (0.0, -core::f64::consts::FRAC_PI_2, 0.09465),
    (0.0, 0.0, 0.0823),
];

/// The UR5 as a chasles chain.
#[must_use]
pub fn ur5<T: Real>() -> Chain<T, 6> {
    let rows = UR5_DH.map(|(a, alpha, d)| {
        DhRow::revolute(T::of_f64(a), T::of_f64(alpha), T::of_f64(d), T::zero())
    });
    match chain_from_dh(
        &rows,
        DhConvention::Standard,
        &Pose::identity(),
        [Limits::unlimited(); 6],
    ) {
        Ok(c) => c,
        Err(e) => panic!("UR5 table is valid: {e}"),
    }
}

/// Deterministic pseudo-random configurations in [−π, π]⁶.
#[must_use]
pub fn configs(n: usize) -> Vec<[f64; 6]> {
    let mut s: u64 = 0x2545_F491_4F6C_DD1D;
    (0..n)
        .map(|_| {
            core::array::from_fn(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 * core::f64::consts::PI
                    - core::f64::consts::PI
            })
        })
        .collect()
}

/// The UR5 in `k`: each node carries the previous DH row's fixed part as its origin and
/// a rotation about its z axis; a fixed end node carries the last row's fixed part.
pub fn k_ur5() -> k::SerialChain<f64> {
    let fixed = |(a, alpha, d): (f64, f64, f64)| {
        // Tz(d) Tx(a) Rx(α) (θ offsets are zero).
        Isometry3::from_parts(
            Translation3::new(a, 0.0, d),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha),
        )
    };
    let mut nodes = Vec::new();
    for i in 0..6 {
        let origin = if i == 0 {
            Isometry3::identity()
        } else {
            fixed(UR5_DH[i - 1])
        };
        nodes.push(
            k::NodeBuilder::new()
                .name(&format!("j{i}"))
                .origin(origin)
                .joint_type(k::JointType::Rotational {
                    axis: Vector3::z_axis(),
                })
                .into_node(),
        );
    }
    nodes.push(
        k::NodeBuilder::new()
            .name("tool")
            .origin(fixed(UR5_DH[5]))
            .joint_type(k::JointType::Fixed)
            .into_node(),
    );
    for w in nodes.windows(2) {
        w[1].set_parent(&w[0]);
    }
    k::SerialChain::new_unchecked(k::Chain::from_nodes(nodes))
}
