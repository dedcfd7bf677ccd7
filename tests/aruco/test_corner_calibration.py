"""The ``graph_corners`` calibration: ``eye_T_camera`` (and the hand-placed markers) from the
corners themselves, exact without noise, within stated bounds on a simulated 60 s
calibration recording with the fast detector and markers placed by hand."""

import dataclasses
import warnings

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.aruco.camera import Camera
from coloc_fg.aruco.corner_calibration import CornerRecording, calibrate_on_corners
from coloc_fg.aruco.detect import DetectionLog, Detections
from coloc_fg.aruco.mapping import MappingParams, MappingWarning, map_markers
from coloc_fg.aruco.markers import placed, room_layout
from coloc_fg.aruco.stream import marker_stream, relocated
from coloc_fg.calibration import CalibrationMethod, CalibrationResult, calibrate, offset_error
from coloc_fg.sim import SimConfig, simulate
from coloc_fg.sim.camera import EYE_R_OPENCV, ArucoModel, LayoutSpec
from coloc_fg.sim.detection_model import project_layout
from coloc_fg.sim.scenario import CALIBRATION, placed_layout
from coloc_fg.trajectory import Trajectory

CAM = Camera.pinhole()
PLANNED = room_layout()
EYE_T_CAMERA = geo.make_pose(EYE_R_OPENCV @ geo.euler_zyx(0.02, -0.03, 0.01), [0.06, 0.01, 0.04])
WORLD_T_TRACK = geo.make_pose(geo.euler_zyx(0.7, 0.0, 0.0), [0.4, -0.3, 0.0])


def _seen(truth, world_T_camera):
    """The exact corners of ``truth`` that a camera at ``world_T_camera`` sees."""
    p = project_layout(CAM, truth, geo.inverse(world_T_camera))
    rows = p.rows[p.inside]
    return Detections(np.asarray(truth.ids)[rows], p.corners[p.inside])


def _recording(truth, n=600, rate_hz=30.0):
    """A headset turning on a circle of 1.5 m at 1.6 m height, looking out at the walls, its
    camera's exact corners of ``truth`` at its own stamps (no interpolation error)."""
    stamps = np.arange(n) / rate_hz
    a = 2 * np.pi * stamps / stamps[-1]
    world_T_eye = np.stack([geo.make_pose(
        geo.euler_zyx(2 * x, 0.15 * np.sin(5 * x), 0.05 * np.cos(3 * x)),
        [1.5 * np.cos(3 * x), 1.5 * np.sin(3 * x), 1.6]) for x in a])
    images = [_seen(truth, pose) for pose in world_T_eye @ EYE_T_CAMERA] if n <= 1000 else []
    track = Trajectory(stamps, geo.inverse(WORLD_T_TRACK) @ world_T_eye, "track", "eye")
    return track, stamps, DetectionLog.from_images(images)


def _start(body_T_eye):
    """A ``graph`` result to start from: 2 mm and 0.1 degrees off the truth, the clock right."""
    off = geo.make_pose(geo.euler_zyx(np.radians(0.1), 0.0, 0.0), [0.002, 0.0, 0.0])
    return CalibrationResult(CalibrationMethod.GRAPH, body_T_eye @ off, WORLD_T_TRACK, 0.0,
                             0, 0.0)


def test_without_noise_eye_T_camera_is_recovered_exactly_on_known_markers():
    track, stamps, log = _recording(PLANNED)
    stream = marker_stream("camera", stamps, stamps, log, PLANNED, CAM)
    assert stream.measured.mean() > 0.9
    start = _start(geo.inverse(EYE_T_CAMERA))
    out = calibrate_on_corners([CornerRecording(track, stream, CAM, start)], PLANNED,
                               search_clock=False)  # the clock is right (searched: below)
    assert out.markers is None
    res = out.results[0]
    assert res.method == CalibrationMethod.GRAPH_CORNERS
    t_err, r_err = offset_error(res.body_T_eye, geo.inverse(EYE_T_CAMERA))
    assert t_err < 1e-5 and r_err < 1e-3  # tight: only the priors' sigmas pull
    assert offset_error(start.body_T_eye, geo.inverse(EYE_T_CAMERA))[0] > 0.0019
    np.testing.assert_allclose(res.world_T_track, WORLD_T_TRACK, atol=1e-5)
    assert res.residual_rmse_m < 1e-5 and res.pairs == stream.measured.sum()
    assert res.clock_offset_s == start.clock_offset_s
    assert np.all(np.linalg.eigvalsh(res.body_T_eye_cov) > 0)


