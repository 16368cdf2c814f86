//! Runtime-sized wrappers of the core's fixed-size dynamic models and trajectories, as
//! `chasles_host::AnyChain` wraps chains: one enum variant per joint count, one copy of
//! each algorithm.

use chasles_core::trajectory::JointTrajectory;
use chasles_core::DynamicChain;

macro_rules! any_n {
    ($(#[$doc:meta])* $name:ident, $inner:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq)]
        #[allow(clippy::large_enum_variant, missing_docs)]
        pub enum $name {
            N1($inner<f64, 1>),
            N2($inner<f64, 2>),
            N3($inner<f64, 3>),
            N4($inner<f64, 4>),
            N5($inner<f64, 5>),
            N6($inner<f64, 6>),
            N7($inner<f64, 7>),
            N8($inner<f64, 8>),
        }
        impl From<$inner<f64, 1>> for $name { fn from(x: $inner<f64, 1>) -> Self { Self::N1(x) } }
        impl From<$inner<f64, 2>> for $name { fn from(x: $inner<f64, 2>) -> Self { Self::N2(x) } }
        impl From<$inner<f64, 3>> for $name { fn from(x: $inner<f64, 3>) -> Self { Self::N3(x) } }
        impl From<$inner<f64, 4>> for $name { fn from(x: $inner<f64, 4>) -> Self { Self::N4(x) } }
        impl From<$inner<f64, 5>> for $name { fn from(x: $inner<f64, 5>) -> Self { Self::N5(x) } }
        impl From<$inner<f64, 6>> for $name { fn from(x: $inner<f64, 6>) -> Self { Self::N6(x) } }
        impl From<$inner<f64, 7>> for $name { fn from(x: $inner<f64, 7>) -> Self { Self::N7(x) } }
        impl From<$inner<f64, 8>> for $name { fn from(x: $inner<f64, 8>) -> Self { Self::N8(x) } }

    };
}

any_n!(
    /// A `DynamicChain<f64, N>` for any `N` in `1..=8`.
    AnyDynamics,
    DynamicChain
);
any_n!(
    /// A `JointTrajectory<f64, N>` for any `N` in `1..=8`.
    AnyTrajectory,
    JointTrajectory
);

/// Runs `body` on the value inside an [`AnyDynamics`], whatever its joint count.
macro_rules! with_dynamics {
    ($any:expr, $v:ident => $body:expr) => {
        match $any {
            $crate::anyn::AnyDynamics::N1($v) => $body,
            $crate::anyn::AnyDynamics::N2($v) => $body,
            $crate::anyn::AnyDynamics::N3($v) => $body,
            $crate::anyn::AnyDynamics::N4($v) => $body,
            $crate::anyn::AnyDynamics::N5($v) => $body,
            $crate::anyn::AnyDynamics::N6($v) => $body,
            $crate::anyn::AnyDynamics::N7($v) => $body,
            $crate::anyn::AnyDynamics::N8($v) => $body,
        }
    };
}
pub(crate) use with_dynamics;

/// Runs `body` on the value inside an [`AnyTrajectory`], whatever its joint count.
macro_rules! with_trajectory {
    ($any:expr, $v:ident => $body:expr) => {
        match $any {
            $crate::anyn::AnyTrajectory::N1($v) => $body,
            $crate::anyn::AnyTrajectory::N2($v) => $body,
            $crate::anyn::AnyTrajectory::N3($v) => $body,
            $crate::anyn::AnyTrajectory::N4($v) => $body,
            $crate::anyn::AnyTrajectory::N5($v) => $body,
            $crate::anyn::AnyTrajectory::N6($v) => $body,
            $crate::anyn::AnyTrajectory::N7($v) => $body,
            $crate::anyn::AnyTrajectory::N8($v) => $body,
        }
    };
}
pub(crate) use with_trajectory;

/// Runs `body` with the const `N` bound to the runtime joint count `n` (1 to 8);
/// `otherwise` for any other count.
macro_rules! by_dof {
    ($n:expr, $N:ident => $body:expr, _ => $otherwise:expr) => {
        match $n {
            1 => {
                const $N: usize = 1;
                $body
            }
            2 => {
                const $N: usize = 2;
                $body
            }
            3 => {
                const $N: usize = 3;
                $body
            }
            4 => {
                const $N: usize = 4;
                $body
            }
            5 => {
                const $N: usize = 5;
                $body
            }
            6 => {
                const $N: usize = 6;
                $body
            }
            7 => {
                const $N: usize = 7;
                $body
            }
            8 => {
                const $N: usize = 8;
                $body
            }
            _ => $otherwise,
        }
    };
}
pub(crate) use by_dof;
