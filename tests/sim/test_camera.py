"""The headset camera seeing the room's markers: its stream, in the fast and rendered modes."""

import dataclasses

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.aruco.stream import relocated
from coloc_fg.errors import ConfigError
from coloc_fg.sim import SimConfig, simulate
from coloc_fg.sim.camera import ArucoModel, LayoutSpec
from coloc_fg.sim.detection_model import DetectionModel
from coloc_fg.sim.scenario import placed_layout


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
        assert len(view.points_xyz) == 4 * ref.markers[k]
        p = geo.transform_points(geo.inverse(world_T_camera[k]), view.points_xyz)
        # to 0.01 px: the truth is interpolated between its 100 Hz samples here
        np.testing.assert_allclose(view.normalised, p[:, :2] / p[:, 2:], rtol=0, atol=1.25e-5)
    samples = ref.samples(user.truth.body_T_eye)
    assert len(samples.corners) == m.sum() and len(samples[3:9].corners) == 6


def test_the_room_cameras_keep_their_corners_but_no_detections():
    """Each corner with the camera that saw it (its calibrated ``camera_T_world``; where they
    are: ``tests/backends/test_room_corner_factors.py``), and only posed image sets have
    them; no detections to solve again."""
    ref = _user(duration=5.0, setup="room_cameras").reference
    assert ref.corners.cameras.shape == (4, 4, 4) and ref.detections is None
    assert np.array_equal(np.diff(ref.corners.offsets) > 0, ref.measured)
    with pytest.raises(ValueError, match="keeps no detections"):
        relocated(ref, ArucoModel().layout.build(), ArucoModel().camera())


def test_the_poses_solved_again_on_the_same_layout_are_the_same():
    user = _user(duration=10.0)
    ref = user.reference
    assert len(ref.detections) == len(ref)
    again = relocated(ref, ArucoModel().layout.build(), ArucoModel().camera())
    for name in ("world_T_body", "markers", "ambiguous", "reprojection_px", "position_sigma_m",
                 "capture_stamps", "arrival_stamps"):
        np.testing.assert_array_equal(getattr(again, name), getattr(ref, name))
    np.testing.assert_array_equal(again.corners.points_xyz, ref.corners.points_xyz)


def test_hand_placed_markers_are_seen_where_they_are_and_solved_where_planned():
    """The camera sees the markers as placed; the poses are solved on the layout as planned
    (3 cm off: the poses go wrong), or on the true one (right again)."""
    spec = LayoutSpec(placement_error_m=0.03, placement_error_deg=3.0, wall_error_m=0.002)
    truth = placed_layout(ArucoModel(layout=spec), 0)
    planned = spec.build()
    anchor = np.asarray(planned.anchor)
    np.testing.assert_array_equal(truth.world_T_marker[anchor],
                                  planned.world_T_marker[anchor])
    miss = geo.inverse(planned.world_T_marker) @ truth.world_T_marker
    assert 0.02 < np.linalg.norm(miss[~anchor, :2, 3], axis=1).mean() < 0.06
    assert 0.0005 < np.abs(miss[~anchor, 2, 3]).mean() < 0.004  # off the wall by mm
    np.testing.assert_allclose(miss[:, 2, 2], 1.0)  # turned about the normal only
    np.testing.assert_array_equal(placed_layout(ArucoModel(layout=spec), 0).world_T_marker,
                                  truth.world_T_marker)  # the same room in every run of a seed
    assert not np.array_equal(placed_layout(ArucoModel(layout=spec), 1).world_T_marker,
                              truth.world_T_marker)
    np.testing.assert_array_equal(placed_layout(ArucoModel(), 0).world_T_marker,
                                  planned.world_T_marker)  # no error: as planned
    user = _user(duration=20.0, layout=spec)
    on_truth = relocated(user.reference, truth, ArucoModel().camera())
    fixed = dataclasses.replace(user, reference=on_truth)
    # on the plan: half the images give no pose (their markers disagree), the rest are off
    # by centimetres (measured 51 % and 74 mm); on the truth: as with a measured layout
    assert user.reference.measured.mean() < 0.7 and np.median(_errors_mm(user)) > 20.0
    assert on_truth.measured.mean() > 0.8 and np.median(_errors_mm(fixed)) < 5.0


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
    ({"mode": "painted"}, "mode one of fast, rendered"),
    ({"setup": "outside_in"}, "setup must be one of headset_camera, room_cameras"),
])
def test_bad_models(change, message):
    with pytest.raises(ConfigError, match=message):
        dataclasses.replace(ArucoModel(), **change)


def test_a_bad_placement_error_is_named():
    with pytest.raises(ConfigError, match="placement_error_m"):
        LayoutSpec(placement_error_m=-0.01)
