import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.errors import AssociationError, FrameError, TrajectoryError
from coloc_fg.trajectory import Trajectory, associate, matching_indices

from .conftest import random_trajectory


def test_validation_errors_name_the_problem():
    eye = np.tile(np.eye(4), (3, 1, 1))
    with pytest.raises(TrajectoryError, match="sorted"):
        Trajectory([0.0, 2.0, 1.0], eye)
    with pytest.raises(TrajectoryError, match="shape"):
        Trajectory([0.0, 1.0], eye)
    bad = eye.copy()
    bad[1, 0, 0] = np.nan
    with pytest.raises(TrajectoryError, match="pose 1 .* not finite"):
        Trajectory([0.0, 1.0, 2.0], bad)
    refl = eye.copy()
    refl[2, :3, :3] = np.diag([1, 1, -1])
    with pytest.raises(TrajectoryError, match="pose 2 .*proper rotation"):
        Trajectory([0.0, 1.0, 2.0], refl)
    with pytest.raises(TrajectoryError, match="not finite"):
        Trajectory([0.0, np.inf, 2.0], eye)
    row = eye.copy()
    row[1, 3, 2] = 0.5
    with pytest.raises(TrajectoryError, match="pose 1 .*last row"):
        Trajectory([0.0, 1.0, 2.0], row)


def test_validation_finds_the_first_bad_pose_of_a_long_trajectory():
    """Poses are checked in blocks: the first fault is found wherever it lies."""
    n = 20000  # more than two blocks
    poses = np.tile(np.eye(4), (n, 1, 1))
    stamps = np.arange(n) / 100.0
    for index, value, what in [((17000, 1, 3), np.inf, "not finite"),
                               ((9000, 3, 3), np.nan, "not finite"),
                               ((16385, 0, 1), 0.01, "proper rotation"),
                               ((8192, 3, 0), 1e-6, "last row")]:
        bad = poses.copy()
        bad[index] = value
        bad[19999, 0, 0] = -1.0  # a later fault does not hide the first
        with pytest.raises(TrajectoryError, match=f"pose {index[0]} .*{what}"):
            Trajectory(stamps, bad)
        with pytest.raises(TrajectoryError, match=f"pose {index[0]} "):
            Trajectory.adopt(stamps.copy(), bad)


def test_adopt_takes_over_without_copying():
    poses = np.tile(np.eye(4), (3, 1, 1))
    stamps = np.array([0.0, 1.0, 2.0])
    traj = Trajectory.adopt(stamps, poses, "a", "b")
    assert traj.poses is poses and traj.stamps is stamps
    with pytest.raises(ValueError):
        poses[0, 0, 3] = 1.0  # the caller's arrays are read-only now
    assert (traj.parent, traj.child) == ("a", "b")
    # results of operations are adopted, and still immutable
    inv = traj.inverse()
    assert inv.stamps is traj.stamps
    with pytest.raises(ValueError):
        inv.poses[0, 0, 3] = 1.0


def test_immutable_and_copies_input():
    poses = np.tile(np.eye(4), (2, 1, 1))
    stamps = np.array([0.0, 1.0])
    traj = Trajectory(stamps, poses)
    stamps[0] = -5
    assert traj.stamps[0] == 0.0
    with pytest.raises(ValueError):
        traj.poses[0, 0, 3] = 1.0
    with pytest.raises(AttributeError):
        traj.parent = "x"  # type: ignore[misc]


def test_slicing_and_indexing():
    traj = random_trajectory(n=10)
    assert len(traj[2:5]) == 3
    assert len(traj[-1]) == 1
    assert traj[-1].stamps[0] == traj.stamps[-1]
    assert len(traj[traj.stamps > 0.05]) == 4
    assert len(traj.between(0.02, 0.05)) == 4


def test_interpolation_hits_samples_and_rejects_outside():
    traj = random_trajectory(n=50)
    again = traj.interpolate(traj.stamps)
    np.testing.assert_allclose(again.poses, traj.poses, atol=1e-12)
    with pytest.raises(TrajectoryError, match="outside"):
        traj.interpolate([traj.stamps[-1] + 1.0])
    held = traj.interpolate([traj.stamps[-1] + 1.0], extrapolate=True)
    np.testing.assert_allclose(held.poses[0], traj.poses[-1])


