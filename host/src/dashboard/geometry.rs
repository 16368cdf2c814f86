//! What the page draws, computed on the server with the core's kinematics: a frame on
//! each joint axis (from the forward kinematics of each prefix of the chain), the tool
//! frame, and the tool's manipulability ellipsoid.
//!
//! A product-of-exponentials model knows each joint's screw axis but not where along
//! the axis the joint "is". The skeleton puts joint `i` at the point of its home axis
//! nearest joint `i − 1` (the base origin for the first joint), which for the usual
//! arms lands on the physical joint or on the common normal to its neighbour; a
//! prismatic joint sits where the previous one does and slides along its direction.
//! The frame's z axis is the joint axis. At configuration `θ` joint `i`'s frame is
//! `e^{ξ̂₁θ₁} ⋯ e^{ξ̂_iθ_i} H_i` (a revolute joint's own exponential leaves its origin
//! where it is).

use chasles_core::nalgebra::SymmetricEigen;
use chasles_core::{twist, Chain, JointKind, Joints, Manipulability, Mat3, Pose, Vec3};
use serde::Serialize;

use crate::{with_chain, AnyChain};

/// A pose as the page wants it: a column-major 4×4 matrix (three.js `Matrix4.fromArray`).
pub type Matrix16 = [f64; 16];

/// The manipulability ellipsoid of the tool origin's linear velocity: the image of the
/// unit ball of joint velocities under `J_v` (the linear rows of the base-frame
/// geometric Jacobian), principal axes and semi-axis lengths from `J_v J_vᵀ`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ellipsoid {
    /// Unit principal axes in base coordinates.
    pub axes: [[f64; 3]; 3],
    /// Semi-axis lengths (m/s per rad/s), one per axis.
    pub radii: [f64; 3],
}

/// The arm at one configuration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Frames {
    /// One frame per joint, base to tool (z = the joint axis).
    pub joints: Vec<Matrix16>,
    /// The tool frame `g_st(θ)`.
    pub tool: Matrix16,
    /// At the tool origin.
    pub ellipsoid: Ellipsoid,
    /// Smallest singular value of the body Jacobian.
    pub sigma_min: f64,
}

/// The joints' home frames of a chain (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    chain: AnyChain,
    home: Vec<Pose<f64>>,
}

/// A rotation whose z axis is the unit vector `z`.
fn rotation_with_z(z: &Vec3<f64>) -> Mat3<f64> {
    let pick = chasles_core::so3::least_aligned_axis(z);
    let x = (pick - z * z.dot(&pick)).normalize();
    let y = z.cross(&x);
    Mat3::from_columns(&[x, y, *z])
}

/// Column-major 4×4 of a pose.
#[must_use]
pub fn matrix16(g: &Pose<f64>) -> Matrix16 {
    let m = g.to_homogeneous();
    let mut out = [0.0; 16];
    for (o, x) in out.iter_mut().zip(m.iter()) {
        *o = *x;
    }
    out
}

/// The position (m) and roll, pitch, yaw (rad) of a [`matrix16`] frame.
#[must_use]
pub fn xyz_rpy(m: &Matrix16) -> ([f64; 3], [f64; 3]) {
    let r =
        Mat3::<f64>::from_column_slice(&[m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]]);
    let (roll, pitch, yaw) = chasles_core::so3::to_rpy(&r);
    ([m[12], m[13], m[14]], [roll, pitch, yaw])
}

impl Skeleton {
    /// The skeleton of `chain`.
    #[must_use]
    pub fn new(chain: AnyChain) -> Self {
        let mut prev = Vec3::zeros();
        let mut home = Vec::with_capacity(chain.dof());
        for (xi, kind) in chain.space_screws().iter().zip(chain.kinds()) {
            let v = Vec3::new(xi[0], xi[1], xi[2]);
            let w = Vec3::new(xi[3], xi[4], xi[5]);
            let (origin, axis) = match kind {
                JointKind::Revolute => {
                    // v = −ω × q, so ω × v is the axis point nearest the base origin.
                    let p0 = w.cross(&v);
                    (p0 + w * w.dot(&(prev - p0)), w)
                }
                JointKind::Prismatic => (prev, v),
            };
            home.push(Pose::new(rotation_with_z(&axis), origin));
            prev = origin;
        }
        Self { chain, home }
    }

    /// The chain.
    #[must_use]
    pub fn chain(&self) -> &AnyChain {
        &self.chain
    }

    /// The number of joints.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// The arm at `q`, or `None` when `q` has the wrong length or a non-finite value.
    #[must_use]
    pub fn frames(&self, q: &[f64]) -> Option<Frames> {
        if q.len() != self.dof() || !q.iter().all(|x| x.is_finite()) {
            return None;
        }
        Some(with_chain!(&self.chain, c => frames_n(c, &self.home, q)))
    }

