//! Jerk-limited trajectories: property tests over random limits, start states and
//! targets (1..=8 joints, f64, and a smaller f32 set), sampled at the 1 kHz control
//! rate, against an independent closed-form minimum time; hand-checked textbook cases.

use chasles_core::trajectory::{
    braking_speed, braking_speed_decelerating, stopping_distance, velocity_step, AxisLimits,
    AxisState, JointTrajectory, MoveTime, Profile, Sample, TrajectoryError,
};
use chasles_core::Real;
use proptest::prelude::*;

mod common;
use common::Rng;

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

/// The states of a joint trajectory's samples (their jerks left out).
fn states<const N: usize>(s: [Sample<f64>; N]) -> [AxisState<f64>; N] {
    s.map(|x| x.state())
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
    /// Two more targets, each preempting the move before it at a fraction of its
    /// duration.
    target2: Vec<f64>,
    target3: Vec<f64>,
    preempt: [f64; 2],
}

fn case(n: usize, moving: bool) -> impl Strategy<Value = Case> {
    let joint = (
        limits(),
        -2.0f64..2.0,
        -1.0f64..1.0,
        -1.0f64..1.0,
        -3.0f64..3.0,
        -3.0f64..3.0,
        -3.0f64..3.0,
    );
    let preempt = [0.0f64..1.0, 0.0f64..1.0];
    (proptest::collection::vec(joint, n), preempt).prop_map(move |(js, preempt)| {
        let mut c = Case {
            limits: vec![],
            start: vec![],
            target: vec![],
            target2: vec![],
            target3: vec![],
            preempt,
        };
        for (l, p, fv, fa, q, q2, q3) in js {
            let s = if moving {
                valid_state(&l, p, fv, fa)
            } else {
                AxisState::at_rest(p)
            };
            c.limits.push(l);
            c.start.push(s);
            c.target.push(q);
            c.target2.push(q2);
            c.target3.push(q3);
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
    check_samples_jerk(s, l, rel, rel, fd_position)
}

/// As [`check_samples`] with a separate relative tolerance on first differences (f32: the
/// sample time itself is rounded, by up to `t·ε`, which a first difference divides by
/// `dt`).
fn check_samples_jerk(
    s: &[AxisState<f64>],
    l: &AxisLimits<f64>,
    rel: f64,
    jerk_rel: f64,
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
            dj <= j * (1.0 + jerk_rel) + rel * a / DT,
            "jerk {dj} > {j} at {k}"
        );
        // Continuity of position and velocity: the step is what the bounds allow.
        let dv = (w[1].velocity - w[0].velocity).abs();
        prop_assert!(dv <= a * DT * (1.0 + jerk_rel) + rel * v, "Δv {dv} at {k}");
        let dp = (w[1].position - w[0].position).abs();
        prop_assert!(
            dp <= v * DT * (1.0 + jerk_rel) + rel * pmax,
            "Δp {dp} at {k}"
        );
    }
    if fd_position {
        // Rounding of a k-th difference: about 2^k·(a few ulp of |p|) / dt^k.
        let e = 16.0 * f64::EPSILON * pmax;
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

/// Samples a joint move at 1 kHz, preempted twice (re-planned from the sampled state
/// to `target2`, then `target3`), and checks every bound, continuity at the
/// preemptions, the exact final state, the common finish, and the minimum time.
fn joint_move<const N: usize>(c: &Case, from_rest: bool) -> Result<(), TestCaseError> {
    let limits: [AxisLimits<f64>; N] = arr(&c.limits);
    let start: [AxisState<f64>; N] = arr(&c.start);
    let target: [f64; N] = arr(&c.target);
    let target2: [f64; N] = arr(&c.target2);
    let target3: [f64; N] = arr(&c.target3);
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
        prop_assert_eq!(p.sample(t_a).state(), AxisState::at_rest(target[i]));
        // The motion itself ends there (the stored cubic, just before the end).
        let just_before = p.sample(t_a * (1.0 - 1e-12));
        let tol = 1e-7 * (1.0 + target[i].abs());
        prop_assert!(
            (just_before.position - target[i]).abs() <= tol,
            "{just_before:?}"
        );
        prop_assert!(just_before.velocity.abs() <= 1e-6, "{just_before:?}");
    }
    prop_assert_eq!(states(a.sample(0.0)), start);

    // Preempt twice, on control ticks; each new move starts from the sampled state.
    let mut tracks: Vec<Vec<AxisState<f64>>> = vec![vec![]; N];
    let push = |tracks: &mut Vec<Vec<AxisState<f64>>>, s: [AxisState<f64>; N]| {
        for i in 0..N {
            tracks[i].push(s[i]);
        }
    };
    push(&mut tracks, states(a.sample(0.0)));
    let mut cur = a;
    for (frac, q) in c.preempt.iter().zip([&target2, &target3]) {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let k_pre = ((frac * cur.duration()) / DT).floor() as usize;
        for k in 1..=k_pre {
            push(&mut tracks, states(cur.sample(k as f64 * DT)));
        }
        let mid = states(cur.sample(k_pre as f64 * DT));
        let next = JointTrajectory::plan(&mid, q, &limits).unwrap();
        prop_assert_eq!(states(next.sample(0.0)), mid);
        cur = next;
    }
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let k_end = (cur.duration() / DT).ceil() as usize + 3;
    for k in 1..=k_end {
        push(&mut tracks, states(cur.sample(k as f64 * DT)));
    }
    for i in 0..N {
        check_samples(&tracks[i], &limits[i], 1e-9, true)?;
        prop_assert_eq!(*tracks[i].last().unwrap(), AxisState::at_rest(target3[i]));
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

fn samples_of(p: &Profile<f64>) -> Vec<AxisState<f64>> {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = (p.duration() / DT).ceil() as usize + 3;
    (0..=n).map(|k| p.sample(k as f64 * DT).state()).collect()
}

fn moving_axis() -> impl Strategy<Value = (AxisLimits<f64>, AxisState<f64>, f64)> {
    (
        limits(),
        -2.0f64..2.0,
        -1.0f64..1.0,
        -1.0f64..1.0,
        -3.0f64..3.0,
    )
        .prop_map(|(l, p, fv, fa, q)| (l, valid_state(&l, p, fv, fa), q))
}

proptest! {
    #![proptest_config(cfg(300))]

    /// A longer duration is met exactly and within the limits, or refused as a blocked
    /// interval (never from rest, where the durations are `[T_min, ∞)`).
    #[test]
    fn plan_with_duration_meets_it((l, s, q) in moving_axis(), from_rest in any::<bool>(), u in 0.0f64..2.0) {
        let s = if from_rest { AxisState::at_rest(s.position) } else { s };
        let t_min = Profile::min_duration(s, q, &l).unwrap();
        let t = t_min * (1.0 + u) + 1e-3 * u;
        match Profile::plan_with_duration(s, q, &l, t) {
            Ok(p) => {
                prop_assert_eq!(p.duration(), t);
                let samples = samples_of(&p);
                check_samples(&samples, &l, 1e-9, true)?;
                let end = p.sample(t * (1.0 - 1e-12));
                prop_assert!((end.position - q).abs() <= 1e-7 * (1.0 + q.abs()), "{end:?} vs {q}");
                prop_assert!(end.velocity.abs() <= 1e-6);
            }
            Err(e) => {
                prop_assert_eq!(e, TrajectoryError::DurationBlocked);
                prop_assert!(!from_rest, "blocked from rest");
            }
        }
        if t_min > 1e-6 {
            let short = Profile::plan_with_duration(s, q, &l, t_min * (1.0 - 1e-6));
            prop_assert_eq!(short, Err(TrajectoryError::DurationTooShort));
        }
    }

    /// Outside the limits (`|v₀|` up to 2·v_max, `|a₀|` up to 2·a_max): the jerk stays
    /// bounded, `|a|` never grows past `max(a_max, |a₀|)`, and once the state is back
    /// inside the limits it stays there.
    #[test]
    fn out_of_limit_starts_brake_into_the_limits(
        l in limits(), fv in -2.0f64..2.0, fa in -2.0f64..2.0, q in -3.0f64..3.0
    ) {
        let s = AxisState::new(0.0, fv * l.velocity, fa * l.acceleration);
        let p = Profile::plan(s, q, &l).unwrap();
        let samples = samples_of(&p);
        let (v, a, j) = (l.velocity, l.acceleration, l.jerk);
        let tol = 1e-9;
        let inside = |x: &AxisState<f64>| {
            x.velocity.abs() <= v * (1.0 + tol)
                && x.acceleration.abs() <= a * (1.0 + tol)
                && (x.velocity + x.acceleration * x.acceleration.abs() / (2.0 * j)).abs()
                    <= v * (1.0 + tol)
        };
        let mut entered = false;
        for (k, w) in samples.windows(2).enumerate() {
            let dj = (w[1].acceleration - w[0].acceleration).abs() / DT;
            // The finite difference resolves the jerk to `j·ulp(t)/DT`: a start far
            // outside the limits can take hours (34,017 s for a₀ = 2·a_max, j = 2),
            // where `t = k·DT` is rounded to 7e-12 s.
            #[allow(clippy::cast_precision_loss)]
            let t_res = 4.0 * f64::EPSILON * (k + 1) as f64;
            prop_assert!(dj <= j * (1.0 + tol + t_res) + 1e-9, "jerk {dj} at t = {}", k as f64 * DT);
            prop_assert!(w[1].acceleration.abs() <= a.max(s.acceleration.abs()) * (1.0 + tol));
            entered |= inside(&w[0]);
            if entered {
                prop_assert!(inside(&w[1]), "left the limits again: {:?}", w[1]);
            }
        }
        prop_assert!(entered);
        prop_assert_eq!(*samples.last().unwrap(), AxisState::at_rest(q));
    }

    /// `velocity_step` at 1 kHz: bounds, no overshoot, exact convergence, and a blend
    /// on a renewed target; position is the integral of the velocity.
    #[test]
    fn velocity_step_tracks_and_blends(
        (l, s, _) in moving_axis(), f1 in -1.2f64..1.2, f2 in -1.2f64..1.2, k_switch in 0usize..3000
    ) {
        let (v, a, j) = (l.velocity, l.acceleration, l.jerk);
        let tol = 1e-9;
        let mut x = s;
        let mut target = (f1 * v).clamp(-v, v);
        // The velocity reached by ramping `a` to zero at once: the only overshoot allowed.
        let mut v_stop = x.velocity + x.acceleration * x.acceleration.abs() / (2.0 * j);
        let mut from_below = x.velocity <= target;
        // Upper bound on the time to the target: ramp `a` to zero, then a rest ramp.
        let ramp = |dv: f64| if dv >= a * a / j { dv / a + a / j } else { 2.0 * (dv / j).sqrt() };
        let mut deadline = x.acceleration.abs() / j + ramp((target - v_stop).abs());
        let mut t = 0.0;
        for k in 0..20_000usize {
            if k == k_switch {
                target = (f2 * v).clamp(-v, v);
                v_stop = x.velocity + x.acceleration * x.acceleration.abs() / (2.0 * j);
                from_below = x.velocity <= target;
                deadline = t + x.acceleration.abs() / j + ramp((target - v_stop).abs());
            }
            let y = velocity_step(x, target, &l, DT);
            prop_assert!(y.acceleration.abs() <= a * (1.0 + tol));
            prop_assert!(y.velocity.abs() <= v * (1.0 + tol));
            prop_assert!((y.acceleration - x.acceleration).abs() <= j * DT * (1.0 + tol) + 1e-12);
            // Trapezoid rule on a piecewise cubic: error ≤ j·dt³/12.
            let dp = y.position - x.position - 0.5 * (x.velocity + y.velocity) * DT;
            prop_assert!(dp.abs() <= j * DT * DT * DT / 12.0 * (1.0 + 1e-6) + 1e-12, "dp {dp}");
            let (hi, lo) = if from_below {
                (target.max(v_stop), f64::NEG_INFINITY)
            } else {
                (f64::INFINITY, target.min(v_stop))
            };
            prop_assert!(y.velocity <= hi + tol * v && y.velocity >= lo - tol * v, "overshoot {y:?} toward {target}");
            x = y;
            t += DT;
            if k > k_switch && t > deadline + 2.0 * DT {
                prop_assert_eq!(x.velocity, target);
                prop_assert_eq!(x.acceleration, 0.0);
                break;
            }
        }
    }

    /// From `braking_speed(d)` at zero acceleration, a `velocity_step` ramp to zero stops
    /// within `d` (and uses all of it: a 0.1 % faster start needs more).
    #[test]
    fn braking_speed_stops_within_the_distance(l in limits(), d in (1e-3f64).ln()..(10.0f64).ln()) {
        let d = d.exp();
        let v0 = braking_speed(d, &l);
        prop_assert!(v0 > 0.0 && v0 <= (2.0 * l.acceleration * d).sqrt() * (1.0 + 1e-12));
        let mut x = AxisState::new(0.0, v0, 0.0);
        for _ in 0..200_000 {
            x = velocity_step(x, 0.0, &l, DT);
            prop_assert!(x.position <= d * (1.0 + 1e-9) + 1e-12, "{x:?} past {d}");
            if x.velocity == 0.0 && x.acceleration == 0.0 {
                break;
            }
        }
        prop_assert_eq!(x.velocity, 0.0);
        prop_assert!(x.position >= d * (1.0 - 1e-9) - 1e-12, "{x:?} short of {d}");
        let faster = stopping_distance(v0 * 1.001, 0.0, &l);
        prop_assert!(faster > d);
        prop_assert!((stopping_distance(v0, 0.0, &l) - d).abs() <= 1e-9 * d);
    }
}

// ---- f32: a smaller set, same properties, tolerances of single precision ----

fn joint_move_f32<const N: usize>(c: &Case) -> Result<(), TestCaseError> {
    let limits: [AxisLimits<f32>; N] = core::array::from_fn(|i| cast_limits(&c.limits[i]));
    let start: [AxisState<f32>; N] = core::array::from_fn(|i| cast_state(&c.start[i]));
    #[allow(clippy::cast_possible_truncation)]
    let target: [f32; N] = core::array::from_fn(|i| c.target[i] as f32);
    let traj = JointTrajectory::plan(&start, &target, &limits).unwrap();
    let t = traj.duration();
    let t_min = (0..N)
        .map(|i| Profile::min_duration(start[i], target[i], &limits[i]).unwrap())
        .fold(0.0f32, f32::max);
    prop_assert!(t >= t_min * (1.0 - 1e-5));
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = (f64::from(t) / DT).ceil() as usize + 3;
    for i in 0..N {
        #[allow(clippy::cast_possible_truncation)]
        let s: Vec<AxisState<f64>> = (0..=n)
            .map(|k| {
                let x = traj.profiles()[i].sample((k as f64 * DT) as f32);
                AxisState::new(x.position.into(), x.velocity.into(), x.acceleration.into())
            })
            .collect();
        let l = AxisLimits {
            velocity: f64::from(limits[i].velocity),
            acceleration: f64::from(limits[i].acceleration),
            jerk: f64::from(limits[i].jerk),
        };
        let jerk_rel = 1e-5 + 4.0 * f64::from(t) * f64::from(f32::EPSILON) / DT;
        check_samples_jerk(&s, &l, 1e-5, jerk_rel, false)?;
        prop_assert_eq!(traj.profiles()[i].duration(), t);
        prop_assert_eq!(traj.sample(t)[i].state(), AxisState::at_rest(target[i]));
        let end = traj.profiles()[i].sample(t * (1.0 - 1e-6));
        prop_assert!(
            (end.position - target[i]).abs() <= 1e-4 * (1.0 + target[i].abs()),
            "{end:?}"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(cfg(80))]

    #[test]
    fn joint_moves_f32(c in (1usize..=6).prop_flat_map(|n| case(n, true))) {
        match c.limits.len() {
            1 => joint_move_f32::<1>(&c)?,
            2 => joint_move_f32::<2>(&c)?,
            3 => joint_move_f32::<3>(&c)?,
            4 => joint_move_f32::<4>(&c)?,
            5 => joint_move_f32::<5>(&c)?,
            _ => joint_move_f32::<6>(&c)?,
        }
    }

    /// f32 from rest against the f64 closed form.
    #[test]
    fn min_time_f32_matches_closed_form(l in limits(), q in -3.0f64..3.0) {
        let closed = closed_form_min_time(q, &l);
        #[allow(clippy::cast_possible_truncation)]
        let t = Profile::<f32>::min_duration(AxisState::at_rest(0.0), q as f32, &cast_limits(&l)).unwrap();
        prop_assert!((f64::from(t) - closed).abs() <= 1e-4 * closed.max(1e-3), "{t} vs {closed}");
    }

    #[test]
    fn velocity_step_f32_converges(l in limits(), f in -1.0f64..1.0) {
        velocity_step_f32_converges_for(&l, f)?;
    }
}

/// `velocity_step` in f32 from rest to `f·v_max`: within the acceleration limit, each
/// period's change of acceleration within `j_max·dt`, no overshoot, and exactly at the
/// target in the end. The last period ramps the acceleration off: its f32 phase
/// durations can make that change exceed `j_max·dt` by rounding (1.00099x, CI's case
/// below), so the jerk bound is 1e-3 relative in f32.
fn velocity_step_f32_converges_for(l: &AxisLimits<f64>, f: f64) -> Result<(), TestCaseError> {
    {
        let lf: AxisLimits<f32> = cast_limits(l);
        #[allow(clippy::cast_possible_truncation)]
        let target = (f * l.velocity) as f32;
        let mut x = AxisState::<f32>::at_rest(0.0);
        let mut done = false;
        for _ in 0..50_000 {
            let y = velocity_step(x, target, &lf, 1e-3);
            prop_assert!(y.acceleration.abs() <= lf.acceleration * (1.0 + 1e-5));
            prop_assert!(
                (y.acceleration - x.acceleration).abs() <= lf.jerk * 1e-3 * (1.0 + 1e-3) + 1e-6
            );
            prop_assert!(
                y.velocity.abs() <= target.abs() * (1.0 + 1e-5) + 1e-6,
                "overshoot {y:?}"
            );
            x = y;
            if x.velocity == target && x.acceleration == 0.0 {
                done = true;
                break;
            }
        }
        prop_assert!(done);
    }
    Ok(())
}

#[test]
fn velocity_step_f32_ends_within_rounding_of_the_jerk_limit() {
    // The case CI's run found: the last period's change 1.00099x j_max·dt.
    let l = AxisLimits {
        velocity: 3.4335611788432985,
        acceleration: 0.9864794246715952,
        jerk: 8.362455880717777,
    };
    velocity_step_f32_converges_for(&l, 0.46687479181710667).unwrap();
}

// ---- hand-checked cases ----

fn phases(p: &Profile<f64>) -> ([f64; 7], [f64; 7]) {
    let ph = p.phases();
    (ph.map(|x| x.0), ph.map(|x| x.1))
}

fn assert_close(a: &[f64], b: &[f64], tol: f64) {
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= tol, "{a:?} vs {b:?}");
    }
}

#[test]
fn textbook_seven_phase_s_curve() {
    // v = a = j = 1 over 10: the acceleration ramp reaches a_max exactly at v_max
    // (a²/j = v): ramps of 1 s, no hold, cruise 10 − 2·1 = 8 s, T = 12 s.
    let p = Profile::plan(AxisState::at_rest(0.0), 10.0, &lim(1.0, 1.0, 1.0)).unwrap();
    assert!((p.duration() - 12.0).abs() < 1e-12);
    let (d, j) = phases(&p);
    assert_close(&d, &[1.0, 0.0, 1.0, 8.0, 1.0, 0.0, 1.0], 1e-12);
    assert_close(&j, &[1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0], 0.0);
    let mid = p.sample(6.0);
    assert_close(
        &[mid.position, mid.velocity, mid.acceleration],
        &[5.0, 1.0, 0.0],
        1e-12,
    );
    let s1 = p.sample(1.0);
    assert_close(
        &[s1.position, s1.velocity, s1.acceleration],
        &[1.0 / 6.0, 0.5, 1.0],
        1e-12,
    );
}

#[test]
fn textbook_trapezoidal_acceleration() {
    // 0 → 10 with v = 5, a = 10, j = 30: T_j = a/j = 1/3, the acceleration holds
    // v/a − a/j = 1/6, T_a = 5/6 covers 5·(5/6)/2 = 25/12 each way, cruise
    // (10 − 25/6)/5 = 7/6: T = 17/6.
    let p = Profile::plan(AxisState::at_rest(0.0), 10.0, &lim(5.0, 10.0, 30.0)).unwrap();
    assert!(
        (p.duration() - 17.0 / 6.0).abs() < 1e-12,
        "{}",
        p.duration()
    );
    let (d, _) = phases(&p);
    let (tj, th) = (1.0 / 3.0, 1.0 / 6.0);
    assert_close(&d, &[tj, th, tj, 7.0 / 6.0, tj, th, tj], 1e-12);
}

#[test]
fn textbook_short_move_reaches_no_limit() {
    // 1 over v = a = 10, j = 1: pure jerk phases of t = (d/2j)^(1/3), T = 4t.
    let p = Profile::plan(AxisState::at_rest(0.0), 1.0, &lim(10.0, 10.0, 1.0)).unwrap();
    let t = 0.5f64.cbrt();
    assert!((p.duration() - 4.0 * t).abs() < 1e-12);
    let (d, _) = phases(&p);
    assert_close(&d, &[t, 0.0, t, 0.0, t, 0.0, t], 1e-9);
    assert!((p.peak_velocity() - t * t).abs() < 1e-9);
}

#[test]
fn textbook_moving_start_and_reverse() {
    let l = lim(1.0, 1.0, 1.0);
    // Already cruising at v_max toward 10: cruise 9 s, then the 2 s stop covering 1.
    let p = Profile::plan(AxisState::new(0.0, 1.0, 0.0), 10.0, &l).unwrap();
    assert!((p.duration() - 11.0).abs() < 1e-12);
    let (d, _) = phases(&p);
    assert_close(&d, &[0.0, 0.0, 0.0, 9.0, 1.0, 0.0, 1.0], 1e-12);
    // Moving away at v_max from a target 1 behind: stop (2 s, 1 past) then come back 2
    // from rest: 2 + closed form(2) ≥ T; the planner blends the reversal.
    let p = Profile::plan(AxisState::new(0.0, 1.0, 0.0), -1.0, &l).unwrap();
    assert!(p.duration() <= 2.0 + closed_form_min_time(2.0, &l) + 1e-12);
    assert_eq!(p.sample(p.duration()).state(), AxisState::at_rest(-1.0));
    // Twice too fast: braked into the limit at full jerk.
    let p = Profile::plan(AxisState::new(0.0, 2.0, 0.0), 100.0, &l).unwrap();
    let (d, j) = phases(&p);
    assert!((d[0] - 1.0).abs() < 1e-12 && j[0] == -1.0, "{d:?} {j:?}");
    assert!((p.peak_velocity() - 1.0).abs() < 1e-15);
}

#[test]
fn textbook_velocity_ramp_and_braking() {
    let l = lim(2.0, 1.0, 1.0);
    // 0 → 1 m/s with a = j = 1: a rises for 1 s (v = 0.5), falls for 1 s; 1 m covered.
    let mut x = AxisState::at_rest(0.0);
    for _ in 0..1000 {
        x = velocity_step(x, 1.0, &l, 1e-3);
    }
    assert_close(
        &[x.velocity, x.acceleration, x.position],
        &[0.5, 1.0, 1.0 / 6.0],
        1e-9,
    );
    for _ in 0..1000 {
        x = velocity_step(x, 1.0, &l, 1e-3);
    }
    assert_close(
        &[x.velocity, x.acceleration, x.position],
        &[1.0, 0.0, 1.0],
        1e-9,
    );
    // Braking: d = a³/j² = 1 is the corner, v = ∛(j d²) = 1; d = 10: v = (−1 + √81)/2 = 4
    // (stopping from 4: 4/a + a/j = 5 s at a mean 2 m/s = 10 m).
    assert!((braking_speed(1.0, &l) - 1.0).abs() < 1e-12);
    assert!((braking_speed(10.0, &l) - 4.0).abs() < 1e-12);
    assert!((braking_speed(0.125, &l) - 0.25).abs() < 1e-12);
    assert!((stopping_distance(4.0, 0.0, &l) - 10.0).abs() < 1e-12);
    assert_eq!(braking_speed(0.0, &l), 0.0);
    assert_eq!(braking_speed(-1.0, &l), 0.0);
    assert_eq!(braking_speed(f64::NAN, &l), 0.0);
}

/// The blocked interval of one start state, located independently by a dense scan of
/// the profile family (200,000 peak velocities, outside this crate): feasible
/// durations are [0.50240, 0.5145] and [0.602276, ∞).
#[test]
fn blocked_interval_moves_the_common_duration() {
    let l = lim(
        1.966_644_710_043_361_7,
        2.850_858_426_258_803,
        11.493_477_599_920_26,
    );
    let s = AxisState::new(
        -0.959_722_647_932_479,
        0.219_085_262_576_381_6,
        1.602_515_902_489_327_8,
    );
    let q = -0.851_247_833_737_961_2;
    let t_min = Profile::min_duration(s, q, &l).unwrap();
    assert!((t_min - 0.502_398).abs() < 1e-5, "{t_min}");
    assert!(Profile::plan_with_duration(s, q, &l, 0.51).is_ok());
    assert_eq!(
        Profile::plan_with_duration(s, q, &l, 0.55),
        Err(TrajectoryError::DurationBlocked)
    );
    assert!(Profile::plan_with_duration(s, q, &l, 0.61).is_ok());
    // A second joint needing 0.55 s pushes the common duration to the next feasible one.
    let slow = lim(1.0, 1.0, 1.0);
    let d2 = {
        // Rest-to-rest distance whose closed-form time is 0.55 s (bisection).
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..200 {
            let m = 0.5 * (lo + hi);
            if closed_form_min_time(m, &slow) < 0.55 {
                lo = m;
            } else {
                hi = m;
            }
        }
        lo
    };
    let traj = JointTrajectory::plan(&[s, AxisState::at_rest(0.0)], &[q, d2], &[l, slow]).unwrap();
    assert!(
        (traj.duration() - 0.602_276).abs() < 1e-5,
        "{}",
        traj.duration()
    );
    assert_eq!(
        states(traj.sample(traj.duration())),
        [AxisState::at_rest(q), AxisState::at_rest(d2)]
    );
}

#[test]
fn errors_one_per_cause() {
    let l = lim(1.0, 1.0, 1.0);
    let rest = AxisState::at_rest(0.0);
    assert_eq!(
        AxisLimits::new(1.0, 0.0, 1.0),
        Err(TrajectoryError::NonPositiveLimit)
    );
    assert_eq!(
        AxisLimits::new(1.0, 1.0, -1.0),
        Err(TrajectoryError::NonPositiveLimit)
    );
    assert_eq!(
        AxisLimits::new(f64::INFINITY, 1.0, 1.0),
        Err(TrajectoryError::NonFinite)
    );
    assert_eq!(
        Profile::plan(rest, f64::NAN, &l),
        Err(TrajectoryError::NonFinite)
    );
    assert_eq!(
        Profile::plan(AxisState::new(0.0, f64::NAN, 0.0), 1.0, &l),
        Err(TrajectoryError::NonFinite)
    );
    let bad = AxisLimits {
        velocity: 1.0,
        acceleration: 1.0,
        jerk: 0.0,
    };
    assert_eq!(
        Profile::plan(rest, 1.0, &bad),
        Err(TrajectoryError::NonPositiveLimit)
    );
    assert_eq!(
        Profile::plan_with_duration(rest, 10.0, &l, 11.0),
        Err(TrajectoryError::DurationTooShort)
    );
    assert_eq!(
        Profile::plan_with_duration(rest, 10.0, &l, f64::NAN),
        Err(TrajectoryError::NonFinite)
    );
    assert_eq!(
        Profile::plan(AxisState::at_rest(-1e308), 1e308, &l),
        Err(TrajectoryError::Overflow)
    );
    for (sp, ac) in [(0.0, 1.0), (1.0, 1.5), (-0.5, 0.5), (f64::NAN, 1.0)] {
        let e = JointTrajectory::plan_scaled(&[rest], &[1.0], &[l], sp, ac).unwrap_err();
        let want = if sp.is_nan() {
            TrajectoryError::NonFinite
        } else {
            TrajectoryError::ScaleOutOfRange
        };
        assert_eq!(e, want);
    }
    // Huge limits: no panic, either a plan or an error.
    let huge = lim(1e300, 1e300, 1e300);
    let _ = Profile::plan(AxisState::new(0.0, 1e299, 1e299), 1e300, &huge);
    // velocity_step refuses nothing but changes nothing on bad input; NaN target stops.
    let x = AxisState::new(0.0, 0.5, 0.0);
    assert_eq!(velocity_step(x, 1.0, &l, 0.0), x);
    assert_eq!(velocity_step(x, 1.0, &bad, 1e-3), x);
    assert!(velocity_step(x, f64::NAN, &l, 1e-3).acceleration < 0.0);
}

#[test]
fn scaled_plan_respects_the_scaled_limits() {
    let l = [lim(2.0, 4.0, 40.0), lim(1.0, 2.0, 10.0)];
    let start = [AxisState::at_rest(0.0), AxisState::at_rest(1.0)];
    let target = [2.0, -1.0];
    let full = JointTrajectory::plan(&start, &target, &l).unwrap();
    let slow = JointTrajectory::plan_scaled(&start, &target, &l, 0.5, 0.25).unwrap();
    assert!(slow.duration() > full.duration());
    for (li, p) in l.iter().zip(slow.profiles()) {
        let s = li.scaled(0.5, 0.25).unwrap();
        assert_eq!(
            s,
            lim(li.velocity * 0.5, li.acceleration * 0.25, li.jerk * 0.25)
        );
        check_samples(&samples_of(p), &s, 1e-9, true).unwrap();
    }
    let closed = (0..2)
        .map(|i| {
            closed_form_min_time(
                target[i] - start[i].position,
                &l[i].scaled(0.5, 0.25).unwrap(),
            )
        })
        .fold(0.0f64, f64::max);
    assert!((slow.duration() - closed).abs() < 1e-9);
}

/// How often blocked intervals matter, over a fixed pseudo-random set of 2-joint moves
/// from moving states (xorshift, seed fixed): the common duration exceeds the slowest
/// joint's minimum only when a faster joint is blocked there, and stays near it;
/// `plan_with_duration` meets every duration it does not report as blocked.
#[test]
fn blocked_intervals_are_rare_and_bounded() {
    let mut rng = Rng(0x1234_5678);
    let mut r = move || rng.unit();
    let (n, mut moved, mut over_2pc, mut worst) = (5000, 0, 0, 1.0f64);
    let (mut pwd, mut pwd_blocked) = (0, 0);
    for _ in 0..n {
        let mut st = [AxisState::at_rest(0.0); 2];
        let mut tg = [0.0; 2];
        let mut li = [lim(1.0, 1.0, 1.0); 2];
        for i in 0..2 {
            let l = lim(
                (0.2f64.ln() + r() * 20f64.ln()).exp(),
                (0.5f64.ln() + r() * 40f64.ln()).exp(),
                (2f64.ln() + r() * 150f64.ln()).exp(),
            );
            st[i] = valid_state(&l, 4.0 * r() - 2.0, 2.0 * r() - 1.0, 2.0 * r() - 1.0);
            tg[i] = 6.0 * r() - 3.0;
            li[i] = l;
        }
        let mins = [0, 1].map(|i| Profile::min_duration(st[i], tg[i], &li[i]).unwrap());
        let t_min = mins[0].max(mins[1]);
        let t = JointTrajectory::plan(&st, &tg, &li).unwrap().duration();
        assert!(t >= t_min);
        if t > t_min * (1.0 + 1e-9) {
            moved += 1;
        }
        if t > t_min * 1.02 {
            over_2pc += 1;
            worst = worst.max(t / t_min);
        }
        for i in 0..2 {
            let want = mins[i] * (1.0 + 2.0 * r());
            pwd += 1;
            match Profile::plan_with_duration(st[i], tg[i], &li[i], want) {
                Ok(p) => assert_eq!(p.duration(), want),
                Err(TrajectoryError::DurationBlocked) => pwd_blocked += 1,
                Err(e) => panic!("{e:?}"),
            }
        }
    }
    println!(
        "{n} syncs: {moved} moved past the slowest minimum, {over_2pc} beyond 2 % \
         (worst ×{worst:.4}); plan_with_duration: {pwd_blocked} of {pwd} blocked"
    );
    assert!(over_2pc * 500 <= n, "{over_2pc} of {n} beyond 2 %");
    assert!(worst < 1.25, "worst ×{worst}");
    assert!(pwd_blocked * 500 <= pwd);
}

/// The largest per-tick jerk (finite difference of the sampled acceleration, in f64)
/// of an f32 profile sampled at `t_k` for k = 1, 2, ...
fn worst_f32_jerk(p: &Profile<f32>, mut t: impl FnMut() -> AxisState<f32>, ticks: u32) -> f64 {
    let mut prev = p.sample(0.0).state();
    let mut worst = 0f64;
    for _ in 0..ticks {
        let s = t();
        let dj = (f64::from(s.acceleration) - f64::from(prev.acceleration)).abs() / DT;
        worst = worst.max(dj);
        prev = s;
    }
    worst
}

/// A 175 s move in f32 at the control rate, its decelerating ramp (17.7 ms of jerk
/// at j = 100) 174.6 s in: sampled at the compensated time of 1 ms periods, the
/// jerk stays within 0.1 % of its limit and the move ends on time at its target.
/// The plain `t += dt` sum (what the firmware did) runs 0.7 % fast there and
/// breaks the bound: checked too, so the test can tell.
#[test]
fn a_long_f32_move_sampled_tick_by_tick_keeps_its_jerk_limit() {
    let dt = DT as f32;
    let l = AxisLimits::<f32>::new(0.0315, 10.0, 100.0).unwrap();
    let p = Profile::plan(AxisState::at_rest(0.0f32), 5.5, &l).unwrap();
    assert!(
        p.duration() > 170.0 && p.duration() < 180.0,
        "{}",
        p.duration()
    );
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let ticks = (f64::from(p.duration()) / DT).ceil() as u32 + 2;
    let mut t = MoveTime::<f32>::zero();
    let mut end = None;
    let mut k = 0u32;
    let compensated = worst_f32_jerk(
        &p,
        || {
            t.advance(dt);
            k += 1;
            let s = p.sample(t).state();
            if end.is_none() && s == AxisState::at_rest(5.5) {
                end = Some(k);
            }
            s
        },
        ticks,
    );
    assert!(compensated <= 100.0 * (1.0 + 1e-3), "jerk {compensated}");
    assert!(compensated >= 99.0, "the ramps were sampled: {compensated}");
    // At rest on the target within one period of the planned duration.
    let end_t = f64::from(end.unwrap()) * DT;
    assert!(
        (end_t - f64::from(p.duration())).abs() <= DT,
        "{end_t} vs {}",
        p.duration()
    );
    let mut plain = 0f32;
    let naive = worst_f32_jerk(
        &p,
        || {
            plain += dt;
            p.sample(plain).state()
        },
        ticks,
    );
    println!(
        "jerk: compensated {compensated}, plain sum {naive}; end at {end_t} s of {}",
        p.duration()
    );
    assert!(naive > 100.0 * 1.005, "the plain f32 sum's jerk {naive}");
}

proptest! {
    #![proptest_config(cfg(500))]

    /// The braking speed with a deceleration under way: the stop from it fits the
    /// distance, it is the largest that does to 2⁻²⁰ of its search interval (or the
    /// interval's top, `min(√(2·a·d), v_max)`), and it is never below the cap from zero
    /// acceleration.
    #[test]
    fn braking_speed_decelerating_is_the_largest_speed_that_stops_in_time(
        l in limits(), d in 1e-5f64..2.0, fa in -1.0f64..0.0
    ) {
        let a = fa * l.acceleration;
        let v = braking_speed_decelerating(d, a, &l);
        let v0 = braking_speed(d, &l);
        prop_assert!(v >= v0, "{v} below the zero-acceleration cap {v0}");
        if v0 >= l.velocity {
            prop_assert_eq!(v, v0);
            return Ok(());
        }
        prop_assert!(v <= l.velocity);
        prop_assert!(stopping_distance(v, a, &l) <= d * (1.0 + 1e-9), "{v} overshoots");
        let top = (2.0 * l.acceleration * d).sqrt().min(l.velocity);
        if v < top {
            let faster = v + (top - v0) * 2e-6 + 1e-12;
            prop_assert!(stopping_distance(faster, a, &l) > d, "{v} is not the largest");
        }
        prop_assert_eq!(braking_speed_decelerating(d, 0.0, &l), v0);
        prop_assert_eq!(braking_speed_decelerating(d, 0.3, &l), v0);
    }
}

proptest! {
    #![proptest_config(cfg(200))]

    /// `mean_velocity` is the secant `(p(t + dt) − p(t))/dt` (checked in f64, where the
    /// secant is exact to 1e-12 here): across phase boundaries, before the start and
    /// past the end.
    #[test]
    fn mean_velocity_is_the_secant((l, s, q) in moving_axis(), dt in 1e-4f64..5e-2) {
        let p = Profile::plan(s, q, &l).unwrap();
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = (p.duration() / dt).ceil() as usize + 2;
        for k in 0..=n {
            let t = k as f64 * dt - 0.5 * dt;
            let before = if t < 0.0 { p.start().position + p.start().velocity * t } else { p.sample(t).position };
            let secant = (p.sample(t + dt).position - before) / dt;
            let mean = p.mean_velocity(t, dt);
            let scale = 1.0 + secant.abs() + p.start().velocity.abs();
            prop_assert!((mean - secant).abs() <= 1e-9 * scale, "t {t}: {mean} vs {secant}");
        }
    }
}

/// The state a move from `s` must pass through at most: `max(v_max, |v₀|,
/// |v₀ + a₀|a₀|/(2j)|)` (a start past the limits, or one forcing an overshoot, only
/// goes as far as it must).
fn speed_bound(s: &AxisState<f64>, l: &AxisLimits<f64>) -> f64 {
    let forced = (s.velocity + s.acceleration * s.acceleration.abs() / (2.0 * l.jerk)).abs();
    l.velocity.max(s.velocity.abs()).max(forced)
}

/// Samples `sample(k·dt)` at 1 kHz over `[0, duration + 3 ms]` (the first 60 s and
/// the last 2 s of a longer move) and checks that no position step exceeds
/// `bound·dt·1.01 + slack`, and that the last sample is the target at rest.
fn check_continuity(
    sample: impl Fn(f64) -> AxisState<f64>,
    duration: f64,
    bound: f64,
    target: f64,
    slack: f64,
) -> Result<(), TestCaseError> {
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = (duration / DT).ceil() as usize + 3;
    let ranges = if n > 62_000 {
        [0..60_000, n - 2_000..n + 1]
    } else {
        [0..n + 1, 0..0]
    };
    for r in ranges {
        let reaches_end = r.end > n;
        let mut prev: Option<AxisState<f64>> = None;
        for k in r {
            #[allow(clippy::cast_precision_loss)]
            let x = sample(k as f64 * DT);
            if let Some(p) = prev {
                let dp = (x.position - p.position).abs();
                prop_assert!(
                    dp <= bound * DT * 1.01 + slack,
                    "step {dp} at t = {} s (bound {bound}): {p:?} → {x:?}",
                    k as f64 * DT
                );
            }
            prev = Some(x);
        }
        if let Some(last) = prev {
            if reaches_end {
                prop_assert_eq!(last, AxisState::at_rest(target));
            }
        }
    }
    Ok(())
}

/// Six joints from random moving states anywhere inside the velocity and acceleration
/// limits (those that force an overshoot included: a re-plan from a running command),
/// a share slightly outside them, and a share of tiny moves: the plan never fails,
/// and every joint, sampled at 1 kHz, moves continuously to its target.
fn moving_six() -> impl Strategy<Value = Case> {
    let joint = (
        limits(),
        -2.0f64..2.0,
        prop_oneof![3 => -1.0f64..1.0, 1 => Just(1.0), 1 => Just(-1.0), 1 => -1.1f64..1.1],
        prop_oneof![3 => -1.0f64..1.0, 1 => Just(1.0), 1 => Just(-1.0), 1 => -1.1f64..1.1],
        prop_oneof![3 => -3.0f64..3.0, 1 => -0.01f64..0.01],
    );
    proptest::collection::vec(joint, 6).prop_map(|js| {
        let mut c = Case {
            limits: vec![],
            start: vec![],
            target: vec![],
            target2: vec![],
            target3: vec![],
            preempt: [0.0; 2],
        };
        for (l, p, fv, fa, dq) in js {
            c.limits.push(l);
            c.start
                .push(AxisState::new(p, fv * l.velocity, fa * l.acceleration));
            // A tiny move is one next to the start.
            c.target.push(if dq.abs() < 0.01 { p + dq } else { dq });
        }
        c
    })
}

proptest! {
    #![proptest_config(cfg(1000))]

    #[test]
    fn six_joint_plans_from_moving_states_are_continuous_f64(c in moving_six()) {
        let (start, target, limits): ([AxisState<f64>; 6], [f64; 6], [AxisLimits<f64>; 6]) =
            (arr(&c.start), arr(&c.target), arr(&c.limits));
        let traj = JointTrajectory::plan(&start, &target, &limits);
        prop_assert!(traj.is_ok(), "{traj:?}");
        let traj = traj.unwrap();
        for i in 0..6 {
            let p = &traj.profiles()[i];
            let slack = 1e-9 * (1.0 + start[i].position.abs() + target[i].abs());
            check_continuity(
                |t| p.sample(t).state(),
                traj.duration(),
                speed_bound(&start[i], &limits[i]),
                target[i],
                slack,
            )?;
        }
    }

    #[test]
    fn six_joint_plans_from_moving_states_are_continuous_f32(c in moving_six()) {
        let c32 = |x: f64| x as f32;
        let start: [AxisState<f32>; 6] = arr::<AxisState<f64>, 6>(&c.start).map(|s| cast_state(&s));
        let target: [f32; 6] = arr::<f64, 6>(&c.target).map(c32);
        let limits: [AxisLimits<f32>; 6] = arr::<AxisLimits<f64>, 6>(&c.limits).map(|l| cast_limits(&l));
        let traj = JointTrajectory::plan(&start, &target, &limits);
        prop_assert!(traj.is_ok(), "{traj:?}");
        let traj = traj.unwrap();
        for i in 0..6 {
            let p = &traj.profiles()[i];
            let s64 = AxisState::new(
                f64::from(start[i].position),
                f64::from(start[i].velocity),
                f64::from(start[i].acceleration),
            );
            let l64 = AxisLimits::new(
                f64::from(limits[i].velocity),
                f64::from(limits[i].acceleration),
                f64::from(limits[i].jerk),
            )
            .unwrap();
            let slack = 1e-5 * (1.0 + s64.position.abs() + f64::from(target[i]).abs());
            check_continuity(
                |t| {
                    #[allow(clippy::cast_possible_truncation)]
                    let x = p.sample(MoveTime::at(t as f32)).state();
                    AxisState::new(
                        f64::from(x.position),
                        f64::from(x.velocity),
                        f64::from(x.acceleration),
                    )
                },
                f64::from(traj.duration()),
                speed_bound(&s64, &l64),
                f64::from(target[i]),
                slack,
            )?;
        }
    }
}

/// The case that reverted the first closed-form planner (kept in the proptest
/// regressions too): a joint (v 0.214, a 18.6, j 5.84) preempted twice; the third
/// plan, from (2.843, 0.062, −0.848) to 0, took a root on the wrong branch, a
/// 0.145 s profile that braked to rest at 2.846 and then stepped 2.8 rad to the
/// target. Every candidate is now verified on its integrated phases.
#[test]
fn regression_wrong_root_jumped_2_8_rad() {
    let l = lim(
        0.214_029_158_340_364_68,
        18.609_835_190_698_62,
        5.839_701_233_761_898,
    );
    let mut cur = Profile::plan(
        AxisState::new(
            -1.024_185_309_141_629_5,
            0.001_779_281_986_727_099_7,
            -1.003_472_721_878_142_5,
        ),
        2.100_784_385_935_679,
        &l,
    )
    .unwrap();
    let mut track = vec![cur.sample(0.0).state()];
    for (frac, q) in [
        (0.767_779_939_422_277_5, 2.845_872_136_709_268),
        (0.979_462_345_267_711_7, 0.0),
    ] {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let k_pre = ((frac * cur.duration()) / DT).floor() as usize;
        for k in 1..=k_pre {
            track.push(cur.sample(k as f64 * DT).state());
        }
        cur = Profile::plan(*track.last().unwrap(), q, &l).unwrap();
    }
    // The last plan reverses: it cannot be a 0.145 s stop.
    assert!(cur.duration() > 10.0, "{}", cur.duration());
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let k_end = (cur.duration() / DT).ceil() as usize + 3;
    for k in 1..=k_end {
        track.push(cur.sample(k as f64 * DT).state());
    }
    check_samples(&track, &l, 1e-9, true).unwrap();
    assert_eq!(*track.last().unwrap(), AxisState::at_rest(0.0));
}

/// Moving f32 starts where no closed-form candidate passed its verification (found by
/// a random search over 20,000 six-joint starts up to 8× outside the limits): the plan falls back on the scan and is continuous.
#[test]
fn regression_unverified_closed_form_falls_back_on_the_scan() {
    type S = AxisState<f32>;
    type Joints6 = ([S; 6], [f32; 6], [AxisLimits<f32>; 6]);
    let l = |v: f32, a: f32, j: f32| AxisLimits::new(v, a, j).unwrap();
    let cases: [Joints6; 2] = [
        (
            [
                S::new(-0.319_071_08, -3.388_995_6, -6.186_528_7),
                S::new(0.192_317_08, 3.787_147, 88.825_95),
                S::new(0.438_266_2, 4.079_965, -136.944_63),
                S::new(-0.725_949_5, 1.634_672_2, -6.122_025),
                S::new(0.350_075_6, -3.362_976_6, 2.658_255_8),
                S::new(-1.806_493_4, 5.444_564, -37.453_537),
            ],
            [
                -2.349_412_7,
                2.607_456_2,
                0.433_780_88,
                2.165_226,
                -2.143_811_2,
                2.947_778_7,
            ],
            [
                l(0.443_155_65, 0.837_729_93, 8.072_447),
                l(0.473_393_38, 11.103_244, 6.667_391),
                l(0.509_995_64, 19.522_56, 2.230_177_2),
                l(0.505_951_6, 3.206_593_3, 210.497_18),
                l(0.528_114_14, 7.361_673_4, 2.763_784_6),
                l(1.292_847_5, 9.303_904, 143.601_3),
            ],
        ),
        (
            [
                S::new(0.094_972_73, -5.373_951, -46.797_93),
                S::new(-1.646_195_8, -13.860_624, -8.184_426),
                S::new(-1.296_370_6, -5.724_822, -106.884_605),
                S::new(0.685_379_86, -21.066_624, 24.237_019),
                S::new(-0.647_377_7, 0.736_170_4, -4.246_26),
                S::new(-0.758_138_7, 6.028_032, -0.131_426_9),
            ],
            [
                -0.087_311_566,
                -1.645_327,
                2.150_165_6,
                -0.366_476_95,
                -0.642_433_2,
                0.334_712_83,
            ],
            [
                l(0.671_743_87, 10.753_579, 52.311_523),
                l(1.732_578, 2.749_371, 51.768_173),
                l(0.846_901_1, 18.782_179, 2.742_599_2),
                l(2.633_328, 3.029_627_3, 57.966_11),
                l(0.375_682_06, 4.436_722_8, 9.449_403),
                l(0.753_504, 0.540_113_45, 105.840_18),
            ],
        ),
    ];
    for (start, target, limits) in cases {
        let traj = JointTrajectory::plan(&start, &target, &limits).unwrap();
        for i in 0..6 {
            let p = &traj.profiles()[i];
            let s = AxisState::new(
                f64::from(start[i].position),
                f64::from(start[i].velocity),
                f64::from(start[i].acceleration),
            );
            let l64 = AxisLimits::new(
                f64::from(limits[i].velocity),
                f64::from(limits[i].acceleration),
                f64::from(limits[i].jerk),
            )
            .unwrap();
            check_continuity(
                |t| {
                    #[allow(clippy::cast_possible_truncation)]
                    let x = p.sample(t as f32).state();
                    AxisState::new(
                        f64::from(x.position),
                        f64::from(x.velocity),
                        f64::from(x.acceleration),
                    )
                },
                f64::from(traj.duration()),
                speed_bound(&s, &l64),
                f64::from(target[i]),
                1e-4,
            )
            .unwrap();
        }
    }
}

/// splitmix64 in `[0, 1)`: the same cases every run.
fn unit(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    #[allow(clippy::cast_precision_loss)]
    let x = ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64;
    x
}

/// Six joints from a moving state, arm-like limits, in `T`.
fn moving_case<T: Real>(r: &mut u64) -> ([AxisState<T>; 6], [T; 6], [AxisLimits<T>; 6]) {
    let mut range = |lo: f64, hi: f64| lo + (hi - lo) * unit(r);
    let mut st = [AxisState::at_rest(T::zero()); 6];
    let mut tg = [T::zero(); 6];
    let mut li = [cast_limits::<T>(&lim(1.0, 1.0, 1.0)); 6];
    for k in 0..6 {
        let l = lim(range(1.0, 3.15), range(5.0, 15.0), range(50.0, 200.0));
        let s = AxisState::new(
            range(-2.5, 2.5),
            range(-0.8, 0.8) * l.velocity,
            range(-0.8, 0.8) * l.acceleration,
        );
        li[k] = cast_limits::<T>(&l);
        st[k] = cast_state::<T>(&s);
        tg[k] = T::of_f64(range(-2.5, 2.5));
    }
    (st, tg, li)
}

fn replan_matches<T: Real>(seed: u64) {
    let mut r = seed;
    let (st, tg, li) = moving_case::<T>(&mut r);
    let mut traj = JointTrajectory::plan(&st, &tg, &li).unwrap();
    for _ in 0..500 {
        // From the state a controller re-plans from: the trajectory it follows.
        let t = T::of_f64(unit(&mut r)) * traj.duration();
        let from = traj.sample(t).map(|s| s.state());
        let (_, goal, _) = moving_case::<T>(&mut r);
        let by_value = JointTrajectory::plan(&from, &goal, &li).unwrap();
        traj.replan(&from, &goal, &li).unwrap();
        assert_eq!(traj, by_value, "{from:?} -> {goal:?}");
        // A target that cannot be planned: refused, the trajectory kept.
        let mut bad = goal;
        bad[3] = T::of_f64(f64::NAN);
        assert_eq!(
            traj.replan(&from, &bad, &li),
            Err(TrajectoryError::NonFinite)
        );
        assert_eq!(traj, by_value);
    }
}

/// In place, the re-plan is the by-value plan bit for bit (f64 and f32), from states
/// sampled on the trajectory it replaces; a re-plan that fails leaves the trajectory
/// as it was.
#[test]
fn replan_in_place_equals_plan_and_keeps_the_trajectory_on_an_error() {
    replan_matches::<f64>(0xA11CE);
    replan_matches::<f32>(0xB0B);
}
