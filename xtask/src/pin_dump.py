# Dumps the arm as Pinocchio's URDF parser builds it, for pin_bench (stdin format).
import sys
import numpy as np
import pinocchio as pin
m = pin.buildModelFromUrdf(sys.argv[1])
out = []
for i in range(1, m.njoints):
    j = m.joints[i]
    k = j.shortname()
    kind = {"JointModelRZ": "RZ", "JointModelRX": "RX", "JointModelRY": "RY"}.get(k, "U")
    ax = getattr(j, "axis", np.array([0.0, 0.0, 1.0]))
    if kind == "U" and k != "JointModelRevoluteUnaligned":
        sys.exit(f"unsupported joint {k}")
    M = m.jointPlacements[i]
    out.append("J %s %s %s %s" % (kind, " ".join(map(lambda v: repr(float(v)), ax)), " ".join(map(lambda v: repr(float(v)), M.translation)), " ".join(map(lambda v: repr(float(v)), M.rotation.flatten()))))
f = m.frames[m.getFrameId(sys.argv[2])]
assert f.parentJoint == m.njoints - 1, "tip frame must hang off the last joint"
M = f.placement
out.append("F %s %s" % (" ".join(map(lambda v: repr(float(v)), M.translation)), " ".join(map(lambda v: repr(float(v)), M.rotation.flatten()))))
print("\n".join(out))
