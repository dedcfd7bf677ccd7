"""Metrics: evo agreement on real data, recovery of known alignments, steps, jitter."""

import copy

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.errors import AssociationError, TrajectoryError
from coloc_fg.io import read_trajectory
from coloc_fg.metrics import (
    ate,
    ate_paired,
    correction_steps,
    jitter,
    relative_vector_error,
    rms,
    rpe_by_distance,
)
from coloc_fg.trajectory import Trajectory

from .conftest import data_file, random_trajectory

REAL_PAIRS = [
    (("tum_fr1_xyz", "freiburg1_xyz-groundtruth.txt"), "tum",
     ("tum_fr1_xyz", "freiburg1_xyz-rgbdslam.txt"), "tum"),
    (("euroc_v102", "V102_groundtruth.csv"), "euroc", ("euroc_v102", "V102.txt"), "tum"),
]


@pytest.mark.parametrize(("ref_parts", "ref_fmt", "est_parts", "est_fmt"), REAL_PAIRS)
@pytest.mark.parametrize("align", ["none", "se3", "sim3", "origin"])
@pytest.mark.parametrize(("max_diff", "offset"), [(0.01, 0.0), (0.02, 0.005)])
def test_ate_equals_evo_on_real_data(ref_parts, ref_fmt, est_parts, est_fmt, align, max_diff,
                                     offset):
    pytest.importorskip("evo")
    from evo.core import metrics as em
    from evo.core import sync
    from evo.tools import file_interface

    ref_path, est_path = data_file(*ref_parts), data_file(*est_parts)
    read_evo = {"tum": file_interface.read_tum_trajectory_file,
                "euroc": file_interface.read_euroc_csv_trajectory}
    r, e = sync.associate_trajectories(read_evo[ref_fmt](str(ref_path)),
                                       read_evo[est_fmt](str(est_path)),
                                       max_diff=max_diff, offset_2=offset)
    e = copy.deepcopy(e)
    if align in ("se3", "sim3"):
        e.align(r, correct_scale=align == "sim3")
    elif align == "origin":
        e.align_origin(r)
    trans = em.APE(em.PoseRelation.translation_part)
    trans.process_data((r, e))
    rot = em.APE(em.PoseRelation.rotation_angle_deg)
    rot.process_data((r, e))
    ours = ate(read_trajectory(ref_path, ref_fmt), read_trajectory(est_path, est_fmt),
               align=align, t_max_diff=max_diff, t_offset=offset)
    assert ours.matched == r.num_poses
    stats = trans.get_all_statistics()
    for key in ("rmse", "mean", "median", "max", "min", "std"):
        assert getattr(ours, f"{key}_m") == pytest.approx(stats[key], abs=1e-6), key
    rstats = rot.get_all_statistics()
    for key in ("rmse", "mean", "median", "max"):
        assert getattr(ours, f"rot_{key}_deg") == pytest.approx(rstats[key], abs=1e-6), key


def test_published_figures_on_real_data():
    """The figures SOURCES.md states that others measured with evo 1.38.1."""
    gt = read_trajectory(data_file("euroc_v102", "V102_groundtruth.csv"), "euroc")
    est = read_trajectory(data_file("euroc_v102", "V102.txt"), "tum")
    assert ate(gt, est).rmse_m == pytest.approx(2.554, abs=5e-4)
    assert ate(gt, est, "se3").rmse_m == pytest.approx(0.0917, abs=5e-5)
    gt = read_trajectory(data_file("tum_fr1_xyz", "freiburg1_xyz-groundtruth.txt"), "tum")
    est = read_trajectory(data_file("tum_fr1_xyz", "freiburg1_xyz-rgbdslam.txt"), "tum")
    assert ate(gt, est).rmse_m == pytest.approx(0.0201, abs=5e-5)
    assert ate(gt, est, "se3").rmse_m == pytest.approx(0.0135, abs=5e-5)


def _moved(traj: Trajectory, transform: np.ndarray, scale: float = 1.0) -> Trajectory:
    poses = np.array(traj.poses)
    poses[:, :3, 3] *= scale
    return traj.replace(poses=transform @ poses)


@pytest.mark.parametrize("align", ["se3", "sim3", "posyaw", "origin"])
def test_alignment_recovers_a_known_transform(align):
    truth = random_trajectory(7, n=500)
    if align == "posyaw":
        transform = geo.pose_from_xyz_yaw([1.0, -2.0, 0.3], 0.8)
    else:
        transform = geo.exp(np.array([0.3, -0.2, 0.9, 1.0, -2.0, 0.3]))
    scale = 1.7 if align == "sim3" else 1.0
    # est = the truth seen from another frame (and, for sim3, at another scale)
    est = _moved(_moved(truth, np.eye(4), 1.0 / scale), geo.inverse(transform))
    res = ate(truth, est, align)
    assert res.rmse_m < 1e-9
    assert res.rot_rmse_deg < 1e-6
    assert res.scale == pytest.approx(scale)
    # with 1 mm of noise per axis the error is about the noise (sqrt(3) mm), not more
    rng = np.random.default_rng(1)
    noisy = est.replace(poses=geo.make_pose(est.rotations, est.positions
                                            + rng.normal(0, 0.001, (len(est), 3))))
    limit = 0.0025 if align != "origin" else 0.01  # origin fits a single noisy pose
    assert ate(truth, noisy, align).rmse_m < limit * scale


