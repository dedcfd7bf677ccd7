import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from coloc_fg import geometry as geo
from coloc_fg.alignment import align_origin, eye_from_body, tilt_deg


def _pose(yaw, pitch, roll, xyz):
    return geo.make_pose(Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix(), xyz)


def test_level_alignment_puts_the_camera_on_the_eye_and_keeps_the_floor_level():
    # the headset frame is level (gravity-aligned); the eye looks down 20 degrees
    world_T_track = geo.pose_from_xyz_yaw([1.0, -2.0, 0.0], 0.9)
    origin_T_camera = _pose(0.3, np.radians(20), np.radians(-5), [0.4, 0.2, 1.7])
    world_T_eye = world_T_track @ origin_T_camera
    origin = align_origin(world_T_eye, origin_T_camera)
    np.testing.assert_allclose(origin, world_T_track, atol=1e-12)
    assert tilt_deg(origin) == pytest.approx(0.0, abs=1e-9)


def test_level_alignment_with_a_noisy_tilted_target_stays_level():
    origin_T_camera = _pose(0.3, np.radians(20), 0.0, [0.4, 0.2, 1.7])
    # the target eye pose disagrees in pitch by 3 degrees: only position and yaw are taken
    world_T_eye = _pose(1.2, np.radians(23), np.radians(2), [2.0, 1.0, 1.65])
    origin = align_origin(world_T_eye, origin_T_camera)
    shown = origin @ origin_T_camera
    np.testing.assert_allclose(shown[:3, 3], world_T_eye[:3, 3], atol=1e-12)
    assert geo.yaw_of(shown) == pytest.approx(geo.yaw_of(world_T_eye))
    assert tilt_deg(origin) == pytest.approx(0.0, abs=1e-9)


def test_full_alignment_is_exact_but_tilts_the_tracking_space():
    origin_T_camera = _pose(0.3, np.radians(20), 0.0, [0.4, 0.2, 1.7])
    world_T_eye = _pose(1.2, np.radians(30), 0.0, [2.0, 1.0, 1.65])
    origin = align_origin(world_T_eye, origin_T_camera, level=False)
    np.testing.assert_allclose(origin @ origin_T_camera, world_T_eye, atol=1e-12)
    assert tilt_deg(origin) == pytest.approx(10.0, abs=1e-6)


def test_eye_from_body_and_stacks():
    body = geo.exp(np.array([[0.1, 0.2, 0.3, 1, 2, 3], [0.0, 0.1, 0.0, 0, 1, 0]]))
    off = geo.exp(np.array([0.01, -0.02, 0.03, 0.06, 0.0, -0.09]))
    np.testing.assert_allclose(eye_from_body(body, off), body @ off)
    cams = np.stack([_pose(0.1, 0.2, 0, [0, 0, 1.7])] * 2)
    assert align_origin(body @ off, cams).shape == (2, 4, 4)
