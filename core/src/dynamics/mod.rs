//! Rigid-body dynamics of a serial chain: inverse dynamics by the recursive
//! Newton–Euler algorithm, gravity torques, Coriolis and centrifugal torques, the
//! joint-space mass matrix by the composite-rigid-body algorithm, and forward dynamics
//! by a Cholesky factorisation of the mass matrix. `no_std`, heap-free, fixed `N`.
//!
//! ```text
//!   τ = M(q) q̈ + C(q, q̇) q̇ + g(q) + J^b(q)ᵀ F_tip
//! ```
//!
//! Conventions (`docs/design.md` §6): each link's inertia is a mass `m`, centre of mass `c` and
//! rotational inertia `I_c` about the centre of mass; its spatial inertia on `(v, ω)`
//! twists is `[[m 1, −m ĉ], [m ĉ, I_c − m ĉ ĉ]]`. Gravity is a base-frame vector,
//! default `(0, 0, −9.81)` m/s². `F_tip = (f, τ)` is the wrench the tool exerts on its
//! environment, in the tool (body) frame.
//!
//! ## How it is computed
//!
//! The product of exponentials makes the base frame the natural one: at `q`, joint
//! `i`'s spatial screw is `S_i = Ad_{e^{ξ̂₁θ₁}⋯e^{ξ̂_{i−1}θ_{i−1}}} ξ_i` (the spatial
//! Jacobian column) and link `i`'s inertia is its home inertia (stored in base
//! coordinates) moved by `e^{ξ̂₁θ₁}⋯e^{ξ̂_iθ_i}`. The recursive Newton–Euler algorithm of
//! Lynch & Park §8.3, written with every twist and wrench in base coordinates, is then:
//!
//! ```text
//!   V₀ = 0,  V̇₀ = (−g, 0)                        (gravity as a base acceleration)
//!   V_i = V_{i−1} + S_i q̇_i
//!   V̇_i = V̇_{i−1} + S_i q̈_i + ad_{V_i} S_i q̇_i
//!   F_{N+1} = Ad_{g_st⁻¹}ᵀ F_tip
//!   F_i = F_{i+1} + G_i V̇_i − ad_{V_i}ᵀ G_i V_i,   τ_i = S_iᵀ F_i
//! ```
//!
//! with `ad_V = [[ω̂, v̂], [0, ω̂]]` for `V = (v, ω)` and `G_i` link `i`'s spatial inertia
//! about the base origin. No per-link frame changes are needed: the link frames enter
//! only once, when the inertias are moved into the base frame at construction. The mass
//! matrix is `M_ij = S_iᵀ G^C_{max(i,j)} S_j` with the composite inertias
//! `G^C_j = Σ_{k≥j} G_k`, which in one frame are plain sums.
//!
//! ## Example: a pendulum
//!
//! ```
//! use chasles_core::{twist, Chain, DynamicChain, Joints, LinkInertia, Mat3, Pose, Vec3};
//!
//! // One revolute joint about y at the origin; a 2 kg point mass 0.5 m along x.
//! let chain = Chain::<f64, 1>::new(
//!     [twist::revolute(&Vec3::y(), &Vec3::zeros())],
//!     Pose::from_translation(Vec3::new(0.5, 0.0, 0.0)),
//! )?;
//! let bob = LinkInertia::point_mass(2.0, Vec3::new(0.5, 0.0, 0.0))?;
//! let arm = DynamicChain::new(chain, &[Pose::identity()], &[bob])?;
//! // Holding it horizontal takes m g l; turning about +y lowers it, so the torque is −.
//! let g = arm.gravity_torques(&Joints::<f64, 1>::new(0.0));
//! assert!((g[0] + 2.0 * 9.81 * 0.5).abs() < 1e-12);
//! // M = m l².
//! let m = arm.mass_matrix(&Joints::<f64, 1>::new(0.3));
//! assert!((m[(0, 0)] - 2.0 * 0.25).abs() < 1e-12);
//! # Ok::<(), Box<dyn core::error::Error>>(())
//! ```

mod inertia;

use core::fmt;

use nalgebra::SMatrix;

pub use inertia::{InertiaError, LinkInertia};

use crate::chain::Chain;
use crate::pose::Pose;
use crate::scalar::{lit, Joints, Mat3, Real, Vec3};
use crate::spatial::{Twist, Wrench};
use crate::twist;

