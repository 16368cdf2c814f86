"""`chasles.Device` goes through `chasles serve` when one holds the port, as the CLI
does: one session controls the arm, the others watch."""
import numpy as np
import pytest

import chasles
from conftest import bin_dir, require, start, stop


@pytest.fixture(scope="module")
def served():
    require(bin_dir() / "chasles-sim")
    sim, port = start(["sim", "--host"])
    broker, socket = start(["serve", "--port", port])
    yield port, socket
    stop(broker)
    stop(sim)


def test_devices_share_the_port_through_the_broker(served, ur5):
    port, socket = served
    with chasles.Device(port) as driver, chasles.Device(f"unix:{socket}") as watcher:
        assert driver.brokered() and watcher.brokered()
        driver.upload_model(ur5)
        target = np.array([0.1, -1.3, 1.2, -0.5, 1.1, 0.1])
        assert driver.move_joints(target, speed=0.5).reached
        np.testing.assert_allclose(watcher.state().positions, target, atol=2e-3)
        with pytest.raises(chasles.DeviceRefused, match="another session controls"):
            watcher.move_joints(np.zeros(6))
        frames = list(watcher.telemetry(period_ms=None, count=50))
        assert len(frames) == 50
