//! Numeric IK on 6-DoF and 7-DoF chains: success rate from nearby seeds, joint limits,
//! unreachable targets, restarts, f32.

use chasles_core::ik::{solve_numeric, IkError, NumericConfig};
use chasles_core::{chain_from_dh, Chain, DhConvention, DhRow, Joints, Limits, Pose, Real, Vec3};

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn joints<const N: usize>(&mut self, a: f64) -> Joints<f64, N> {
        Joints::from_fn(|_, _| (2.0 * self.next() - 1.0) * a)
    }
}

const H: f64 = core::f64::consts::FRAC_PI_2;

fn ur5<T: Real>(lim: Limits<T>) -> Chain<T, 6> {
    let a = [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0];
    let d = [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823];
    let al = [H, 0.0, 0.0, H, -H, 0.0];
    let rows: [DhRow<T>; 6] = core::array::from_fn(|i| {
        DhRow::revolute(
            T::of_f64(a[i]),
            T::of_f64(al[i]),
            T::of_f64(d[i]),
            T::zero(),
        )
    });
    chain_from_dh(&rows, DhConvention::Standard, &Pose::identity(), [lim; 6]).unwrap()
}

/// A 7-DoF redundant arm (Panda-like modified DH).
fn arm7(lim: [Limits<f64>; 7]) -> Chain<f64, 7> {
    let a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088];
    let al = [0.0, -H, H, H, -H, H, H];
    let d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0];
    let rows: [DhRow<f64>; 7] = core::array::from_fn(|i| DhRow::revolute(a[i], al[i], d[i], 0.0));
    let tool = Pose::from_translation(Vec3::new(0.0, 0.0, 0.107));
    chain_from_dh(&rows, DhConvention::Modified, &tool, lim).unwrap()
}

fn success_rate<const N: usize>(c: &Chain<f64, N>, n: usize, seed: u64) -> f64 {
    let mut rng = Rng(seed);
    let mut cfg = NumericConfig::default();
    cfg.position_tolerance = 1e-6;
    cfg.orientation_tolerance = 1e-6;
    let mut ok = 0;
    for _ in 0..n {
        let q = rng.joints::<N>(3.0);
        let g = c.fk(&q);
        let seed = q + rng.joints::<N>(0.3);
        let r = solve_numeric(c, &g, &[seed], &cfg).unwrap();
        assert!(r.q.iter().all(|x| x.is_finite()));
        assert!(r.iterations <= u32::from(cfg.max_iterations));
        if r.converged {
            let p = c.fk(&r.q);
            assert!(r.position_error <= 1e-6 && r.orientation_error <= 1e-6);
            assert!((p.translation - g.translation).norm() < 1e-6);
            ok += 1;
        }
    }
    ok as f64 / n as f64
}

#[test]
fn six_dof_success_rate() {
    let rate = success_rate(&ur5::<f64>(Limits::unlimited()), 10_000, 1);
    assert!(rate >= 0.995, "success rate {rate}");
}

#[test]
fn seven_dof_success_rate() {
    let rate = success_rate(&arm7([Limits::unlimited(); 7]), 10_000, 2);
    assert!(rate >= 0.995, "success rate {rate}");
}

#[test]
fn joint_limits_are_respected() {
    let mut lim = [Limits::<f64>::unlimited(); 7];
    for (i, l) in lim.iter_mut().enumerate() {
        l.lower = -1.5 - 0.1 * i as f64;
        l.upper = 1.2 + 0.1 * i as f64;
    }
    let c = arm7(lim);
    let mut rng = Rng(3);
    let mut cfg = NumericConfig::default();
    cfg.restarts = 3;
    let mut conv = 0;
    for _ in 0..2000 {
        let q = Joints::<f64, 7>::from_fn(|i, _| {
            lim[i].lower + (lim[i].upper - lim[i].lower) * rng.next()
        });
        let g = c.fk(&q);
        let seed = q + rng.joints::<7>(0.3);
        let r = solve_numeric(&c, &g, &[seed], &cfg).unwrap();
        for (x, l) in r.q.iter().zip(lim.iter()) {
            assert!(l.contains(*x), "{x} outside [{}, {}]", l.lower, l.upper);
        }
        conv += usize::from(r.converged);
    }
    assert!(conv >= 1900, "{conv}/2000");
}

#[test]
fn unreachable_target_stops_within_the_bound() {
    let c = ur5::<f64>(Limits::unlimited());
    let mut cfg = NumericConfig::default();
    cfg.max_iterations = 50;
    cfg.restarts = 2;
    let g = Pose::from_translation(Vec3::new(3.0, 0.0, 0.0));
    let r = solve_numeric(&c, &g, &[Joints::zeros()], &cfg).unwrap();
    assert!(!r.converged);
    assert!(r.iterations <= 3 * 50);
    assert!(r.position_error > 1.9 && r.position_error.is_finite());
    assert!(r.q.iter().all(|x| x.is_finite()));
    // Non-finite inputs.
    let mut bad = g;
    bad.translation.y = f64::NAN;
    assert_eq!(
        solve_numeric(&c, &bad, &[], &cfg),
        Err(IkError::NonFiniteTarget)
    );
    let mut s = Joints::<f64, 6>::zeros();
    s[2] = f64::INFINITY;
    assert_eq!(
        solve_numeric(&c, &g, &[s], &cfg),
        Err(IkError::NonFiniteSeed)
    );
    cfg.max_step = 0.0;
    assert_eq!(
        solve_numeric(&c, &g, &[], &cfg),
        Err(IkError::InvalidConfig)
    );
}

#[test]
fn restarts_find_far_solutions() {
    let c = ur5::<f64>(Limits::unlimited());
    let mut rng = Rng(4);
    let mut cfg = NumericConfig::default();
    cfg.restarts = 20;
    let mut ok = 0;
    for _ in 0..200 {
        let g = c.fk(&rng.joints::<6>(3.0));
        let r = solve_numeric(&c, &g, &[], &cfg).unwrap();
        ok += usize::from(r.converged);
    }
    assert!(ok >= 195, "{ok}/200");
}

#[test]
fn f32_solver() {
    let c = ur5::<f64>(Limits::unlimited()).cast::<f32>();
    let mut rng = Rng(5);
    let mut cfg = NumericConfig::<f32>::default();
    cfg.position_tolerance = 1e-4;
    cfg.orientation_tolerance = 1e-4;
    let mut ok = 0;
    for _ in 0..1000 {
        let q = rng.joints::<6>(3.0);
        let g = c.fk(&q.cast());
        let seed = (q + rng.joints::<6>(0.3)).cast::<f32>();
        let r = solve_numeric(&c, &g, &[seed], &cfg).unwrap();
        assert!(r.q.iter().all(|x| x.is_finite()));
        ok += usize::from(r.converged);
    }
    assert!(ok >= 980, "{ok}/1000");
}
