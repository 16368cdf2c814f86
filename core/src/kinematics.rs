//! Forward kinematics and Jacobians of a [`Chain`], by the product of exponentials.
//!
//! [`Chain::kinematics`] is the workhorse: one forward pass computes each joint
//! exponential once, the pose, the spatial Jacobian (column `i` is
//! `Ad_{e^{ξ̂₁θ₁}⋯e^{ξ̂_{i−1}θ_{i−1}}} ξ_i`) and the body Jacobian `J^b = Ad_{g_st⁻¹} J^s`.
//! [`Chain::jacobian_body`] computes the body Jacobian independently by a backward pass
//! over the body screws, as the body form of the product of exponentials defines it.

use core::fmt;

use crate::chain::{Chain, Turn};
use crate::pose::Pose;
use crate::scalar::{Jacobian, Joints, Mat3, Real, Vec3};
use crate::spatial::Twist;
use crate::{so3, twist};

/// The coordinates a twist (and so a Jacobian's rows) is expressed in, as Pinocchio's
/// `ReferenceFrame` names them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ReferenceFrame {
    /// At the tool origin, axes aligned with the base (Pinocchio's LOCAL_WORLD_ALIGNED):
    /// `(ṗ, ω)`, the tool origin's linear velocity and the angular velocity, both in base
    /// coordinates. A pure `ω` rotates the tool about its own origin.
    #[default]
    WorldAligned,
    /// The tool frame (LOCAL): the body twist `V^b = (v, ω)` in tool coordinates.
    Body,
    /// The base frame (WORLD): the spatial twist `V^s = (v, ω)`, whose `v` is the
    /// velocity of the body point passing through the base origin.
    Space,
}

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
    /// The geometric Jacobian whose rows are a twist in `frame`: [`Self::jacobian_space`],
    /// [`Self::jacobian_body`] or [`Self::jacobian_world_aligned`].
    #[must_use]
    pub fn jacobian(&self, frame: ReferenceFrame) -> Jacobian<T, N> {
        match frame {
            ReferenceFrame::WorldAligned => self.jacobian_world_aligned(),
            ReferenceFrame::Body => self.jacobian_body,
            ReferenceFrame::Space => self.jacobian_space,
        }
    }

    /// The geometric Jacobian at the tool, aligned with the base (Pinocchio's LOCAL_WORLD_ALIGNED): rows
    /// `(ṗ, ω)` with the tool origin's velocity `ṗ` and the angular velocity `ω`, both in
    /// base coordinates; `blockdiag(R, R) J^b`.
    #[must_use]
    pub fn jacobian_world_aligned(&self) -> Jacobian<T, N> {
        base_from_space(&self.jacobian_space, &self.pose.translation)
    }

    /// The analytical Jacobian for ZYZ Euler angles `φ = (α, β, γ)` of the tool
    /// rotation: rows `(ṗ, φ̇)` = `blockdiag(I, T(φ)⁻¹) J_base` where `ω = T(φ) φ̇`. Also
    /// returns `φ`.
    ///
    /// # Errors
    /// [`AnalyticJacobianError::EulerSingular`] where `|sin β| ≤ √ε` (β ≈ 0 or π), where the ZYZ
    /// representation has no rate map.
    pub fn jacobian_analytic_zyz(&self) -> Result<(Jacobian<T, N>, [T; 3]), AnalyticJacobianError> {
        let (a, b, g) = so3::to_zyz(&self.pose.rotation);
        let (sa, ca) = a.sin_cos();
        let (sb, cb) = b.sin_cos();
        if sb.abs() <= crate::scalar::sqrt_eps::<T>() {
            return Err(AnalyticJacobianError::EulerSingular);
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
        let mut j = self.jacobian_world_aligned();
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
    j.fixed_view_mut::<6, 1>(0, i).copy_from(xi.as_vector());
}

/// Column `i` of `j` set to `(v, ω)`, element by element (the forward pass writes each
/// column as it is computed).
#[inline(always)]
fn set_col_parts<T: Real, const N: usize>(
    j: &mut Jacobian<T, N>,
    i: usize,
    v: &Vec3<T>,
    w: &Vec3<T>,
) {
    let mut c = j.fixed_view_mut::<6, 1>(0, i);
    c[0] = v.x;
    c[1] = v.y;
    c[2] = v.z;
    c[3] = w.x;
    c[4] = w.y;
    c[5] = w.z;
}

impl<T: Real, const N: usize> Chain<T, N> {
    /// Forward kinematics, space form: `g_st(θ) = e^{ξ̂₁θ₁} ⋯ e^{ξ̂ₙθₙ} g_st(0)`.
    /// (Out of line in an MCU image: one copy for its many callers.)
    #[must_use]
    #[cfg_attr(target_os = "none", inline(never))]
    pub fn fk(&self, q: &Joints<T, N>) -> Pose<T> {
        self.pass(q, |_, _, _| {})
    }

    /// The forward pass in the joints' own frames (see [`crate::chain::LocalJoint`]):
    /// `g = F_0 Z₀(θ₀) C₀ ⋯ Z_{N−1}(θ_{N−1}) tool`, each `Z_i` a plane rotation of the
    /// running frame's x and y columns (and a shift along its z), each `C_i` a shift and
    /// a plane rotation of y and z. Calls `col(i, p, z)` with joint `i`'s axis (unit `z`
    /// through `p`, base coordinates) as the pass reaches it. Equal to composing
    /// [`twist::exp_joint`] of the space screws, with about a third of the operations.
    #[inline(always)]
    fn pass<F: FnMut(usize, &Vec3<T>, &Vec3<T>)>(&self, q: &Joints<T, N>, mut col: F) -> Pose<T> {
        let r = &self.base.rotation;
        let (mut x, mut y, mut z) = (
            Vec3::new(r[(0, 0)], r[(1, 0)], r[(2, 0)]),
            Vec3::new(r[(0, 1)], r[(1, 1)], r[(2, 1)]),
            Vec3::new(r[(0, 2)], r[(1, 2)], r[(2, 2)]),
        );
        let mut p = self.base.translation;
        // The angle of joint i's Rz: a prismatic joint's is its fixed Rz(offset).
        let arg = |i: usize| {
            let j = &self.local[i];
            if j.revolute {
                q[i] + j.offset
            } else {
                j.offset
            }
        };
        // All joints' sines and cosines at once where that vectorises (f64), else
        // each as its joint comes (see `Real::BATCH_SIN_COS`).
        let batch = T::BATCH_SIN_COS.then(|| {
            let args: [T; N] = core::array::from_fn(arg);
            T::sin_cos_array(&args)
        });
        for i in 0..N {
            let j = &self.local[i];
            let th = q[i];
            col(i, &p, &z);
            let (s, c) = match &batch {
                Some((ss, cs)) => (ss[i], cs[i]),
                None => arg(i).sin_cos_fast(),
            };
            if j.pitch != T::zero() {
                p += z * (j.pitch * th);
            }
            let xr = x * c + y * s;
            y = y * c - x * s;
            x = xr;
            if i + 1 < N {
                p += x * j.shift.x + y * j.shift.y + z * j.shift.z;
                match j.turn {
                    Turn::Zero => {}
                    Turn::Quarter => {
                        let yr = z;
                        z = -y;
                        y = yr;
                    }
                    Turn::MinusQuarter => {
                        let yr = -z;
                        z = y;
                        y = yr;
                    }
                    Turn::Half => {
                        y = -y;
                        z = -z;
                    }
                    Turn::General => {
                        let (sa, ca) = j.alpha_sc;
                        let yr = y * ca + z * sa;
                        z = z * ca - y * sa;
                        y = yr;
                    }
                }
            }
        }
        if self.tool_aligned {
            let t = &self.tool.translation;
            Pose::new(
                Mat3::from_columns(&[x, y, z]),
                p + x * t.x + y * t.y + z * t.z,
            )
        } else {
            Pose::new(Mat3::from_columns(&[x, y, z]), p).compose(&self.tool)
        }
    }

    /// `(v, ω)` spatial Jacobian column of joint `i` with axis `z` through `p`.
    #[inline(always)]
    fn space_column(&self, js: &mut Jacobian<T, N>, i: usize, p: &Vec3<T>, z: &Vec3<T>) {
        let j = &self.local[i];
        let v = if j.revolute {
            p.cross(z) + z * j.pitch
        } else {
            *z
        };
        let w = if j.revolute { *z } else { Vec3::zeros() };
        set_col_parts(js, i, &v, &w);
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
        // On bare metal the Jacobians stay locals: built in place there, the Cortex-M4F
        // pass costs 1,898 instructions instead of 1,582 (`cargo xtask bench-mcu`).
        #[cfg(target_os = "none")]
        {
            let mut js = Jacobian::<T, N>::zeros();
            let pose = self.pass(q, |i, p, z| self.space_column(&mut js, i, p, z));
            let mut jb = Jacobian::<T, N>::zeros();
            body_from_space(&pose, &js, &mut jb);
            Kinematics {
                pose,
                jacobian_space: js,
                jacobian_body: jb,
            }
        }
        // On the host, built in place: faster there under
        // `cargo bench -p chasles-bench --bench kinematics`.
        #[cfg(not(target_os = "none"))]
        {
            self.kinematics_in_place(q)
        }
    }

    /// [`Chain::kinematics`] written into one result (the host's form).
    #[cfg(not(target_os = "none"))]
    #[inline(always)]
    fn kinematics_in_place(&self, q: &Joints<T, N>) -> Kinematics<T, N> {
        let mut k = Kinematics {
            pose: Pose::identity(),
            jacobian_space: Jacobian::<T, N>::zeros(),
            jacobian_body: Jacobian::<T, N>::zeros(),
        };
        let js = &mut k.jacobian_space;
        k.pose = self.pass(q, |i, p, z| self.space_column(js, i, p, z));
        body_from_space(&k.pose, &k.jacobian_space, &mut k.jacobian_body);
        k
    }

    /// Pose and body Jacobian only, as [`Chain::kinematics`] computes them (the same
    /// values), without returning `J^s`: what the resolved-rate law needs.
    #[inline(always)]
    pub(crate) fn pose_jacobian_body(&self, q: &Joints<T, N>) -> (Pose<T>, Jacobian<T, N>) {
        let mut js = Jacobian::<T, N>::zeros();
        let pose = self.pass(q, |i, p, z| self.space_column(&mut js, i, p, z));
        let mut jb = Jacobian::<T, N>::zeros();
        body_from_space(&pose, &js, &mut jb);
        (pose, jb)
    }
}

/// `J^b = Ad_{g⁻¹} J^s`: `ω^b = Rᵀω^s`, `v^b = Rᵀ(v^s − p × ω^s)`, column by column.
#[inline(always)]
fn body_from_space<T: Real, const N: usize>(
    pose: &Pose<T>,
    js: &Jacobian<T, N>,
    jb: &mut Jacobian<T, N>,
) {
    let rt = pose.rotation.transpose();
    let pt = &pose.translation;
    for i in 0..N {
        let c = js.fixed_view::<6, 1>(0, i);
        let v = Vec3::new(c[0], c[1], c[2]);
        let w = Vec3::new(c[3], c[4], c[5]);
        let wb = rt * w;
        let vb = rt * (v - pt.cross(&w));
        set_col_parts(jb, i, &vb, &wb);
    }
}

impl<T: Real, const N: usize> Chain<T, N> {
    /// Spatial Jacobian `J^s(θ)` (base frame, `(v, ω)` rows).
    #[must_use]
    pub fn jacobian_space(&self, q: &Joints<T, N>) -> Jacobian<T, N> {
        let mut js = Jacobian::<T, N>::zeros();
        self.pass(q, |i, p, z| self.space_column(&mut js, i, p, z));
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
            set_col(&mut jb, i, &g.act_inv(&self.body[i]));
            g = twist::exp_joint(&self.body[i], q[i]).compose(&g);
        }
        jb
    }

    /// Velocity, in base coordinates, of the point fixed to the tool at `p_tool` (tool
    /// coordinates) when the joints move at `qd`: `ṗ = v^s + ω^s × (g p_tool)`.
    #[must_use]
    pub fn point_velocity(&self, q: &Joints<T, N>, qd: &Joints<T, N>, p_tool: &Vec3<T>) -> Vec3<T> {
        let k = self.kinematics(q);
        let vs = Twist::from_vector(k.jacobian_space * qd);
        let p = k.pose.transform_point(p_tool);
        vs.linear() + vs.angular().cross(&p)
    }

    /// The chain's tool velocity as a spatial twist `V^s = J^s θ̇` (`(v, ω)`, base frame).
    #[must_use]
    pub fn spatial_velocity(&self, q: &Joints<T, N>, qd: &Joints<T, N>) -> Twist<T> {
        Twist::from_vector(self.jacobian_space(q) * qd)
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

/// Why the ZYZ analytical Jacobian does not exist at a configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum AnalyticJacobianError {
    /// `sin β ≈ 0`: the ZYZ rate map `T(φ)` is singular (representation singularity).
    EulerSingular,
}

impl fmt::Display for AnalyticJacobianError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::EulerSingular => f.write_str("ZYZ Euler rate map is singular (sin beta = 0)"),
        }
    }
}

