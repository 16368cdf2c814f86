//! Shared generators, oracles and arms for the core's integration tests.
#![allow(dead_code)]

use chasles_core::{twist, Chain, Joints, Pose, Real, Twist, Vec3};
use proptest::prelude::*;

#[allow(unused_imports)] // Not every test binary uses every fixture.
pub use chasles_testkit::fixtures::{panda_with, rotation, unit, ur5_unlimited, ur5_with};
#[allow(unused_imports)] // Not every test binary draws random numbers.
pub use chasles_testkit::rng::Rng;

/// Raw material for one joint: kind selector, axis, point, pitch selector.
#[derive(Clone, Debug)]
pub struct JointSpec {
    pub prismatic: bool,
    pub axis: (f64, f64),
    pub point: [f64; 3],
}

/// Raw material for a chain of up to 8 joints plus a home pose and a configuration.
#[derive(Clone, Debug)]
pub struct ChainSpec {
    pub joints: Vec<JointSpec>,
    pub home_rot: (f64, f64, f64),
    pub home_p: [f64; 3],
    pub q: Vec<f64>,
}

pub fn joint_spec() -> impl Strategy<Value = JointSpec> {
    (
        prop::bool::weighted(0.25),
        (0.0..1.0f64, 0.0..1.0f64),
        prop::array::uniform3(-1.0..1.0f64),
    )
        .prop_map(|(prismatic, axis, point)| JointSpec {
            prismatic,
            axis,
            point,
        })
}

/// Chains of 1..=8 joints, mixed revolute/prismatic, random home pose and configuration.
pub fn chain_spec() -> impl Strategy<Value = ChainSpec> {
    (1usize..=8).prop_flat_map(|n| {
        (
            prop::collection::vec(joint_spec(), n),
            (0.0..1.0f64, 0.0..1.0f64, 0.0..std::f64::consts::PI),
            prop::array::uniform3(-1.0..1.0f64),
            prop::collection::vec(-std::f64::consts::PI..std::f64::consts::PI, n),
        )
            .prop_map(|(joints, home_rot, home_p, q)| ChainSpec {
                joints,
                home_rot,
                home_p,
                q,
            })
    })
}

impl ChainSpec {
    /// The chain as `Chain<T, N>` (N must equal the number of joints).
    pub fn chain<T: Real, const N: usize>(&self) -> Chain<T, N> {
        assert_eq!(self.joints.len(), N);
        let screws: [Twist<f64>; N] = core::array::from_fn(|i| {
            let j = &self.joints[i];
            let a = unit(j.axis.0, j.axis.1);
            if j.prismatic {
                twist::prismatic(&a)
            } else {
                twist::revolute(&a, &Vec3::from(j.point))
            }
        });
        let home = Pose::new(
            rotation(self.home_rot.0, self.home_rot.1, self.home_rot.2),
            Vec3::from(self.home_p),
        );
        Chain::<f64, N>::new(screws, home)
            .expect("valid random chain")
            .cast()
    }

    pub fn q<T: Real, const N: usize>(&self) -> Joints<T, N> {
        Joints::<T, N>::from_fn(|i, _| T::of_f64(self.q[i]))
    }
}

/// Calls `$body` with `N` bound to the spec's joint count (1..=8).
#[macro_export]
macro_rules! with_n {
    ($n:expr, $f:ident, $($arg:expr),*) => {
        match $n {
            1 => $f::<1>($($arg),*),
            2 => $f::<2>($($arg),*),
            3 => $f::<3>($($arg),*),
            4 => $f::<4>($($arg),*),
            5 => $f::<5>($($arg),*),
            6 => $f::<6>($($arg),*),
            7 => $f::<7>($($arg),*),
            8 => $f::<8>($($arg),*),
            n => panic!("unsupported joint count {n}"),
        }
    };
}
