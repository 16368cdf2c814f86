//! A straight line of the tool, planned offline: sampled in Cartesian space and solved
//! to joints.

use chasles_core::path::{CartesianLimits, LinePath};
use chasles_core::trajectory::{AxisLimits, AxisState, Profile};
use chasles_core::{solve_numeric, Chain, JointLimits, Joints, Pose};

use super::fk::fk;
use super::ik::numeric_config;
use super::plan::{
    check_period, check_plan_joints, sample_times, JointPlan, PlanError, PlanSample, Sampling,
};
use crate::urdf::UrdfChain;
use crate::with_chain;

/// Where the tool is at one sample of a straight-line plan.
#[derive(Clone, Debug, PartialEq)]
pub struct LinePoint {
    /// Path parameter in `[0, 1]`.
    pub s: f64,
    /// Tool origin on the segment (m).
    pub xyz: [f64; 3],
}

/// A planned straight-line move ([`plan_line`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LinePlan {
    /// The joints along the line, sampled every `period` from 0 and at the end of the
    /// Cartesian time scaling: positions reaching the pose at each sample, velocities
    /// the Jacobian's (pseudo-)inverse applied to the tool's velocity `rate(s) ṡ`,
    /// accelerations finite differences of those; compared with the given limits (not
    /// scaled).
    pub joints: JointPlan,
    /// The tool at each of `joints.samples`, index for index.
    pub points: Vec<LinePoint>,
    /// Length of the segment (m).
    pub length: f64,
    /// Rotation angle from start to end (rad).
    pub angle: f64,
    /// Limits on the path parameter `s` (1/s, 1/s², 1/s³) from the default Cartesian
    /// limits scaled by `speed`/`accel`.
    pub path_limits: AxisLimits<f64>,
    /// The largest of `|q̇|/v_max` and `|q̈|/a_max` over joints and samples: above 1
    /// the controller must slow the line down where it happens.
    pub joint_limit_ratio: f64,
}

fn line_for<const N: usize>(
    c: &Chain<f64, N>,
    path: &LinePath<f64>,
    profile: &Profile<f64>,
    from: &[f64],
    period: f64,
) -> Result<(Vec<LinePoint>, Vec<PlanSample>), PlanError> {
    let mut cfg = numeric_config();
    cfg.restarts = 0;
    let mut q = Joints::<f64, N>::from_column_slice(from);
    let times = sample_times(profile.duration(), period)?;
    let mut points = Vec::with_capacity(times.len());
    let mut out: Vec<PlanSample> = Vec::with_capacity(times.len());
    for t in times {
        let st = profile.sample(t);
        let s = st.position.clamp(0.0, 1.0);
        let g = path.pose(s);
        if t > 0.0 {
            let sol =
                solve_numeric(c, &g, &[q], &cfg).map_err(|_| PlanError::LeavesWorkspace { s })?;
            if !sol.converged {
                return Err(PlanError::LeavesWorkspace { s });
            }
            q = sol.q;
        }
        if let Some(joint) = q.iter().zip(c.limits()).position(|(x, l)| !l.contains(*x)) {
            return Err(PlanError::LeavesLimits { joint, s });
        }
        let j = c.kinematics(&q).jacobian_world_aligned();
        let v = (path.rate(s) * st.velocity).to_vector();
        let jt = j.transpose();
        // Least squares for N ≤ 6 (exact on the line), least norm for N > 6.
        let qd: Joints<f64, N> = if N <= 6 {
            (jt * j).try_inverse().map(|m| m * (jt * v))
        } else {
            (j * jt).try_inverse().map(|m| jt * (m * v))
        }
        .ok_or(PlanError::LeavesWorkspace { s })?;
        points.push(LinePoint {
            s,
            xyz: [g.translation.x, g.translation.y, g.translation.z],
        });
        out.push(PlanSample {
            t,
            q: q.iter().copied().collect(),
            qd: qd.iter().copied().collect(),
            qdd: vec![0.0; N],
        });
    }
    // q̈ by central differences (one-sided at the ends).
    let n = out.len();
    for i in 0..n {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
        let dt = out[b].t - out[a].t;
        if dt > 0.0 {
            let qdd: Vec<f64> = out[b]
                .qd
                .iter()
                .zip(&out[a].qd)
                .map(|(x, y)| (x - y) / dt)
                .collect();
            out[i].qdd = qdd;
        }
    }
    Ok((points, out))
}

/// Plans the straight-line move of `arm`'s tool from its pose at `from` to `target`
/// (the industrial `MoveL`, as the controller's `MoveLine`): the core's [`LinePath`]
/// (segment and slerp) on one jerk-limited time scaling within the default Cartesian
/// limits scaled by `sampling.speed` and `.accel`, sampled every `.period`, with the joints at
/// each sample by inverse kinematics continued from the one before and their
/// velocities from the Jacobian. The time scaling is not slowed for the joint limits
/// here: [`LinePlan::joint_limit_ratio`] says by how much they would be exceeded.
///
/// # Errors
/// [`PlanError`]: `from` does not fit or is outside the limits, a bad period, a bad
/// pose, or a line that leaves the workspace or the joint limits.
pub fn plan_line(
    arm: &UrdfChain,
    limits: &[JointLimits<f64>],
    from: &[f64],
    target: &Pose<f64>,
    &Sampling {
        speed,
        accel,
        period,
    }: &Sampling,
) -> Result<LinePlan, PlanError> {
    check_plan_joints(arm, "from", from)?;
    check_period(period)?;
    let start = fk(arm, from).map_err(|error| PlanError::Joints {
        which: "from",
        error,
    })?;
    let start = Pose::new(start.rotation(), start.translation());
    let path = LinePath::new(&start, target).map_err(PlanError::Path)?;
    let path_limits = path
        .scalar_limits(&CartesianLimits::default(), speed, accel)
        .map_err(PlanError::Path)?;
    let profile = if path_limits.velocity.is_finite() {
        Profile::plan(AxisState::at_rest(0.0), 1.0, &path_limits).map_err(PlanError::Trajectory)?
    } else {
        // Neither translates nor rotates: already there.
        Profile::at_rest(1.0)
    };
    let (points, samples) =
        with_chain!(&arm.chain, c => line_for(c, &path, &profile, from, period))?;
    let joints = JointPlan::new(
        arm.dof(),
        (profile.duration(), period),
        &arm.joint_names,
        limits.iter().map(AxisLimits::from).collect(),
        samples,
    );
    let joint_limit_ratio = joints
        .limits
        .iter()
        .zip(joints.peak_velocity.iter().zip(&joints.peak_acceleration))
        .map(|(l, (v, a))| (v / l.velocity).max(a / l.acceleration))
        .fold(0.0, f64::max);
    Ok(LinePlan {
        joints,
        points,
        length: path.length(),
        angle: path.angle(),
        path_limits,
        joint_limit_ratio,
    })
}