    /// The tool pose at `q` (the target of a joint move), or `None` as for
    /// [`frames`](Self::frames).
    #[must_use]
    pub fn tool(&self, q: &[f64]) -> Option<Matrix16> {
        if q.len() != self.dof() || !q.iter().all(|x| x.is_finite()) {
            return None;
        }
        Some(with_chain!(&self.chain, c => matrix16(&c.fk(&Joints::from_column_slice(q)))))
    }
}

fn frames_n<const N: usize>(c: &Chain<f64, N>, home: &[Pose<f64>], q: &[f64]) -> Frames {
    let mut prefix = Pose::identity();
    let mut joints = Vec::with_capacity(N);
    for ((h, theta), xi) in home.iter().zip(q).zip(c.space_screws()) {
        prefix = prefix.compose(&twist::exp_joint(xi, *theta));
        joints.push(matrix16(&prefix.compose(h)));
    }
    let k = c.kinematics(&Joints::from_column_slice(q));
    let jb = k.jacobian_world_aligned();
    let jv = jb.fixed_rows::<3>(0);
    let eig = SymmetricEigen::new(jv * jv.transpose());
    let mut axes = [[0.0; 3]; 3];
    let mut radii = [0.0; 3];
    for i in 0..3 {
        let col = eig.eigenvectors.column(i);
        axes[i] = [col[0], col[1], col[2]];
        radii[i] = eig.eigenvalues[i].max(0.0).sqrt();
    }
    Frames {
        joints,
        tool: matrix16(&k.pose),
        ellipsoid: Ellipsoid { axes, radii },
        sigma_min: Manipulability::of(&k.jacobian_body).sigma_min,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use chasles_core::twist;

    /// A planar 2R arm with unit links along x, axes along z.
    fn planar() -> Skeleton {
        let z = Vec3::z();
        let chain = Chain::<f64, 2>::new(
            [
                twist::revolute(&z, &Vec3::zeros()),
                twist::revolute(&z, &Vec3::x()),
            ],
            Pose::from_translation(Vec3::new(2.0, 0.0, 0.0)),
        )
        .unwrap();
        Skeleton::new(chain.into())
    }

    fn origin(m: &Matrix16) -> [f64; 3] {
        [m[12], m[13], m[14]]
    }

    #[test]
    fn joint_frames_follow_the_prefix_kinematics() {
        let s = planar();
        let f = s.frames(&[std::f64::consts::FRAC_PI_2, 0.0]).unwrap();
        // Joint 1 at the base, joint 2 one metre along the rotated first link, tool two.
        let close = |a: [f64; 3], b: [f64; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(
            close(origin(&f.joints[0]), [0.0, 0.0, 0.0]),
            "{:?}",
            f.joints[0]
        );
        assert!(
            close(origin(&f.joints[1]), [0.0, 1.0, 0.0]),
            "{:?}",
            f.joints[1]
        );
        assert!(close(origin(&f.tool), [0.0, 2.0, 0.0]), "{:?}", f.tool);
        // The z axis of each joint frame is the joint axis.
        assert!(close(
            [f.joints[1][8], f.joints[1][9], f.joints[1][10]],
            [0.0, 0.0, 1.0]
        ));
    }

    #[test]
    fn ellipsoid_collapses_at_the_stretched_singularity() {
        let s = planar();
        // Stretched out: the tool cannot move along the arm, one semi-axis is zero.
        let f = s.frames(&[0.0, 0.0]).unwrap();
        let mut r = f.ellipsoid.radii;
        r.sort_by(f64::total_cmp);
        assert!(r[0].abs() < 1e-9 && r[1].abs() < 1e-9, "{r:?}");
        assert!((r[2] - 5f64.sqrt()).abs() < 1e-9, "{r:?}");
        // The body Jacobian keeps rank 2 there (the angular rows), so σ_min stays > 0.
        assert!(f.sigma_min > 0.1 && f.sigma_min.is_finite());
        // Bent: the planar velocities span two directions.
        let f = s.frames(&[0.0, 1.0]).unwrap();
        let mut r = f.ellipsoid.radii;
        r.sort_by(f64::total_cmp);
        assert!(r[0].abs() < 1e-9 && r[1] > 0.1, "{r:?}");
    }

    #[test]
    fn wrong_joint_counts_and_non_finite_values_are_refused() {
        let s = planar();
        assert!(s.frames(&[0.0]).is_none());
        assert!(s.frames(&[0.0, f64::NAN]).is_none());
        assert!(s.tool(&[0.0, 0.0, 0.0]).is_none());
        assert_eq!(origin(&s.tool(&[0.0, 0.0]).unwrap()), [2.0, 0.0, 0.0]);
    }

    #[test]
    fn xyz_rpy_of_a_frame() {
        let g = Pose::from_xyz_rpy([0.1, -0.2, 0.3], [0.3, -0.2, 1.1]);
        let (p, r) = xyz_rpy(&matrix16(&g));
        for (a, b) in p.iter().zip([0.1, -0.2, 0.3]) {
            assert!((a - b).abs() < 1e-12, "{p:?}");
        }
        for (a, b) in r.iter().zip([0.3, -0.2, 1.1]) {
            assert!((a - b).abs() < 1e-12, "{r:?}");
        }
    }
}
