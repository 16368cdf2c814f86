//! The tests' pseudo-random generators, one definition for every test suite of the
//! workspace (the core's, the firmware's, the end-to-end tests, the benchmarks and the
//! host's examples). Fixed seeds, so every run draws the same cases; not the core's own
//! generator (that one is crate-private in `core/src/rng.rs`).

use chasles_core::{Joints, Vec3};

/// The tests' one pseudo-random generator: xorshift64 (shifts 13, 7, 17), fixed seeds
/// so every run draws the same cases.
pub struct Rng(pub u64);

impl Rng {
    /// The next 64-bit output.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// The next number in `[0, 1)` (53 random bits).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in `[−a, a)`.
    pub fn symmetric(&mut self, a: f64) -> f64 {
        (2.0 * self.unit() - 1.0) * a
    }

    /// Each joint uniform in `[−a, a)` ([`symmetric`](Self::symmetric)).
    pub fn joints<const N: usize>(&mut self, a: f64) -> Joints<f64, N> {
        Joints::from_fn(|_, _| self.symmetric(a))
    }

    /// Each joint uniform in `[lo, hi)` ([`range`](Self::range)).
    pub fn joints_in<const N: usize>(&mut self, lo: f64, hi: f64) -> Joints<f64, N> {
        Joints::from_fn(|_, _| self.range(lo, hi))
    }

    /// Each coordinate uniform in `[−a, a)`.
    pub fn vec3(&mut self, a: f64) -> Vec3<f64> {
        Vec3::new(self.symmetric(a), self.symmetric(a), self.symmetric(a))
    }

    /// A unit vector: a [`vec3`](Self::vec3) of norm over 0.2, normalised.
    pub fn unit_vec3(&mut self) -> Vec3<f64> {
        loop {
            let v = self.vec3(1.0);
            if v.norm() > 0.2 {
                return v.normalize();
            }
        }
    }
}

/// xorshift32 (shifts 13, 17, 5): the garbage byte streams of the link tests.
pub struct XorShift32(pub u32);

impl XorShift32 {
    /// The next 32-bit output.
    pub fn next_u32(&mut self) -> u32 {
        let x = &mut self.0;
        *x ^= *x << 13;
        *x ^= *x >> 17;
        *x ^= *x << 5;
        *x
    }

    /// The top byte of the next output.
    pub fn byte(&mut self) -> u8 {
        self.next_u32().to_be_bytes()[0]
    }

    /// `n` bytes, each the top byte of one output.
    pub fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.byte()).collect()
    }
}
