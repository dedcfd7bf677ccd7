"""Every calibration method (by name, :func:`calibrate`) recovers the simulator's body-to-eye
offset and clock offset."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.calibration import CalibrationMethod, calibrate, offset_error
from coloc_fg.errors import ConfigError
from coloc_fg.sim import HeadsetModel, MocapModel, SimConfig, simulate

NOISE_FREE = SimConfig(
    duration_s=40.0,
    headset=HeadsetModel(noise_pos_m=0, noise_rot_deg=0, pos_rw_per_sqrt_s=0,
                         pos_rw_per_sqrt_m=0, yaw_rw_per_sqrt_s_deg=0,
                         yaw_rw_per_sqrt_m_deg=0, reloc_per_min=0),
    mocap=MocapModel(noise_pos_m=0, noise_rot_deg=0, outlier_rate=0, dropout_fraction=0,
                     latency_jitter_ms=0),
)


@pytest.fixture(scope="module")
def clean():
    return simulate("calibration", NOISE_FREE, seed=3).users[0]


@pytest.fixture(scope="module")
def noisy():
    return simulate("calibration", SimConfig(duration_s=60.0), seed=0).users[0]


#: the methods on poses (``graph_corners`` takes corners: tests/aruco/test_corner_calibration.py)
ON_POSES = [m for m in CalibrationMethod if not m.needs_corners]


@pytest.mark.parametrize("method", ON_POSES)
def test_noise_free_recovery_is_exact(clean, method):
    res = calibrate(clean.headset.track_T_eye, clean.reference.trajectory(), method,
                    clock_offset_s=0.0)
    t_err, r_err = res.errors(clean.truth.body_T_eye)
    # the mocap truth at its capture instants comes from the motion model itself, while the
    # methods interpolate the 100 Hz headset frames there: a few micrometres of second-order
    # interpolation error remain without any noise
    assert t_err < 1e-5 and r_err < 1e-4
    np.testing.assert_allclose(res.world_T_track, clean.headset.world_T_track.poses[0],
                               atol=3e-5)


# stated tolerances per method on this seed's 60 s recording with the default noise
TOLERANCE = {"paper": (0.003, 0.1), "shah": (0.01, 0.5), "li": (0.04, 0.5),
             "tsai": (0.005, 0.5), "park": (0.005, 0.5), "horaud": (0.005, 0.5),
             "andreff": (0.025, 0.5), "daniilidis": (0.005, 0.5), "graph": (0.0015, 0.05)}


@pytest.mark.parametrize("method", ON_POSES)
def test_recovery_with_default_noise_within_stated_tolerance(noisy, method):
    res = calibrate(noisy.headset.track_T_eye, noisy.reference.trajectory(), method,
                    clock_offset_s=0.0)
    t_err, r_err = res.errors(noisy.truth.body_T_eye)
    t_tol, r_tol = TOLERANCE[method]
    assert t_err < t_tol and r_err < r_tol, (t_err, r_err)


def test_clock_offset_is_estimated():
    cfg = SimConfig(duration_s=60.0, mocap=MocapModel(clock_offset_s=0.137))
    user = simulate("calibration", cfg, seed=1).users[0]
    res = calibrate(user.headset.track_T_eye, user.reference.trajectory(), "paper")
    assert res.clock_offset_s == pytest.approx(0.137, abs=0.001)
    t_err, r_err = res.errors(user.truth.body_T_eye)
    assert t_err < 0.005 and r_err < 0.3


def test_unknown_method_lists_the_known_ones(clean):
    with pytest.raises(ConfigError, match="known: paper, shah, li"):
        calibrate(clean.headset.track_T_eye, clean.reference.trajectory(), "magic", 0.0)


def test_graph_corners_on_poses_is_refused_naming_what_it_takes(clean):
    with pytest.raises(ValueError, match="graph_corners calibrates from the corners a headset "
                                         "camera saw.*calibrate_on_corners"):
        calibrate(clean.headset.track_T_eye, clean.reference.trajectory(), "graph_corners")


def test_offset_error_known_case():
    truth = geo.exp(np.array([0.1, 0.0, 0.0, 0.06, 0.0, -0.09]))
    est = truth @ geo.make_pose(geo.rot_z(np.radians(2.0)), [0.003, 0.004, 0.0])
    t, r = offset_error(est, truth)
    assert t == pytest.approx(0.005) and r == pytest.approx(2.0)
