#!/usr/bin/env python3
"""Cross-check `chasles fk` and `chasles ik` against Pinocchio, an independent
implementation, through the CLI's JSON contract.

usage: pinocchio_check.py CHASLES_BIN URDF BASE TIP [N]

For N random configurations: the pose and the spatial (WORLD) and body (LOCAL)
Jacobians of `chasles fk --json` against Pinocchio's, both with twists (v, w); then every
solution of `chasles ik --json` for the pose of that configuration, put through
Pinocchio's forward kinematics, must reproduce the pose. Prints the worst differences
and exits 1 if any exceeds its tolerance.
"""
import json
import subprocess
import sys

import numpy as np
import pinocchio as pin

import pin_common


def run(cmd, allow_fail=False):
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0 and allow_fail:
        return None
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:2])} failed ({out.returncode}): {out.stderr.strip()}")
    return json.loads(out.stdout)


def probe_joint_names(exe, chain, full):
    """The chain's joint names, from `chasles fk` at zero (its joint count is found by
    trying 1..=8 values)."""
    for n in range(1, 9):
        j = run([exe, "fk", *chain, "--q", ",".join(["0"] * n), "--json"], allow_fail=True)
        if j is not None:
            return j["joint_names"]
    raise SystemExit("chasles fk accepts no joint count in 1..=8 for this chain")


def main():
    exe, urdf, base, tip = sys.argv[1:5]
    n = int(sys.argv[5]) if len(sys.argv) > 5 else 50
    full = pin.buildModelFromUrdf(urdf)
    chain = ["--urdf", urdf, "--base", base, "--tip", tip]
    # The chain's joints, in order, as chasles sees them; every other joint of the
    # robot (fingers, other limbs) is locked at zero in a reduced Pinocchio model.
    names = probe_joint_names(exe, chain, full)
    lock = [full.getJointId(nm) for nm in full.names[1:] if nm not in names]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    if [model.names[i] for i in range(1, model.njoints)] != names:
        raise SystemExit(f"joint order differs: {list(model.names)[1:]} vs {names}")
    data = model.createData()
    fb, ft = model.getFrameId(base), model.getFrameId(tip)
    rng = np.random.default_rng(7)
    lo, hi = [], []
    for i in range(1, model.njoints):
        j = model.joints[i]
        if j.nq == 2:
            lo.append(-np.pi); hi.append(np.pi)
        else:
            lo.append(max(model.lowerPositionLimit[j.idx_q], -np.pi))
            hi.append(min(model.upperPositionLimit[j.idx_q], np.pi))
    worst = dict(pose=0.0, jacobian_space=0.0, jacobian_body=0.0, ik_pose=0.0)
    ik_unconverged = 0

    def to_pin(theta):
        return pin_common.to_pin(model, theta)

    def fk(theta):
        q = to_pin(theta)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        return data.oMf[fb].inverse() * data.oMf[ft]

    for _ in range(n):
        q = rng.uniform(lo, hi)
        m = fk(q)
        pin.computeJointJacobians(model, data, to_pin(q))
        # Jacobians in the base link's frame: WORLD expressed in base coordinates.
        ad = data.oMf[fb].inverse().action
        js = ad @ pin.getFrameJacobian(model, data, ft, pin.ReferenceFrame.WORLD)
        jb = pin.getFrameJacobian(model, data, ft, pin.ReferenceFrame.LOCAL)
        qs = ",".join(repr(float(x)) for x in q)
        j = run([exe, "fk", *chain, "--q", qs, "--json"])
        assert j["twist_order"] == "v_w"
        worst["pose"] = max(worst["pose"], np.abs(np.array(j["pose"]) - m.homogeneous).max())
        worst["jacobian_space"] = max(worst["jacobian_space"], np.abs(np.array(j["jacobian_space"]) - js).max())
        worst["jacobian_body"] = max(worst["jacobian_body"], np.abs(np.array(j["jacobian_body"]) - jb).max())
        pose = ",".join(repr(float(x)) for x in m.homogeneous.flatten())
        ik = run([exe, "ik", *chain, "--pose", pose, "--json"])
        if not ik["converged"]:
            ik_unconverged += 1
            continue
        for sol in ik["solutions"]:
            err = np.abs(fk(np.array(sol)).homogeneous - m.homogeneous).max()
            worst["ik_pose"] = max(worst["ik_pose"], err)
    print(f"{urdf} ({base} -> {tip}), {n} configurations:")
    for k, v in worst.items():
        print(f"  worst |chasles - pinocchio| {k:15s} {v:.3e}")
    print(f"  ik not converged: {ik_unconverged}/{n}")
    bad = worst["pose"] > 1e-12 or worst["jacobian_space"] > 1e-12 or worst["jacobian_body"] > 1e-12 \
        or worst["ik_pose"] > 1e-9 or ik_unconverged > 0
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