def test_posyaw_keeps_roll_and_pitch():
    truth = random_trajectory(8, n=300)
    tilt = geo.exp(np.array([0.05, 0.0, 0.4, 0.5, 0.5, 0.0]))
    est = _moved(truth, tilt)
    res = ate(truth, est, "posyaw")
    assert np.allclose(res.transform[:3, :3], geo.rot_z(geo.yaw_of(res.transform)))
    assert res.rot_rmse_deg > 1.0  # the tilt stays visible
    assert ate(truth, est, "se3").rmse_m < 1e-9


def test_alignment_needs_enough_pairs():
    truth = random_trajectory(1, n=2)
    with pytest.raises(AssociationError, match="at least 3"):
        ate(truth, truth, "se3")


def test_rpe_zero_for_a_rigidly_moved_copy_and_known_for_scale():
    truth = random_trajectory(4, n=400)
    moved = _moved(truth, geo.exp(np.array([0.1, 0.2, 0.3, 1, 2, 3])))
    res = rpe_by_distance(truth, moved, delta_m=1.0)
    assert res.trans_rmse_m < 1e-9 and res.pairs > 10
    res = rpe_by_distance(truth, _moved(moved, np.eye(4), 1.1), delta_m=1.0)
    # a 10 % scale error gives 10 % of each segment's straight-line length as error: at
    # most 10 % of the 1 m travelled (plus one sample), and close to it on smooth paths
    assert 0.08 <= res.trans_median_m <= 0.101


def test_correction_steps_find_a_known_jump():
    n = 100
    t = np.arange(n) / 100.0
    eye = Trajectory(t, geo.make_pose(np.tile(np.eye(3), (n, 1, 1)),
                                      np.column_stack([t, 0 * t, 0 * t + 1.6])), "track", "eye")
    origin = np.tile(np.eye(4), (n, 1, 1))
    origin[50:, 0, 3] = 0.05  # a 5 cm jump at frame 50
    origin[70:] = geo.pose_from_xyz_yaw([0.05, 0, 0], np.radians(2.0))  # then a 2 deg turn
    res = correction_steps(Trajectory(t, origin, "world", "track"), eye)
    assert res.jumps == 2
    assert res.translation_m[49] == pytest.approx(0.05)
    assert res.rotation_deg[69] == pytest.approx(2.0)
    assert res.max_rotation_deg == pytest.approx(2.0)
    smooth = np.tile(np.eye(4), (n, 1, 1))
    smooth[:, 0, 3] = np.linspace(0, 0.05, n)  # the same 5 cm, spread out
    res = correction_steps(Trajectory(t, smooth, "world", "track"), eye)
    assert res.jumps == 0 and res.max_translation_m == pytest.approx(0.05 / 99)
    with pytest.raises(TrajectoryError, match="needs world_T_track and track_T_eye"):
        correction_steps(Trajectory(t, smooth, "world", "origin"), eye)


def test_jitter_measures_high_frequency_noise_only():
    rng = np.random.default_rng(3)
    smooth = random_trajectory(9, n=3000)
    assert jitter(smooth) < 3e-4  # smooth motion of metres: only edge effects remain
    noisy = smooth.replace(poses=geo.make_pose(smooth.rotations, smooth.positions
                                               + rng.normal(0, 0.002, (3000, 3))))
    # white noise of 2 mm per axis: the part above 10 Hz of a 50 Hz band is 80 %
    expected = 0.002 * np.sqrt(3) * np.sqrt(0.8)
    assert jitter(noisy) == pytest.approx(expected, rel=0.1)


def test_ate_paired_takes_pairs_as_given():
    truth = random_trajectory(12, n=200)
    est = truth.replace(poses=geo.make_pose(truth.rotations, truth.positions + [0.0, 0.003, 0.0]))
    res = ate_paired(truth, est)
    assert res.rmse_m == pytest.approx(0.003) and res.matched == 200
    # no association: a copy shifted in time is compared sample by sample, not re-matched
    shifted = est.shifted(1e-3)
    assert ate_paired(truth, shifted).rmse_m == pytest.approx(0.003)
    with pytest.raises(TrajectoryError, match="same, non-zero length"):
        ate_paired(truth, est[:10])
    assert np.isnan(rms(np.zeros(0))) and rms(np.array([3.0, 4.0])) == pytest.approx(12.5**0.5)


def test_relative_vector_error():
    a, b = np.zeros((2, 3)), np.array([[1.0, 0, 0], [0, 1, 0]])
    seen_b = b + [[0.0, 0.03, 0.0], [0.04, 0.0, 0.0]]
    np.testing.assert_allclose(relative_vector_error(a, b, a, seen_b), [0.03, 0.04])


