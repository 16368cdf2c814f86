#!/usr/bin/env python3
"""Cross-check `chasles dynamics` against Pinocchio's rnea, computeGeneralizedGravity
and crba, through the CLI's JSON contract.

usage: pinocchio_dynamics.py CHASLES_BIN URDF BASE TIP [N]

The chain's joints (as `chasles fk` names them) stay free; every other joint of the
robot is locked at zero in a reduced Pinocchio model, which lumps the bodies they carry
into their parents — the rule chasles applies. Gravity is Pinocchio's (0, 0, -9.81) in
the world frame, passed to chasles in the base link's coordinates. For N random states
(q, q̇, q̈, and a tool wrench): tau against rnea (+ J_toolᵀ F with Pinocchio's LOCAL
frame Jacobian), gravity_torque against computeGeneralizedGravity, coriolis against
nonLinearEffects − g, mass_matrix against crba, total_mass against the subtree mass
below the first joint. Prints the worst relative differences (max |Δ| / max(1, max |x|))
and exits 1 if any exceeds 1e-9.
"""
import json
import subprocess
import sys

import numpy as np
import pinocchio as pin

import pin_common

TOL = 1e-9


def run(cmd, allow_fail=False):
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0 and allow_fail:
        return None
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:2])} failed ({out.returncode}): {out.stderr.strip()}")
    return json.loads(out.stdout)


def probe_joint_names(exe, chain):
    for n in range(1, 9):
        j = run([exe, "fk", *chain, "--q", ",".join(["0"] * n), "--json"], allow_fail=True)
        if j is not None:
            return j["joint_names"]
    raise SystemExit("chasles fk accepts no joint count in 1..=8 for this chain")


def rel(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.abs(a - b).max() / max(1.0, np.abs(b).max())


def csv(x):
    return ",".join(repr(float(v)) for v in x)


def main():
    exe, urdf, base, tip = sys.argv[1:5]
    n = int(sys.argv[5]) if len(sys.argv) > 5 else 20
    full = pin.buildModelFromUrdf(urdf)
    chain = ["--urdf", urdf, "--base", base, "--tip", tip]
    names = probe_joint_names(exe, chain)
    lock = [full.getJointId(nm) for nm in full.names[1:] if nm not in names]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    if [model.names[i] for i in range(1, model.njoints)] != names:
        raise SystemExit(f"joint order differs: {list(model.names)[1:]} vs {names}")
    data = model.createData()
    fb, ft = model.getFrameId(base), model.getFrameId(tip)
    pin.forwardKinematics(model, data, pin.neutral(model))
    pin.updateFramePlacements(model, data)
    # Gravity in the base link's coordinates (the base does not move).
    r_wb = data.oMf[fb].rotation
    gravity = r_wb.T @ model.gravity.linear
    rng = np.random.default_rng(11)
    worst = dict(tau=0.0, tau_wrench=0.0, gravity_torque=0.0, coriolis=0.0, mass_matrix=0.0)

    def to_pin(theta):
        return pin_common.to_pin(model, theta)

    nv = model.nv
    for k in range(n):
        th = rng.uniform(-np.pi, np.pi, nv)
        v = rng.uniform(-2.0, 2.0, nv)
        a = rng.uniform(-3.0, 3.0, nv)
        f = rng.uniform(-10.0, 10.0, 6)
        q = to_pin(th)
        tau = pin.rnea(model, data, q, v, a)
        g = pin.computeGeneralizedGravity(model, data, q)
        nle = pin.nonLinearEffects(model, data, q, v)
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jt = pin.getFrameJacobian(model, data, ft, pin.ReferenceFrame.LOCAL)
        # Pinocchio's frame Jacobians are (v, w): the wrench is (f, tau) on the tool.
        tau_w = tau + jt.T @ f
        args = [*chain, "--q", csv(th), "--qd", csv(v), "--qdd", csv(a),
                "--gravity", csv(gravity), "--json"]
        j = run([exe, "dynamics", *args])
        jw = run([exe, "dynamics", *args, "--wrench", csv(f)])
        worst["tau"] = max(worst["tau"], rel(j["tau"], tau))
        worst["tau_wrench"] = max(worst["tau_wrench"], rel(jw["tau"], tau_w))
        worst["gravity_torque"] = max(worst["gravity_torque"], rel(j["gravity_torque"], g))
        worst["coriolis"] = max(worst["coriolis"], rel(j["coriolis"], nle - g))
        worst["mass_matrix"] = max(worst["mass_matrix"], rel(j["mass_matrix"], m))
    # The mass the joints carry: every body of the reduced model below the base's body.
    moving = sum(model.inertias[i].mass for i in range(1, model.njoints))
    mass_err = abs(j["total_mass"] - moving) / max(1.0, moving)
    print(f"{urdf} ({base} -> {tip}), {nv} joints, {n} states, moving mass {moving:.6g} kg:")
    for key, val in worst.items():
        print(f"  worst relative |chasles - pinocchio| {key:15s} {val:.3e}")
    print(f"  total_mass relative difference {mass_err:.3e}")
    bad = max(worst.values()) > TOL or mass_err > TOL
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
