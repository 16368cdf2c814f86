//! The 6-joint re-plan from a moving state to rest, chasles against Ruckig (the
//! official C++ library, community version, through the `ruckig` crate's bindings) on
//! the same 2,000 seeded random arm-like cases in the same run: each joint starts with
//! `|v₀| ≤ 0.8·v_max`, `|a₀| ≤ 0.8·a_max`, its target at rest, limits `v` 1–3.15,
//! `a` 5–15, `j` 50–200. Prints both mean durations (they must agree: both are
//! time-optimal and synchronised), µs per plan, and the ratio. The Ruckig figure
//! includes its Rust wrapper's copy of the input vectors into C++ (a few hundred ns,
//! measured and printed apart).

use std::hint::black_box;
use std::time::Instant;

use chasles_core::trajectory::{AxisLimits, AxisState, JointTrajectory};

const CASES: usize = 2_000;
const DOF: usize = 6;
const ROUNDS: usize = 7;

/// splitmix64: the same cases every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        #[allow(clippy::cast_precision_loss)]
        let x = ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64;
        x
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

struct Case {
    start: [AxisState<f64>; DOF],
    target: [f64; DOF],
    limits: [AxisLimits<f64>; DOF],
}

fn cases() -> Vec<Case> {
    let mut r = Rng(0x5EED);
    (0..CASES)
        .map(|_| {
            let mut c = Case {
                start: [AxisState::at_rest(0.0); DOF],
                target: [0.0; DOF],
                limits: [AxisLimits {
                    velocity: 1.0,
                    acceleration: 1.0,
                    jerk: 1.0,
                }; DOF],
            };
            for k in 0..DOF {
                let l = AxisLimits {
                    velocity: r.range(1.0, 3.15),
                    acceleration: r.range(5.0, 15.0),
                    jerk: r.range(50.0, 200.0),
                };
                c.limits[k] = l;
                c.start[k] = AxisState::new(
                    r.range(-2.5, 2.5),
                    r.range(-0.8, 0.8) * l.velocity,
                    r.range(-0.8, 0.8) * l.acceleration,
                );
                c.target[k] = r.range(-2.5, 2.5);
            }
            c
        })
        .collect()
}

/// The best of `ROUNDS` passes over every case, in µs per plan.
fn time_per_plan(mut pass: impl FnMut() -> f64) -> (f64, f64) {
    let mut best = f64::INFINITY;
    let mut sum = 0.0;
    for _ in 0..ROUNDS {
        let t0 = Instant::now();
        sum = pass();
        #[allow(clippy::cast_precision_loss)]
        let us = t0.elapsed().as_secs_f64() * 1e6 / CASES as f64;
        best = best.min(us);
    }
    (best, sum)
}

/// Every joint within 1e-9 of its limits at 1 kHz (the velocity's, or the overshoot its
/// start forces), and at its
/// target at rest at the end.
fn check_plan(t: &JointTrajectory<f64, DOF>, c: &Case) {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = (t.duration() / 1e-3).ceil() as usize;
    for k in 0..=n {
        #[allow(clippy::cast_precision_loss)]
        let s = t.sample(k as f64 * 1e-3);
        for ((x, l), s0) in s.iter().zip(&c.limits).zip(&c.start) {
            // A start whose acceleration cannot be ramped off before v_max overshoots
            // as far as it must.
            let forced =
                (s0.velocity + s0.acceleration * s0.acceleration.abs() / (2.0 * l.jerk)).abs();
            let vmax = l.velocity.max(forced);
            assert!(
                x.velocity.abs() <= vmax * (1.0 + 1e-9),
                "|v| {} > {vmax}",
                x.velocity
            );
            assert!(
                x.acceleration.abs() <= l.acceleration * (1.0 + 1e-9),
                "|a| {} > {}",
                x.acceleration,
                l.acceleration
            );
            assert!(
                x.jerk.abs() <= l.jerk * (1.0 + 1e-9),
                "|j| {} > {}",
                x.jerk,
                l.jerk
            );
        }
    }
    let end = t.sample(t.duration());
    for (x, q) in end.iter().zip(&c.target) {
        assert!(
            (x.position - q).abs() < 1e-9 && x.velocity == 0.0,
            "end {x:?} vs {q}"
        );
    }
    // Just before the end, already within rounding of the target.
    let near = t.sample(t.duration() * (1.0 - 1e-12));
    for (x, q) in near.iter().zip(&c.target) {
        assert!((x.position - q).abs() < 1e-7, "near the end {x:?} vs {q}");
    }
}

