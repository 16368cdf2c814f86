"""The device client against the host simulator (`chasles sim --host`): a move, a
jog, an e-stop, 1,000 telemetry frames at 1 kHz with none lost, and stop, e-stop
and Ctrl-C reaching the arm during a blocking call."""
import _thread
import threading
import time

import numpy as np
import pytest

import chasles


@pytest.fixture(scope="module")
def dev(sim_port, ur5):
    d = chasles.Device(sim_port)
    d.upload_model(ur5)
    yield d
    d.close()


def test_info_and_state(dev, ur5):
    info = dev.info()
    assert info["board"] == "sim" and info["dof"] == 6 and info["tick_hz"] == 1000
    s = dev.state()
    assert s.positions.shape == (6,) and s.positions.dtype == np.float64
    assert s.tool.shape == (4, 4)
    # The device's tool pose is the host's FK (f32 on the wire).
    np.testing.assert_allclose(s.tool, ur5.fk(s.positions), atol=1e-5)
    assert not dev.brokered()


def test_move_joints(dev, ur5):
    target = np.array([0.3, -1.2, 1.1, -0.4, 1.2, 0.2])
    r = dev.move_joints(target, speed=0.8)
    assert r.reached and r.status == "reached", r
    np.testing.assert_allclose(r.state.positions, target, atol=2e-3)
    assert r.planned_duration > 0
    np.testing.assert_allclose(dev.state().positions, target, atol=2e-3)


def test_stream_joints_follows_a_30_hz_path_and_stops(dev):
    q0 = dev.state().positions
    times = np.arange(0, 46) / 30.0
    path = q0 + 0.2 * np.sin(2 * np.pi * 0.5 * times)[:, None] * np.ones(6)
    r = dev.stream_joints(times, path)
    assert r["sent"] == 46 and r["clamped"] == 0, r
    # The stream ends: the device ramps to a stop at the deadline and holds.
    for _ in range(300):
        s = dev.state()
        if s.mode not in ("streaming", "stopping"):
            break
        time.sleep(0.01)
    assert s.mode == "holding" and s.move_status == "stream ended (no target within its deadline)", s
    np.testing.assert_allclose(s.positions, path[-1], atol=0.1)
    with pytest.raises(chasles.InputError, match="shape"):
        dev.stream_joints(times, path[:, :5])
    with pytest.raises(chasles.InputError, match="times"):
        dev.stream_joints(times[::-1].copy(), path)
    # A gap the stream would not live through is refused before anything is sent.
    before = dev.state().positions
    with pytest.raises(chasles.InputError, match=r"target 3 \(t = 6.500 s\) comes 6.000 s after .* 4.9 s"):
        dev.stream_joints(np.array([0.0, 0.5, 6.5]), path[:3])
    with pytest.raises(chasles.InputError, match="0.150 s deadline"):
        dev.stream_joints(np.array([0.0, 0.1, 0.3]), path[:3], deadline=0.15)
    np.testing.assert_array_equal(dev.state().positions, before)


def test_stream_poses_follows_the_tool_and_skips_what_it_cannot_reach(dev, ur5):
    q0 = dev.state().positions
    times = np.arange(0, 31) / 30.0
    poses = np.array([ur5.fk(q0 + 0.15 * np.sin(np.pi * t) * np.ones(6)) for t in times])
    # Two targets 10 m away: no solution; the last reachable one is held meanwhile.
    poses[10, :3, 3] += 10.0
    poses[20, :3, 3] -= 10.0
    r = dev.stream_poses(times, poses)
    assert (r["sent"], r["unreachable"], r["stale"]) == (31, 2, 0), r
    for _ in range(300):
        s = dev.state()
        if s.mode not in ("streaming", "stopping"):
            break
        time.sleep(0.01)
    assert s.mode == "holding", s
    np.testing.assert_allclose(s.tool[:3, 3], poses[-1][:3, 3], atol=0.02)
    with pytest.raises(chasles.InputError, match=r"\(T, 4, 4\)"):
        dev.stream_poses(times, poses[:, :3, :])
    bent = poses.copy()
    bent[3, 0, 0] = 2.0
    with pytest.raises(chasles.InputError, match=r"poses\[3\] is not a rigid transform"):
        dev.stream_poses(times, bent)


