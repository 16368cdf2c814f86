//! Forward kinematics and Jacobians of a [`Chain`], by the product of exponentials.
//!
//! [`Chain::kinematics`] is the workhorse: one forward pass computes each joint
//! exponential once, the pose, the spatial Jacobian (column `i` is
//! `Ad_{e^{ξ̂₁θ₁}⋯e^{ξ̂_{i−1}θ_{i−1}}} ξ_i`) and the body Jacobian `J^b = Ad_{g_st⁻¹} J^s`.
//! [`Chain::jacobian_body`] computes the body Jacobian independently by a backward pass
//! over the body screws, as the body form of the product of exponentials defines it.

use crate::chain::{Chain, JointKind};
use crate::error::AnalyticError;
use crate::pose::Pose;
use crate::scalar::{Jacobian, Joints, Mat3, Real, Twist, Vec3};
use crate::{so3, twist};

/// The pose and both Jacobians at one configuration. Jacobian rows are `(v, ω)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematics<T: Real, const N: usize> {
    /// `g_st(θ)`: tool to base.
    pub pose: Pose<T>,
    /// Spatial Jacobian `J^s`: `V^s = J^s θ̇`, base frame, `(v, ω)` rows.
    pub jacobian_space: Jacobian<T, N>,
    /// Body Jacobian `J^b`: `V^b = J^b θ̇`, tool frame, `(v, ω)` rows.
    pub jacobian_body: Jacobian<T, N>,
}

impl<T: Real, const N: usize> Kinematics<T, N> {
    /// The geometric Jacobian in the base frame (Pinocchio's LOCAL_WORLD_ALIGNED): rows
    /// `(ṗ, ω)` with the tool origin's velocity `ṗ` and the angular velocity `ω`, both in
    /// base coordinates; `blockdiag(R, R) J^b`.
    #[must_use]
    pub fn jacobian_base(&self) -> Jacobian<T, N> {
        base_from_space(&self.jacobian_space, &self.pose.translation)
    }

    /// The analytical Jacobian for ZYZ Euler angles `φ = (α, β, γ)` of the tool
    /// rotation: rows `(ṗ, φ̇)` = `blockdiag(I, T(φ)⁻¹) J_base` where `ω = T(φ) φ̇`. Also
    /// returns `φ`.
    ///
    /// # Errors
    /// [`AnalyticError::EulerSingular`] where `|sin β| ≤ √ε` (β ≈ 0 or π), where the ZYZ
    /// representation has no rate map.
    pub fn jacobian_analytic_zyz(&self) -> Result<(Jacobian<T, N>, [T; 3]), AnalyticError> {
        let (a, b, g) = so3::to_zyz(&self.pose.rotation);
        let (sa, ca) = a.sin_cos();
        let (sb, cb) = b.sin_cos();
        if sb.abs() <= crate::scalar::sqrt_eps::<T>() {
            return Err(AnalyticError::EulerSingular);
        }
        // T(φ) = [[0, −sα, cα sβ], [0, cα, sα sβ], [1, 0, cβ]]; its inverse in closed form.
        let z = T::zero();
        let o = T::one();
        let tinv = Mat3::new(
            -ca * cb / sb,
            -sa * cb / sb,
            o,
            -sa,
            ca,
            z,
            ca / sb,
            sa / sb,
            z,
        );
        let mut j = self.jacobian_base();
        for mut col in j.column_iter_mut() {
            let w = Vec3::new(col[3], col[4], col[5]);
            let r = tinv * w;
            col[3] = r.x;
            col[4] = r.y;
            col[5] = r.z;
        }
        Ok((j, [a, b, g]))
    }
}

/// `(ṗ, ω)` base-frame Jacobian from the spatial one: `ṗ = v^s + ω^s × p`.
fn base_from_space<T: Real, const N: usize>(js: &Jacobian<T, N>, p: &Vec3<T>) -> Jacobian<T, N> {
    let mut j = *js;
    for mut col in j.column_iter_mut() {
        let w = Vec3::new(col[3], col[4], col[5]);
        let l = w.cross(p);
        col[0] += l.x;
        col[1] += l.y;
        col[2] += l.z;
    }
    j
}

#[inline(always)]
fn set_col<T: Real, const N: usize>(j: &mut Jacobian<T, N>, i: usize, xi: &Twist<T>) {
    j.fixed_view_mut::<6, 1>(0, i).copy_from(xi);
}

impl<T: Real, const N: usize> Chain<T, N> {
    /// `e^{ξ̂_iθ}` for joint `i` (space screw at home); the identity for `i ≥ N`.
    #[must_use]
    pub fn joint_exp(&self, i: usize, theta: T) -> Pose<T> {
        match self.space.get(i) {
            Some(xi) => twist::exp_joint(xi, theta),
            None => Pose::identity(),
        }
    }

    /// Forward kinematics, space form: `g_st(θ) = e^{ξ̂₁θ₁} ⋯ e^{ξ̂ₙθₙ} g_st(0)`.
    #[must_use]
    pub fn fk(&self, q: &Joints<T, N>) -> Pose<T> {
        let mut g = Pose::identity();
        for i in 0..N {
            self.step(&mut g, i, q[i]);
        }
        g.compose(&self.home)
    }

