//! TEMPORARY STUB (never committed): the API of the trajectory module, naive inside.
#![allow(missing_docs, clippy::all, clippy::pedantic)]
use crate::scalar::{lit, Real};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisLimits<T> {
    pub velocity: T,
    pub acceleration: T,
    pub jerk: T,
}
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisState<T> {
    pub position: T,
    pub velocity: T,
    pub acceleration: T,
}
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrajectoryError {
    NonFinite,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Profile<T> {
    p0: T,
    p1: T,
    v: T,
    a: T,
    ta: T,
    tv: T,
}
impl<T: Real> Profile<T> {
    pub fn plan(
        start: AxisState<T>,
        target: T,
        l: &AxisLimits<T>,
    ) -> Result<Self, TrajectoryError> {
        let d = (target - start.position).abs();
        let mut v = l.velocity;
        let a = l.acceleration;
        let mut ta = v / a;
        if a * ta * ta > d {
            ta = (d / a).sqrt();
            v = a * ta;
        }
        let tv = if v > T::zero() {
            (d - a * ta * ta) / v
        } else {
            T::zero()
        };
        Ok(Self {
            p0: start.position,
            p1: target,
            v,
            a,
            ta,
            tv,
        })
    }
    pub fn duration(&self) -> T {
        self.ta + self.ta + self.tv
    }
    pub fn sample(&self, t: T) -> AxisState<T> {
        let s = if self.p1 >= self.p0 {
            T::one()
        } else {
            -T::one()
        };
        let t = t.max(T::zero()).min(self.duration());
        let h = lit::<T>(0.5);
        let (p, v, a) = if t < self.ta {
            (h * self.a * t * t, self.a * t, self.a)
        } else if t < self.ta + self.tv {
            (
                h * self.a * self.ta * self.ta + self.v * (t - self.ta),
                self.v,
                T::zero(),
            )
        } else {
            let r = self.duration() - t;
            (
                (self.p1 - self.p0).abs() - h * self.a * r * r,
                self.a * r,
                -self.a,
            )
        };
        AxisState {
            position: self.p0 + s * p,
            velocity: s * v,
            acceleration: s * a,
        }
    }
}
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointTrajectory<T, const N: usize> {
    p: [Profile<T>; N],
    d: T,
}
impl<T: Real, const N: usize> JointTrajectory<T, N> {
    pub fn plan(
        start: &[AxisState<T>; N],
        target: &[T; N],
        l: &[AxisLimits<T>; N],
    ) -> Result<Self, TrajectoryError> {
        let mut p = [Profile {
            p0: T::zero(),
            p1: T::zero(),
            v: T::zero(),
            a: T::zero(),
            ta: T::zero(),
            tv: T::zero(),
        }; N];
        let mut d = T::zero();
        for i in 0..N {
            p[i] = Profile::plan(start[i], target[i], &l[i])?;
            d = d.max(p[i].duration());
        }
        Ok(Self { p, d })
    }
    pub fn duration(&self) -> T {
        self.d
    }
    pub fn sample(&self, t: T) -> [AxisState<T>; N] {
        core::array::from_fn(|i| self.p[i].sample(t))
    }
}
pub fn velocity_step<T: Real>(
    s: AxisState<T>,
    target: T,
    l: &AxisLimits<T>,
    dt: T,
) -> AxisState<T> {
    let dv = (target - s.velocity)
        .max(-l.acceleration * dt)
        .min(l.acceleration * dt);
    let v = s.velocity + dv;
    AxisState {
        position: s.position + v * dt,
        velocity: v,
        acceleration: dv / dt,
    }
}
pub fn braking_speed<T: Real>(d: T, l: &AxisLimits<T>) -> T {
    (lit::<T>(2.0) * l.acceleration * d).sqrt()
}