def test_run_program_blends_through_its_via_points(dev):
    q0 = dev.state().positions
    offsets = np.array(
        [
            [0.5, -0.3, 0.4, 0.3, 0.4, 0.5],
            [0.9, 0.1, -0.2, 0.6, -0.3, 0.2],
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ]
    )
    wps = q0 + offsets
    blended = dev.run_program(wps, speed=0.8, blend=[0.08, 0.1, 0.0])
    assert blended["reached"] and blended["status"] == "reached", blended
    assert [(s, b) for s, b, _ in blended["segments"]] == [(0, True), (1, True), (2, False)]
    np.testing.assert_allclose(dev.state().positions, q0, atol=2e-3)
    # The same program stop-and-go takes longer.
    stops = dev.run_program(wps, speed=0.8)
    assert [b for _, b, _ in stops["segments"]] == [False, False, False]
    assert blended["total"] < stops["total"], (blended["total"], stops["total"])
    with pytest.raises(chasles.InputError, match="shape"):
        dev.run_program(wps[:, :5])
    with pytest.raises(chasles.InputError, match="blend"):
        dev.run_program(wps, blend=2.0)
    with pytest.raises(chasles.InputError, match="speed"):
        dev.run_program(wps, speed=[1.0, 0.5])


def test_jog_moves_the_tool(dev):
    before = dev.state().tool[:3, 3]
    r = dev.jog([0.02, 0, 0, 0, 0, 0], duration=0.5)
    after = r.state.tool[:3, 3]
    moved = after - before
    assert 0.004 < moved[0] < 0.02, moved
    assert abs(moved[1]) < 2e-3 and abs(moved[2]) < 2e-3


def test_move_line(dev, ur5):
    start = dev.state().positions
    goal = ur5.fk(start)
    goal[2, 3] += 0.03
    r = dev.move_line(goal, speed=0.5)
    assert r.reached, r
    np.testing.assert_allclose(dev.state().tool[:3, 3], goal[:3, 3], atol=2e-3)


def test_telemetry_1000_frames_at_1khz(dev):
    stream = dev.telemetry(period_ms=1, count=1000)
    frames = list(stream)
    assert len(frames) == 1000
    assert stream.received == 1000 and stream.lost == 0
    ticks = np.array([f.tick for f in frames])
    assert np.all(np.diff(ticks) == 1), "frames missing between ticks"
    assert frames[0].positions.shape == (6,)


def test_estop_refuses_moves_until_cleared(dev):
    dev.estop()
    s = dev.state()
    assert s.fault == "e-stop" and s.mode == "faulted"
    with pytest.raises(chasles.DeviceRefused) as e:
        dev.move_joints(np.zeros(6))
    assert isinstance(e.value, chasles.Error) and "refused" in str(e.value), str(e.value)
    with pytest.raises(ValueError, match="the active fault is 'e-stop'"):
        dev.clear("link lost")
    assert dev.clear("e-stop") == "e-stop"
    assert dev.state().fault is None
    assert dev.clear() is None
    assert dev.move_joints([0.2, -1.0, 1.0, -0.5, 1.0, 0.0]).reached


def test_bad_arguments(dev):
    with pytest.raises(ValueError, match="target has shape"):
        dev.move_joints([0.0, 1.0])
    with pytest.raises(ValueError, match="speed 2 is not a fraction"):
        dev.move_joints(np.zeros(6), speed=2.0)
    with pytest.raises(ValueError, match="twist has shape"):
        dev.jog([1, 2, 3])


def test_link_errors_have_the_clis_message(cli, tmp_path):
    port = str(tmp_path / "nothing-here")
    want = cli.error("info", "--port", port)
    with pytest.raises(chasles.LinkError) as e:
        chasles.Device(port, timeout=0.5)
    assert isinstance(e.value, OSError)
    assert str(e.value) in want, (str(e.value), want)


