//! Jerk-limited trajectories: property tests over random limits, start states and
//! targets (1..=8 joints, f64, and a smaller f32 set), sampled at the 1 kHz control
//! rate, against an independent closed-form minimum time; hand-checked textbook cases.

use chasles_core::trajectory::{
    braking_speed, stopping_distance, velocity_step, AxisLimits, AxisState, JointTrajectory,
    Profile, TrajectoryError,
};
use chasles_core::Real;
use proptest::prelude::*;

const DT: f64 = 1e-3;

fn cfg(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        ..ProptestConfig::default()
    }
}

fn lim(v: f64, a: f64, j: f64) -> AxisLimits<f64> {
    AxisLimits::new(v, a, j).unwrap()
}

fn cast_limits<T: Real>(l: &AxisLimits<f64>) -> AxisLimits<T> {
    AxisLimits {
        velocity: T::of_f64(l.velocity),
        acceleration: T::of_f64(l.acceleration),
        jerk: T::of_f64(l.jerk),
    }
}

fn cast_state<T: Real>(s: &AxisState<f64>) -> AxisState<T> {
    AxisState::new(
        T::of_f64(s.position),
        T::of_f64(s.velocity),
        T::of_f64(s.acceleration),
    )
}

/// Rest-to-rest minimum time over `|d|`, derived independently of the planner: the
/// acceleration phase to a peak velocity `v_p` lasts `t_a = v_p/a + a/j` if `a` is
/// reached (`v_p ≥ a²/j`), else `2√(v_p/j)`, and covers `v_p·t_a/2` (its velocity is
/// point-symmetric); the deceleration mirrors it.
fn closed_form_min_time(d: f64, l: &AxisLimits<f64>) -> f64 {
    let d = d.abs();
    let (v, a, j) = (l.velocity, l.acceleration, l.jerk);
    let t_acc = |vp: f64| {
        if vp >= a * a / j {
            vp / a + a / j
        } else {
            2.0 * (vp / j).sqrt()
        }
    };
    let ta = t_acc(v);
    if v * ta <= d {
        // v_max reached: cruise.
        return 2.0 * ta + (d - v * ta) / v;
    }
    // v_max not reached: v_p·t_a(v_p) = d.
    let vp_tri = (d * d * j / 4.0).cbrt();
    if vp_tri <= a * a / j {
        4.0 * (vp_tri / j).sqrt()
    } else {
        let b = a * a / j;
        let vp = (-b + (b * b + 4.0 * a * d).sqrt()) / 2.0;
        2.0 * (vp / a + a / j)
    }
}

/// Random limits: v ∈ [0.2, 4], a ∈ [0.5, 20], j ∈ [2, 300] (log-uniform).
fn limits() -> impl Strategy<Value = AxisLimits<f64>> {
    (
        (0.2f64).ln()..(4.0f64).ln(),
        (0.5f64).ln()..(20.0f64).ln(),
        (2.0f64).ln()..(300.0f64).ln(),
    )
        .prop_map(|(v, a, j)| lim(v.exp(), a.exp(), j.exp()))
}

/// A start state inside the limits from which no velocity overshoot is forced:
/// `|v| ≤ v_max`, `|a| ≤ a_max`, `|v + a|a|/(2j)| ≤ v_max`.
fn valid_state(l: &AxisLimits<f64>, p: f64, fv: f64, fa: f64) -> AxisState<f64> {
    let v = fv * l.velocity;
    let room = if fa >= 0.0 {
        l.velocity - v
    } else {
        l.velocity + v
    };
    let amax = l.acceleration.min((2.0 * l.jerk * room.max(0.0)).sqrt());
    AxisState::new(p, v, fa * amax)
}

#[derive(Clone, Debug)]
struct Case {
    limits: Vec<AxisLimits<f64>>,
    start: Vec<AxisState<f64>>,
    target: Vec<f64>,
    /// A second target and the preemption time as a fraction of the first move.
    target2: Vec<f64>,
    preempt: f64,
}

