"""The QTM emulator read back with the official qtm-rt SDK, on loopback."""

import asyncio
import subprocess
import sys
import time

import numpy as np
import pytest

from coloc_fg.io import write_trajectory
from coloc_fg.io.qtm_emulator import QtmEmulator
from coloc_fg.io.qtm_protocol import QtmError, frames_from_trajectories
from coloc_fg.io.qtm_rt import QtmSource

from ..conftest import random_trajectory

pytest.importorskip("qtm_rt")


def _bodies(n=400):
    return {"Head": random_trajectory(1, n=n, child="Head"),
            "Hand": random_trajectory(2, n=n, child="Hand")}


async def _replay(bodies, *, euler=False, frequency=None, drop=None, speed=0.0):
    emu = QtmEmulator(bodies, speed=speed, port=0, drop_after_frames=drop)
    host, port = await emu.start()
    src = QtmSource(host, port, euler=euler, frequency_hz=frequency)
    try:
        await asyncio.wait_for(src.run(idle_timeout_s=1.0), timeout=60)
    finally:
        await emu.close()
    return emu, src


@pytest.mark.parametrize("euler", [False, True])
def test_every_frame_arrives_in_order_with_the_poses_replayed(euler):
    bodies = _bodies()
    emu, src = asyncio.run(_replay(bodies, euler=euler))
    assert src.names == ["Head", "Hand"]
    assert src.frames == list(range(1, 401))
    np.testing.assert_allclose(src.qtm_stamps, bodies["Head"].stamps, atol=1e-6)
    for name, traj in bodies.items():
        stream = src.stream(name)
        assert stream.valid.all()
        # float32 on the wire: millimetres to ~1e-4, rotations to ~1e-6
        np.testing.assert_allclose(stream.world_T_body[:, :3, 3], traj.positions, atol=2e-7 * 1000)
        np.testing.assert_allclose(stream.world_T_body[:, :3, :3], traj.rotations, atol=1e-5)
        assert np.all(np.diff(stream.arrival_stamps) >= 0)


def test_frames_survive_dropped_connections_and_gaps_are_reported():
    emu, src = asyncio.run(_replay(_bodies(), drop=150))
    assert src.frames == list(range(1, 401))
    assert emu.connections == 3
    assert [(g.last_frame, g.next_frame) for g in src.gaps] == [(150, 151), (300, 301)]
    assert all(g.back_at >= g.lost_at for g in src.gaps)


def test_frequency_divisor_and_untracked_bodies():
    bodies = _bodies()
    short = bodies["Hand"][100:200]  # the hand is seen only in part of the recording
    emu, src = asyncio.run(_replay({"Head": bodies["Head"], "Hand": short}, frequency=25.0))
    assert src.frames == list(range(1, 401, 4))  # 100 Hz / 25 Hz
    hand = src.stream("Hand")
    assert hand.valid.sum() == 25 and not hand.valid[0]
    assert np.isnan(hand.world_T_body[~hand.valid]).all()


def test_real_time_pacing():
    bodies = {"Head": random_trajectory(3, n=60, child="Head")}  # 0.6 s at 100 Hz
    t0 = time.monotonic()
    emu, src = asyncio.run(_replay(bodies, speed=2.0))
    elapsed = time.monotonic() - t0 - 1.0  # minus the idle timeout that ends the run
    assert len(src.frames) == 60
    assert 0.25 < elapsed < 0.6  # ~0.3 s at twice real time


def test_no_server_is_a_clear_error():
    async def go():
        await QtmSource("127.0.0.1", 1).run()

    with pytest.raises(QtmError, match="cannot connect to QTM at 127.0.0.1:1"):
        asyncio.run(go())


def test_frames_grid_marks_gaps():
    a = random_trajectory(4, n=100)
    gap = a[np.r_[0:40, 60:100]]
    _, poses = frames_from_trajectories({"A": gap}, rate_hz=100.0)
    assert np.isnan(poses[45, 0]).all() and np.isfinite(poses[10, 0]).all()


def test_replay_command_serves_a_recording(tmp_path):
    traj = random_trajectory(5, n=200, child="Tool")
    path = tmp_path / "rec.txt"
    write_trajectory(path, traj, "tum")
    proc = subprocess.Popen([sys.executable, "-m", "coloc_fg.cli", "replay", str(path),
                             "--format", "tum", "--body", "Tool", "--port", "0", "--speed", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert "replaying 200 frames of Tool" in line, proc.stderr.read()
        port = int(line.rsplit(":", 1)[1].split()[0])
        src = QtmSource("127.0.0.1", port)
        asyncio.run(asyncio.wait_for(src.run(idle_timeout_s=1.0), timeout=60))
        assert src.frames == list(range(1, 201))
        np.testing.assert_allclose(src.stream("Tool").world_T_body[:, :3, 3], traj.positions,
                                   atol=2e-4)
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_replay_command_errors(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "coloc_fg.cli", "replay",
                           str(tmp_path / "nope.txt"), "--format", "tum"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "no such file" in proc.stderr
