"""The headset camera seeing the room's markers: its stream, in the fast and rendered modes."""

import dataclasses

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.errors import ConfigError
from coloc_fg.sim import SimConfig, simulate
from coloc_fg.sim.camera import ArucoModel
from coloc_fg.sim.detection_model import DetectionModel


def _user(duration=60.0, scenario="patrol", seed=0, **model):
    cfg = SimConfig(duration_s=duration, reference="aruco", aruco=ArucoModel(**model))
    return simulate(scenario, cfg, seed=seed).users[0]


def _errors_mm(user, clock_offset_s=0.0):
    ref = user.reference
    m = ref.measured
    truth = user.truth.world_T_eye.interpolate(ref.capture_stamps[m] - clock_offset_s).poses \
        @ geo.inverse(user.truth.body_T_eye)
    return 1000 * np.linalg.norm(ref.world_T_body[m][:, :3, 3] - truth[:, :3, 3], axis=1)


def test_fast_mode_stream_rate_latency_and_accuracy():
    user = _user(latency_ms=60.0, latency_jitter_ms=5.0, clock_offset_s=0.3)
    ref = user.reference
    assert ref.kind == "aruco" and ref.body == "user1_camera"
    local = ref.capture_stamps - 0.3  # the camera's clock is 0.3 s ahead
    assert 1.0 / np.median(np.diff(local)) == pytest.approx(30.0)
    assert np.mean(ref.arrival_stamps - local) == pytest.approx(0.060, abs=1e-3)
    assert np.all(np.diff(ref.arrival_stamps) >= 0)
    assert ref.measured.mean() > 0.8
    assert np.all(ref.markers[ref.measured] >= 2)  # no lone-marker poses by default
    err = _errors_mm(user, 0.3)
    assert np.median(err) < 5.0 and np.percentile(err, 99) < 30.0 and err.max() < 60.0
    sigma = ref.position_sigma_m[ref.measured]
    assert np.all(sigma <= 0.02)


def test_each_pose_keeps_the_corners_it_rests_on():
    """The corners behind each pose, undistorted, are where the true camera sees their world
    points (to the detector's noise), and only posed images have them."""
    exact = DetectionModel(sigma_at_side_px=(1e-9,) * 8, blur=0.0, wrong_angle_deg=1e3)
    user = _user(duration=10.0, detection=exact, distortion=(-0.1, 0.02, 0.0, 0.0))
    ref = user.reference
    m = ref.measured
    assert len(ref.corners) == len(ref) and np.array_equal(np.diff(ref.corners.offsets) > 0, m)
    world_T_camera = user.truth.world_T_eye.interpolate(ref.capture_stamps).poses \
        @ geo.inverse(user.truth.body_T_eye)
    for k in np.flatnonzero(m)[::10]:
        view = ref.corners.view(k)
        assert len(view.world_xyz) == 4 * ref.markers[k]
        p = geo.transform_points(geo.inverse(world_T_camera[k]), view.world_xyz)
        # to 0.01 px: the truth is interpolated between its 100 Hz samples here
        np.testing.assert_allclose(view.normalised, p[:, :2] / p[:, 2:], rtol=0, atol=1.25e-5)
    samples = ref.samples(user.truth.body_T_eye)
    assert len(samples.corners) == m.sum() and len(samples[3:9].corners) == 6


def test_the_room_cameras_keep_no_corners():
    assert _user(duration=5.0, setup="room_cameras").reference.corners is None


def test_the_camera_looks_ahead_of_the_eye():
    camera_T_eye = ArucoModel().draw_offset(np.random.default_rng(0))
    eye_T_camera = geo.inverse(camera_T_eye)
    forward = eye_T_camera[:3, :3] @ [0.0, 0.0, 1.0]  # OpenCV's z, in the eye's axes
    assert forward[0] > 0.95 and forward[2] < 0  # forward, tilted down
    assert 0.04 < eye_T_camera[0, 3] < 0.08


def test_the_same_seed_gives_the_same_motion_and_headset_as_mocap():
    """What differs between a mocap run and a markers run of one seed is the reference only:
    the mocap and the camera offsets draw the same number of values."""
    markers = _user(duration=20.0)
    mocap = simulate("patrol", SimConfig(duration_s=20.0), seed=0).users[0]
    np.testing.assert_array_equal(markers.truth.world_T_eye.poses,
                                  mocap.truth.world_T_eye.poses)
    np.testing.assert_array_equal(markers.headset.track_T_eye.poses,
                                  mocap.headset.track_T_eye.poses)


def test_rendered_mode_detects_with_opencv_and_agrees_with_the_fast_mode():
    fast = _user(duration=6.0, scenario="circle")
    rendered = _user(duration=6.0, scenario="circle", mode="rendered")
    assert rendered.reference.measured.mean() > 0.8
    err = _errors_mm(rendered)
    assert np.median(err) < 6.0 and np.median(err) == pytest.approx(
        np.median(_errors_mm(fast)), rel=0.5)
    again = _user(duration=6.0, scenario="circle", mode="rendered")
    np.testing.assert_array_equal(again.reference.world_T_body, rendered.reference.world_T_body)


@pytest.mark.parametrize("change, message", [
    ({"rate_hz": 0.5}, "rate_hz"),
    ({"exposure_ms": -1.0}, "exposure_ms"),
    ({"distortion": (0.1, 0.2, 0.3)}, "distortion"),
    ({"width": 10}, "width"),
    ({"mode": "painted"}, "mode 'fast' or 'rendered'"),
    ({"setup": "outside_in"}, "setup must be one of headset_camera, room_cameras"),
])
def test_bad_models(change, message):
    with pytest.raises(ConfigError, match=message):
        dataclasses.replace(ArucoModel(), **change)