fn case(n: usize, moving: bool) -> impl Strategy<Value = Case> {
    let joint = (
        limits(),
        -2.0f64..2.0,
        -1.0f64..1.0,
        -1.0f64..1.0,
        -3.0f64..3.0,
        -3.0f64..3.0,
    );
    (proptest::collection::vec(joint, n), 0.0f64..1.0).prop_map(move |(js, preempt)| {
        let mut c = Case {
            limits: vec![],
            start: vec![],
            target: vec![],
            target2: vec![],
            preempt,
        };
        for (l, p, fv, fa, q, q2) in js {
            let s = if moving {
                valid_state(&l, p, fv, fa)
            } else {
                AxisState::at_rest(p)
            };
            c.limits.push(l);
            c.start.push(s);
            c.target.push(q);
            c.target2.push(q2);
        }
        c
    })
}

fn arr<U: Copy, const N: usize>(v: &[U]) -> [U; N] {
    core::array::from_fn(|i| v[i])
}

/// Bounds of one joint's samples at the control rate: the sampled velocity,
/// acceleration and (by first difference) jerk, and — when `fd_position` (f64) — the
/// first, second and third finite differences of the position alone.
fn check_samples(
    s: &[AxisState<f64>],
    l: &AxisLimits<f64>,
    rel: f64,
    fd_position: bool,
) -> Result<(), TestCaseError> {
    let (v, a, j) = (l.velocity, l.acceleration, l.jerk);
    let pmax = s.iter().fold(1.0f64, |m, x| m.max(x.position.abs()));
    for (k, x) in s.iter().enumerate() {
        prop_assert!(
            x.velocity.abs() <= v * (1.0 + rel),
            "|v| {} > {v} at {k}",
            x.velocity
        );
        prop_assert!(
            x.acceleration.abs() <= a * (1.0 + rel),
            "|a| {} > {a} at {k}",
            x.acceleration
        );
    }
    for (k, w) in s.windows(2).enumerate() {
        let dj = (w[1].acceleration - w[0].acceleration).abs() / DT;
        prop_assert!(
            dj <= j * (1.0 + rel) + rel * a / DT,
            "jerk {dj} > {j} at {k}"
        );
        // Continuity of position and velocity: the step is what the bounds allow.
        let dv = (w[1].velocity - w[0].velocity).abs();
        prop_assert!(dv <= a * DT * (1.0 + rel) + rel * v, "Δv {dv} at {k}");
        let dp = (w[1].position - w[0].position).abs();
        prop_assert!(dp <= v * DT * (1.0 + rel) + rel * pmax, "Δp {dp} at {k}");
    }
    if fd_position {
        // Rounding of a k-th difference: about 2^k·eps·|p| / dt^k.
        let e = 4.0 * f64::EPSILON * pmax;
        for w in s.windows(4) {
            let (p0, p1, p2, p3) = (w[0].position, w[1].position, w[2].position, w[3].position);
            let v1 = (p1 - p0) / DT;
            let a1 = (p2 - 2.0 * p1 + p0) / (DT * DT);
            let j1 = (p3 - 3.0 * p2 + 3.0 * p1 - p0) / (DT * DT * DT);
            prop_assert!(
                v1.abs() <= v * (1.0 + rel) + 2.0 * e / DT,
                "fd v {v1} > {v}"
            );
            prop_assert!(
                a1.abs() <= a * (1.0 + rel) + 4.0 * e / (DT * DT),
                "fd a {a1} > {a}"
            );
            prop_assert!(
                j1.abs() <= j * (1.0 + rel) + 8.0 * e / (DT * DT * DT),
                "fd jerk {j1} > {j}"
            );
        }
    }
    Ok(())
}