impl core::error::Error for AnalyticJacobianError {}

#[cfg(test)]
mod tests {
    use crate::pose::Pose;
    use crate::robots;
    use crate::scalar::{Joints, Mat3, Vec3};
    use crate::so3;
    use crate::Chain;

    /// The forward pass against the body form of the product of exponentials (each
    /// joint's exponential composed in turn, a derivation the pass does not share), on
    /// chains whose tool is aligned with the last joint (the pass ends with a shift) and
    /// on the same chains with the tool turned off the last axis (a composition).
    #[test]
    fn the_pass_ends_with_a_shift_only_where_the_tool_is_aligned() {
        let arms: [Chain<f64, 6>; 2] = [robots::ur5().unwrap(), robots::puma560().unwrap()];
        for arm in arms {
            assert!(arm.tool_aligned, "the DH flange's z is the last axis");
            let turned = Pose::new(
                so3::exp(&Vec3::new(0.3, -0.2, 0.1)),
                Vec3::new(0.01, 0.02, 0.03),
            );
            let home = arm.home().compose(&turned);
            let off = Chain::new(*arm.space_screws(), home).unwrap();
            assert!(!off.tool_aligned);
            // A tool turned about the last axis and offset from it stays aligned.
            let about_z = Pose::new(so3::rot_z(0.4), Vec3::new(0.05, -0.04, 0.03));
            let shifted = Chain::new(*arm.space_screws(), arm.home().compose(&about_z)).unwrap();
            assert!(shifted.tool_aligned);
            for c in [arm, off, shifted] {
                for k in 0..50 {
                    let q =
                        Joints::<f64, 6>::from_fn(|i, _| ((k * 7 + i * 3) % 11) as f64 * 0.5 - 2.5);
                    let (a, b) = (c.fk(&q), c.fk_body(&q));
                    let dr = (a.rotation - b.rotation).amax();
                    let dp = (a.translation - b.translation).amax();
                    assert!(dr < 1e-14 && dp < 1e-14, "{dr} {dp}");
                    let kin = c.kinematics(&q);
                    assert_eq!(kin.pose, a);
                }
            }
        }
        // Aligned to rounding (a home built through rotations): still the shift, and
        // the tool's rotation is exactly the identity.
        let ur5: Chain<f64, 6> = robots::ur5().unwrap();
        let r = ur5.home().rotation * so3::exp(&Vec3::new(0.0, 0.0, 1e-17));
        let c = Chain::new(*ur5.space_screws(), Pose::new(r, ur5.home().translation)).unwrap();
        assert!(c.tool_aligned);
        assert_eq!(c.tool.rotation, Mat3::identity());
    }
}
