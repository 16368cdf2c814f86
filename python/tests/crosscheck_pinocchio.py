"""`import chasles` against Pinocchio's Python API on real arms (run by
`cargo xtask crosscheck`; needs `pin` and `example-robot-data`).

usage: crosscheck_pinocchio.py ROBOTS_DIR

On the bundled UR5 and the example-robot-data arms (the chains `cargo xtask
crosscheck` uses): for random configurations, the pose, the WORLD, LOCAL and
LOCAL_WORLD_ALIGNED Jacobians (chasles' space, body and world_aligned, rows (v, w)),
batched (and on a chain with a coupled joint, against Pinocchio's mimic joints);
then, where the URDF has inertias, `rnea`, `computeGeneralizedGravity`, `crba` and
`aba` against inverse_dynamics, gravity_torques, mass_matrix and
forward_dynamics. Exits 1 past the tolerances (1e-12 for kinematics, relative 1e-9 for
dynamics, whose URDF inertias Pinocchio reads in its own way).
"""
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

import chasles

ROOT = Path(__file__).resolve().parents[2]
ROBOTS = [
    ("ur_description/urdf/ur3_robot.urdf", "base_link", "tool0"),
    ("ur_description/urdf/ur5_robot.urdf", "base_link", "tool0"),
    ("ur_description/urdf/ur10_robot.urdf", "base_link", "ee_link"),
    ("panda_description/urdf/panda.urdf", "panda_link0", "panda_link8"),
    ("xarm_description/urdf/xarm7.urdf", "world", "link7"),
    ("z1_description/urdf/z1.urdf", "world", "link06"),
    ("kinova_description/robots/kinova.urdf", "base", "j2s6s200_end_effector"),
]


def to_pin(model, theta):
    q = []
    for i in range(1, model.njoints):
        t = theta[i - 1]
        q += [np.cos(t), np.sin(t)] if model.joints[i].nq == 2 else [t]
    return np.array(q)


def check(urdf, base, tip, n=30):
    robot = chasles.Robot.from_urdf(urdf, base, tip)
    full = pin.buildModelFromUrdf(str(urdf))
    lock = [full.getJointId(nm) for nm in full.names[1:] if nm not in robot.joint_names]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    assert [model.names[i] for i in range(1, model.njoints)] == robot.joint_names
    data = model.createData()
    fb, ft = model.getFrameId(base), model.getFrameId(tip)
    rng = np.random.default_rng(7)
    lo = np.maximum(robot.limits["lower"], -np.pi)
    hi = np.minimum(robot.limits["upper"], np.pi)
    qs = rng.uniform(lo, hi, size=(n, robot.dof))
    pose, js, jb = robot.kinematics(qs)
    jw = robot.jacobian(qs, "world_aligned")
    worst = dict(pose=0.0, space=0.0, body=0.0, world_aligned=0.0)
    for i, q in enumerate(qs):
        pq = to_pin(model, q)
        pin.computeJointJacobians(model, data, pq)
        pin.updateFramePlacements(model, data)
        base_inv = data.oMf[fb].inverse()
        m = base_inv * data.oMf[ft]
        ad = base_inv.action
        r = base_inv.rotation
        ps = ad @ pin.getFrameJacobian(model, data, ft, pin.WORLD)
        pb = pin.getFrameJacobian(model, data, ft, pin.LOCAL)
        pw = pin.getFrameJacobian(model, data, ft, pin.LOCAL_WORLD_ALIGNED)
        pw = np.vstack([r @ pw[:3], r @ pw[3:]])
        worst["pose"] = max(worst["pose"], np.abs(pose[i] - m.homogeneous).max())
        worst["space"] = max(worst["space"], np.abs(js[i] - ps).max())
        worst["body"] = max(worst["body"], np.abs(jb[i] - pb).max())
        worst["world_aligned"] = max(worst["world_aligned"], np.abs(jw[i] - pw).max())
    bad = [k for k, v in worst.items() if v > 1e-12]
    dyn = {}
    # Dynamics where both mean the same thing: gravity in the base frame, so a base at
    # Pinocchio's world origin, and no continuous joints (nq = 2 in Pinocchio).
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    base_at_origin = np.allclose(data.oMf[fb].homogeneous, np.eye(4), atol=1e-15)
    if robot.has_dynamics and base_at_origin:
        if all(model.joints[i].nq == 1 for i in range(1, model.njoints)):
            qd, qdd = rng.uniform(-1, 1, (2, n, robot.dof))
            tau = robot.inverse_dynamics(qs, qd, qdd)
            g = robot.gravity_torques(qs)
            mm = robot.mass_matrix(qs)
            fd = robot.forward_dynamics(qs, qd, tau + 1.0)
            d = dict(rnea=0.0, gravity=0.0, crba=0.0, aba=0.0)
            rel = lambda a, b: np.abs(a - b).max() / max(1.0, np.abs(b).max())
            for i in range(n):
                d["rnea"] = max(d["rnea"], rel(tau[i], pin.rnea(model, data, qs[i], qd[i], qdd[i])))
                d["gravity"] = max(d["gravity"], rel(g[i], pin.computeGeneralizedGravity(model, data, qs[i])))
                m = pin.crba(model, data, qs[i])
                m = np.triu(m) + np.triu(m, 1).T
                d["crba"] = max(d["crba"], rel(mm[i], m))
                d["aba"] = max(d["aba"], rel(fd[i], pin.aba(model, data, qs[i], qd[i], tau[i] + 1.0)))
            dyn = d
            bad += [k for k, v in d.items() if v > 1e-9]
    print(f"{urdf} ({base} -> {tip}), {n} configurations (batched):")
    for k, v in {**worst, **dyn}.items():
        print(f"  worst |chasles - pinocchio| {k:14s} {v:.3e}")
    return bad


