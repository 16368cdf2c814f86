"""IK, dynamics and plans against `chasles ik|dynamics|plan --json` (to 1e-12)."""
import csv

import numpy as np
import pytest

import chasles
from conftest import DYNAMIC, ROOT, URDFS, numbers
from test_kinematics import configurations

TOL = 1e-12
IK_ROBOTS = [URDFS[0], URDFS[1], URDFS[3], URDFS[5]]  # UR5, PUMA (closed form), 7-DOF, 2R


@pytest.mark.parametrize("urdf,base,tip", IK_ROBOTS, ids=[u[0].stem for u in IK_ROBOTS])
def test_ik_matches_the_cli(cli, urdf, base, tip):
    robot = chasles.Robot.from_urdf(urdf, base, tip)
    qs = configurations(robot, 3, seed=11)
    for q, seed in zip(qs, [None, qs[1] + 0.05, None]):
        target = robot.fk(q)
        args = ["ik", "--urdf", urdf, "--base", base, "--tip", tip, f"--pose={numbers(target)}"]
        if seed is not None:
            args.append(f"--seed={numbers(seed)}")
        j = cli.json(*args)
        r = robot.ik(target, seed=seed, all_solutions=True)
        assert r.converged == j["converged"]
        assert r.solver == j["solver"]
        assert r.family == j.get("family")
        assert r.iterations == j["iterations"]
        assert r.joint_names == j["joint_names"]
        assert r.solutions.shape == (len(j["solutions"]), robot.dof)
        if j["solutions"]:
            np.testing.assert_allclose(r.solutions, j["solutions"], rtol=0, atol=TOL)
            np.testing.assert_allclose(r.q, j["solutions"][0], rtol=0, atol=TOL)
        np.testing.assert_allclose(r.position_error, j["position_error"], rtol=0, atol=TOL)
        np.testing.assert_allclose(r.orientation_error, j["orientation_error"], rtol=0, atol=TOL)
        assert (r.closest is None) == ("closest" not in j)
        first = robot.ik(target, seed=seed)
        assert first.solutions.shape[0] == min(1, r.solutions.shape[0])