/// The `N × N` joint-space mass matrix.
pub type MassMatrix<T, const N: usize> = SMatrix<T, N, N>;

/// Why a dynamic model cannot be built, or a forward-dynamics step not taken.
/// Exhaustive, as the core's other errors: the wire protocol maps every variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DynamicsError {
    /// A link's inertia is not physical.
    Inertia {
        /// The link (zero-based; link `i` is moved by joint `i`).
        link: u8,
        /// What is wrong with it.
        error: InertiaError,
    },
    /// A link's home frame is not finite or not a rigid transform.
    LinkFrame {
        /// The link.
        link: u8,
    },
    /// Every link is massless and has no rotational inertia: the model has no dynamics.
    NoInertia,
    /// The gravity vector is not finite.
    NonFiniteGravity,
    /// The mass matrix is not numerically positive definite at this configuration (a
    /// joint moves no inertia), so forward dynamics is undefined.
    SingularMassMatrix,
}

impl fmt::Display for DynamicsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Inertia { link, error } => write!(f, "link {link}: {error}"),
            Self::LinkFrame { link } => {
                write!(f, "link {link}: home frame is not a finite rigid transform")
            }
            Self::NoInertia => f.write_str("no link has mass or rotational inertia"),
            Self::NonFiniteGravity => f.write_str("gravity vector is not finite"),
            Self::SingularMassMatrix => {
                f.write_str("mass matrix is not positive definite (a joint moves no inertia)")
            }
        }
    }
}

impl core::error::Error for DynamicsError {}

/// Standard gravity, `(0, 0, −9.81)` m/s², in the base frame.
#[must_use]
pub fn default_gravity<T: Real>() -> Vec3<T> {
    Vec3::new(T::zero(), T::zero(), lit(-9.81))
}

/// `l` validated again by [`LinkInertia::new`] (out of line in an MCU image: the
/// per-link loop unrolls to calls, not to N copies of the validation).
#[cfg_attr(target_os = "none", inline(never))]
fn recheck<T: Real>(l: &mut LinkInertia<T>) -> Result<(), InertiaError> {
    *l = LinkInertia::new(l.mass(), l.com(), l.inertia())?;
    Ok(())
}

/// A [`Chain`] with the inertia of each moving link: link `i` is the rigid body that
/// joint `i` moves (together with everything fixed to it, up to joint `i + 1`), and a
/// gravity vector. The inertias are stored in base coordinates at the home
/// configuration (see the [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DynamicChain<T: Real, const N: usize> {
    chain: Chain<T, N>,
    /// Per link, in base coordinates at `q = 0`.
    links: [LinkInertia<T>; N],
    gravity: Vec3<T>,
}

/// Per joint at one configuration: the spatial screw `S_i` and link `i`'s placement
/// `e^{ξ̂₁θ₁}⋯e^{ξ̂_iθ_i}` (which maps its home inertia to its current one).
struct Pass<T: Real, const N: usize> {
    screw: [Twist<T>; N],
    placement: [Pose<T>; N],
    /// `e^{ξ̂₁θ₁}⋯e^{ξ̂ₙθₙ}`.
    last: Pose<T>,
}

impl<T: Real, const N: usize> DynamicChain<T, N> {
    /// The chain with link inertias given in each link's own frame: `frames[i]` maps
    /// link `i`'s coordinates to base coordinates at the home configuration (`M_i`), and
    /// `links[i]` is link `i`'s inertia in those coordinates. Gravity is
    /// [`default_gravity`].
    ///
    /// # Errors
    /// [`DynamicsError::LinkFrame`] for a frame that is not a finite rigid transform,
    /// [`DynamicsError::Inertia`] as [`DynamicChain::from_base_inertias`].
    pub fn new(
        chain: Chain<T, N>,
        frames: &[Pose<T>; N],
        links: &[LinkInertia<T>; N],
    ) -> Result<Self, DynamicsError> {
        let mut base = [LinkInertia::zero(); N];
        for (i, (b, (f, l))) in base
            .iter_mut()
            .zip(frames.iter().zip(links.iter()))
            .enumerate()
        {
            let link = i as u8;
            let f = Pose::try_new(f.rotation, f.translation)
                .map_err(|_| DynamicsError::LinkFrame { link })?;
            *b = l.expressed_in(&f);
        }
        Self::from_base_inertias(chain, &base)
    }

