//! Paden–Kahan subproblems: random instances with known answers reproduce the geometry
//! (f64 to 1e-12, f32 to 1e-4), and every degenerate case is an explicit variant.

use chasles_core::ik::subproblems::{angle_about, sp1, sp2, sp3, sp4, Solutions};
use chasles_core::so3::exp_unit;
use chasles_core::{wrap_angle, Vec3};

mod common;
use common::Rng;

fn rot_about(w: &Vec3<f64>, r: &Vec3<f64>, t: f64, p: &Vec3<f64>) -> Vec3<f64> {
    exp_unit(w, t) * (p - r) + r
}

#[test]
fn sp1_random_instances() {
    let mut g = Rng(1);
    for _ in 0..10_000 {
        let (w, r, p) = (g.unit_vec3(), g.vec3(2.0), g.vec3(2.0));
        let t = g.symmetric(3.1);
        let q = rot_about(&w, &r, t, &p);
        match sp1(&w, &r, &p, &q) {
            Solutions::One(x) => {
                assert!((rot_about(&w, &r, x, &p) - q).norm() < 1e-12);
                assert!(wrap_angle(x - t).abs() < 1e-9);
            }
            s => panic!("{s:?}"),
        }
    }
    // f32
    let (w, r, p) = (
        Vec3::new(0.0f32, 0.6, 0.8),
        Vec3::new(0.1f32, 0.2, 0.3),
        Vec3::new(1.0f32, -0.5, 0.2),
    );
    let q = exp_unit(&w, 0.7f32) * (p - r) + r;
    let x = sp1(&w, &r, &p, &q).first();
    assert!((x - 0.7).abs() < 1e-4);
}

#[test]
fn sp1_degenerate_cases() {
    let w = Vec3::z();
    let r = Vec3::zeros();
    // p on the axis, q = p: every angle.
    let p = Vec3::new(0.0, 0.0, 1.0);
    assert_eq!(sp1(&w, &r, &p, &p), Solutions::Infinite(0.0));
    // p on the axis, q elsewhere: no angle helps.
    assert_eq!(sp1(&w, &r, &p, &Vec3::x()), Solutions::Approximate(0.0));
    // Different radius: least squares, the angle of closest approach.
    let s = sp1(&w, &r, &Vec3::x(), &Vec3::new(0.0, 2.0, 0.0));
    assert_eq!(s, Solutions::Approximate(core::f64::consts::FRAC_PI_2));
    // Different height: least squares too.
    let s = sp1(&w, &r, &Vec3::x(), &Vec3::new(-1.0, 0.0, 0.5));
    match s {
        Solutions::Approximate(x) => assert!((x.abs() - core::f64::consts::PI).abs() < 1e-12),
        s => panic!("{s:?}"),
    }
}

#[test]
fn sp2_random_instances() {
    let mut g = Rng(2);
    let mut two = 0;
    for _ in 0..10_000 {
        let (w1, w2, r, p) = (g.unit_vec3(), g.unit_vec3(), g.vec3(2.0), g.vec3(2.0));
        let (t1, t2) = (g.symmetric(3.1), g.symmetric(3.1));
        let q = exp_unit(&w1, t1) * exp_unit(&w2, t2) * (p - r) + r;
        let s = sp2(&w1, &w2, &r, &p, &q);
        let (arr, n) = s.to_array();
        assert!(s.is_exact(), "{s:?}");
        let mut found = false;
        for &(a, b) in arr.iter().take(n) {
            let qq = exp_unit(&w1, a) * exp_unit(&w2, b) * (p - r) + r;
            assert!(
                (qq - q).norm() < 1e-12 * (1.0 + q.norm()) * 10.0,
                "{}",
                (qq - q).norm()
            );
            found |= wrap_angle(a - t1).abs() < 1e-6 && wrap_angle(b - t2).abs() < 1e-6;
        }
        if matches!(s, Solutions::Two(..)) {
            two += 1;
            assert!(found);
        }
    }
    assert!(two > 9_900);
}