def test_without_noise_the_markers_are_mapped_exactly_along():
    truth = placed(PLANNED, 0.03, 3.0, np.random.default_rng(0), wall_m=0.002)
    track, stamps, log = _recording(truth)
    two_step = map_markers([(log, CAM)], PLANNED, MappingParams(min_images=3))
    stream = marker_stream("camera", stamps, stamps, log, two_step.layout, CAM)
    start = _start(geo.inverse(EYE_T_CAMERA))
    out = calibrate_on_corners([CornerRecording(track, stream, CAM, start)], PLANNED,
                               MappingParams(min_images=3), map_markers=True,
                               start_layout=two_step.layout, search_clock=False)
    t_err, r_err = offset_error(out.results[0].body_T_eye, geo.inverse(EYE_T_CAMERA))
    assert t_err < 1e-4 and r_err < 0.01
    rows = np.flatnonzero(out.markers.mapped)
    assert len(rows) >= 40
    miss = geo.inverse(out.markers.layout.world_T_marker[rows]) @ truth.world_T_marker[rows]
    assert np.linalg.norm(miss[:, :3, 3], axis=1).max() < 1e-4
    assert np.degrees(geo.rotation_angle(miss)).max() < 0.01
    anchor = np.asarray(PLANNED.anchor)
    np.testing.assert_array_equal(out.markers.layout.world_T_marker[anchor],
                                  PLANNED.world_T_marker[anchor])
    assert out.markers.reprojection_px < 1e-3


def test_the_clock_offset_is_searched_on_the_corners():
    """The headset at 300 Hz, the camera at 30 Hz on a clock 40 ms ahead, each image at one
    of the headset's own stamps; the start's clock 9 ms off: the search finds the clock, and
    eye_T_camera follows (kept at the start's clock, it is five times as far off or more)."""
    offset = 0.040
    track, stamps, _ = _recording(PLANNED, n=3000, rate_hz=300.0)
    images = np.arange(15, 3000 - 15, 10)  # 30 Hz, inside the headset's span either way
    poses = WORLD_T_TRACK @ track.poses[images] @ EYE_T_CAMERA
    log = DetectionLog.from_images([_seen(PLANNED, pose) for pose in poses])
    capture = stamps[images] + offset
    stream = marker_stream("camera", capture, capture, log, PLANNED, CAM)
    start = dataclasses.replace(_start(geo.inverse(EYE_T_CAMERA)),
                                clock_offset_s=offset + 0.009)
    rec = CornerRecording(track, stream, CAM, start)
    res = calibrate_on_corners([rec], PLANNED).results[0]
    assert abs(res.clock_offset_s - offset) < 0.001
    assert res.clock_offset_sigma_s is not None and res.clock_offset_sigma_s > 0
    found = offset_error(res.body_T_eye, geo.inverse(EYE_T_CAMERA))[0]
    kept = calibrate_on_corners([rec], PLANNED, search_clock=False).results[0]
    assert kept.clock_offset_s == start.clock_offset_s
    off = offset_error(kept.body_T_eye, geo.inverse(EYE_T_CAMERA))[0]
    assert found < 0.2 * off, (found, off, res.clock_offset_s - offset)