    /// The chain with link inertias given in base coordinates at the home
    /// configuration. Gravity is [`default_gravity`].
    ///
    /// # Errors
    /// [`DynamicsError::Inertia`] naming the first link whose inertia is not physical
    /// (inertias built by [`LinkInertia::new`] always are; this re-checks them after the
    /// change of frame), [`DynamicsError::NoInertia`] when every link is massless
    /// without rotational inertia.
    pub fn from_base_inertias(
        chain: Chain<T, N>,
        links: &[LinkInertia<T>; N],
    ) -> Result<Self, DynamicsError> {
        let mut checked = *links;
        for (i, l) in checked.iter_mut().enumerate() {
            recheck(l).map_err(|error| DynamicsError::Inertia {
                link: i as u8,
                error,
            })?;
        }
        if checked.iter().all(LinkInertia::is_zero) {
            return Err(DynamicsError::NoInertia);
        }
        Ok(Self {
            chain,
            links: checked,
            gravity: default_gravity(),
        })
    }

    /// The same model with another gravity vector (base frame, m/s²).
    ///
    /// # Errors
    /// [`DynamicsError::NonFiniteGravity`].
    pub fn with_gravity(mut self, gravity: Vec3<T>) -> Result<Self, DynamicsError> {
        if !gravity.iter().all(|x| x.is_finite()) {
            return Err(DynamicsError::NonFiniteGravity);
        }
        self.gravity = gravity;
        Ok(self)
    }

    /// The kinematic chain.
    #[must_use]
    pub fn chain(&self) -> &Chain<T, N> {
        &self.chain
    }

    /// The links' inertias in base coordinates at the home configuration.
    #[must_use]
    pub fn home_inertias(&self) -> &[LinkInertia<T>; N] {
        &self.links
    }

    /// The gravity vector (base frame, m/s²).
    #[must_use]
    pub fn gravity(&self) -> Vec3<T> {
        self.gravity
    }

    /// The sum of the links' masses (kg): everything the joints carry.
    #[must_use]
    pub fn total_mass(&self) -> T {
        self.links.iter().fold(T::zero(), |s, l| s + l.mass())
    }

    /// The same model in another precision.
    #[must_use]
    pub fn cast<U: Real>(&self) -> DynamicChain<U, N> {
        DynamicChain {
            chain: self.chain.cast(),
            links: self.links.map(|l| l.cast()),
            gravity: self.gravity.map(crate::scalar::cast),
        }
    }

    /// The forward pass of the product of exponentials: spatial screws and placements.
    #[inline(always)]
    fn pass(&self, q: &Joints<T, N>) -> Pass<T, N> {
        let screws = self.chain.space_screws();
        let mut screw = [Twist::zeros(); N];
        let mut placement = [Pose::identity(); N];
        let mut g = Pose::identity();
        for i in 0..N {
            screw[i] = g.act(&screws[i]);
            g = g.compose(&twist::exp_joint(&screws[i], q[i]));
            placement[i] = g;
        }
        Pass {
            screw,
            placement,
            last: g,
        }
    }

    /// The tip wrench (body frame, exerted by the tool) in base coordinates.
    fn tip_wrench(&self, last: &Pose<T>, tip: Option<&Wrench<T>>) -> Wrench<T> {
        match tip {
            Some(f) => last.compose(self.chain.home()).act(f),
            None => Wrench::zeros(),
        }
    }

