"""Wrong shapes, dtypes and values raise ValueError (chasles.InputError) with the
CLI's message, and never crash the interpreter."""
import numpy as np
import pytest

import chasles
from conftest import ROOT

UR5 = ["--urdf", ROOT / "host/data/ur5.urdf", "--base", "base_link", "--tip", "tool0"]


def test_joint_count_message_is_the_clis(cli, ur5):
    want = cli.error("fk", *UR5, "--q", "1,2,3", "--json").replace("--q", "q")
    with pytest.raises(ValueError) as e:
        ur5.fk([1.0, 2.0, 3.0])
    assert isinstance(e.value, chasles.InputError) and isinstance(e.value, chasles.Error)
    assert str(e.value) == want


def test_nan_message_is_the_clis(cli, ur5):
    want = cli.error("fk", *UR5, "--q=0,0,nan,0,0,0", "--json").replace("--q", "q")
    with pytest.raises(ValueError) as e:
        ur5.fk([0, 0, np.nan, 0, 0, 0])
    # Same words up to what to do (the CLI says how to write a number list).
    assert str(e.value).split(";")[0] == want.split(";")[0]
    with pytest.raises(ValueError, match=r"value 2 of q\[1\] is `inf`"):
        ur5.fk(np.array([np.zeros(6), [0, np.inf, 0, 0, 0, 0]]))


def test_urdf_messages_are_the_clis(cli):
    want = cli.error("fk", "--urdf", ROOT / "host/data/ur5.urdf", "--base", "nowhere", "--tip", "tool0", "--q", "0")
    with pytest.raises(chasles.ModelError) as e:
        chasles.Robot.from_urdf(ROOT / "host/data/ur5.urdf", "nowhere", "tool0")
    assert str(e.value).split(";")[0] == want.split(";")[0]
    assert "choose base from the URDF's links: base_link" in str(e.value)
    with pytest.raises(chasles.ModelError, match="mimic|floating|planar|not supported|unsupported"):
        chasles.Robot.from_urdf(ROOT / "host/tests/data/floating_joint.urdf", "world", "tool")


def test_target_pose_is_checked(ur5):
    with pytest.raises(ValueError, match="target is not a rigid transform"):
        ur5.ik(np.ones((4, 4)))
    with pytest.raises(ValueError, match=r"target has shape \(3, 3\)"):
        ur5.ik(np.eye(3))


@pytest.mark.parametrize(
    "bad",
    [
        None,
        "abc",
        {"q": 1},
        object(),
        [[1, 2], [3]],
        np.zeros(6, dtype=np.float32),
        np.zeros(6, dtype=np.int64),
        np.zeros(6, dtype=complex),
        np.zeros((2, 3, 6)),
        np.zeros((0,)),
        np.zeros((4, 5)),
        np.array(["1", "2", "3", "4", "5", "6"]),
        np.full(6, np.nan),
        [1e308 * 10] * 6,
    ],
    ids=lambda b: type(b).__name__,
)
def test_bad_inputs_raise_value_error(ur5, bad):
    required = [
        lambda: ur5.fk(bad),
        lambda: ur5.jacobian(bad, "body"),
        lambda: ur5.kinematics(bad),
        lambda: ur5.mass_matrix(bad),
        lambda: ur5.ik(bad),
        lambda: ur5.plan_joints(np.zeros(6), bad),
    ]
    # None is the default of the optional ones.
    optional = [
        lambda: ur5.inverse_dynamics(np.zeros(6), qd=bad),
        lambda: ur5.gravity_torques(np.zeros(6), gravity=bad),
        lambda: ur5.ik(np.eye(4), seed=bad),
    ]
    for call in required + (optional if bad is not None else []):
        with pytest.raises(ValueError) as e:
            call()
        assert isinstance(e.value, chasles.Error)
        assert "\n" not in str(e.value)


def test_bad_options(ur5):
    with pytest.raises(ValueError, match="frame is 'local'"):
        ur5.jacobian(np.zeros(6), "local")
    with pytest.raises(ValueError, match="solver is 'fast'"):
        ur5.ik(np.eye(4), solver="fast")
    with pytest.raises(ValueError, match="gravity has shape"):
        ur5.inverse_dynamics(np.zeros(6), gravity=[0, 0])
    with pytest.raises(chasles.PlanError, match="speed"):
        ur5.plan_joints(np.zeros(6), np.ones(6), speed=2.0)
    with pytest.raises(ValueError, match="kinds has 'X'"):
        chasles.Robot.from_dh([[0, 0, 0, 0]], kinds="X")
    with pytest.raises(chasles.ModelError, match="the chain is not valid"):
        chasles.Robot.from_screws([[0, 0, 0, 0, 0, 2.0]], np.eye(4))
    with pytest.raises(ValueError, match="limits has the key 'speed'"):
        chasles.Robot.from_dh([[0, 0, 0, 0]], limits={"speed": [1.0]})
