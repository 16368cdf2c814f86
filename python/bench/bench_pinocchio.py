"""`import chasles` against Pinocchio's Python API, in the same run, on the bundled UR5.

usage: bench_pinocchio.py [--configurations N] [--repeats R] [--json FILE]

- Batched: the tool pose and the space (WORLD) and body (LOCAL) Jacobians of N random
  configurations. chasles: `Robot.kinematics(Q)` (one call for the batch), and
  `fk(Q)` + `jacobian(Q, "space")` + `jacobian(Q, "body")`; Pinocchio: its fastest
  Python loop (`computeJointJacobians` + `updateFramePlacements` + two
  `getFrameJacobian`s per configuration; the `forwardKinematics` +
  `computeFrameJacobian` loop is timed too and the faster of the two is used).
- Single call: one `fk(q)` (pose as a 4x4 array) against one
  `pinocchio.forwardKinematics(model, data, q)` (which computes the placements but
  returns nothing), and against the same work as chasles' (plus
  `updateFramePlacement` and `.homogeneous`).

Medians over R repeats; prints the ratios (> 1: chasles faster) and checks that both
libraries agree to 1e-12 on the batch.
"""
import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

import chasles

ROOT = Path(__file__).resolve().parents[2]
URDF = ROOT / "host" / "data" / "ur5.urdf"


def median_time(f, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def per_call(f, calls, repeats):
    def loop():
        for _ in range(calls):
            f()
    return median_time(loop, repeats) / calls


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--configurations", type=int, default=10_000)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    robot = chasles.Robot.from_urdf(URDF, "base_link", "tool0")
    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    fid = model.getFrameId("tool0")
    assert [model.names[i] for i in range(1, model.njoints)] == robot.joint_names
    rng = np.random.default_rng(0)
    qs = rng.uniform(-np.pi, np.pi, size=(a.configurations, 6))

    def pin_batch():
        poses, js, jb = [], [], []
        for q in qs:
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            poses.append(data.oMf[fid].homogeneous)
            js.append(pin.getFrameJacobian(model, data, fid, pin.WORLD))
            jb.append(pin.getFrameJacobian(model, data, fid, pin.LOCAL))
        return poses, js, jb

    def pin_batch_frame_jacobian():
        out = []
        for q in qs:
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacement(model, data, fid)
            out.append((
                data.oMf[fid].homogeneous,
                pin.computeFrameJacobian(model, data, q, fid, pin.WORLD),
                pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL),
            ))
        return out

    def chasles_batch():
        return robot.kinematics(qs)

    def chasles_batch_three():
        return robot.fk(qs), robot.jacobian(qs, "space"), robot.jacobian(qs, "body")

    # Same numbers first.
    poses, js, jb = pin_batch()
    cp, cs, cb = chasles_batch()
    worst = max(
        np.abs(cp - np.array(poses)).max(),
        np.abs(cs - np.array(js)).max(),
        np.abs(cb - np.array(jb)).max(),
    )
    t_pin = min(median_time(pin_batch, a.repeats), median_time(pin_batch_frame_jacobian, a.repeats))
    t_kin = median_time(chasles_batch, a.repeats)
    t_three = median_time(chasles_batch_three, a.repeats)

    q = qs[0]

    def pin_fk_same_work():
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        return data.oMf[fid].homogeneous

    calls = 20_000
    s_chasles = per_call(lambda: robot.fk(q), calls, a.repeats)
    s_pin = per_call(lambda: pin.forwardKinematics(model, data, q), calls, a.repeats)
    s_pin_same = per_call(pin_fk_same_work, calls, a.repeats)

    n = a.configurations
    result = {
        "configurations": n,
        "repeats": a.repeats,
        "pinocchio_version": pin.__version__,
        "worst_difference": float(worst),
        "batch_pinocchio_s": t_pin,
        "batch_chasles_kinematics_s": t_kin,
        "batch_chasles_fk_jacobians_s": t_three,
        "batch_ratio": t_pin / t_kin,
        "batch_ratio_three_calls": t_pin / t_three,
        "single_chasles_fk_us": s_chasles * 1e6,
        "single_pinocchio_forward_kinematics_us": s_pin * 1e6,
        "single_pinocchio_same_work_us": s_pin_same * 1e6,
        "single_overhead_ratio": s_chasles / s_pin,
    }
    print(f"UR5, {n} configurations, medians of {a.repeats} runs (pinocchio {pin.__version__}):")
    print(f"  batched FK + J^s + J^b: pinocchio loop {t_pin * 1e3:9.2f} ms")
    print(f"                          chasles kinematics(Q) {t_kin * 1e3:9.2f} ms  -> {t_pin / t_kin:6.1f}x faster")
    print(f"                          chasles fk + 2 jacobian {t_three * 1e3:7.2f} ms  -> {t_pin / t_three:6.1f}x faster")
    print(f"  single fk(q): chasles {s_chasles * 1e6:.2f} us, pinocchio forwardKinematics {s_pin * 1e6:.2f} us"
          f" (with the pose as an array: {s_pin_same * 1e6:.2f} us)")
    print(f"  single-call ratio chasles / forwardKinematics: {s_chasles / s_pin:.2f} (target <= 2)")
    print(f"  worst |chasles - pinocchio| over the batch: {worst:.2e}")
    if a.json:
        a.json.write_text(json.dumps(result, indent=2) + "\n")
    ok = worst <= 1e-12
    if not ok:
        print("chasles and pinocchio disagree beyond 1e-12", file=sys.stderr)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