    /// The recursive Newton–Euler algorithm with base acceleration `a0` (`(−g, 0)` for
    /// gravity, zero without).
    fn rnea(
        &self,
        q: &Joints<T, N>,
        qd: &Joints<T, N>,
        qdd: &Joints<T, N>,
        a0: &Vec3<T>,
        tip: Option<&Wrench<T>>,
    ) -> Joints<T, N> {
        let p = self.pass(q);
        let mut v = Twist::<T>::zeros();
        let mut a = Twist::from_parts(a0, &Vec3::zeros());
        // The wrench each link needs, G V̇ − ad_Vᵀ G V, in base coordinates.
        let mut need = [Wrench::<T>::zeros(); N];
        for i in 0..N {
            let s = &p.screw[i];
            v += *s * qd[i];
            let (vl, vw) = (v.linear(), v.angular());
            let (sl, sw) = (s.linear(), s.angular());
            // ad_V S = (ω × s_v + v × s_ω, ω × s_ω).
            let ads = Twist::from_parts(&(vw.cross(&sl) + vl.cross(&sw)), &vw.cross(&sw));
            a += *s * qdd[i] + ads * qd[i];
            let (al, aw) = (a.linear(), a.angular());
            let link = &self.links[i];
            let g = &p.placement[i];
            let m = link.mass();
            let c = g.transform_point(&link.com());
            let r = &g.rotation;
            let rot_inertia = |w: &Vec3<T>| r * (link.inertia() * (r.tr_mul(w)));
            // Momentum of V: p = m (v + ω × c), L = c × p + I ω.
            let pm = (vl + vw.cross(&c)) * m;
            let lm = c.cross(&pm) + rot_inertia(&vw);
            // G V̇.
            let pa = (al + aw.cross(&c)) * m;
            let la = c.cross(&pa) + rot_inertia(&aw);
            // − ad_Vᵀ (p, L) = (ω × p, v × p + ω × L).
            need[i] =
                Wrench::from_parts(&(pa + vw.cross(&pm)), &(la + vl.cross(&pm) + vw.cross(&lm)));
        }
        let mut f = self.tip_wrench(&p.last, tip);
        let mut tau = Joints::<T, N>::zeros();
        for i in (0..N).rev() {
            f += need[i];
            tau[i] = f.power(&p.screw[i]);
        }
        tau
    }

    /// Inverse dynamics by the recursive Newton–Euler algorithm:
    /// `τ = M(q) q̈ + C(q, q̇) q̇ + g(q) + J^b(q)ᵀ F_tip`, with the model's gravity and
    /// `tip` the `(f, τ)` wrench the tool exerts on its environment in the tool frame
    /// (none when `None`). Torques for revolute joints (N m), forces for prismatic (N).
    #[must_use]
    pub fn inverse_dynamics(
        &self,
        q: &Joints<T, N>,
        qd: &Joints<T, N>,
        qdd: &Joints<T, N>,
        tip: Option<&Wrench<T>>,
    ) -> Joints<T, N> {
        self.rnea(q, qd, qdd, &(-self.gravity), tip)
    }

    /// Gravity torques `g(q)`: the joint torques that hold the arm still against
    /// gravity. A pass cheaper than [`DynamicChain::inverse_dynamics`] with
    /// `q̇ = q̈ = 0`: each joint carries the weight `Σ_{k≥i} m_k g` acting at the
    /// composite centre of mass of the links beyond it.
    #[must_use]
    pub fn gravity_torques(&self, q: &Joints<T, N>) -> Joints<T, N> {
        let screws = self.chain.space_screws();
        let mut screw = [Twist::<T>::zeros(); N];
        // m_k c_k in base coordinates at q.
        let mut moment = [Vec3::<T>::zeros(); N];
        let mut g = Pose::identity();
        for i in 0..N {
            screw[i] = g.act(&screws[i]);
            g = g.compose(&twist::exp_joint(&screws[i], q[i]));
            let l = &self.links[i];
            moment[i] = g.transform_point(&l.com()) * l.mass();
        }
        let (mut m, mut h) = (T::zero(), Vec3::<T>::zeros());
        let mut tau = Joints::<T, N>::zeros();
        for i in (0..N).rev() {
            m += self.links[i].mass();
            h += moment[i];
            // F = G^C (−g, 0) = (−m g, −h × g).
            let f = Wrench::from_parts(&(-self.gravity * m), &(-h.cross(&self.gravity)));
            tau[i] = f.power(&screw[i]);
        }
        tau
    }

    /// Coriolis and centrifugal torques `C(q, q̇) q̇` (no gravity, no tip wrench).
    #[must_use]
    pub fn coriolis_torques(&self, q: &Joints<T, N>, qd: &Joints<T, N>) -> Joints<T, N> {
        self.rnea(q, qd, &Joints::zeros(), &Vec3::zeros(), None)
    }

