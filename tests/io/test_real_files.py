"""Readers on the real recordings of ../shared/data: counts, rates, first and last poses."""

import warnings

import numpy as np
import pytest

from coloc_fg.io import read_trajectory
from coloc_fg.io.quest_raw import TruncatedRowWarning, ticks_to_unix

from ..conftest import data_file


def _quest(name):
    with pytest.warns(TruncatedRowWarning, match="last row is cut off"):
        return read_trajectory(data_file("quest_pro_ur5e", name), "quest-raw")


def test_quest_raw_traj1_known_values():
    q = _quest("center_eye_data_traj1.txt")
    assert len(q) == 9426  # 9427 lines, the last one cut off (no newline after it)
    assert q.rate_hz() == pytest.approx(71.9, abs=0.3)
    # first row: ticks_b 638423060965740250 = 2024-01-31 13:54:56.574 UTC
    assert q.stamps[0] == pytest.approx(ticks_to_unix(638423060965740250))
    assert q.stamps[0] == pytest.approx(1706709296.574, abs=1e-3)
    # Unity (x, y, z) = (-0.0004213825, 1.716051, 0.0001051374) -> internal (z, -x, y)
    np.testing.assert_allclose(q.positions[0], [0.0001051374, 0.0004213825, 1.716051])
    np.testing.assert_allclose(q.positions[-1], [0.00369329, -0.02523816, 1.697733])


def test_quest_raw_calib_and_clock_choice():
    q = _quest("center_eye_data_calib.txt")
    assert len(q) == 16514
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TruncatedRowWarning)
        a = read_trajectory(data_file("quest_pro_ur5e", "center_eye_data_calib.txt"),
                            "quest-raw", clock="a")
    # ticks_a runs one hour ahead of ticks_b in these recordings
    assert np.median(a.stamps - q.stamps) == pytest.approx(3600.0, abs=1e-3)


def test_rosbag_tool_pose_known_values():
    bag = read_trajectory(data_file("quest_pro_ur5e", "tcp_bags_traj1.bag"),
                          "rosbag:/my_ur5e/endeffpos")
    assert len(bag) == 4441
    assert bag.rate_hz() == pytest.approx(30.0, abs=0.1)
    np.testing.assert_allclose(bag.positions[0], [-0.4008, -0.2495, 0.5465], atol=1e-4)
    # the bag starts about 12 s before the headset log and runs past its end
    q = _quest("center_eye_data_traj1.txt")
    assert 11.0 < q.stamps[0] - bag.stamps[0] < 15.0 and bag.stamps[-1] > q.stamps[-1]


def test_rosbag_agrees_with_the_authors_linked_ground_truth():
    """The authors' tool trajectory (TUM, re-stamped and resampled by their pipeline) lies on
    the path our reader gets from the bag, within the 30 Hz sampling (< 3 mm)."""
    from scipy.spatial import cKDTree

    bag = read_trajectory(data_file("quest_pro_ur5e", "tcp_bags_traj1.bag"),
                          "rosbag:/my_ur5e/endeffpos")
    gt = read_trajectory(data_file("quest_pro_ur5e", "authors_linked_traj1_tool1_gt_cut.txt"),
                         "tum")
    assert len(gt) == 3555 and gt.rate_hz() == pytest.approx(30.0, abs=0.01)
    dist, _ = cKDTree(bag.positions).query(gt.positions)
    assert np.percentile(dist, 99) < 0.003
    np.testing.assert_allclose(gt.positions[0], [-0.40074, -0.24956, 0.54655], atol=1e-5)


def test_rosbag_errors_list_topics():
    from coloc_fg.errors import FormatError

    path = data_file("head_motion_optitrack", "real_world_head_movement_example_0.bag")
    with pytest.raises(FormatError, match="topics: /optitrack_node/rigid_body_0"):
        read_trajectory(path, "rosbag:/nope")
    with pytest.raises(FormatError, match="has type optitrack/msg/RigidBody"):
        read_trajectory(path, "rosbag:/optitrack_node/rigid_body_debug_0")
    head = read_trajectory(path, "rosbag:/optitrack_node/rigid_body_0")
    assert len(head) > 1000 and head.rate_hz() > 50


def test_optitrack_and_unity_csv_known_values():
    opti = read_trajectory(data_file("quest_optitrack_example", "opti.csv"), "optitrack-csv:-y")
    assert len(opti) == 1675 and opti.rate_hz() == pytest.approx(120.0, abs=0.1)
    # t=0: (x, y, z) = (0.128665, -0.719521, -0.048227), -Y up -> internal (z', x, -y) order
    np.testing.assert_allclose(opti.positions[0], [0.048227, 0.128665, 0.719521])
    unity = read_trajectory(data_file("quest_optitrack_example", "unity.csv"), "unity-csv")
    assert len(unity) == 943 and unity.stamps[0] == pytest.approx(-0.003678952473958)
    np.testing.assert_allclose(unity.positions[0], [0.01076883, -0.001939222, 1.146193])


def test_optitrack_up_axis_is_minus_y_in_the_example():
    """Calibrated against the gravity-aligned Quest, only -Y up gives a level room."""
    from coloc_fg.alignment import tilt_deg
    from coloc_fg.calibration import calibrate

    unity = read_trajectory(data_file("quest_optitrack_example", "unity.csv"), "unity-csv")
    tilts = {}
    for up in ("y", "-y", "z"):
        opti = read_trajectory(data_file("quest_optitrack_example", "opti.csv"),
                               f"optitrack-csv:{up}")
        tilts[up] = tilt_deg(calibrate(unity, opti, "paper").world_T_track)
    assert tilts["-y"] < 5.0 and tilts["y"] > 170.0 and 80 < tilts["z"] < 100