def test_a_marker_the_corners_see_too_rarely_keeps_its_start():
    truth = placed(PLANNED, 0.03, 3.0, np.random.default_rng(1), wall_m=0.002)
    track, stamps, log = _recording(truth, n=90)
    two_step = map_markers([(log, CAM)], PLANNED, MappingParams(min_images=1))
    assert two_step.mapped.sum() > 20
    stream = marker_stream("camera", stamps, stamps, log, two_step.layout, CAM)
    out = calibrate_on_corners([CornerRecording(track, stream, CAM,
                                                _start(geo.inverse(EYE_T_CAMERA)))],
                               PLANNED, MappingParams(min_images=10_000), map_markers=True,
                               start_layout=two_step.layout)
    assert not out.markers.mapped.any()
    np.testing.assert_array_equal(out.markers.layout.world_T_marker,
                                  two_step.layout.world_T_marker)


def test_a_calibration_recording_with_hand_placed_markers():
    """Seed 0's room, its markers 3 cm / 3 degrees off their plan (2 mm off the wall), one
    user's 60 s calibration recording in the fast mode, a 5 mm wall prior: the two-step
    map, the ``graph`` on its poses, then ``graph_corners``. Measured: eye_T_camera 0.71 mm
    off (the graph's 1.24 mm), its sigma 0.94 mm; the markers 1.15 mm off on average and
    3.25 mm at worst (the two-step map's 1.35 / 3.30)."""
    model = ArucoModel(layout=LayoutSpec(placement_error_m=0.03, placement_error_deg=3.0,
                                         wall_error_m=0.002))
    rec = simulate(CALIBRATION, SimConfig(duration_s=60.0, reference="aruco", aruco=model),
                   seed=0, run=1).users[0]
    camera, planned, params = model.camera(), model.layout.build(), MappingParams(
        wall_sigma_m=0.005)
    with warnings.catch_warnings():
        warnings.simplefilter("error", MappingWarning)
        two_step = map_markers([(rec.reference.detections, camera)], planned, params)
    stream = relocated(rec.reference, two_step.layout, camera, model.pose_limits)
    graph = calibrate(rec.headset.track_T_eye, stream.trajectory("capture"), "graph",
                      tracked=rec.headset.tracked, noise="data")
    out = calibrate_on_corners([CornerRecording(rec.headset.track_T_eye, stream, camera,
                                                graph)], planned, params, map_markers=True,
                               start_layout=two_step.layout)
    truth = rec.truth.body_T_eye
    res = out.results[0]
    t_err, r_err = res.errors(truth)
    assert t_err < 0.0015 and r_err < 0.05
    assert t_err < graph.errors(truth)[0]  # the corners do better than the poses here
    sigma = np.sqrt(np.trace(res.body_T_eye_cov[3:, 3:]))
    assert 0.2 < t_err / sigma < 5.0  # the covariance is of the error's size
    rows = np.flatnonzero(out.markers.mapped)
    assert len(rows) == 52
    layout = placed_layout(model, 0)
    miss = geo.inverse(out.markers.layout.world_T_marker[rows]) @ layout.world_T_marker[rows]
    pos = np.linalg.norm(miss[:, :3, 3], axis=1)
    assert pos.max() < 0.005 and pos.mean() < 0.0015


def test_a_stream_without_detections_is_refused():
    track, stamps, log = _recording(PLANNED, n=60)
    stream = marker_stream("camera", stamps, stamps, log, PLANNED, CAM)
    bare = type(stream)(**{**stream.__dict__, "detections": None})
    with pytest.raises(ValueError, match="graph_corners: the marker stream of 'camera' keeps "
                                         "no detections"):
        calibrate_on_corners([CornerRecording(track, bare, CAM, _start(np.eye(4)))], PLANNED)


def test_a_headset_recording_that_misses_the_images_is_refused():
    track, stamps, log = _recording(PLANNED, n=60)
    stream = marker_stream("camera", stamps + 100.0, stamps + 100.0, log, PLANNED, CAM)
    with pytest.raises(ValueError, match="only 0 images of 'camera' with a pose fall inside"):
        calibrate_on_corners([CornerRecording(track, stream, CAM, _start(np.eye(4)))], PLANNED)
