"""A scenario whose head moves as a recorded person's did, with simulated SLAM and mocap."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.config import load_config
from coloc_fg.errors import ConfigError
from coloc_fg.io import read_trajectory
from coloc_fg.sim import SimConfig, simulate
from coloc_fg.trajectory import Trajectory

from ..conftest import data_file

HEAD = "head_motion_optitrack", "real_world_head_movement_example_0.bag"


def _head(duration: float = 30.0, rate: float = 120.0) -> Trajectory:
    """A seated head: nodding, turning and swaying about a point 5 m from the origin."""
    t = 1000.0 + np.arange(int(duration * rate) + 1) / rate
    s = t - t[0]
    rot = geo.euler_zyx(0.8 * np.sin(0.4 * s), 0.2 * np.sin(0.9 * s), 0.05 * np.sin(0.3 * s))
    pos = np.column_stack([5.0 + 0.1 * np.sin(0.5 * s), -2.0 + 0.05 * np.cos(0.7 * s),
                           0.7 + 0.02 * np.sin(1.1 * s)])
    return Trajectory(t, geo.make_pose(rot, pos), "mocap", "head")


def test_the_truth_is_the_recording_centred_at_eye_height():
    head = _head()
    sc = simulate("recorded", SimConfig(head_motion=head), seed=0)
    user = sc.users[0]
    truth = user.truth.world_T_eye
    assert truth.stamps[0] == 0.0 and truth.duration == pytest.approx(30.0, abs=0.01)
    raw = head.interpolate(head.stamps[0] + truth.stamps).poses
    np.testing.assert_allclose(truth.rotations, raw[:, :3, :3], atol=1e-9)
    moved = truth.positions - raw[:, :3, 3]
    np.testing.assert_allclose(moved - moved[0], 0.0, atol=1e-9)  # one shift for all
    assert np.allclose(truth.positions[:, :2].mean(axis=0), 0.0, atol=1e-9)
    assert 1.6 <= np.median(truth.positions[:, 2]) <= 1.8  # the user's eye height
    # the mocap measures it (noise aside) and the headset drifts on top
    eye = user.reference.trajectory().compose(user.truth.body_T_eye, child="eye")
    inside = (eye.stamps > 1.0) & (eye.stamps < 29.0)
    err = eye.positions[inside] - truth.interpolate(eye.stamps[inside]).positions
    assert np.median(np.linalg.norm(err, axis=1)) < 0.002
    # the hands follow below the head
    assert np.all(user.truth.world_T_rhand.positions[:, 2] < truth.positions[:, 2] - 0.3)


def test_seeds_draw_the_noise_not_the_motion():
    head = _head()
    a, b = (simulate("recorded", SimConfig(head_motion=head), seed=s).users[0]
            for s in (1, 2))
    np.testing.assert_allclose(a.truth.world_T_eye.rotations, b.truth.world_T_eye.rotations)
    assert not np.allclose(a.headset.track_T_eye.positions, b.headset.track_T_eye.positions)


def test_bad_head_motions_are_refused():
    with pytest.raises(ConfigError, match="needs SimConfig.head_motion"):
        simulate("recorded", SimConfig())
    with pytest.raises(ConfigError, match="duration_s 60 s is longer than the head motion"):
        simulate("recorded", SimConfig(head_motion=_head(), duration_s=60.0))
    with pytest.raises(ConfigError, match="at least 1 s"):
        simulate("recorded", SimConfig(head_motion=_head(0.5)))


def test_the_recorded_gameplay_head_motion():
    """The real head motion (OptiTrack, Motive's Y-up frame, read with ``up: y``): its body
    is upright in internal axes, and the scenario plays its 112 s."""
    head = read_trajectory(data_file(*HEAD), "rosbag:/optitrack_node/rigid_body_0", up="y")
    up = head.rotations[:, :, 2].mean(axis=0)
    assert up[2] > 0.95  # the body's z axis points up
    user = simulate("recorded", SimConfig(head_motion=head), seed=0).users[0]
    assert user.truth.world_T_eye.duration == pytest.approx(112.3, abs=0.1)


def test_a_scenario_with_missing_head_motion_is_skipped_with_a_warning(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("scenarios:\n  - {name: line}\n  - name: g\n    motion: recorded\n"
                   "    head_motion: {path: nope.bag, format: 'rosbag:/t'}\n")
    with pytest.warns(UserWarning, match=r"scenarios\[1\].head_motion.path: no such file.*"
                                         r"scenario 'g' skipped"):
        assert [s.name for s in load_config(cfg).scenarios] == ["line"]
    cfg.write_text("scenarios:\n  - {name: line, head_motion: {path: x, format: tum}}\n")
    with pytest.raises(ConfigError, match="head_motion: a recorded scenario"):
        load_config(cfg)
