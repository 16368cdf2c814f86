"""A URDF chain with a coupled (mimic) joint through `chasles.Robot`: the wrist of
`host/tests/data/coupled_arm.urdf` follows the elbow as `0.1 - elbow`, so the robot
takes three values (yaw, shoulder, elbow). Checked against a plain product of 4x4
matrices written from the file's numbers, finite differences of it, and the
robot's own dynamics identities."""
import numpy as np
import pytest

import chasles
from conftest import DATA

URDF = DATA / "coupled_arm.urdf"


def rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    m = np.eye(4)
    if axis == "z":
        m[:2, :2] = [[c, -s], [s, c]]
    else:  # y
        m[0, 0], m[0, 2], m[2, 0], m[2, 2] = c, s, -s, c
    return m


def tr(x, y, z):
    m = np.eye(4)
    m[:3, 3] = [x, y, z]
    return m


def by_hand(x):
    return (
        rot("z", x[0]) @ tr(0, 0, 0.2) @ rot("y", x[1]) @ tr(0.3, 0, 0)
        @ rot("y", x[2]) @ tr(0.25, 0, 0) @ rot("y", 0.1 - x[2]) @ tr(0.08, 0, 0.02)
    )


@pytest.fixture(scope="module")
def robot():
    return chasles.Robot.from_urdf(URDF, "base_link", "tool0")


XS = np.array([[0.0, 0.0, 0.0], [0.3, -0.4, 0.7], [-1.2, 0.9, -0.85], [2.4, -2.0, 1.05]])


def test_the_robot_has_the_independent_joints(robot):
    assert robot.dof == 3
    assert robot.joint_names == ["yaw", "shoulder", "elbow"]
    assert robot.chain_joint_names == ["yaw", "shoulder", "elbow", "wrist"]
    assert robot.coupled_joints == [("wrist", "elbow", -1.0, 0.1)]
    # The elbow's range narrowed by the wrist's [-1, 1]: [-0.9, 1.1].
    assert np.allclose(robot.limits["lower"], [-2.5, -2.5, -0.9])
    assert np.allclose(robot.limits["upper"], [2.5, 2.5, 1.1])
    assert robot.ik_family == "numeric"
    with pytest.raises(chasles.InputError):
        robot.fk([0.0, 0.0, 0.0, 0.0])


def test_fk_and_jacobians_match_the_matrix_product(robot):
    g = robot.fk(XS)
    for x, gi in zip(XS, g):
        assert np.abs(gi - by_hand(x)).max() < 1e-12
    for x in XS:
        jb = robot.jacobian(x, frame="body")
        inv = np.linalg.inv(by_hand(x))
        for i in range(3):
            h = 1e-6
            d = (by_hand(x + h * np.eye(3)[i]) - by_hand(x - h * np.eye(3)[i])) / (2 * h)
            a = inv @ d
            col = [a[0, 3], a[1, 3], a[2, 3], a[2, 1], a[0, 2], a[1, 0]]
            assert np.abs(jb[:, i] - col).max() < 1e-8
        pose, js, jb2 = robot.kinematics(x)
        assert np.abs(jb2 - jb).max() < 1e-15
        assert np.abs(js - robot.jacobian(x)).max() < 1e-15


def test_ik_solves_in_the_independent_joints(robot):
    for x in XS:
        g = by_hand(x)
        r = robot.ik(g)
        assert r.converged, r
        assert np.abs(by_hand(r.q) - g).max() < 1e-6
        assert abs(0.1 - r.q[2]) <= 1.0 + 1e-12
        p = robot.ik(g, position_only=True)
        assert p.converged
        assert np.linalg.norm(by_hand(p.q)[:3, 3] - g[:3, 3]) < 1e-6


def test_dynamics_in_the_independent_joints(robot):
    assert robot.has_dynamics
    assert robot.total_mass == pytest.approx(2.0 + 1.5 + 1.0 + 0.4 + 0.05 + 0.05)
    rng = np.random.default_rng(7)
    for x in XS:
        qd, qdd = rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 3)
        m = robot.mass_matrix(x)
        assert np.abs(m - m.T).max() < 1e-12
        assert np.linalg.eigvalsh(m).min() > 0
        tau = robot.inverse_dynamics(x, qd, qdd)
        h = robot.coriolis_torques(x, qd) + robot.gravity_torques(x)
        assert np.abs(tau - (m @ qdd + h)).max() < 1e-10
        assert np.abs(robot.forward_dynamics(x, qd, tau) - qdd).max() < 1e-9
    # Batched as one row at a time.
    batch = robot.mass_matrix(XS)
    assert batch.shape == (4, 3, 3)
    assert np.abs(batch[1] - robot.mass_matrix(XS[1])).max() == 0


def test_planning_needs_independent_joints(robot):
    with pytest.raises(chasles.ModelError, match="joint `wrist` mimics `elbow`"):
        robot.plan_joints([0, 0, 0], [0, 0, 0.1])
