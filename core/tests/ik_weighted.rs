//! Weighted, position-only and tool-axis IK on random 4- and 5-joint chains: every
//! reachable target (the forward kinematics of a random configuration within the
//! limits) converges; properties of the weighted goal.

use chasles_core::ik::{solve_weighted, IkGoal, NumericConfig};
use chasles_core::{ChainBuilder, JointKind, JointLimits, Joints, Pose};
use proptest::prelude::*;

mod common;
use common::Rng;

/// A random revolute chain (an arm: links 0.05–0.4 m, random joint axes, limits of
/// 1.5–3 rad either side of zero, a random tool offset).
fn random_chain<const N: usize>(rng: &mut Rng) -> chasles_core::Chain<f64, N> {
    let mut b = ChainBuilder::<f64, N>::new();
    for _ in 0..N {
        let lim = JointLimits::new(-rng.range(1.5, 3.0), rng.range(1.5, 3.0), 3.0);
        b.joint(JointKind::Revolute, &rng.unit_vec3(), lim);
        let link = rng.unit_vec3() * rng.range(0.05, 0.4);
        let rpy = [rng.symmetric(3.0), rng.symmetric(1.5), rng.symmetric(3.0)];
        b.fixed(&Pose::from_xyz_rpy(link.into(), rpy));
    }
    b.build().expect("a valid random chain")
}

fn within_limits<const N: usize>(c: &chasles_core::Chain<f64, N>, rng: &mut Rng) -> Joints<f64, N> {
    Joints::from_fn(|i, _| {
        let l = c.limits()[i];
        rng.range(l.lower, l.upper)
    })
}

fn config() -> NumericConfig<f64> {
    let mut cfg = NumericConfig::default();
    cfg.restarts = 49;
    cfg
}

/// Position-only and approach-axis IK for `cases` random reachable targets on each
/// of `chains` random chains: the count that converged (each checked by FK).
fn converged<const N: usize>(chains: usize, cases: usize, seed: u64) -> (usize, usize) {
    let mut rng = Rng(seed);
    let cfg = config();
    let (mut ok, mut total) = (0, 0);
    for _ in 0..chains {
        let c = random_chain::<N>(&mut rng);
        for _ in 0..cases {
            let q = within_limits(&c, &mut rng);
            let g = c.fk(&q);
            // A random tool-frame axis, pointing where it points at q.
            let tool = rng.unit_vec3();
            let dir = g.rotation * tool;
            let goals = [
                IkGoal::position(g.translation),
                IkGoal::Axis {
                    position: g.translation,
                    tool_axis: tool,
                    direction: dir,
                },
            ];
            for goal in &goals {
                total += 1;
                let s = solve_weighted(&c, goal, &[], &cfg).unwrap();
                let h = c.fk(&s.q);
                for (x, l) in s.q.iter().zip(c.limits()) {
                    assert!(l.contains(*x), "{} outside the limits", s.q);
                }
                if s.converged {
                    assert!((h.translation - g.translation).norm() <= 1e-9);
                    if let IkGoal::Axis { .. } = goal {
                        assert!((h.rotation * tool - dir).norm() <= 2e-9);
                    }
                    ok += 1;
                } else {
                    eprintln!("not converged: q {q} goal {goal:?} -> {s:?}");
                }
            }
        }
    }
    (ok, total)
}

#[test]
fn every_reachable_target_converges_on_random_four_joint_chains() {
    let (ok, total) = converged::<4>(40, 25, 41);
    assert_eq!(ok, total, "{ok} of {total} converged");
}

#[test]
fn every_reachable_target_converges_on_random_five_joint_chains() {
    let (ok, total) = converged::<5>(40, 25, 51);
    assert_eq!(ok, total, "{ok} of {total} converged");
}

#[test]
fn full_weights_solve_the_full_pose() {
    let mut rng = Rng(61);
    for _ in 0..20 {
        let c = random_chain::<6>(&mut rng);
        let q = within_limits(&c, &mut rng);
        let g = c.fk(&q);
        let goal = IkGoal::weighted(g, [1.0, 1.0, 1.0, 0.5, 0.5, 0.5]);
        let s = solve_weighted(&c, &goal, &[], &config()).unwrap();
        assert!(s.converged, "{s:?}");
        let (p, o) = c.fk(&s.q).error_to(&g);
        assert!(p <= 1e-9 && o <= 1e-9, "{p} {o}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// At the forward kinematics of the seed the residual is zero: the solve ends at
    /// once, at the seed, whatever the weights.
    #[test]
    fn the_residual_is_zero_at_fk_of_the_seed(
        seed in any::<u64>(),
        w in prop::array::uniform6(0.0..3.0f64),
    ) {
        prop_assume!(w.iter().any(|x| *x > 0.0));
        let mut rng = Rng(seed | 1);
        let c = random_chain::<5>(&mut rng);
        let q = within_limits(&c, &mut rng);
        let g = c.fk(&q);
        let s = solve_weighted(&c, &IkGoal::weighted(g, w), &[q], &config()).unwrap();
        prop_assert!(s.converged);
        prop_assert_eq!(s.iterations, 0);
        prop_assert!((s.q - q).amax() < 1e-12);
    }

    /// An axis weighted 0 is ignored: moving the target along it (or rotating the
    /// target when no rotation axis is weighted) leaves the seed a solution.
    #[test]
    fn a_zero_weight_ignores_its_axis(
        seed in any::<u64>(),
        axis in 0usize..3,
        shift in -0.5..0.5f64,
        turn in prop::array::uniform3(-3.0..3.0f64),
    ) {
        let mut rng = Rng(seed | 1);
        let c = random_chain::<4>(&mut rng);
        let q = within_limits(&c, &mut rng);
        let g = c.fk(&q);
        let mut w = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
        w[axis] = 0.0;
        let mut p = g.translation;
        p[axis] += shift;
        let moved = Pose::new(Pose::<f64>::from_xyz_rpy([0.0; 3], turn).rotation, p);
        let s = solve_weighted(&c, &IkGoal::weighted(moved, w), &[q], &config()).unwrap();
        prop_assert!(s.converged);
        prop_assert_eq!(s.iterations, 0);
        prop_assert!(s.position_error < 1e-12 && s.orientation_error == 0.0);
        // Weighted, the same shift is an error the solver must remove.
        w[axis] = 1.0;
        let s = solve_weighted(&c, &IkGoal::weighted(moved, w), &[q], &config()).unwrap();
        let h = c.fk(&s.q);
        if shift.abs() > 1e-6 {
            prop_assert!(s.iterations > 0);
        }
        if s.converged {
            prop_assert!((h.translation - p).norm() <= 1e-9);
        }
    }
}