def call_later(delay, f):
    """Runs `f` on a thread after `delay` seconds; returns what it records: when it
    was called (`at`) and how long it took (`took`)."""
    done = {}

    def run():
        time.sleep(delay)
        done["at"] = time.monotonic()
        f()
        done["took"] = time.monotonic() - done["at"]

    th = threading.Thread(target=run)
    th.start()
    return th, done


def at_rest(dev):
    for _ in range(300):
        s = dev.state()
        if s.mode not in ("streaming", "stopping"):
            return s
        time.sleep(0.01)
    return s


def test_estop_from_another_thread_reaches_a_stream_at_once(dev):
    q0 = dev.state().positions
    times = np.linspace(0, 5, 151)
    path = q0 + 0.1 * np.sin(np.pi * times / 5)[:, None] * np.ones(6)
    th, done = call_later(0.5, dev.estop)
    try:
        r = dev.stream_joints(times, path)
        returned = time.monotonic()
        th.join()
        # The stream sent the e-stop for the other thread, and no target after it.
        assert done["took"] < 0.2, done
        assert returned - done["at"] < 0.2, (returned - done["at"], done)
        assert r["cancelled"] and 10 < r["sent"] < 30, r
        s = dev.state()
        assert s.fault == "e-stop" and s.mode == "faulted", s
    finally:
        th.join()
        at_rest(dev)
        dev.clear()
    assert dev.state().fault is None


def test_stop_from_another_thread_ends_a_blocking_move(dev):
    q0 = dev.state().positions
    target = q0 + np.array([0.5, -0.5, 0.5, -0.5, 0.5, 0.5])
    th, done = call_later(0.5, dev.stop)
    r = dev.move_joints(target, speed=0.05)
    returned = time.monotonic()
    th.join()
    assert done["took"] < 0.2, done
    # Stopped with a ramp (no fault), well short of the target.
    assert r.status == "stopped" and not r.reached, r
    assert returned - done["at"] < 1.0, returned - done["at"]
    s = dev.state()
    assert s.fault is None and s.mode == "holding", s
    assert np.all(np.abs(s.velocities) < 1e-6), s.velocities
    assert np.max(np.abs(s.positions - target)) > 0.3, s.positions


def test_ctrl_c_stops_a_stream_and_raises(dev):
    q0 = dev.state().positions
    times = np.linspace(0, 5, 151)
    path = q0 + 0.05 * np.sin(np.pi * times / 5)[:, None] * np.ones(6)
    th, done = call_later(0.5, _thread.interrupt_main)
    with pytest.raises(KeyboardInterrupt):
        dev.stream_joints(times, path, speed=0.5)
    raised = time.monotonic()
    th.join()
    assert raised - done["at"] < 0.3, raised - done["at"]
    s = dev.state()
    assert s.mode == "holding" and s.move_status == "stopped", s
    assert np.all(np.abs(s.velocities) < 1e-6), s.velocities


def test_close_from_another_thread_during_a_blocking_move_returns():
    # The blocking call holds the link and takes the GIL back every few ms (to see
    # Ctrl-C); close() waited for the link holding the GIL: each waited for the other
    # forever. Run in a child process so that a hang fails the test, not the suite, on
    # a simulator of its own (this process's devices may hold the session's).
    import subprocess
    import sys

    from conftest import start, stop

    sim, port = start(["sim", "--host"])
    script = f"""
import threading, chasles
d = chasles.Device({port!r})
q = d.state().positions
threading.Timer(0.3, d.close).start()
r = d.move_joints(q + 0.1, speed=0.1)
print("moved", r.status)
"""
    try:
        out = subprocess.run(
            [sys.executable, "-c", script], capture_output=True, text=True, timeout=30
        )
    finally:
        stop(sim)
    assert out.returncode == 0 and "moved" in out.stdout, (out.stdout, out.stderr)
