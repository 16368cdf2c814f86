"""Serial-arm kinematics, dynamics and the chasles controller client, on numpy arrays.

Joint vectors are float64 arrays (lists are converted; arrays of another dtype are
refused): one configuration of shape ``(N,)`` or a batch of shape ``(B, N)``, which is
computed without holding the GIL. Twists, wrenches and Jacobian rows are ``(v, ω)``,
linear first (``TWIST_ORDER == "v_w"``). Radians and metres; poses are 4×4
homogeneous matrices ``[[R, p], [0, 0, 0, 1]]``, tool to base.
"""

from collections.abc import Iterator, Mapping
from os import PathLike
from typing import Any, Dict, Literal, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
TWIST_ORDER: str
MAX_JOINTS: int

ArrayLike = Union[npt.NDArray[np.float64], Sequence[float], Sequence[Sequence[float]], float]
F64 = npt.NDArray[np.float64]
Frame3 = Literal["space", "body", "world_aligned"]

class Error(Exception):
    """Base class of every error chasles raises."""

class InputError(Error, ValueError):
    """An argument has the wrong shape, dtype or value (NaN, an unknown option)."""

class ModelError(Error, ValueError):
    """A URDF, DH table, screw list or model that cannot be used."""

class PlanError(Error, ValueError):
    """A move that cannot be planned (outside the limits, leaves the workspace)."""

class LinkError(Error, OSError):
    """The link to the device failed: cannot open, no answer, lost."""

class DeviceTimeout(LinkError, TimeoutError):
    """No reply from the device in time (after every retry)."""

class ProtocolError(Error):
    """The device speaks another protocol version, or answered with the wrong reply."""

class DeviceRefused(Error):
    """The device refused the request; nothing changed on it."""

class UnreachableError(Error):
    """No joint configuration within the limits reaches the pose."""

class MoveError(Error):
    """A move did not finish in time."""

class IkResult:
    """The result of ``Robot.ik``: the fields of ``chasles ik --json``."""

    solutions: F64
    """``(K, N)``: configurations reaching the target within 1e-9 m and 1e-9 rad."""
    converged: bool
    iterations: int
    position_error: float
    orientation_error: float
    solver: str
    """``"analytic"``, ``"numeric"`` or ``"analytic+numeric"``."""
    constraint: str
    """``"pose"``, ``"position-only"``, ``"weights"`` or ``"axis"``: what was solved for
    (for a partial goal, the errors are that goal's)."""
    family: Optional[str]
    joint_names: list[str]
    closest: Optional[F64]
    """When not converged: the closest configuration found."""
    q: Optional[F64]
    """The first solution, or None."""

class Trajectory:
    """A jerk-limited, time-synchronised joint move (the controller's planner)."""

    @property
    def duration(self) -> float: ...
    @property
    def joint_names(self) -> list[str]: ...
    def sample(self, t: ArrayLike) -> Tuple[F64, F64, F64]:
        """``(q, qd, qdd)`` at ``t``: ``(N,)`` each for a float, ``(T, N)`` for ``T`` times."""

class LinePlan:
    """A straight line of the tool, sampled every ``period`` (``chasles plan pose``)."""

    duration: float
    period: float
    t: F64
    q: F64
    qd: F64
    qdd: F64
    xyz: F64
    length: float
    angle: float
    joint_limit_ratio: float
    joint_names: list[str]
    def sample(self, t: ArrayLike) -> Tuple[F64, F64, F64]:
        """``(q, qd, qdd)`` at ``t``, linear between the samples."""