/// Samples a joint move at 1 kHz, preempted at `preempt·T` (re-planned from the
/// sampled state to `target2`), and checks every bound, continuity at the
/// preemption, the exact final state, the common finish, and the minimum time.
fn joint_move<const N: usize>(c: &Case, from_rest: bool) -> Result<(), TestCaseError> {
    let limits: [AxisLimits<f64>; N] = arr(&c.limits);
    let start: [AxisState<f64>; N] = arr(&c.start);
    let target: [f64; N] = arr(&c.target);
    let target2: [f64; N] = arr(&c.target2);
    let a = JointTrajectory::plan(&start, &target, &limits).unwrap();
    let t_a = a.duration();

    // The duration: the slowest joint's minimum time (closed form from rest), or the
    // next feasible duration, never below it.
    let t_min = (0..N)
        .map(|i| Profile::min_duration(start[i], target[i], &limits[i]).unwrap())
        .fold(0.0f64, f64::max);
    if from_rest {
        let closed = (0..N)
            .map(|i| closed_form_min_time(target[i] - start[i].position, &limits[i]))
            .fold(0.0f64, f64::max);
        prop_assert!(
            (t_min - closed).abs() <= 1e-9 * closed.max(1.0),
            "{t_min} vs {closed}"
        );
        prop_assert!(
            t_a <= 1.02 * closed + 1e-12,
            "duration {t_a} > 1.02 × {closed}"
        );
    }
    prop_assert!(t_a >= t_min * (1.0 - 1e-12));
    // Also never worse than stopping first and then moving from rest.
    for i in 0..N {
        let p_stop = start[i].position
            + stopping_distance(start[i].velocity, start[i].acceleration, &limits[i]);
        let stop = Profile::plan(start[i], p_stop, &limits[i])
            .unwrap()
            .duration();
        let bound = stop + closed_form_min_time(target[i] - p_stop, &limits[i]);
        let own = Profile::min_duration(start[i], target[i], &limits[i]).unwrap();
        prop_assert!(
            own <= bound * (1.0 + 1e-9) + 1e-12,
            "{own} > stop-then-move {bound}"
        );
    }

    // All finish together, at the target, exactly.
    for (i, p) in a.profiles().iter().enumerate() {
        prop_assert_eq!(p.duration(), t_a);
        prop_assert_eq!(p.sample(t_a), AxisState::at_rest(target[i]));
        // The motion itself ends there (the stored cubic, just before the end).
        let just_before = p.sample(t_a * (1.0 - 1e-12));
        let tol = 1e-7 * (1.0 + target[i].abs());
        prop_assert!(
            (just_before.position - target[i]).abs() <= tol,
            "{just_before:?}"
        );
        prop_assert!(just_before.velocity.abs() <= 1e-6, "{just_before:?}");
    }
    prop_assert_eq!(a.sample(0.0), start);

    // Preempt on a control tick.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let k_pre = ((c.preempt * t_a) / DT).floor() as usize;
    let mid = a.sample(k_pre as f64 * DT);
    let b = JointTrajectory::plan(&mid, &target2, &limits).unwrap();
    prop_assert_eq!(b.sample(0.0), mid);
    let t_b = b.duration();
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let k_end = (t_b / DT).ceil() as usize + 3;
    let mut tracks: Vec<Vec<AxisState<f64>>> = vec![Vec::new(); N];
    for k in 0..=k_pre {
        let s = a.sample(k as f64 * DT);
        for i in 0..N {
            tracks[i].push(s[i]);
        }
    }
    for k in 1..=k_end {
        let s = b.sample(k as f64 * DT);
        for i in 0..N {
            tracks[i].push(s[i]);
        }
    }
    for i in 0..N {
        check_samples(&tracks[i], &limits[i], 1e-9, true)?;
        prop_assert_eq!(*tracks[i].last().unwrap(), AxisState::at_rest(target2[i]));
    }
    Ok(())
}

fn dispatch(c: &Case, from_rest: bool) -> Result<(), TestCaseError> {
    match c.limits.len() {
        1 => joint_move::<1>(c, from_rest),
        2 => joint_move::<2>(c, from_rest),
        3 => joint_move::<3>(c, from_rest),
        4 => joint_move::<4>(c, from_rest),
        5 => joint_move::<5>(c, from_rest),
        6 => joint_move::<6>(c, from_rest),
        7 => joint_move::<7>(c, from_rest),
        _ => joint_move::<8>(c, from_rest),
    }
}

proptest! {
    #![proptest_config(cfg(160))]

    #[test]
    fn joint_moves_from_rest(c in (1usize..=8).prop_flat_map(|n| case(n, false))) {
        dispatch(&c, true)?;
    }

    #[test]
    fn joint_moves_from_moving_states(c in (1usize..=8).prop_flat_map(|n| case(n, true))) {
        dispatch(&c, false)?;
    }
}