fn main() {
    let cases = cases();
    // chasles.
    let (chasles_us, chasles_sum) = time_per_plan(|| {
        let mut sum = 0.0;
        for c in &cases {
            match JointTrajectory::plan(black_box(&c.start), black_box(&c.target), &c.limits) {
                Ok(t) => sum += t.duration(),
                Err(e) => panic!("chasles plan: {e}"),
            }
        }
        sum
    });
    // Ruckig: offline calculation of the whole trajectory (phase synchronisation off,
    // time synchronisation as chasles).
    let mut otg = ruckig::Ruckig::new_direct_and_offline(DOF);
    let mut traj = ruckig::Trajectory::new_direct(DOF);
    let mut input = ruckig::InputParameter::new(DOF);
    let fill = |input: &mut ruckig::InputParameter, c: &Case| {
        input.current_position = c.start.iter().map(|s| s.position).collect();
        input.current_velocity = c.start.iter().map(|s| s.velocity).collect();
        input.current_acceleration = c.start.iter().map(|s| s.acceleration).collect();
        input.target_position = c.target.to_vec();
        input.target_velocity = vec![0.0; DOF];
        input.target_acceleration = vec![0.0; DOF];
        input.max_velocity = c.limits.iter().map(|l| l.velocity).collect();
        input.max_acceleration = c.limits.iter().map(|l| l.acceleration).collect();
        input.max_jerk = c.limits.iter().map(|l| l.jerk).collect();
    };
    let inputs: Vec<ruckig::InputParameter> = cases
        .iter()
        .map(|c| {
            let mut i = ruckig::InputParameter::new(DOF);
            fill(&mut i, c);
            i
        })
        .collect();
    let mut inputs = inputs;
    let (ruckig_us, ruckig_sum) = time_per_plan(|| {
        let mut sum = 0.0;
        for i in &mut inputs {
            let res = otg.calculate(black_box(i), &mut traj) as i32;
            assert!(res >= 0, "ruckig: result {res}");
            sum += traj.get_duration();
        }
        sum
    });
    // The wrapper's own share: the same calls on an input Ruckig rejects at once.
    fill(&mut input, &cases[0]);
    input.max_velocity = vec![-1.0; DOF];
    let (wrapper_us, _) = time_per_plan(|| {
        for _ in 0..CASES {
            black_box(otg.calculate(black_box(&mut input), &mut traj));
        }
        0.0
    });
    // The durations, case by case: equal (both time-optimal, synchronised) but where
    // a joint's blocked interval moves the common duration differently.
    let (mut worst, mut differ, mut longer, mut forced) = (0.0f64, 0usize, 0usize, 0usize);
    for (c, i) in cases.iter().zip(&mut inputs) {
        let ours = JointTrajectory::plan(&c.start, &c.target, &c.limits)
            .map(|t| t.duration())
            .unwrap_or(f64::NAN);
        otg.calculate(i, &mut traj);
        let theirs = traj.get_duration();
        let e = (ours - theirs).abs() / theirs.max(1e-9);
        worst = worst.max(e);
        if e > 1e-9 {
            // Where they differ, chasles' plan is checked: within every limit at 1 kHz
            // and at the target at rest at its end.
            if let Ok(t) = JointTrajectory::plan(&c.start, &c.target, &c.limits) {
                check_plan(&t, c);
            }
            differ += 1;
            if c.start.iter().zip(&c.limits).any(|(s, l)| {
                (s.velocity + s.acceleration * s.acceleration.abs() / (2.0 * l.jerk)).abs()
                    > l.velocity
            }) {
                forced += 1;
            }
            if ours > theirs {
                longer += 1;
            }
        }
    }
    #[allow(clippy::cast_precision_loss)]
    let n = CASES as f64;
    println!(
        "re-plan, 6 joints, moving start → rest, {CASES} seeded cases (best of {ROUNDS} passes):"
    );
    println!(
        "  chasles f64: {chasles_us:.2} µs/plan, mean duration {:.6} s",
        chasles_sum / n
    );
    println!(
        "  ruckig 0.19 (C++ via cxx): {ruckig_us:.2} µs/plan (its wrapper's input copy and \
         validation alone: {wrapper_us:.2} µs), mean duration {:.6} s",
        ruckig_sum / n
    );
    println!(
        "  durations differing by > 1e-9 (relative): {differ} of {CASES} cases \
         ({longer} longer in chasles, {forced} with a joint whose start forces a velocity \
         overshoot, which Ruckig brakes first; chasles' plans there sampled at 1 kHz: within the \
         limits, at the targets), worst {worst:.2e}"
    );
    println!(
        "  ratio ruckig/chasles: {:.2} (above 1: chasles faster)",
        ruckig_us / chasles_us
    );
}
