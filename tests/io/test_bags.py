"""ROS 1 and ROS 2 bags: written with rosbags, read back, and fuzzed with the right suffix and
layout so that every example reaches the bag parser (a mutated bag is a valid trajectory or
a FormatError, nothing else)."""

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coloc_fg import geometry as geo
from coloc_fg.errors import FormatError
from coloc_fg.io import read_trajectory
from coloc_fg.io._text import MAX_POSITION_M
from coloc_fg.trajectory import Trajectory

from ..conftest import random_trajectory

rosbags = pytest.importorskip("rosbags")
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

TOPIC = "/pose"


def write_bag(path: Path, traj: Trajectory, ros2: bool, values: np.ndarray | None = None,
              corrupt=None) -> None:
    """A bag of geometry_msgs/PoseStamped on /pose (``values``: raw x y z qx qy qz qw rows
    instead of the trajectory's, to write what no trajectory would hold; ``corrupt(k, data)``
    replaces message k's serialized bytes)."""
    store = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
    types = store.types
    pos, quat = geo.to_pos_quat_xyzw(traj.poses)
    rows = values if values is not None else np.column_stack([pos, quat])
    writer = Writer2(path, version=8) if ros2 else Writer1(path)
    with writer:
        conn = writer.add_connection(TOPIC, "geometry_msgs/msg/PoseStamped", typestore=store)
        for k, (t, row) in enumerate(zip(traj.stamps, rows, strict=True)):
            sec, nsec = int(t), int(round((t - int(t)) * 1e9))
            header = types["std_msgs/msg/Header"](
                **({"seq": 0} if not ros2 else {}),
                stamp=types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
                frame_id="map")
            msg = types["geometry_msgs/msg/PoseStamped"](
                header=header, pose=types["geometry_msgs/msg/Pose"](
                    position=types["geometry_msgs/msg/Point"](*row[:3]),
                    orientation=types["geometry_msgs/msg/Quaternion"](*row[3:])))
            data = store.serialize_cdr(msg, conn.msgtype) if ros2 else \
                store.serialize_ros1(msg, conn.msgtype)
            writer.write(conn, int(t * 1e9), corrupt(k, data) if corrupt else data)


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    d = tmp_path_factory.mktemp("bags")
    traj = random_trajectory(8, n=30).shifted(100.0)
    write_bag(d / "one.bag", traj, ros2=False)
    write_bag(d / "two", traj, ros2=True)
    return traj, d


@pytest.mark.parametrize("name", ["one.bag", "two"])
def test_bags_read_back(bags, name):
    traj, d = bags
    got = read_trajectory(d / name, f"rosbag:{TOPIC}")
    np.testing.assert_allclose(got.stamps, traj.stamps, atol=1e-9)
    np.testing.assert_allclose(got.poses, traj.poses, atol=1e-9)


@pytest.mark.parametrize(("row", "message"), [
    ([1e308, 0, 0, 0, 0, 0, 1], "message 5: topic /pose: position"),
    ([0, 0, 0, 0, 0, 0, 1e-5], "message 5: topic /pose: quaternion norm 1e-05"),
    ([0, float("nan"), 0, 0, 0, 0, 1], "message 5: topic /pose: position"),
])
def test_absurd_values_in_a_bag_are_errors(tmp_path, row, message):
    traj = random_trajectory(9, n=10)
    pos, quat = geo.to_pos_quat_xyzw(traj.poses)
    values = np.column_stack([pos, quat])
    values[4] = row
    write_bag(tmp_path / "bad.bag", traj, ros2=False, values=values)
    with pytest.raises(FormatError, match=message):
        read_trajectory(tmp_path / "bad.bag", f"rosbag:{TOPIC}")


def _check(path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            traj = read_trajectory(path, f"rosbag:{TOPIC}")
        except FormatError:
            return
    assert len(traj) > 0 and np.all(np.diff(traj.stamps) >= 0)
    assert np.all(np.isfinite(traj.poses)) and np.all(np.abs(traj.positions) <= MAX_POSITION_M)
    assert np.all(geo.is_rotation(traj.rotations))


MUTATIONS = st.lists(st.tuples(st.integers(0, 1 << 20), st.integers(0, 16),
                               st.binary(max_size=8)), min_size=1, max_size=4)


def _mutate(data: bytes, cuts) -> bytes:
    out = bytearray(data)
    for pos, length, insert in cuts:
        pos %= max(len(out), 1)
        out[pos: pos + length] = insert
    return bytes(out)


@settings(max_examples=120, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cuts=MUTATIONS)
def test_fuzz_mutated_ros1_bags(tmp_path, bags, cuts):
    _, d = bags
    path = tmp_path / "m.bag"
    path.write_bytes(_mutate((d / "one.bag").read_bytes(), cuts))
    _check(path)


@settings(max_examples=80, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cuts=MUTATIONS, which=st.sampled_from(["db3", "metadata"]))
def test_fuzz_mutated_ros2_bags(tmp_path, bags, cuts, which):
    _, d = bags
    target = tmp_path / "m2"
    if target.exists():
        shutil.rmtree(target)
    shutil.copytree(d / "two", target)
    victim = next(target.glob("*.db3")) if which == "db3" else target / "metadata.yaml"
    victim.write_bytes(_mutate(victim.read_bytes(), cuts))
    _check(target)


FLOATS = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([1e308, -1e308, 1e-308, 0.0, 2.0, 1e7, 3e7]))


@settings(max_examples=60, deadline=None)
@given(ros2=st.booleans(), k=st.integers(0, 9), cuts=MUTATIONS,
       value=st.tuples(st.integers(0, 6), FLOATS))
def test_fuzz_messages_inside_valid_bags(tmp_path_factory, ros2, k, cuts, value):
    """The bag's structure intact, one message's bytes or one of its values mutated: decoding
    and the value checks are reached."""
    traj = random_trajectory(10, n=10)
    pos, quat = geo.to_pos_quat_xyzw(traj.poses)
    values = np.column_stack([pos, quat])
    values[k, value[0]] = value[1]
    path = tmp_path_factory.mktemp("msg") / ("m" if ros2 else "m.bag")
    write_bag(path, traj, ros2, values,
              corrupt=lambda j, data: _mutate(data, cuts) if j == (k + 3) % 10 else data)
    _check(path)
