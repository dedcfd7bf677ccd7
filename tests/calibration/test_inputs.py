"""A calibration judges its own inputs: too few samples, a headset that lost tracking, no
rotation, or a residual no noise explains are refused with numbers; doubtful ones warned of."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.calibration import CalibrationWarning, calibrate, calibrate_users
from coloc_fg.calibration.inputs import rotation_spread_deg, tracked_fraction
from coloc_fg.errors import CalibrationError
from coloc_fg.latency import estimate_latency
from coloc_fg.sim import HeadsetModel, MocapModel, SimConfig, simulate
from coloc_fg.trajectory import Trajectory

from ..conftest import random_trajectory


@pytest.fixture(scope="module")
def user():
    return simulate("calibration", SimConfig(duration_s=30.0), seed=0).users[0]


@pytest.mark.parametrize("method", ["paper", "tsai", "graph"])
@pytest.mark.parametrize("n", [0, 5, 60])
def test_too_few_reference_samples_say_how_many(user, method, n):
    with pytest.raises(CalibrationError, match=f"has {n} measured samples; a calibration "
                       "needs at least 100"):
        calibrate(user.headset.track_T_eye, user.reference.trajectory()[:n], method)


def test_latency_with_too_few_samples_says_how_many():
    a = random_trajectory(1, n=300)
    with pytest.raises(Exception, match="has 3 samples; latency estimation needs at least 10"):
        estimate_latency(a, a[:3])
    with pytest.raises(Exception, match="has 0 samples"):
        estimate_latency(a[:0], a)


def test_a_headset_lost_for_good_is_refused():
    """The issue's case: relocalisations so frequent and long that tracking is lost for good
    after the first; the calibration was 274 mm off with no warning."""
    cfg = SimConfig(duration_s=60.0, headset=HeadsetModel(reloc_per_min=6000,
                                                          loss_s=(1000.0, 1000.0)))
    user = simulate("calibration", cfg, seed=0).users[0]
    for method in ("paper", "graph"):
        with pytest.raises(CalibrationError, match=r"8\.\d % of the headset's frames are "
                           r"not frozen \(tracked\); a calibration needs 50 %"):
            calibrate(user.headset.track_T_eye, user.reference.trajectory(), method)
        with pytest.raises(CalibrationError, match=r"are tracked; a calibration needs 50 %"):
            calibrate(user.headset.track_T_eye, user.reference.trajectory(), method,
                      tracked=user.headset.tracked)
    with pytest.raises(CalibrationError, match="frames are tracked"):
        calibrate_users([(user.headset.track_T_eye, user.reference.trajectory())],
                        tracked=[user.headset.tracked])


def test_a_partly_lost_headset_is_warned_of(user):
    tracked = np.ones(len(user.headset.track_T_eye), bool)
    tracked[: int(0.2 * len(tracked))] = False
    with pytest.warns(CalibrationWarning, match=r"80\.0 % of the headset's frames are tracked;"
                      " a calibration is doubtful below 90 %"):
        calibrate(user.headset.track_T_eye, user.reference.trajectory(), "paper", tracked=tracked)


def test_rotation_about_one_axis_only_is_refused():
    """A head that only turns about the vertical: body_T_eye's tilt is unobservable."""
    n = 3000
    t = np.arange(n) / 100.0
    yaw = 1.0 * np.sin(0.5 * t)
    track_T_eye = Trajectory(t, geo.pose_from_xyz_yaw(np.column_stack(
        [np.cos(0.2 * t), np.sin(0.2 * t), np.full(n, 1.7)]), yaw), "track", "eye")
    body_T_eye = geo.exp(np.array([0.05, 0.02, 0.1, 0.06, 0.0, -0.09]))
    world_T_body = track_T_eye.compose(geo.inverse(body_T_eye), child="body")
    assert rotation_spread_deg(track_T_eye.rotations) < 0.01
    with pytest.raises(CalibrationError, match="the head turns about one axis only"):
        calibrate(track_T_eye, world_T_body, "paper")


@pytest.mark.parametrize("scenario", ["calibration", "patrol"])
def test_a_residual_no_noise_explains_is_refused(user, scenario):
    """The reference of another recording (along the same path, or another): no rigid
    offset fits."""
    other = simulate(scenario, SimConfig(duration_s=30.0), seed=9).users[0]
    with pytest.raises(CalibrationError, match=r"misses the reference by \d+\.\d mm RMS; "
                       "more than 50 mm"):
        calibrate(user.headset.track_T_eye, other.reference.trajectory(), "paper",
                  clock_offset_s=0.0)


def test_the_fractions_of_ordinary_recordings(user):
    assert tracked_fraction(user.headset.track_T_eye) == 1.0
    assert rotation_spread_deg(user.headset.track_T_eye.rotations) > 5.0
    mocap = simulate("patrol", SimConfig(repetitions=1, mocap=MocapModel()), seed=1).users[0]
    assert 1.0 < rotation_spread_deg(mocap.headset.track_T_eye.rotations) < 5.0