def test_interpolation_of_linear_motion_is_exact():
    t = np.arange(5.0)
    poses = geo.make_pose(geo.rot_z(0.1 * t), np.column_stack([t, 2 * t, 0 * t]))
    traj = Trajectory(t, poses)
    mid = traj.interpolate([1.5, 2.25])
    np.testing.assert_allclose(mid.positions, [[1.5, 3.0, 0.0], [2.25, 4.5, 0.0]])
    np.testing.assert_allclose(mid.yaw, [0.15, 0.225])


def test_resample():
    traj = random_trajectory(n=101, rate=100.0)
    res = traj.resample(50.0)
    assert len(res) == 51
    assert res.rate_hz() == pytest.approx(50.0)


def test_compose_checks_frames_and_stamps():
    a = random_trajectory(0, parent="world", child="origin")
    b = random_trajectory(1, parent="origin", child="eye")
    c = a.compose(b)
    assert (c.parent, c.child) == ("world", "eye")
    np.testing.assert_allclose(c.poses, a.poses @ b.poses)
    with pytest.raises(FrameError, match="'eye' != 'world'"):
        b.compose(a)
    with pytest.raises(TrajectoryError, match="stamps differ"):
        a.compose(b.shifted(0.001))
    inv = c.inverse()
    assert (inv.parent, inv.child) == ("eye", "world")
    const = a.compose(np.eye(4), child="x")
    assert const.child == "x"
    pre = b.premultiply(np.eye(4), parent="world")
    assert pre.name == "world_T_eye"


def test_duplicates_are_kept_and_deduplicated_on_request():
    t = np.array([0.0, 1.0, 1.0, 2.0])
    poses = geo.make_pose(np.eye(3), np.column_stack([np.arange(4.0), np.zeros(4), np.zeros(4)]))
    traj = Trajectory(t, poses)
    assert traj.has_duplicate_stamps()
    assert len(traj.deduplicated()) == 3
    np.testing.assert_allclose(traj.deduplicated("last").positions[1], [2, 0, 0])
    np.testing.assert_allclose(traj.deduplicated("first").positions[1], [1, 0, 0])
    np.testing.assert_allclose(traj.interpolate([1.0]).positions[0], [2, 0, 0])


def test_from_quaternions_rejects_zero_norm():
    with pytest.raises(TrajectoryError, match="zero"):
        Trajectory.from_pos_quat_xyzw([0.0], [[0, 0, 0]], [[0, 0, 0, 0]])


def _evo_matching(s1, s2, max_diff, offset):
    """evo's linear reference algorithm, for comparison."""
    s2 = s2 + offset
    i1, i2 = [], []
    for i, s in enumerate(s1):
        d = np.abs(s2 - s)
        j = int(np.argmin(d))
        if d[j] <= max_diff:
            i1.append(i)
            i2.append(j)
    return i1, i2


def test_matching_indices_equal_nearest_search(rng):
    s1 = np.sort(rng.uniform(0, 10, 300))
    s2 = np.sort(rng.uniform(0, 10, 500))
    for max_diff, offset in [(0.01, 0.0), (0.02, 0.3), (1.0, -0.2)]:
        i1, i2 = matching_indices(s1, s2, max_diff, offset)
        r1, r2 = _evo_matching(s1, s2, max_diff, offset)
        assert list(i1) == r1
        # the nearest stamp is the same up to exact ties
        np.testing.assert_allclose(np.abs(s2[i2] + offset - s1[i1]),
                                   np.abs(s2[r2] + offset - s1[r1]))


def test_associate_nearest_and_interpolate():
    ref = random_trajectory(0, n=200, rate=100.0)
    est = ref.resample(30.0).shifted(0.5)
    r, e = associate(ref, est, max_diff=0.006, offset=-0.5)
    assert len(r) == len(e) > 50
    np.testing.assert_allclose(e.stamps - 0.5, r.stamps, atol=0.006)
    ri, ei = associate(ref, est, max_diff=0.05, offset=-0.5, method="interpolate")
    np.testing.assert_allclose(ei.stamps - 0.5, ri.stamps, atol=1e-12)
    assert len(ri) > len(r)
    with pytest.raises(AssociationError, match="no matching timestamps"):
        associate(ref, est.shifted(100.0), max_diff=0.01)
