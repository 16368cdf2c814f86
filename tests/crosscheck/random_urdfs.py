#!/usr/bin/env python3
"""Cross-check `chasles fk`, `chasles ik` and `chasles dynamics` against Pinocchio on
randomly generated URDF arms: structures no real robot of `pinocchio_check.py` and
`pinocchio_dynamics.py` has.

usage: random_urdfs.py CHASLES_BIN OUT_DIR [N_ROBOTS] [N_CONFIGS]

With a fixed seed, writes N_ROBOTS (default 40) URDFs into OUT_DIR (rand_NN.urdf) and,
for each, N_CONFIGS (default 20) random states compared as the two scripts above do:
- `chasles fk --json`: pose, jacobian_space (Pinocchio WORLD, moved to the base frame),
  jacobian_body (LOCAL) and jacobian_base (LOCAL_WORLD_ALIGNED in base coordinates);
  translations and linear rows divided by max(1, arm size), tolerance 1e-9;
- `chasles ik --json` for the pose of that state: when `converged`, every solution put
  through Pinocchio's FK must reproduce the pose (1e-6, scaled likewise); non-convergence
  is counted, and fails the run only for 6-DoF chains;
- `chasles dynamics --json` (with and without a tool wrench): tau against rnea
  (+ J_LOCALᵀ F), gravity_torque, coriolis (nonLinearEffects − g), mass_matrix (crba),
  total_mass (Pinocchio's reduced model, and the generator's own sum of the masses below
  the first chain joint); relative max |Δ| / max(1, max |x|), tolerance 1e-8.

The generated robots have, across the set: 1 to 8 chain joints (revolute, continuous,
prismatic) with non-unit, non-axis-aligned axes (and the default axis); joint origins
with large rpy angles, angles near ±π and pitch at ±π/2; fixed joints between chain
joints and a fixed tool link after the last one (the tip); a base link below the URDF
root (a fixed or movable joint above it) on some robots; side branches with fixed and
movable joints off the chain's links, off the links above the base and below the tip;
random inertials (positive mass, off-centre com, a rotated tensor, a rotated inertial
origin) and links without one; limits on revolute and prismatic joints, none on
continuous ones; elements in shuffled file order. Every fifth robot is instead a 6R arm
of a closed-form IK family (spherical wrist with intersecting or parallel shoulder axes,
three parallel axes; each also reversed) or a near miss of one, built from random lines
with random joint frames on them; for those the IK line says which solver chasles used
and, reported but not checked, how many numeric solutions from random seeds the closed
form's solution list lacks (docs/design.md §5: the closed form returns all solutions).

Pinocchio reference: its full model, with every joint that is not a chain joint locked
at zero in a reduced model (it lumps their bodies into their parents, docs/design.md §6);
continuous joints are (cos θ, sin θ) there. Pinocchio normalises URDF axes itself; the
script checks that before relying on it.

Prints one line per robot and a summary; exits 1 on any tolerance failure, a refused
URDF, a joint-name mismatch or a 6-DoF IK that does not converge. The generator writes
nothing docs/design.md §7 calls unsupported, so every refusal (non-zero exit) is a failure; its
stderr is printed.
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
import pinocchio as pin

import pin_common

SEED = 20240607
TOL_KIN = 1e-9
TOL_IK = 1e-6
TOL_DYN = 1e-8
PI = np.pi
ACTUATED = ("revolute", "continuous", "prismatic")


# ---------------------------------------------------------------------------------------
# Generator
# ---------------------------------------------------------------------------------------

def f(x):
    return repr(float(x))


def random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rpy_matrix(rpy):
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def xyz_rpy(t):
    """URDF `<origin>` (xyz, rpy; R = Rz(y) Ry(p) Rx(r)) of a homogeneous transform."""
    r = t[:3, :3]
    rpy = [np.arctan2(r[2, 1], r[2, 2]), np.arctan2(-r[2, 0], np.hypot(r[0, 0], r[1, 0])),
           np.arctan2(r[1, 0], r[0, 0])]
    assert np.abs(rpy_matrix(rpy) - r).max() < 1e-13, "rpy of a rotation near gimbal lock"
    return list(t[:3, 3]), rpy


def unit(v):
    return v / np.linalg.norm(v)


# 6R arms of the closed-form IK families of docs/design.md §5 (core/src/ik/analytic), built
# from random lines by `family_lines`, and two near misses (axis 6 off the wrist centre).
FAMILIES = ["spherical_wrist_intersecting", "spherical_wrist_parallel", "three_parallel",
            "spherical_wrist_intersecting reversed", "spherical_wrist_parallel reversed",
            "three_parallel reversed", "near miss 1e-5 (no closed form)",
            "near miss 3e-9 (within the classification tolerance)"]


def family_lines(rng, fam):
    d = lambda: unit(rng.normal(size=3))
    pt = lambda: rng.normal(0.0, 0.4, 3)
    sign = lambda: rng.choice([-1.0, 1.0])
    pw = pt()
    wrist = [(pw, d()), (pw, d()), (pw, d())]
    if fam.startswith("spherical_wrist_intersecting") or fam.startswith("near miss"):
        r12 = pt()
        lines = [(r12, d()), (r12, d()), (pt(), d())] + wrist
    elif fam.startswith("spherical_wrist_parallel"):
        w2 = d()
        lines = [(pt(), d()), (pt(), w2), (pt(), sign() * w2)] + wrist
    else:
        w2, p56 = d(), pt()
        lines = [(pt(), d()), (pt(), w2), (pt(), sign() * w2), (pt(), sign() * w2),
                 (p56, d()), (p56, d())]
    if fam.startswith("near miss"):
        # Axis 6 moved off the wrist centre, perpendicular to itself.
        off = 1e-5 if "1e-5" in fam else 3e-9
        p, w = lines[5]
        lines[5] = (p + off * unit(np.cross(w, rng.normal(size=3))), w)
    if fam.endswith("reversed"):
        lines = lines[::-1]
    return lines


class Gen:
    """One random robot: links (name -> inertial or None) and joints (dicts)."""

    def __init__(self, rng, name):
        self.rng = rng
        self.name = name
        self.links = {}
        self.joints = []
        self.features = set()

    # --- elements -------------------------------------------------------------------
    def rpy(self):
        rng = self.rng
        mode = rng.choice(["zero", "small", "large", "near_pi", "gimbal", "gimbal_near"],
                          p=[0.1, 0.2, 0.3, 0.15, 0.15, 0.1])
        if mode == "zero":
            return [0.0, 0.0, 0.0]
        if mode == "small":
            return list(rng.uniform(-0.5, 0.5, 3))
        if mode == "large":
            self.features.add("rpy beyond ±π")
            return list(rng.uniform(-7.0, 7.0, 3))
        if mode == "near_pi":
            self.features.add("rpy near ±π")
            eps = rng.choice([0.0, 1e-12, 1e-7, 1e-4])
            v = [rng.choice([-1, 1]) * (PI - eps) for _ in range(3)]
            v[1] = rng.uniform(-PI, PI) if rng.random() < 0.5 else v[1]
            return v
        self.features.add("pitch ±π/2")
        eps = 0.0 if mode == "gimbal" else rng.choice([1e-12, -1e-9, 1e-6])
        return [rng.uniform(-PI, PI), rng.choice([-1, 1]) * (PI / 2) + eps, rng.uniform(-PI, PI)]

    def xyz(self):
        rng = self.rng
        if rng.random() < 0.1:
            return [0.0, 0.0, 0.0]
        v = rng.normal(0.0, 0.25, 3)
        v[rng.random(3) < 0.2] = 0.0
        return list(v)

    def axis(self):
        rng = self.rng
        r = rng.random()
        if r < 0.1:
            self.features.add("default axis")
            return None  # URDF default 1 0 0
        if r < 0.3:
            a = np.zeros(3)
            a[rng.integers(3)] = rng.choice([-1, 1]) * rng.choice([1.0, 0.5, 2.5])
            return list(a)
        a = rng.normal(size=3)
        scale = rng.uniform(0.1, 5.0)
        if abs(np.linalg.norm(a) * scale - 1.0) > 1e-3:
            self.features.add("non-unit axis")
        return list(a * scale)

    def inertial(self, force=False):
        rng = self.rng
        if not force and rng.random() < 0.25:
            self.features.add("link without <inertial>")
            return None
        m = float(np.exp(rng.uniform(np.log(0.05), np.log(10.0))))
        a, b, c = rng.uniform(0.02, 0.6, 3)
        d = np.array([b * b + c * c, a * a + c * c, a * a + b * b]) * m / 12.0
        if rng.random() < 0.05:
            d = np.zeros(3)  # a point mass
            self.features.add("point-mass inertial")
        r = random_rotation(rng)
        tensor = r @ np.diag(d) @ r.T
        return dict(mass=m, xyz=list(rng.normal(0.0, 0.15, 3)), rpy=self.rpy(), tensor=tensor)

    def link(self, force_inertial=False):
        name = f"l{len(self.links)}"
        self.links[name] = self.inertial(force_inertial)
        return name

    def joint(self, kind, parent, origin=None, axis=None, wide=False):
        """A joint and its child link; `origin` (xyz, rpy) and `axis` random unless given;
        `wide`: revolute limits of at least ±2 rad (for the closed-form families)."""
        rng = self.rng
        child = self.link()
        xyz, rpy = origin if origin is not None else (self.xyz(), self.rpy())
        j = dict(name=f"j{len(self.joints)}_{kind[:4]}", type=kind, parent=parent, child=child,
                 xyz=list(xyz), rpy=list(rpy), axis=None, limit=None)
        if kind in ACTUATED:
            j["axis"] = self.axis() if axis is None else list(axis)
        if kind == "revolute" and wide:
            j["limit"] = (rng.uniform(-4.0, -2.0), rng.uniform(2.0, 4.0), rng.uniform(0.5, 4.0))
        elif kind == "revolute":
            lo = rng.uniform(-3.5, 1.0)
            j["limit"] = (lo, lo + rng.uniform(0.3, 5.0), rng.uniform(0.5, 4.0))
        elif kind == "prismatic":
            lo = rng.uniform(-0.6, 0.3)
            j["limit"] = (lo, lo + rng.uniform(0.05, 1.0), rng.uniform(0.1, 2.0))
        elif kind == "continuous" and rng.random() < 0.5:
            j["limit"] = (None, None, rng.uniform(0.5, 4.0))  # velocity/effort only
        self.joints.append(j)
        return j

    def actuated_kind(self):
        return str(self.rng.choice(ACTUATED, p=[0.5, 0.25, 0.25]))

    def branch(self, parent, depth):
        """A side subtree hanging off `parent`."""
        cur = parent
        for _ in range(depth):
            kind = str(self.rng.choice(["fixed", *ACTUATED], p=[0.4, 0.3, 0.15, 0.15]))
            if kind != "fixed":
                self.features.add("movable side joint")
            cur = self.joint(kind, cur)["child"]
            if self.rng.random() < 0.3:
                self.joint("fixed", cur)  # a fork
        return cur

    # --- structure -----------------------------------------------------------------
    def build(self, dof, base_below_root, branches, lines=None):
        """`lines`: for a closed-form family, the chain's home joint axes in base
        coordinates, (point, unit direction) per joint, all revolute or continuous;
        otherwise every origin and axis is random."""
        rng = self.rng
        root = self.link()
        cur = root
        above = []
        if base_below_root:
            for _ in range(rng.integers(1, 3)):
                kind = "fixed" if rng.random() < 0.5 else self.actuated_kind()
                cur = self.joint(kind, cur)["child"]
                above.append(cur)
            self.features.add("base below the root" + (" (movable joint above)" if any(
                j["type"] != "fixed" for j in self.joints) else ""))
        base = cur
        chain_links = [base]
        names = []
        frame = np.eye(4)  # the current link's home frame in base coordinates
        for k in range(dof):
            target = None
            if lines is not None:
                # A joint frame on the prescribed axis, in a random orientation.
                point, w = lines[k]
                target = np.eye(4)
                target[:3, :3] = random_rotation(rng)
                target[:3, 3] = point + rng.normal(0.0, 0.3) * w
            for _ in range(rng.choice([0, 0, 1, 2])):
                if target is None:
                    cur = self.joint("fixed", cur)["child"]
                else:
                    # Part of the way there through an intermediate frame.
                    mid = np.eye(4)
                    mid[:3, :3] = random_rotation(rng)
                    mid[:3, 3] = rng.normal(0.0, 0.3, 3)
                    cur = self.joint("fixed", cur, origin=xyz_rpy(np.linalg.inv(frame) @ mid))["child"]
                    frame = mid
                chain_links.append(cur)
                self.features.add("fixed joint inside the chain")
            if target is None:
                j = self.joint(self.actuated_kind(), cur)
            else:
                w_local = target[:3, :3].T @ lines[k][1] * rng.uniform(0.3, 3.0)
                kind = "continuous" if rng.random() < 0.3 else "revolute"
                j = self.joint(kind, cur, origin=xyz_rpy(np.linalg.inv(frame) @ target),
                               axis=w_local, wide=True)
                frame = target
            names.append(j["name"])
            cur = j["child"]
            chain_links.append(cur)
        tip = self.joint("fixed", cur)["child"]
        chain_links.append(tip)
        if branches:
            for _ in range(rng.integers(1, 4)):
                self.branch(chain_links[rng.integers(len(chain_links))], int(rng.integers(1, 4)))
            self.features.add("side branches")
            if rng.random() < 0.5:
                self.branch(tip, int(rng.integers(1, 3)))
                self.features.add("links below the tip")
            if above and rng.random() < 0.5:
                self.branch(root, 2)
                self.features.add("branch above the base")
        first = next(j for j in self.joints if j["name"] == names[0])
        moving = self.subtree(first["child"])
        if all(self.links[l] is None for l in moving):
            self.links[tip] = self.inertial(force=True)
        self.moving_mass = sum(self.links[l]["mass"] for l in moving if self.links[l])
        self.base, self.tip, self.names = base, tip, names
        # Arm size: the joint offsets along the base-to-tip path and the prismatic travel.
        size = 0.0
        for j in self.joints:
            if j["child"] in chain_links[1:]:
                size += np.linalg.norm(j["xyz"])
                if j["type"] == "prismatic" and j["name"] in names:
                    size += max(abs(j["limit"][0]), abs(j["limit"][1]))
        self.size = max(1.0, size)

    def subtree(self, link):
        out, stack = [], [link]
        while stack:
            l = stack.pop()
            out.append(l)
            stack += [j["child"] for j in self.joints if j["parent"] == l]
        return out

    def urdf(self):
        parts = []
        for name, ine in self.links.items():
            if ine is None:
                parts.append(f'  <link name="{name}"/>')
                continue
            t = ine["tensor"]
            parts.append(
                f'  <link name="{name}">\n    <inertial>\n'
                f'      <origin xyz="{" ".join(map(f, ine["xyz"]))}" rpy="{" ".join(map(f, ine["rpy"]))}"/>\n'
                f'      <mass value="{f(ine["mass"])}"/>\n'
                f'      <inertia ixx="{f(t[0, 0])}" ixy="{f(t[0, 1])}" ixz="{f(t[0, 2])}" '
                f'iyy="{f(t[1, 1])}" iyz="{f(t[1, 2])}" izz="{f(t[2, 2])}"/>\n'
                f'    </inertial>\n  </link>')
        for j in self.joints:
            s = (f'  <joint name="{j["name"]}" type="{j["type"]}">\n'
                 f'    <parent link="{j["parent"]}"/>\n    <child link="{j["child"]}"/>\n'
                 f'    <origin xyz="{" ".join(map(f, j["xyz"]))}" rpy="{" ".join(map(f, j["rpy"]))}"/>\n')
            if j["axis"] is not None:
                s += f'    <axis xyz="{" ".join(map(f, j["axis"]))}"/>\n'
            if j["limit"] is not None:
                lo, hi, vel = j["limit"]
                b = "" if lo is None else f'lower="{f(lo)}" upper="{f(hi)}" '
                s += f'    <limit {b}effort="10.0" velocity="{f(vel)}"/>\n'
            parts.append(s + "  </joint>")
        self.rng.shuffle(parts)
        return f'<?xml version="1.0"?>\n<robot name="{self.name}">\n' + "\n".join(parts) + "\n</robot>\n"


def generate(rng, i):
    """Robot `i`: every fifth one (i = 4, 9, 14, ...) a 6R arm of a closed-form family
    (FAMILIES in turn), the others of 1 + i % 8 joints of random geometry."""
    g = Gen(rng, f"rand_{i:02d}")
    g.family = None
    if i % 5 == 4:
        g.family = FAMILIES[(i // 5) % len(FAMILIES)]
        g.features.add("closed-form family")
        g.build(6, base_below_root=(i % 3 != 0), branches=(i % 4 != 3),
                lines=family_lines(rng, g.family))
    else:
        g.build(1 + i % 8, base_below_root=(i % 3 != 0), branches=(i % 4 != 3))
    return g


# ---------------------------------------------------------------------------------------
# Comparison
# ---------------------------------------------------------------------------------------

class Refused(Exception):
    def __init__(self, cmd, rc, stderr):
        super().__init__(f"{cmd} exited {rc}")
        self.cmd, self.rc, self.stderr = cmd, rc, stderr


def chasles(cmd):
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        raise Refused(" ".join(cmd[1:2]), "timeout", "(no answer in 120 s)")
    if out.returncode != 0:
        raise Refused(" ".join(cmd[1:2]), out.returncode, out.stderr.strip())
    return json.loads(out.stdout)


def csv(x):
    return ",".join(repr(float(v)) for v in np.ravel(x))


def rel(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.abs(a - b).max() / max(1.0, np.abs(b).max())


def pose_err(a, b, size):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return max(np.abs(a[:3, :3] - b[:3, :3]).max(), np.abs(a[:3, 3] - b[:3, 3]).max() / size)


def jac_err(a, b, size):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return np.inf
    return max(np.abs(a[:3] - b[:3]).max() / size, np.abs(a[3:] - b[3:]).max())


def frame_jacobian(model, data, frame, ref):
    # 6 x nv even for nv = 1 (the Python binding returns a 6-vector then).
    return np.asarray(pin.getFrameJacobian(model, data, frame, ref)).reshape(6, model.nv)


def check_reference():
    """Pinocchio normalises a URDF axis (the comparison relies on it)."""
    xml = ('<?xml version="1.0"?><robot name="n"><link name="a"/><link name="b"/>'
           '<joint name="p" type="prismatic"><parent link="a"/><child link="b"/>'
           '<axis xyz="0 3 4"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
           '</robot>')
    with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as fh:
        fh.write(xml)
    try:
        m = pin.buildModelFromUrdf(fh.name)
    finally:
        os.unlink(fh.name)
    d = m.createData()
    pin.forwardKinematics(m, d, np.array([1.0]))
    if np.abs(d.oMi[1].translation - [0.0, 0.6, 0.8]).max() > 1e-15:
        raise SystemExit("this Pinocchio does not normalise URDF axes; the reference is wrong")


def check_robot(exe, g, urdf, n, rng):
    """Returns (worst dict, ik dict, problems list)."""
    problems = []
    full = pin.buildModelFromUrdf(urdf)
    chain = ["--urdf", urdf, "--base", g.base, "--tip", g.tip]
    lock = [full.getJointId(nm) for nm in full.names[1:] if nm not in g.names]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    pin_names = [model.names[i] for i in range(1, model.njoints)]
    if pin_names != g.names:
        raise SystemExit(f"{urdf}: script error, Pinocchio's chain {pin_names} is not {g.names}")
    data = model.createData()
    fb = model.getFrameId(g.base, pin.FrameType.BODY)
    ft = model.getFrameId(g.tip, pin.FrameType.BODY)
    if fb >= model.nframes or ft >= model.nframes:
        raise SystemExit(f"{urdf}: script error, no Pinocchio frame for {g.base} or {g.tip}")
    lo, hi, limited = [], [], []
    for i in range(1, model.njoints):
        j = model.joints[i]
        if j.nq == 2:  # continuous: no limit, sampled over two turns
            lo.append(-2 * PI); hi.append(2 * PI); limited.append(False)
        else:
            lo.append(model.lowerPositionLimit[j.idx_q]); hi.append(model.upperPositionLimit[j.idx_q])
            limited.append(True)
    lo, hi, limited = np.array(lo), np.array(hi), np.array(limited)

    def to_pin(theta):
        return pin_common.to_pin(model, theta)

    def fk(theta):
        pin.framesForwardKinematics(model, data, to_pin(theta))
        return data.oMf[fb].inverse() * data.oMf[ft]

    pin.framesForwardKinematics(model, data, pin.neutral(model))
    r_wb = data.oMf[fb].rotation.copy()
    gravity = r_wb.T @ model.gravity.linear
    worst = dict(pose=0.0, jacobian=0.0, dynamics=0.0, ik_pose=0.0, total_mass=0.0)
    worst_at = {}
    ik = dict(converged=0, tried=0, solutions=0, outside_limits=0, residual=0.0, solvers={},
              numeric_checked=0, numeric_missing=0)
    nv = model.nv

    def note(key, val, q):
        if val > worst[key]:
            worst[key] = val
            worst_at[key] = q

    for _ in range(n):
        th = rng.uniform(lo, hi)
        qd = rng.uniform(-2.0, 2.0, nv)
        qdd = rng.uniform(-3.0, 3.0, nv)
        wrench = rng.uniform(-10.0, 10.0, 6)
        q = to_pin(th)
        # --- kinematics
        m = fk(th)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        ad = data.oMf[fb].inverse().action
        js = ad @ frame_jacobian(model, data, ft, pin.ReferenceFrame.WORLD)
        jb = frame_jacobian(model, data, ft, pin.ReferenceFrame.LOCAL)
        jlwa = frame_jacobian(model, data, ft, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        rot = np.kron(np.eye(2), r_wb.T)
        jbase = rot @ jlwa
        j = chasles([exe, "fk", *chain, "--q", csv(th), "--json"])
        if j.get("joint_names") != g.names:
            problems.append(f"chasles joint_names {j.get('joint_names')} is not {g.names}")
        if j["twist_order"] != "v_w":
            problems.append(f"twist_order {j['twist_order']}")
        note("pose", pose_err(j["pose"], m.homogeneous, g.size), th)
        e = max(jac_err(j["jacobian_space"], js, g.size), jac_err(j["jacobian_body"], jb, g.size),
                jac_err(j["jacobian_base"], jbase, g.size) if "jacobian_base" in j else 0.0)
        note("jacobian", e, th)
        # --- inverse kinematics
        target = m.homogeneous
        r = chasles([exe, "ik", *chain, "--pose", csv(target), "--json"])
        ik["tried"] += 1
        used = r.get("solver", "?") + (f" ({r['family']})" if r.get("family") else "")
        ik["solvers"][used] = ik["solvers"].get(used, 0) + 1
        if r["converged"]:
            ik["converged"] += 1
            for sol in r["solutions"]:
                ik["solutions"] += 1
                sol = np.array(sol, dtype=float)
                if np.any(limited & ((sol < lo - 1e-12) | (sol > hi + 1e-12))):
                    ik["outside_limits"] += 1
                note("ik_pose", pose_err(fk(sol).homogeneous, target, g.size), th)
            if g.family is not None and r.get("solver") == "analytic":
                # "All solutions" (reported, not checked): numeric solutions from random
                # seeds should be among the closed form's, up to 2π on each joint.
                sols = np.array(r["solutions"], dtype=float)
                for _ in range(3):
                    seed = rng.uniform(np.maximum(lo, -PI), np.minimum(hi, PI))
                    rn = chasles([exe, "ik", *chain, "--pose", csv(target), "--solver", "numeric",
                                  "--seed", csv(seed), "--json"])
                    if not rn["converged"]:
                        continue
                    qn = np.array(rn["solutions"][0], dtype=float)
                    note("ik_pose", pose_err(fk(qn).homogeneous, target, g.size), th)
                    ik["numeric_checked"] += 1
                    diff = np.angle(np.exp(1j * (sols - qn)))
                    if np.abs(diff).max(axis=1).min() > 1e-4:  # near-singular: loose
                        ik["numeric_missing"] += 1
        else:
            ik["residual"] = max(ik["residual"], r.get("position_error", 0.0) / g.size,
                                 r.get("orientation_error", 0.0))
        # --- dynamics
        tau = pin.rnea(model, data, q, qd, qdd).copy()
        grav = pin.computeGeneralizedGravity(model, data, q).copy()
        nle = pin.nonLinearEffects(model, data, q, qd).copy()
        mm = pin.crba(model, data, q)
        mm = np.triu(mm) + np.triu(mm, 1).T
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jt = frame_jacobian(model, data, ft, pin.ReferenceFrame.LOCAL)
        tau_w = tau + jt.T @ wrench
        args = [*chain, "--q", csv(th), "--qd", csv(qd), "--qdd", csv(qdd),
                "--gravity", csv(gravity), "--json"]
        d = chasles([exe, "dynamics", *args])
        dw = chasles([exe, "dynamics", *args, "--wrench", csv(wrench)])
        e = max(rel(d["tau"], tau), rel(dw["tau"], tau_w), rel(d["gravity_torque"], grav),
                rel(d["coriolis"], nle - grav), rel(d["mass_matrix"], mm))
        note("dynamics", e, th)
        moving = sum(model.inertias[i].mass for i in range(1, model.njoints))
        worst["total_mass"] = max(worst["total_mass"], rel(d["total_mass"], moving),
                                  rel(d["total_mass"], g.moving_mass))
    return worst, worst_at, ik, problems


def main():
    if len(sys.argv) < 3:
        raise SystemExit(__doc__.split("\n\n")[1])
    exe, out_dir = sys.argv[1:3]
    n_robots = int(sys.argv[3]) if len(sys.argv) > 3 else 40
    n_configs = int(sys.argv[4]) if len(sys.argv) > 4 else 20
    check_reference()
    os.makedirs(out_dir, exist_ok=True)
    rng = np.random.default_rng(SEED)
    overall = dict(pose=0.0, jacobian=0.0, dynamics=0.0, ik_pose=0.0, total_mass=0.0)
    failures, refused = [], []
    ik_total = dict(tried=0, converged=0, solutions=0, outside_limits=0, numeric_checked=0,
                    numeric_missing=0)
    families = []
    ik_by_dof = {}
    coverage = {}
    for i in range(n_robots):
        g = generate(rng, i)
        urdf = os.path.join(out_dir, f"{g.name}.urdf")
        with open(urdf, "w") as fh:
            fh.write(g.urdf())
        for feat in g.features:
            coverage[feat] = coverage.get(feat, 0) + 1
        kinds = "".join({"revolute": "R", "continuous": "C", "prismatic": "P"}[j["type"]]
                        for nm in g.names for j in g.joints if j["name"] == nm)
        head = (f"{g.name} dof {len(g.names)} {kinds:8s} links {len(g.links):2d} "
                f"base {g.base}{'' if g.base == 'l0' else '*'} tip {g.tip}")
        try:
            worst, worst_at, ik, problems = check_robot(exe, g, urdf, n_configs,
                                                        np.random.default_rng(SEED + i))
        except Refused as e:
            print(f"{head}: chasles {e.cmd} REFUSED ({e.rc}; nothing in this URDF is "
                  f"unsupported by docs/design.md §7, so a failure):\n    {e.stderr}")
            refused.append(g.name)
            failures.append(f"{g.name}: refused by chasles {e.cmd}")
            continue
        for k in overall:
            overall[k] = max(overall[k], worst[k])
        for k in ik_total:
            ik_total[k] += ik[k]
        dof = len(g.names)
        t, c = ik_by_dof.get(dof, (0, 0))
        ik_by_dof[dof] = (t + ik["tried"], c + ik["converged"])
        print(f"{head}: pose {worst['pose']:.1e} J {worst['jacobian']:.1e} "
              f"dyn {worst['dynamics']:.1e} mass {worst['total_mass']:.1e} | "
              f"ik {ik['converged']}/{ik['tried']} converged, fk(sol) {worst['ik_pose']:.1e}"
              + (f", {ik['outside_limits']} sol. outside limits" if ik["outside_limits"] else "")
              + (f", worst residual not converged {ik['residual']:.1e}"
                 if ik["converged"] < ik["tried"] else ""))
        if g.family is not None:
            used = ", ".join(f"{k} x{v}" for k, v in sorted(ik["solvers"].items()))
            line = (f"    built as {g.family}; chasles ik used {used}; numeric solutions from "
                    f"random seeds not among the closed form's: "
                    f"{ik['numeric_missing']}/{ik['numeric_checked']}")
            print(line)
            if ik["numeric_missing"]:
                families.append(f"{g.name} ({g.family}): {ik['numeric_missing']}/"
                                f"{ik['numeric_checked']}")
        bad = []
        if worst["pose"] > TOL_KIN:
            bad.append("pose")
        if worst["jacobian"] > TOL_KIN:
            bad.append("jacobian")
        if worst["dynamics"] > TOL_DYN:
            bad.append("dynamics")
        if worst["total_mass"] > TOL_DYN:
            bad.append("total_mass")
        if worst["ik_pose"] > TOL_IK:
            bad.append("ik solution pose")
        if dof == 6 and ik["converged"] < ik["tried"]:
            bad.append("6-DoF ik not converged")
        where = {"ik solution pose": "ik_pose"}
        for k in bad:
            at = worst_at.get(where.get(k, k))
            print(f"    FAIL {k}" + (f" at q = {csv(at)}" if at is not None else ""))
        for p in problems[:3]:
            print(f"    FAIL {p}")
        if bad or problems:
            failures.append(f"{g.name}: {', '.join(bad + problems[:1])}")
    done = n_robots - len(refused)
    print(f"\nsummary: {n_robots} random URDFs in {out_dir}, {n_configs} states each "
          f"({done} robots compared, {len(refused)} refused by chasles)")
    print(f"  worst pose error (rotation, translation / arm size)    {overall['pose']:.3e}  (tol {TOL_KIN:g})")
    print(f"  worst Jacobian error (space, body, base; v rows / size) {overall['jacobian']:.3e}  (tol {TOL_KIN:g})")
    print(f"  worst relative dynamics error (tau, tau+wrench, g, C, M) {overall['dynamics']:.3e}  (tol {TOL_DYN:g})")
    print(f"  worst relative total_mass error                        {overall['total_mass']:.3e}  (tol {TOL_DYN:g})")
    print(f"  worst FK(ik solution) error                            {overall['ik_pose']:.3e}  (tol {TOL_IK:g})")
    print(f"  ik converged {ik_total['converged']}/{ik_total['tried']}; by DoF: "
          + ", ".join(f"{d}: {c}/{t}" for d, (t, c) in sorted(ik_by_dof.items()))
          + f"; {ik_total['solutions']} solutions checked, {ik_total['outside_limits']} outside the joint limits")
    print(f"  closed-form completeness (reported, not checked): {ik_total['numeric_missing']} of "
          f"{ik_total['numeric_checked']} numeric solutions not among the closed form's"
          + (f" ({'; '.join(families)})" if families else ""))
    print("  coverage (robots): " + "; ".join(f"{k} {v}" for k, v in sorted(coverage.items())))
    if failures:
        print(f"FAILED ({len(failures)}):")
        for fl in failures:
            print(f"  {fl}")
        sys.exit(1)
    print("all within tolerance")


if __name__ == "__main__":
    main()
