import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from coloc_fg import geometry as geo
from coloc_fg.alignment import align_origin, tilt_deg


def _pose(yaw, pitch, roll, xyz):
    return geo.make_pose(Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix(), xyz)


def test_level_alignment_puts_the_camera_on_the_eye_and_keeps_the_floor_level():
    # the headset frame is level (gravity-aligned); the eye looks down 20 degrees
    world_T_track = geo.pose_from_xyz_yaw([1.0, -2.0, 0.0], 0.9)
    track_T_eye = _pose(0.3, np.radians(20), np.radians(-5), [0.4, 0.2, 1.7])
    world_T_eye = world_T_track @ track_T_eye
    origin = align_origin(world_T_eye, track_T_eye)
    np.testing.assert_allclose(origin, world_T_track, atol=1e-12)
    assert tilt_deg(origin) == pytest.approx(0.0, abs=1e-9)


def test_level_alignment_with_a_noisy_tilted_target_stays_level():
    track_T_eye = _pose(0.3, np.radians(20), 0.0, [0.4, 0.2, 1.7])
    # the target eye pose disagrees in pitch by 3 degrees: only position and yaw are taken
    world_T_eye = _pose(1.2, np.radians(23), np.radians(2), [2.0, 1.0, 1.65])
    origin = align_origin(world_T_eye, track_T_eye)
    shown = origin @ track_T_eye
    np.testing.assert_allclose(shown[:3, 3], world_T_eye[:3, 3], atol=1e-12)
    assert geo.yaw_of(shown) == pytest.approx(geo.yaw_of(world_T_eye))
    assert tilt_deg(origin) == pytest.approx(0.0, abs=1e-9)


def test_full_alignment_is_exact_but_tilts_the_tracking_space():
    track_T_eye = _pose(0.3, np.radians(20), 0.0, [0.4, 0.2, 1.7])
    world_T_eye = _pose(1.2, np.radians(30), 0.0, [2.0, 1.0, 1.65])
    origin = align_origin(world_T_eye, track_T_eye, level=False)
    np.testing.assert_allclose(origin @ track_T_eye, world_T_eye, atol=1e-12)
    assert tilt_deg(origin) == pytest.approx(10.0, abs=1e-6)


def test_alignment_of_stacks():
    cams = np.stack([_pose(0.1, 0.2, 0, [0, 0, 1.7]), _pose(-2.0, 0.0, 0.1, [1, 0, 1.6])])
    eyes = np.stack([_pose(0.5, 0.1, 0, [2, 1, 1.7]), _pose(1.0, 0.3, 0.0, [0, 1, 1.65])])
    origins = align_origin(eyes, cams)
    assert origins.shape == (2, 4, 4)
    for k in range(2):
        np.testing.assert_allclose(origins[k], align_origin(eyes[k], cams[k]), atol=1e-12)