    /// One step of the forward pass: `g ← g e^{ξ̂_iθ}`, returning joint `i`'s spatial
    /// Jacobian column `Ad_g ξ_i` (g before the step). Uses the axis point `q` and pitch
    /// `h` of the screw: with `ω' = Rω`, `q' = g q`, the column is `(q' × ω' + hω', ω')`
    /// and the new translation is `q' − R' q + hθω'` — the same as composing with
    /// [`twist::exp_joint`], with fewer operations.
    #[inline(always)]
    fn step(&self, g: &mut Pose<T>, i: usize, theta: T) -> Twist<T> {
        let a = g.rotation * self.axis[i];
        if self.kinds[i] == JointKind::Prismatic {
            g.translation += a * theta;
            return twist::from_parts(&a, &Vec3::zeros());
        }
        let qw = g.transform_point(&self.point[i]);
        let h = self.pitch[i];
        let col = twist::from_parts(&(qw.cross(&a) + a * h), &a);
        g.rotation *= so3::exp_unit(&self.axis[i], theta);
        g.translation = qw - g.rotation * self.point[i] + a * (h * theta);
        col
    }

    /// Forward kinematics, body form: `g_st(θ) = g_st(0) e^{B̂₁θ₁} ⋯ e^{B̂ₙθₙ}`.
    #[must_use]
    pub fn fk_body(&self, q: &Joints<T, N>) -> Pose<T> {
        let mut g = self.home;
        for i in 0..N {
            g = g.compose(&twist::exp_joint(&self.body[i], q[i]));
        }
        g
    }

    /// Pose, spatial and body Jacobian in one forward pass (each exponential once).
    #[must_use]
    pub fn kinematics(&self, q: &Joints<T, N>) -> Kinematics<T, N> {
        let mut js = Jacobian::<T, N>::zeros();
        let mut g = Pose::identity();
        for i in 0..N {
            let col = self.step(&mut g, i, q[i]);
            set_col(&mut js, i, &col);
        }
        let pose = g.compose(&self.home);
        // J^b = Ad_{g⁻¹} J^s = [[Rᵀ, −Rᵀp̂], [0, Rᵀ]] J^s, as two 3×N products.
        let rt = pose.rotation.transpose();
        let jw = js.fixed_rows::<3>(3);
        let jv = js.fixed_rows::<3>(0) - so3::hat(&pose.translation) * jw;
        let mut jb = Jacobian::<T, N>::zeros();
        jb.fixed_rows_mut::<3>(0).copy_from(&(rt * jv));
        jb.fixed_rows_mut::<3>(3).copy_from(&(rt * jw));
        Kinematics {
            pose,
            jacobian_space: js,
            jacobian_body: jb,
        }
    }

    /// Spatial Jacobian `J^s(θ)` (base frame, `(v, ω)` rows).
    #[must_use]
    pub fn jacobian_space(&self, q: &Joints<T, N>) -> Jacobian<T, N> {
        let mut js = Jacobian::<T, N>::zeros();
        let mut g = Pose::identity();
        for i in 0..N {
            let col = self.step(&mut g, i, q[i]);
            set_col(&mut js, i, &col);
        }
        js
    }

    /// Body Jacobian `J^b(θ)` (tool frame, `(v, ω)` rows) by a backward pass over the
    /// body screws: column `i` is `Ad⁻¹_{e^{B̂_{i+1}θ_{i+1}}⋯e^{B̂ₙθₙ}} B_i`, which equals
    /// `Ad⁻¹_{e^{ξ̂_iθ_i}⋯e^{ξ̂ₙθₙ} g_st(0)} ξ_i`.
    #[must_use]
    pub fn jacobian_body(&self, q: &Joints<T, N>) -> Jacobian<T, N> {
        let mut jb = Jacobian::<T, N>::zeros();
        let mut g = Pose::identity(); // e^{B̂_{i+1}θ_{i+1}} ⋯ e^{B̂ₙθₙ}
        for i in (0..N).rev() {
            set_col(&mut jb, i, &g.ad_inv(&self.body[i]));
            g = twist::exp_joint(&self.body[i], q[i]).compose(&g);
        }
        jb
    }

    /// Velocity, in base coordinates, of the point fixed to the tool at `p_tool` (tool
    /// coordinates) when the joints move at `qd`: `ṗ = v^s + ω^s × (g p_tool)`.
    #[must_use]
    pub fn point_velocity(&self, q: &Joints<T, N>, qd: &Joints<T, N>, p_tool: &Vec3<T>) -> Vec3<T> {
        let k = self.kinematics(q);
        let vs: Twist<T> = k.jacobian_space * qd;
        let p = k.pose.transform_point(p_tool);
        twist::linear(&vs) + twist::angular(&vs).cross(&p)
    }

    /// The chain's tool velocity as a spatial twist `V^s = J^s θ̇` (`(v, ω)`, base frame).
    #[must_use]
    pub fn spatial_velocity(&self, q: &Joints<T, N>, qd: &Joints<T, N>) -> Twist<T> {
        self.jacobian_space(q) * qd
    }
}

/// `2π`-wrapping of an angle into `(−π, π]`.
#[must_use]
pub fn wrap_angle<T: Real>(a: T) -> T {
    let two_pi = T::two_pi();
    let mut r = a % two_pi;
    if r > T::pi() {
        r -= two_pi;
    } else if r <= -T::pi() {
        r += two_pi;
    }
    r
}