    /// The joint-space mass matrix `M(q)` by the composite-rigid-body algorithm;
    /// symmetric, and positive definite when every joint moves some inertia.
    #[must_use]
    pub fn mass_matrix(&self, q: &Joints<T, N>) -> MassMatrix<T, N> {
        let p = self.pass(q);
        let mut out = MassMatrix::<T, N>::zeros();
        // Composite inertia of links j.. about the base origin: m, h = Σ m c, I_o.
        let (mut m, mut h, mut io) = (T::zero(), Vec3::<T>::zeros(), Mat3::<T>::zeros());
        for j in (0..N).rev() {
            let l = &self.links[j];
            let g = &p.placement[j];
            let c = g.transform_point(&l.com());
            let r = &g.rotation;
            let mj = l.mass();
            m += mj;
            h += c * mj;
            io += r * l.inertia() * r.transpose()
                + (Mat3::identity() * c.norm_squared() - c * c.transpose()) * mj;
            let s = &p.screw[j];
            let (sl, sw) = (s.linear(), s.angular());
            // F = G^C S = (m v + ω × h, h × v + I_o ω).
            let f = Wrench::from_parts(&(sl * m + sw.cross(&h)), &(h.cross(&sl) + io * sw));
            for i in 0..=j {
                let x = f.power(&p.screw[i]);
                out[(i, j)] = x;
                out[(j, i)] = x;
            }
        }
        out
    }

    /// Forward dynamics: `q̈ = M(q)⁻¹ (τ − C(q, q̇) q̇ − g(q) − J^bᵀ F_tip)`, by a
    /// Cholesky factorisation of the mass matrix.
    ///
    /// # Errors
    /// [`DynamicsError::SingularMassMatrix`] when `M(q)` is not numerically positive
    /// definite (or not finite).
    pub fn forward_dynamics(
        &self,
        q: &Joints<T, N>,
        qd: &Joints<T, N>,
        tau: &Joints<T, N>,
        tip: Option<&Wrench<T>>,
    ) -> Result<Joints<T, N>, DynamicsError> {
        let bias = self.rnea(q, qd, &Joints::zeros(), &(-self.gravity), tip);
        let m = self.mass_matrix(q);
        let mut x = tau - bias;
        cholesky_solve(m, &mut x)?;
        Ok(x)
    }
}

/// Solves `A x = b` in place for a symmetric positive-definite `A` by `A = L Lᵀ`. A
/// pivot at or below `N · ε · max diag(A)` counts as not positive definite.
///
/// # Errors
/// [`DynamicsError::SingularMassMatrix`].
pub(crate) fn cholesky_solve<T: Real, const N: usize>(
    mut a: MassMatrix<T, N>,
    b: &mut Joints<T, N>,
) -> Result<(), DynamicsError> {
    let scale = (0..N).fold(T::zero(), |s, i| s.max(a[(i, i)]));
    let floor = scale * T::default_epsilon() * lit::<T>(N as f64);
    if !a.iter().all(|x| x.is_finite()) || scale <= T::zero() {
        return Err(DynamicsError::SingularMassMatrix);
    }
    // Lower triangle of `a` becomes L.
    for j in 0..N {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if d.partial_cmp(&floor) != Some(core::cmp::Ordering::Greater) {
            return Err(DynamicsError::SingularMassMatrix);
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..N {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    // L y = b, then Lᵀ x = y.
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= a[(i, k)] * b[k];
        }
        b[i] = s / a[(i, i)];
    }
    for i in (0..N).rev() {
        let mut s = b[i];
        for k in i + 1..N {
            s -= a[(k, i)] * b[k];
        }
        b[i] = s / a[(i, i)];
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_rejects_singular_and_solves() {
        let a = MassMatrix::<f64, 2>::new(4.0, 2.0, 2.0, 3.0);
        let mut b = Joints::<f64, 2>::new(1.0, 2.0);
        cholesky_solve(a, &mut b).unwrap();
        assert!((a * b - Joints::<f64, 2>::new(1.0, 2.0)).amax() < 1e-15);
        let s = MassMatrix::<f64, 2>::new(1.0, 1.0, 1.0, 1.0);
        assert_eq!(
            cholesky_solve(s, &mut b),
            Err(DynamicsError::SingularMassMatrix)
        );
        let mut nan = MassMatrix::<f64, 2>::identity();
        nan[(1, 0)] = f64::NAN;
        assert_eq!(
            cholesky_solve(nan, &mut b),
            Err(DynamicsError::SingularMassMatrix)
        );
    }
}
