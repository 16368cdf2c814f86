//! Accuracy probe for the closed-form IK: over random configurations of several arms
//! (UR5, UR5 with base and tool transforms, PUMA-560, reversed UR5), the worst pose
//! error of an exact solution, how many exceed 1e-12 / 1e-10 / 1e-9, how many targets
//! lost their generating configuration, and the same next to the wrist singularity
//! (θ₅ within 1e-3 of 0). `ik_accuracy [n]`.
use chasles_bench::{configs, ur5};
use chasles_core::ik::AnalyticIk;
use chasles_core::{robots, wrap_angle, Chain, Joints, Pose, Twist};

fn puma() -> Chain<f64, 6> {
    robots::puma560().expect("PUMA table is valid")
}

fn rebase(c: &Chain<f64, 6>, b: &Pose<f64>, tool: &Pose<f64>) -> Chain<f64, 6> {
    let s = c.space_screws().map(|x| b.act(&x));
    Chain::new(s, b.compose(c.home()).compose(tool)).expect("valid")
}

fn reversed(c: &Chain<f64, 6>) -> Chain<f64, 6> {
    let gi = c.home().inverse();
    let s = c.space_screws();
    let r: [Twist<f64>; 6] = core::array::from_fn(|i| -gi.act(&s[5 - i]));
    Chain::new(r, gi).expect("valid")
}

fn probe(name: &str, c: &Chain<f64, 6>, qs: &[Joints<f64, 6>]) {
    let ik = AnalyticIk::new(c).expect("closed form");
    let (mut worst, mut over12, mut over10, mut over9, mut missing, mut n) =
        (0.0f64, 0, 0, 0, 0, 0);
    for q in qs {
        let g = c.fk(q);
        let sols = ik.solve(&g).expect("finite");
        for s in sols.exact() {
            let e = c.fk(s).max_abs_diff(&g);
            worst = worst.max(e);
            over12 += usize::from(e > 1e-12);
            over10 += usize::from(e > 1e-10);
            over9 += usize::from(e > 1e-9);
            n += 1;
        }
        let found = sols.as_slice().iter().any(|s| {
            s.iter()
                .zip(q.iter())
                .all(|(a, b)| wrap_angle(a - b).abs() < 1e-6)
        });
        missing += usize::from(!found);
    }
    println!(
        "{name:<28} {} targets, {n} exact solutions: worst {worst:.2e}, >1e-12 {over12}, \
         >1e-10 {over10}, >1e-9 {over9}, generating config missing {missing}",
        qs.len()
    );
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20_000);
    let qs: Vec<Joints<f64, 6>> = configs(n)
        .iter()
        .map(|q| Joints::from_column_slice(q))
        .collect();
    // Next to the wrist singularity: θ₅ in ±1e-3 (log-uniform down to 1e-9).
    let near: Vec<Joints<f64, 6>> = qs
        .iter()
        .enumerate()
        .map(|(i, q)| {
            let mut q = *q;
            let m = 10f64.powf(-3.0 - 6.0 * (i as f64 / n as f64));
            q[4] = if i % 2 == 0 { m } else { -m };
            q
        })
        .collect();
    let u = ur5::<f64>();
    if std::env::args().nth(2).as_deref() == Some("sweep") {
        // Worst error of an exact solution per decade of |θ₅|.
        for (name, c) in [("ur5", u), ("puma", puma())] {
            let ik = AnalyticIk::new(&c).expect("closed form");
            for k in 1..=12 {
                let mut worst = 0.0f64;
                for (i, q) in qs.iter().take(2000).enumerate() {
                    let mut q = *q;
                    let m = 10f64.powf(-f64::from(k) - (i as f64) / 2000.0);
                    q[4] = if i % 2 == 0 { m } else { -m };
                    let g = c.fk(&q);
                    for s in ik.solve(&g).expect("finite").exact() {
                        worst = worst.max(c.fk(s).max_abs_diff(&g));
                    }
                }
                println!("{name} |θ5| in [1e-{}, 1e-{k}]: worst {worst:.2e}", k + 1);
            }
        }
        return;
    }
    let ub = rebase(
        &u,
        &Pose::from_xyz_rpy([1.0, 2.0, 0.5], [3.0, 0.2, 1.0]),
        &Pose::from_xyz_rpy([0.0, 0.05, 0.2], [0.4, 0.0, -0.3]),
    );
    let p = puma();
    for (name, c) in [
        ("ur5", &u),
        ("ur5 base+tool", &ub),
        ("ur5 reversed", &reversed(&u)),
        ("puma", &p),
        ("puma reversed", &reversed(&p)),
    ] {
        probe(name, c, &qs);
        probe(&format!("{name}, |θ5| < 1e-3"), c, &near);
    }
}