def check_coupled(urdf, base, tip, n=200):
    """A chain with a coupled joint (a mimic whose leader is on the chain) against
    Pinocchio's mimic joints (`mimic=True`): the pose and the three Jacobians in the
    independent joints, whose columns carry the coupled joints' motion."""
    robot = chasles.Robot.from_urdf(urdf, base, tip)
    assert robot.coupled_joints, "a chain with a coupled joint"
    model = pin.buildModelFromUrdf(str(urdf), mimic=True)
    data = model.createData()
    fb, ft = model.getFrameId(base), model.getFrameId(tip)
    ids = [model.getJointId(nm) for nm in robot.joint_names]
    cols = [model.idx_vs[i] for i in ids]
    rng = np.random.default_rng(7)
    lo = np.maximum(robot.limits["lower"], -np.pi)
    hi = np.minimum(robot.limits["upper"], np.pi)
    qs = rng.uniform(lo, hi, size=(n, robot.dof))
    pose, js, jb = robot.kinematics(qs)
    jw = robot.jacobian(qs, "world_aligned")
    worst = dict(pose=0.0, space=0.0, body=0.0, world_aligned=0.0)
    for i, q in enumerate(qs):
        pq = pin.neutral(model)
        for j, x in zip(ids, q):
            pq[model.idx_qs[j]] = x
        pin.computeJointJacobians(model, data, pq)
        pin.updateFramePlacements(model, data)
        base_inv = data.oMf[fb].inverse()
        m = base_inv * data.oMf[ft]
        r = base_inv.rotation
        ps = (base_inv.action @ pin.getFrameJacobian(model, data, ft, pin.WORLD))[:, cols]
        pb = pin.getFrameJacobian(model, data, ft, pin.LOCAL)[:, cols]
        pw = pin.getFrameJacobian(model, data, ft, pin.LOCAL_WORLD_ALIGNED)[:, cols]
        pw = np.vstack([r @ pw[:3], r @ pw[3:]])
        worst["pose"] = max(worst["pose"], np.abs(pose[i] - m.homogeneous).max())
        worst["space"] = max(worst["space"], np.abs(js[i] - ps).max())
        worst["body"] = max(worst["body"], np.abs(jb[i] - pb).max())
        worst["world_aligned"] = max(worst["world_aligned"], np.abs(jw[i] - pw).max())
    print(f"{urdf} ({base} -> {tip}, coupled {robot.coupled_joints}), {n} configurations:")
    for k, v in worst.items():
        print(f"  worst |chasles - pinocchio| {k:14s} {v:.3e}")
    return [k for k, v in worst.items() if v > 1e-12]


def main():
    robots = Path(sys.argv[1])
    cases = [(ROOT / "host/data/ur5.urdf", "base_link", "tool0")]
    cases += [(robots / p, b, t) for p, b, t in ROBOTS]
    failed, checked = [], 0
    for urdf, base, tip in cases:
        if not urdf.is_file():
            print(f"{urdf}: not in this example-robot-data, skipped")
            continue
        try:
            bad = check(urdf, base, tip)
        except chasles.ModelError as e:
            if "xacro" not in str(e):
                raise
            print(f"{urdf}: a xacro file in this example-robot-data, skipped")
            continue
        checked += 1
        if bad:
            failed.append(f"{urdf.name}: {', '.join(bad)}")
    coupled = ROOT / "host/tests/data/coupled_arm.urdf"
    bad = check_coupled(coupled, "base_link", "tool0")
    if bad:
        failed.append(f"{coupled.name}: {', '.join(bad)}")
    print(f"{checked} arms checked, and one coupled chain")
    if checked < 2:
        print("fewer than 2 arms could be checked", file=sys.stderr)
        sys.exit(1)
    if failed:
        print("disagreement with pinocchio: " + "; ".join(failed), file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
