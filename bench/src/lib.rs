//! Shared arms for the benchmarks: the UR5 as a DH table, for chasles and for peers.

use chasles_core::{chain_from_dh, Chain, DhConvention, DhRow, Limits, Pose, Real};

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
