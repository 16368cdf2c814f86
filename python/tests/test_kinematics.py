"""FK and Jacobians against `chasles fk --json` on the bundled URDFs (to 1e-12), and
batches against loops."""
import threading
import time

import numpy as np
import pytest

import chasles
from conftest import URDFS, numbers

TOL = 1e-12


def configurations(robot, k, seed=1):
    rng = np.random.default_rng(seed)
    lo = np.maximum(robot.limits["lower"], -2.5)
    hi = np.minimum(robot.limits["upper"], 2.5)
    return rng.uniform(lo, hi, size=(k, robot.dof))


@pytest.mark.parametrize("urdf,base,tip", URDFS, ids=[u[0].stem for u in URDFS])
def test_fk_and_jacobians_match_the_cli(cli, urdf, base, tip):
    robot = chasles.Robot.from_urdf(urdf, base, tip)
    for q in configurations(robot, 3):
        j = cli.json("fk", "--urdf", urdf, "--base", base, "--tip", tip, f"--q={numbers(q)}")
        assert robot.joint_names == j["joint_names"]
        assert chasles.TWIST_ORDER == j["twist_order"] == "v_w"
        np.testing.assert_allclose(robot.fk(q), j["pose"], rtol=0, atol=TOL)
        np.testing.assert_allclose(robot.jacobian(q, "space"), j["jacobian_space"], rtol=0, atol=TOL)
        np.testing.assert_allclose(robot.jacobian(q, "body"), j["jacobian_body"], rtol=0, atol=TOL)
        np.testing.assert_allclose(
            robot.jacobian(q, "world_aligned"), j["jacobian_base"], rtol=0, atol=TOL
        )
        pose, js, jb = robot.kinematics(q)
        np.testing.assert_allclose(pose, j["pose"], rtol=0, atol=TOL)
        np.testing.assert_allclose(js, j["jacobian_space"], rtol=0, atol=TOL)
        np.testing.assert_allclose(jb, j["jacobian_body"], rtol=0, atol=TOL)


@pytest.mark.parametrize("urdf,base,tip", URDFS[:4], ids=[u[0].stem for u in URDFS[:4]])
def test_batches_equal_loops(urdf, base, tip):
    robot = chasles.Robot.from_urdf(urdf, base, tip)
    qs = configurations(robot, 50, seed=2)
    poses = robot.fk(qs)
    assert poses.shape == (50, 4, 4) and poses.dtype == np.float64
    for frame in ("space", "body", "world_aligned"):
        jac = robot.jacobian(qs, frame)
        assert jac.shape == (50, 6, robot.dof)
        for i, q in enumerate(qs):
            assert np.array_equal(jac[i], robot.jacobian(q, frame))
    pose, js, jb = robot.kinematics(qs)
    for i, q in enumerate(qs):
        assert np.array_equal(poses[i], robot.fk(q))
        assert np.array_equal(pose[i], poses[i])
        assert np.array_equal(js[i], robot.jacobian(q, "space"))
    # An empty batch is a batch.
    assert robot.fk(qs[:0]).shape == (0, 4, 4)


def test_layouts_give_the_same_numbers(ur5):
    qs = configurations(ur5, 20, seed=3)
    want = ur5.fk(qs)
    fortran = np.asfortranarray(qs)
    strided = np.zeros((20, 12))
    strided[:, ::2] = qs
    assert np.array_equal(ur5.fk(fortran), want)
    assert np.array_equal(ur5.fk(strided[:, ::2]), want)
    assert np.array_equal(ur5.fk(qs.tolist()), want)
    assert np.array_equal(ur5.fk(qs[::-1])[::-1], want)
    big_endian = qs.astype(">f8")
    with pytest.raises(ValueError):
        ur5.fk(big_endian)


def test_jacobian_is_the_derivative_of_fk(ur5):
    # Independent of the CLI: J^s columns are the spatial twists (v, w) of d/dq_i g g^-1.
    q = configurations(ur5, 1, seed=4)[0]
    h = 1e-6
    g = ur5.fk(q)
    js = ur5.jacobian(q, "space")
    for i in range(ur5.dof):
        dq = np.zeros(ur5.dof)
        dq[i] = h
        dg = (ur5.fk(q + dq) - ur5.fk(q - dq)) / (2 * h)
        xi = dg @ np.linalg.inv(g)
        w = np.array([xi[2, 1], xi[0, 2], xi[1, 0]])
        np.testing.assert_allclose(js[:, i], np.concatenate([xi[:3, 3], w]), atol=1e-8)


def test_batches_release_the_gil(ur5):
    qs = configurations(ur5, 200_000, seed=5)
    done = threading.Event()
    t0 = [0.0]

    def work():
        ur5.fk(qs)
        t0[0] = time.perf_counter()
        done.set()

    counted = 0
    worker = threading.Thread(target=work)
    worker.start()
    while not done.is_set():
        counted += 1
    worker.join()
    # With the GIL held for the whole batch this thread could not have run meanwhile.
    assert counted > 1000, counted


def test_dh_and_screws_build_the_same_chain():
    # The UR5's standard DH table, and the chain of its own screws.
    dh = [
        [0.0, np.pi / 2, 0.089159, 0.0],
        [-0.425, 0.0, 0.0, 0.0],
        [-0.39225, 0.0, 0.0, 0.0],
        [0.0, np.pi / 2, 0.10915, 0.0],
        [0.0, -np.pi / 2, 0.09465, 0.0],
        [0.0, 0.0, 0.0823, 0.0],
    ]
    a = chasles.Robot.from_dh(dh)
    b = chasles.Robot.from_screws(a.screws, a.home)
    assert a.dof == b.dof == 6 and a.kinds == ["revolute"] * 6
    assert a.ik_family.startswith("closed form")
    for q in configurations(a, 10, seed=6):
        np.testing.assert_allclose(a.fk(q), b.fk(q), atol=1e-12)
        np.testing.assert_allclose(a.jacobian(q, "body"), b.jacobian(q, "body"), atol=1e-12)
    with pytest.raises(chasles.ModelError):
        a.mass_matrix(np.zeros(6))
    prismatic = chasles.Robot.from_dh([[0, 0, 0.5, 0]], kinds="P", limits={"lower": [0.0], "upper": [1.0]})
    assert prismatic.kinds == ["prismatic"]
    np.testing.assert_allclose(prismatic.fk([0.25])[:3, 3], [0, 0, 0.75], atol=1e-15)
    assert prismatic.limits["upper"][0] == 1.0
