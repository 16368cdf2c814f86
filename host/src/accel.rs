//! The closed-form IK compiled a second time for AVX2 and FMA, chosen at run time.
//!
//! The `chasles` binary is built for baseline x86-64 and runs anywhere; on a CPU with
//! AVX2 and FMA, [`solve_analytic`] runs a copy of [`AnalyticIk::solve`] compiled for
//! them: three-operand instructions (no register copies) and four-lane `atan2`
//! batches. The arithmetic is the same operations in the same order (Rust does not
//! contract `a·b + c` into an FMA, and every operation is IEEE-rounded either way), so
//! both copies give the same bits; the tests below check it. Measured in
//! `cargo bench -p chasles-bench --bench ik` (`chasles_f64_dispatch`).
//!
//! The only `unsafe` of the host crate: calling the AVX2 copy is sound exactly when
//! the CPU has those features, which is checked right before.

use chasles_core::ik::{AnalyticIk, AnalyticSolutions};
use chasles_core::{IkError, Pose};

/// [`AnalyticIk::solve`], through its AVX2 + FMA copy where the CPU has them.
///
/// # Errors
/// As [`AnalyticIk::solve`].
pub fn solve_analytic(
    ik: &AnalyticIk<f64>,
    target: &Pose<f64>,
) -> Result<AnalyticSolutions<f64>, IkError> {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: `solve_avx2_fma` needs AVX2 and FMA, and the CPU has both (checked
        // just above by `has_avx2_fma`).
        #[allow(unsafe_code)]
        return unsafe { solve_avx2_fma(ik, target) };
    }
    ik.solve(target)
}

/// Whether this CPU runs [`solve_analytic`]'s AVX2 + FMA copy (the detection is
/// cached by `std`).
#[must_use]
pub fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`AnalyticIk::solve`] (inlined here) compiled with AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn solve_avx2_fma(
    ik: &AnalyticIk<f64>,
    target: &Pose<f64>,
) -> Result<AnalyticSolutions<f64>, IkError> {
    ik.solve(target)
}

#[cfg(test)]
mod tests {
    use super::{has_avx2_fma, solve_analytic};
    use chasles_core::ik::AnalyticIk;
    use chasles_core::{robots, Chain, Joints, Pose};

    /// Configurations spread over (−π, π]⁶ by a fixed irrational sequence, plus the
    /// singular ones (θ₅ = 0, θ₃ = 0, home).
    fn configs() -> Vec<Joints<f64, 6>> {
        let mut qs: Vec<Joints<f64, 6>> = (1..=400)
            .map(|k| {
                Joints::from_fn(|i, _| {
                    let x = f64::from(k) * (0.618_033_988_749_895 + 0.1 * i as f64);
                    (x.fract() * 2.0 - 1.0) * std::f64::consts::PI
                })
            })
            .collect();
        let mut singular = qs[0];
        singular[4] = 0.0;
        qs.push(singular);
        singular[2] = 0.0;
        qs.push(singular);
        qs.push(Joints::zeros());
        qs
    }

    /// The dispatched solver gives the portable solver's bits, on each family and on a
    /// chain solved in reversed order.
    #[test]
    fn the_avx2_copy_gives_the_portable_bits() {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/data/ur5.urdf");
        let loaded = crate::urdf::load_chain(std::path::Path::new(urdf), "base_link", "tool0")
            .expect("the UR5 URDF loads");
        let crate::AnyChain::C6(ur5_urdf) = loaded.chain else {
            panic!("the UR5 has 6 joints");
        };
        let mut chains: Vec<Chain<f64, 6>> = vec![
            ur5_urdf,
            robots::ur5().expect("UR5"),
            robots::puma560().expect("PUMA-560"),
        ];
        // The PUMA seen from its tool: the spherical wrist at the base (reversed order).
        let p = robots::puma560::<f64>().expect("PUMA-560");
        let gi = p.home().inverse();
        let s = p.space_screws();
        let rev = core::array::from_fn(|i| -gi.act(&s[5 - i]));
        chains.push(Chain::new(rev, gi).expect("reversed PUMA"));
        println!("accel: AVX2 + FMA on this CPU: {}", has_avx2_fma());
        let mut compared = 0;
        for c in &chains {
            let ik = AnalyticIk::new(c).expect("closed form");
            for q in configs() {
                let g: Pose<f64> = c.fk(&q);
                let (a, b) = (solve_analytic(&ik, &g), ik.solve(&g));
                assert_eq!(a, b, "{q:?}");
                let a = a.expect("finite target");
                for (x, y) in a.as_slice().iter().zip(b.expect("finite").as_slice()) {
                    for (u, v) in x.iter().zip(y.iter()) {
                        assert_eq!(u.to_bits(), v.to_bits(), "{q:?}");
                    }
                }
                compared += a.len();
            }
        }
        assert!(compared > 10_000, "{compared}");
    }
}
