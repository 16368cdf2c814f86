"""Fixtures of the chasles Python tests: the repository, the `chasles` CLI the
numbers are compared with, and an emulated controller (`chasles sim --host`)."""
import json
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

import chasles

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "host" / "tests" / "data"

# (URDF, base, tip): the bundled arms the CLI's own tests use.
URDFS = [
    (ROOT / "host" / "data" / "ur5.urdf", "base_link", "tool0"),
    (DATA / "puma.urdf", "base", "flange"),
    (DATA / "general_6r.urdf", "base", "tool"),
    (DATA / "seven_dof.urdf", "link0", "flange"),
    (DATA / "prismatic.urdf", "base", "ram"),
    (DATA / "planar_2r.urdf", "base", "tool"),
    (DATA / "planar_2r_inertial.urdf", "base", "tool"),
    (DATA / "fixed_middle.urdf", "base", "finger"),
    (DATA / "two_arms.urdf", "base", "r_hand"),
]
# The ones with inertias.
DYNAMIC = [
    (ROOT / "host" / "data" / "ur5.urdf", "base_link", "tool0"),
    (DATA / "planar_2r_inertial.urdf", "base", "tool"),
]


def bin_dir() -> Path:
    """Where `chasles` and `chasles-sim` are: CHASLES_BIN_DIR (set by `cargo xtask
    test`), else the workspace's release build."""
    d = os.environ.get("CHASLES_BIN_DIR")
    if d:
        return Path(d)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release"


def require(path: Path) -> Path:
    if path.is_file():
        return path
    if os.environ.get("CHASLES_BIN_DIR") or os.environ.get("CI"):
        pytest.fail(f"{path} is missing (cargo xtask test builds it)")
    pytest.skip(f"{path} is missing: run `cargo build --release -p chasles-host --bin chasles`")


@pytest.fixture(scope="session")
def exe() -> Path:
    return require(bin_dir() / "chasles")


def numbers(x) -> str:
    """A joint vector or matrix as the CLI's comma-separated numbers, exactly."""
    return ",".join(repr(float(v)) for v in np.asarray(x, dtype=float).ravel())


class Cli:
    def __init__(self, exe: Path):
        self.exe = exe

    def json(self, *args):
        out = subprocess.run([str(self.exe), *map(str, args), "--json"], capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)

    def error(self, *args) -> str:
        """The one-line error of a failing command, without `error: `."""
        out = subprocess.run([str(self.exe), *map(str, args)], capture_output=True, text=True)
        assert out.returncode != 0, out.stdout
        line = out.stderr.strip().splitlines()[-1]
        return line.removeprefix("error: ")


@pytest.fixture(scope="session")
def cli(exe) -> Cli:
    return Cli(exe)


@pytest.fixture(scope="session")
def ur5() -> chasles.Robot:
    return chasles.Robot.from_urdf(ROOT / "host" / "data" / "ur5.urdf", "base_link", "tool0")


def start(args):
    """Starts `chasles ARGS...`; returns the process and the first line it prints."""
    exe = require(bin_dir() / "chasles")
    proc = subprocess.Popen(
        [str(exe), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    line = proc.stdout.readline().strip()
    if not line:
        proc.kill()
        pytest.fail(f"chasles {' '.join(args)} printed nothing: {proc.stderr.read()}")
    return proc, line


def stop(proc):
    """Ctrl-C, as a person stops `chasles sim` or `chasles serve`."""
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


@pytest.fixture(scope="session")
def sim_port():
    """The port of a host simulator started for the session, stopped at its end."""
    require(bin_dir() / "chasles-sim")
    proc, port = start(["sim", "--host"])
    yield port
    stop(proc)