class Robot:
    """A serial arm: chain, joint names and limits, and (from a URDF with
    ``<inertial>`` elements) its dynamic model."""

    @staticmethod
    def from_urdf(path: Union[str, PathLike[str]], base: str, tip: str) -> Robot:
        """The chain from link ``base`` to link ``tip`` of a URDF file."""
    @staticmethod
    def from_urdf_string(text: str, base: str, tip: str) -> Robot: ...
    @staticmethod
    def from_dh(
        dh: ArrayLike,
        convention: Literal["standard", "modified"] = "standard",
        kinds: Optional[str] = None,
        tool: Optional[ArrayLike] = None,
        limits: Optional[Mapping[str, ArrayLike]] = None,
        joint_names: Optional[Sequence[str]] = None,
    ) -> Robot:
        """A chain from a DH table, rows ``(a, alpha, d, theta)``."""
    @staticmethod
    def from_screws(
        screws: ArrayLike,
        home: ArrayLike,
        limits: Optional[Mapping[str, ArrayLike]] = None,
        joint_names: Optional[Sequence[str]] = None,
    ) -> Robot:
        """A chain from its space screws ``(v, ω)`` and home pose."""
    @property
    def dof(self) -> int: ...
    @property
    def joint_names(self) -> list[str]:
        """The joints of every joint vector: the independent ones on a chain with coupled
        (mimic) joints."""
    @property
    def chain_joint_names(self) -> list[str]:
        """Every movable joint of the chain, coupled ones included."""
    @property
    def coupled_joints(self) -> list[Tuple[str, str, float, float]]:
        """``(joint, independent joint, multiplier, offset)`` per coupled joint."""
    @property
    def base(self) -> str: ...
    @property
    def tip(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def kinds(self) -> list[str]: ...
    @property
    def limits(self) -> dict[str, F64]:
        """``lower``, ``upper``, ``velocity``, ``acceleration``, ``jerk``: ``(N,)`` each."""
    @property
    def home(self) -> F64: ...
    @property
    def screws(self) -> F64: ...
    @property
    def ik_family(self) -> str: ...
    @property
    def has_dynamics(self) -> bool: ...
    @property
    def total_mass(self) -> float: ...
    @property
    def warnings(self) -> list[str]: ...
    def fk(self, q: ArrayLike) -> F64:
        """Tool pose: ``(4, 4)``, or ``(B, 4, 4)``."""
    def jacobian(self, q: ArrayLike, frame: Frame3 = "space") -> F64:
        """Jacobian, rows ``(v, ω)``: ``(6, N)``, or ``(B, 6, N)``."""
    def kinematics(self, q: ArrayLike) -> Tuple[F64, F64, F64]:
        """``(pose, J_space, J_body)`` in one pass."""
    def ik(
        self,
        target: ArrayLike,
        seed: Optional[ArrayLike] = None,
        all_solutions: bool = False,
        position_only: bool = False,
        weights: Optional[ArrayLike] = None,
        solver: Literal["auto", "numeric", "analytic"] = "auto",
        axis: Optional[ArrayLike] = None,
        tool_axis: Optional[ArrayLike] = None,
    ) -> IkResult:
        """Inverse kinematics for the ``(4, 4)`` pose ``target``. ``position_only``,
        ``weights`` (six, on x, y, z, rx, ry, rz; base axes) or ``axis`` (the tool's z
        axis, or ``tool_axis``, along this base-frame direction at ``target``'s
        position; rotation about it free) solve a partial goal with the core's
        weighted numeric solver (``result.constraint`` names it)."""
    def inverse_dynamics(
        self,
        q: ArrayLike,
        qd: Optional[ArrayLike] = None,
        qdd: Optional[ArrayLike] = None,
        gravity: Optional[ArrayLike] = None,
        tip_wrench: Optional[ArrayLike] = None,
    ) -> F64: ...
    def gravity_torques(self, q: ArrayLike, gravity: Optional[ArrayLike] = None) -> F64: ...
    def coriolis_torques(self, q: ArrayLike, qd: ArrayLike) -> F64: ...
    def mass_matrix(self, q: ArrayLike) -> F64: ...
    def forward_dynamics(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        tau: ArrayLike,
        gravity: Optional[ArrayLike] = None,
        tip_wrench: Optional[ArrayLike] = None,
    ) -> F64: ...
    def ik_path(
        self,
        positions: ArrayLike,
        seed: ArrayLike,
        axis: Optional[ArrayLike] = None,
        tool_axis: Optional[ArrayLike] = None,
        max_step: float = 0.5,
        within: Tuple[float, float] = (1e-3, 1e-2),
    ) -> F64:
        """Tool positions ``(M, 3)`` solved into joint targets ``(M, N)`` row by row,
        as ``chasles stream --position-only`` (``axis``: ``--axis``): each row from
        the row before's solution, the first from ``seed``; ``UnreachableError``
        (naming the row, from 0) for a row not reached, or reached only with a joint
        moving more than ``max_step`` from the row before (the first: from ``seed``).
        Not for chains with coupled joints."""
    def plan_joints(
        self,
        q0: ArrayLike,
        q1: ArrayLike,
        limits: Optional[Mapping[str, ArrayLike]] = None,
        speed: float = 1.0,
        accel: float = 1.0,
    ) -> Trajectory: ...
    def plan_line(
        self,
        q0: ArrayLike,
        target: ArrayLike,
        speed: float = 1.0,
        accel: float = 1.0,
        period: float = 0.001,
    ) -> LinePlan: ...

class Frame:
    """One state report of the device."""

    @property
    def tick(self) -> int: ...
    @property
    def mode(self) -> str: ...
    @property
    def fault(self) -> Optional[str]: ...
    @property
    def flags(self) -> list[str]: ...
    @property
    def positions(self) -> F64: ...
    @property
    def velocities(self) -> F64: ...
    @property
    def tool(self) -> F64: ...
    @property
    def gravity_torque(self) -> Optional[F64]: ...
    @property
    def position_error(self) -> Optional[float]: ...
    @property
    def orientation_error(self) -> Optional[float]: ...
    @property
    def joint_error(self) -> Optional[float]: ...
    @property
    def tracking_error(self) -> Optional[float]: ...
    @property
    def sigma_min(self) -> Optional[float]: ...
    @property
    def move_id(self) -> int: ...
    @property
    def move_status(self) -> str: ...
    @property
    def loop_overruns(self) -> int: ...

class MoveResult:
    """How a move or a jog ended."""

    move_id: int
    status: str
    reached: bool
    position_error: float
    orientation_error: float
    joint_error: Optional[float]
    planned_duration: Optional[float]
    seconds: float
    state: Frame

class TelemetryStream(Iterator[Frame]):
    """Telemetry frames as they arrive; ``lost`` counts the frames that never did."""

    lost: int
    received: int
    def __iter__(self) -> TelemetryStream: ...
    def __next__(self) -> Frame: ...

class Device:
    """A connection to one controller (through ``chasles serve`` when one holds the port).

    ``stop()`` and ``estop()`` reach the device from any thread within milliseconds, also
    during another thread's blocking call. Ctrl-C during a blocking call that moves the
    arm stops it with a ramp, waits for it to rest, then raises ``KeyboardInterrupt``."""

    def __init__(self, port: str, timeout: float = 5.0) -> None: ...
    @property
    def port(self) -> str: ...
    def brokered(self) -> bool: ...
    def info(self) -> dict[str, Union[str, int]]: ...
    def state(self) -> Frame: ...
    def move_joints(
        self, target: ArrayLike, speed: float = 1.0, accel: float = 1.0, timeout: float = 30.0
    ) -> MoveResult: ...
    def move_line(
        self,
        target: ArrayLike,
        speed: float = 1.0,
        accel: float = 1.0,
        tolerance: Tuple[float, float] = (0.001, 0.01),
        joint_space: bool = False,
        timeout: float = 30.0,
    ) -> MoveResult: ...
    def jog(self, twist: ArrayLike, frame: str = "world_aligned", duration: float = 1.0) -> MoveResult: ...
    def stream_joints(
        self,
        times: ArrayLike,
        targets: ArrayLike,
        speed: float = 1.0,
        accel: float = 1.0,
        deadline: Optional[float] = None,
    ) -> Dict[str, Any]: ...
    def stream_poses(
        self,
        times: ArrayLike,
        poses: ArrayLike,
        speed: float = 1.0,
        accel: float = 1.0,
        deadline: Optional[float] = None,
    ) -> Dict[str, Any]: ...
    def run_program(
        self,
        waypoints: ArrayLike,
        speed: Optional[ArrayLike] = None,
        blend: Optional[ArrayLike] = None,
        timeout: float = 60.0,
    ) -> Dict[str, Any]: ...
    def heartbeat(self) -> None:
        """Keeps the link alive (the device's watchdog faults a moving arm whose host is
        silent longer than 500 ms by default)."""
    def stop(self) -> None:
        """Stops the current motion with a ramp. From any thread, also during another
        thread's blocking call (which sends it within milliseconds and returns as
        stopped; a stream's dict says ``cancelled``)."""
    def estop(self) -> None:
        """Emergency stop, latched until ``clear``. From any thread, as ``stop``."""
    def clear(self, fault: Optional[str] = None) -> Optional[str]: ...
    def upload_model(self, robot: Robot) -> None: ...
    def telemetry(
        self, period_ms: Optional[float] = 1.0, count: Optional[int] = None, duration: Optional[float] = None
    ) -> TelemetryStream: ...
    def close(self) -> None: ...
    def __enter__(self) -> Device: ...
    def __exit__(self, *args: object) -> bool: ...