#[test]
fn sp2_degenerate_cases() {
    let (x, y, z) = (Vec3::x(), Vec3::y(), Vec3::z());
    let r = Vec3::zeros();
    // Tangency: one solution. Rotate x about y then z: reachable set; v = x itself
    // at (0,0) is generic. Choose u on the cone edge: u = z·1, v = z → γ = 0.
    let s = sp2(&z, &y, &r, &x, &Vec3::new(0.0, 1.0, 0.0));
    assert!(s.is_exact());
    // p on axis 2: θ2 free.
    let s = sp2(&z, &y, &r, &y, &x);
    assert!(matches!(s, Solutions::Infinite(_)), "{s:?}");
    let (a, b) = s.first();
    assert!((exp_unit(&z, a) * exp_unit(&y, b) * y - x).norm() < 1e-12);
    // Norm mismatch: approximate.
    assert!(matches!(
        sp2(&z, &y, &r, &x, &(y * 2.0)),
        Solutions::Approximate(_)
    ));
    // Unreachable direction (γ² < 0): rotating x about x (ω₂ = x) then z can't reach z.
    let s = sp2(&z, &x, &r, &Vec3::new(1.0, 0.0, 0.0), &z);
    assert!(
        matches!(s, Solutions::Approximate(_) | Solutions::Infinite(_)),
        "{s:?}"
    );
    let s = sp2(
        &z,
        &x,
        &r,
        &Vec3::new(0.6, 0.8, 0.0),
        &Vec3::new(0.0, 0.0, 1.0),
    );
    assert!(matches!(s, Solutions::Approximate(_)), "{s:?}");
    // Collinear axes: only θ1 + θ2 matters.
    let s = sp2(&z, &z, &r, &x, &y);
    match s {
        Solutions::Infinite((a, b)) => {
            assert!((a + b - core::f64::consts::FRAC_PI_2).abs() < 1e-12)
        }
        s => panic!("{s:?}"),
    }
}

#[test]
fn sp3_random_instances_and_degenerate_cases() {
    let mut g = Rng(3);
    for _ in 0..10_000 {
        let (w, r, p, q) = (g.unit_vec3(), g.vec3(2.0), g.vec3(2.0), g.vec3(2.0));
        let t = g.symmetric(3.1);
        let d = (q - rot_about(&w, &r, t, &p)).norm();
        let s = sp3(&w, &r, &p, &q, d);
        let (arr, n) = s.to_array();
        assert!(s.is_exact() && n == 2, "{s:?}");
        let mut found = false;
        for &x in arr.iter().take(n) {
            let e = ((q - rot_about(&w, &r, x, &p)).norm() - d).abs();
            assert!(e < 1e-12 * 10.0, "{e}");
            found |= wrap_angle(x - t).abs() < 1e-6;
        }
        assert!(found);
    }
    let (z, r) = (Vec3::z(), Vec3::zeros());
    let p = Vec3::x();
    let q = Vec3::new(3.0, 0.0, 0.0);
    // Tangency: closest distance 2 at θ = 0, farthest 4 at θ = π.
    assert!(
        matches!(sp3(&z, &r, &p, &q, 2.0f64), Solutions::Two(a, b) if a.abs() < 1e-7 && b.abs() < 1e-7)
    );
    // Too close / too far: the closest answer, flagged.
    assert_eq!(sp3(&z, &r, &p, &q, 1.0), Solutions::Approximate(0.0));
    assert!(
        matches!(sp3(&z, &r, &p, &q, 5.0f64), Solutions::Approximate(a) if (a.abs() - core::f64::consts::PI).abs() < 1e-12)
    );
    // p on the axis: the distance never changes.
    let on = Vec3::new(0.0, 0.0, 1.0);
    let d = (q - on).norm();
    assert_eq!(sp3(&z, &r, &on, &q, d), Solutions::Infinite(0.0));
    assert_eq!(sp3(&z, &r, &on, &q, d + 0.5), Solutions::Approximate(0.0));
}

#[test]
fn sp4_and_angle_about() {
    let mut g = Rng(4);
    for _ in 0..10_000 {
        let (h, w, r, p) = (g.unit_vec3(), g.unit_vec3(), g.vec3(2.0), g.vec3(2.0));
        let t = g.symmetric(3.1);
        let d = h.dot(&(exp_unit(&w, t) * (p - r)));
        let s = sp4(&h, &w, &r, &p, d);
        let (arr, n) = s.to_array();
        assert!(s.is_exact(), "{s:?}");
        let mut found = false;
        for &x in arr.iter().take(n) {
            assert!((h.dot(&(exp_unit(&w, x) * (p - r))) - d).abs() < 1e-12);
            found |= wrap_angle(x - t).abs() < 1e-6;
        }
        assert!(found);
        let m = exp_unit(&w, t);
        assert!(wrap_angle(angle_about(&w, &m) - t).abs() < 1e-12);
    }
    // Out of reach, and θ-independent cases.
    let (z, x, r) = (Vec3::z(), Vec3::x(), Vec3::zeros());
    assert!(matches!(sp4(&x, &z, &r, &x, 2.0f64), Solutions::Approximate(a) if a.abs() < 1e-12));
    assert_eq!(sp4(&z, &z, &r, &x, 0.0), Solutions::Infinite(0.0));
    assert_eq!(sp4(&z, &z, &r, &x, 1.0), Solutions::Approximate(0.0));
}