def test_ik_position_only_and_weights(ur5):
    q = configurations(ur5, 1, seed=12)[0]
    goal = ur5.fk(q)
    goal_rotated = goal.copy()
    goal_rotated[:3, :3] = np.eye(3)  # a position the arm reaches in many orientations
    r = ur5.ik(goal_rotated, position_only=True)
    assert r.converged and r.solver == "numeric"
    np.testing.assert_allclose(ur5.fk(r.q)[:3, 3], goal[:3, 3], atol=1e-9)
    assert r.position_error <= 1e-9
    # Weights that ignore z of the position: the solution may differ in z only.
    w = ur5.ik(goal, weights=[1, 1, 0, 1, 1, 1])
    assert w.converged
    np.testing.assert_allclose(ur5.fk(w.q)[:2, 3], goal[:2, 3], atol=1e-9)
    with pytest.raises(ValueError, match="weights"):
        ur5.ik(goal, weights=[0, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="closed-form"):
        ur5.ik(goal, position_only=True, solver="analytic")
    assert r.constraint == "position-only" and w.constraint == "weights"


def test_ik_axis(ur5):
    # The tool's z axis along the direction it has at q, at q's position: converged,
    # the position and the axis met; rotation about the axis free.
    for q in configurations(ur5, 5, seed=13):
        goal = ur5.fk(q)
        spun = goal.copy()
        spun[:3, :3] = np.eye(3)  # only the position of the target is used
        r = ur5.ik(spun, axis=goal[:3, 2])
        assert r.converged and r.constraint == "axis", r
        g = ur5.fk(r.q)
        np.testing.assert_allclose(g[:3, 3], goal[:3, 3], atol=1e-9)
        np.testing.assert_allclose(g[:3, 2], goal[:3, 2], atol=1e-8)
        # Another tool axis (its x) along where x pointed.
        r = ur5.ik(spun, axis=goal[:3, 0], tool_axis=[1, 0, 0])
        assert r.converged
        np.testing.assert_allclose(ur5.fk(r.q)[:3, 0], goal[:3, 0], atol=1e-8)
    with pytest.raises(ValueError, match="axis"):
        ur5.ik(goal, axis=[0, 0, 1], position_only=True)
    with pytest.raises(ValueError, match="zero"):
        ur5.ik(goal, axis=[0, 0, 0])
    with pytest.raises(ValueError, match="tool_axis"):
        ur5.ik(goal, tool_axis=[0, 0, 1])


def test_ik_path_follows_a_circle_on_one_branch(ur5):
    # A 4 cm circle of the tool's origin with its z axis held down where it points at
    # the seed: every row reached, the axis held, no joint jumping between rows.
    seed = np.array([0.0, -1.2, 1.4, -0.3, 1.1, 0.4])
    g = ur5.fk(seed)
    a = np.linspace(0, 2 * np.pi, 61)
    c = g[:3, 3] - [0.04, 0, 0]
    circle = np.stack([c[0] + 0.04 * np.cos(a), c[1] + 0.04 * np.sin(a), np.full_like(a, c[2])], 1)
    q = ur5.ik_path(circle, seed, axis=g[:3, 2], within=(0, 0))
    assert q.shape == (61, 6)
    poses = ur5.fk(q)
    np.testing.assert_allclose(poses[:, :3, 3], circle, atol=1e-7)
    np.testing.assert_allclose(poses[:, :3, 2], np.tile(g[:3, 2], (61, 1)), atol=2e-6)
    assert np.abs(np.diff(q, axis=0)).max() < 0.1
    # Position only, and a row out of reach named.
    q = ur5.ik_path(circle, seed)
    np.testing.assert_allclose(ur5.fk(q)[:, :3, 3], circle, atol=1e-7)
    far = np.vstack([circle[:5], [[3.0, 0.0, 0.3]]])
    with pytest.raises(chasles.UnreachableError, match="goal 5"):
        ur5.ik_path(far, seed)
    with pytest.raises(ValueError, match=r"shape \(M, 3\)"):
        ur5.ik_path(circle[:, :2], seed)
    with pytest.raises(ValueError, match="max_step"):
        ur5.ik_path(circle, seed, max_step=0)
    with pytest.raises(ValueError, match="finite tolerances"):
        ur5.ik_path(circle, seed, within=(float("inf"), 0.0))
    # A first row far from the seed is a jump from it.
    with pytest.raises(chasles.UnreachableError, match="goal 0 .* from the seed"):
        ur5.ik_path(circle[30:], seed, max_step=0.01)


def test_unreachable_pose_is_a_result(ur5):
    far = np.eye(4)
    far[:3, 3] = [5.0, 0.0, 0.0]
    r = ur5.ik(far)
    assert not r.converged and r.solutions.shape == (0, 6) and r.q is None
    assert r.closest.shape == (6,) and r.position_error > 3.0


@pytest.mark.parametrize("urdf,base,tip", DYNAMIC, ids=[u[0].stem for u in DYNAMIC])
def test_dynamics_match_the_cli(cli, urdf, base, tip):
    robot = chasles.Robot.from_urdf(urdf, base, tip)
    rng = np.random.default_rng(13)
    for k in range(3):
        q = configurations(robot, 1, seed=20 + k)[0]
        qd, qdd = rng.uniform(-1, 1, (2, robot.dof))
        gravity = [0.3, -0.2, -9.7]
        wrench = rng.uniform(-5, 5, 6)
        j = cli.json(
            "dynamics", "--urdf", urdf, "--base", base, "--tip", tip,
            f"--q={numbers(q)}", f"--qd={numbers(qd)}", f"--qdd={numbers(qdd)}",
            f"--gravity={numbers(gravity)}", f"--wrench={numbers(wrench)}",
        )
        close = dict(rtol=TOL, atol=TOL)
        np.testing.assert_allclose(
            robot.inverse_dynamics(q, qd, qdd, gravity=gravity, tip_wrench=wrench), j["tau"], **close
        )
        np.testing.assert_allclose(robot.gravity_torques(q, gravity=gravity), j["gravity_torque"], **close)
        np.testing.assert_allclose(robot.coriolis_torques(q, qd), j["coriolis"], **close)
        np.testing.assert_allclose(robot.mass_matrix(q), j["mass_matrix"], **close)
        assert robot.total_mass == pytest.approx(j["total_mass"], rel=1e-15)


def test_dynamics_batches_and_forward_dynamics(ur5):
    rng = np.random.default_rng(14)
    q = configurations(ur5, 30, seed=15)
    qd, qdd = rng.uniform(-1, 1, (2, 30, 6))
    tau = ur5.inverse_dynamics(q, qd, qdd)
    m = ur5.mass_matrix(q)
    g = ur5.gravity_torques(q)
    c = ur5.coriolis_torques(q, qd)
    assert tau.shape == (30, 6) and m.shape == (30, 6, 6)
    for i in range(30):
        assert np.array_equal(tau[i], ur5.inverse_dynamics(q[i], qd[i], qdd[i]))
        assert np.array_equal(m[i], ur5.mass_matrix(q[i]))
        np.testing.assert_allclose(tau[i], m[i] @ qdd[i] + c[i] + g[i], rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(ur5.forward_dynamics(q, qd, tau), qdd, rtol=1e-9, atol=1e-9)
    with pytest.raises(ValueError, match="qd has shape"):
        ur5.inverse_dynamics(q, qd[:5])


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


def test_plans_match_the_cli(cli, ur5, tmp_path):
    q0 = np.array([0, -1.2, 1.4, -0.3, 1.1, 0.4])
    q1 = np.array([1.5, -0.4, 0.2, -1.3, 1.6, -0.8])
    chain = ["--urdf", ROOT / "host/data/ur5.urdf", "--base", "base_link", "--tip", "tool0"]
    out = tmp_path / "plan.csv"
    j = cli.json("plan", "joints", *chain, f"--from={numbers(q0)}", f"--to={numbers(q1)}",
                 "--speed", "0.5", "--csv", out)
    t = ur5.plan_joints(q0, q1, speed=0.5)
    assert t.duration == pytest.approx(j["duration"], abs=TOL)
    header, rows = read_csv(out)
    q, qd, qdd = t.sample(rows[:, 0])
    n = 6
    # The CSV prints its numbers rounded: compare to its precision.
    np.testing.assert_allclose(q, rows[:, 1:1 + n], atol=1e-6)
    np.testing.assert_allclose(qd, rows[:, 1 + n:1 + 2 * n], atol=1e-6)
    np.testing.assert_allclose(qdd, rows[:, 1 + 2 * n:1 + 3 * n], atol=1e-5)
    np.testing.assert_allclose(t.sample(t.duration)[0], q1, atol=1e-12)
    np.testing.assert_allclose(t.sample(0.0)[0], q0, atol=1e-12)
    # A straight line: the tool stays on the segment, and ends at the target.
    target = ur5.fk(q0 * 0.9)
    line = ur5.plan_line(q0, target)
    assert line.q.shape == (line.t.shape[0], 6)
    np.testing.assert_allclose(ur5.fk(line.q)[:, :3, 3], line.xyz, atol=1e-8)
    np.testing.assert_allclose(ur5.fk(line.q[-1]), target, atol=1e-8)
    np.testing.assert_allclose(line.sample(line.t[5])[0], line.q[5], atol=1e-15)
    with pytest.raises(chasles.PlanError, match="outside the position limits"):
        ur5.plan_joints(q0, np.full(6, 7.0))
