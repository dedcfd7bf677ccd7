"""Fixed cameras in the room seeing a cube of markers on each headset (room_cameras)."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.errors import ConfigError
from coloc_fg.sim import SimConfig, simulate
from coloc_fg.sim.camera import ArucoModel
from coloc_fg.sim.detection_model import DetectionModel
from coloc_fg.sim.room_cameras import MarkerCube, RoomCameras

#: a detector without noise: corners where they project, never a corner that runs off
EXACT = DetectionModel(sigma_at_side_px=(1e-9,) * 8, wrong_angle_deg=1e6)


def _run(scenario="patrol", duration=60.0, seed=0, **model):
    model = {"setup": "room_cameras", **model}
    cfg = SimConfig(duration_s=duration, reference="aruco", aruco=ArucoModel(**model))
    return simulate(scenario, cfg, seed=seed)


def _errors(user):
    """Position [m] and rotation [deg] errors of the measured cube poses."""
    ref = user.reference
    m = ref.measured
    truth = user.truth.world_T_eye.interpolate(ref.capture_stamps[m]).poses \
        @ geo.inverse(user.truth.body_T_eye)
    pos = np.linalg.norm(ref.world_T_body[m][:, :3, 3] - truth[:, :3, 3], axis=1)
    rot = np.degrees(geo.rotation_angle(np.swapaxes(ref.world_T_body[m][:, :3, :3], 1, 2)
                                        @ truth[:, :3, :3]))
    return pos, rot


def test_the_cameras_hang_in_the_corners_looking_at_the_middle():
    rig = RoomCameras().build(7.0)
    pos = rig.world_T_camera[:, :3, 3]
    np.testing.assert_allclose(np.abs(pos), [[3.3, 3.3, 2.8]] * 4)
    for pose in rig.world_T_camera:
        forward = pose[:3, 2]  # OpenCV's z
        to_aim = np.array([0.0, 0.0, 1.2]) - pose[:3, 3]
        np.testing.assert_allclose(forward, to_aim / np.linalg.norm(to_aim), atol=1e-12)
        assert abs(pose[2, 0]) < 1e-12  # upright: image x is level
    np.testing.assert_array_equal(rig.calibrated_world_T_camera, rig.world_T_camera)
    drawn = RoomCameras(pose_error_m=0.01, pose_error_deg=1.0).build(
        7.0, np.random.default_rng(0))
    miss = geo.inverse(drawn.world_T_camera) @ drawn.calibrated_world_T_camera
    assert 0.002 < np.linalg.norm(miss[:, :3, 3], axis=1).mean() < 0.03
    assert 0.3 < np.degrees(geo.rotation_angle(miss)).mean() < 3.0
    one = RoomCameras(positions_m=((0.0, 3.0, 2.5),)).build(7.0)
    assert one.world_T_camera.shape == (1, 4, 4)


def test_each_user_wears_a_cube_of_five_markers_of_their_own():
    cube = MarkerCube()
    first, second = cube.layout(0), cube.layout(1)
    assert first.ids == (0, 1, 2, 3, 4) and second.ids == (5, 6, 7, 8, 9)
    normals = first.world_T_marker[:, :3, 2]
    centres = first.world_T_marker[:, :3, 3]
    np.testing.assert_allclose(centres, normals * 0.08, atol=1e-12)  # on the faces, facing out
    np.testing.assert_allclose(normals[0], [0, 0, 1], atol=1e-12)  # the top one
    with pytest.raises(ConfigError, match="user 21's cube needs ids 100-104"):
        cube.layout(20)
    with pytest.raises(ConfigError, match="a white cell around each marker"):
        MarkerCube(size_m=0.12, cube_m=0.14)
    with pytest.raises(ConfigError, match="unknown ArUco dictionary"):
        MarkerCube(dictionary="DICT_9")


def test_without_noise_the_cube_poses_are_exact():
    users = _run(duration=20.0, exposure_ms=0.0, detection=EXACT,
                 room=RoomCameras(pose_error_m=0.0, pose_error_deg=0.0)).users
    ref = users[0].reference
    assert ref.kind == "aruco" and ref.body == "user1_cube"
    assert ref.measured.mean() > 0.97
    pos, rot = _errors(users[0])
    assert pos.max() < 2e-5 and rot.max() < 1e-3  # the PnP refinement's tolerance


def test_with_noise_the_poses_are_within_millimetres():
    """Fast mode, cameras calibrated to 1 mm / 0.05 degrees (the default), a 60 s patrol:
    median below 8 mm, the 99th percentile below 3 cm, the worst below 5 cm."""
    user = _run().users[0]
    ref = user.reference
    assert ref.measured.mean() > 0.97
    assert np.all(ref.markers[ref.measured] >= 2)
    pos, rot = _errors(user)
    assert np.median(pos) < 0.008 and np.percentile(pos, 99) < 0.03 and pos.max() < 0.05
    assert np.median(rot) < 1.0
    assert np.all(ref.position_sigma_m[ref.measured] <= 0.02)


def test_the_same_seed_gives_the_same_motion_and_headset_as_mocap():
    cube = _run(duration=10.0).users[0]
    mocap = simulate("patrol", SimConfig(duration_s=10.0), seed=0).users[0]
    np.testing.assert_array_equal(cube.truth.world_T_eye.poses, mocap.truth.world_T_eye.poses)
    np.testing.assert_array_equal(cube.headset.track_T_eye.poses,
                                  mocap.headset.track_T_eye.poses)
    offset = geo.inverse(cube.truth.body_T_eye)[:3, 3]  # the cube above the eye
    assert 0.13 < offset[2] < 0.19


def test_rendered_mode_agrees_with_the_fast_mode():
    """OpenCV's detector on rendered images of the cube from the four cameras, against the
    fast mode on the same walk: poses as often (within 10 points), median errors within a
    factor of 2.5 (the README's benchmark compares the two on a 60 s patrol)."""
    exact_rig = RoomCameras(pose_error_m=0.0, pose_error_deg=0.0)
    fast = _run("circle", 6.0, room=exact_rig).users[0]
    rendered = _run("circle", 6.0, room=exact_rig, mode="rendered").users[0]
    assert rendered.reference.measured.mean() > 0.85
    assert rendered.reference.measured.mean() == pytest.approx(
        fast.reference.measured.mean(), abs=0.1)
    median_r, median_f = np.median(_errors(rendered)[0]), np.median(_errors(fast)[0])
    assert median_r < 0.005 and median_f / 2.5 < median_r < 2.5 * median_f


@pytest.mark.parametrize("kind, change, message", [
    (RoomCameras, {"pose_error_m": -1.0}, "pose_error_m"),
    (RoomCameras, {"positions_m": ((0.0, 0.0, 1.25),)}, "cannot look at aim_m"),
    (MarkerCube, {"first_id": -1}, "first_id"),
    (MarkerCube, {"size_m": 0.005, "cube_m": 0.1}, "size_m"),
])
def test_bad_parts(kind, change, message):
    with pytest.raises(ConfigError, match=message):
        kind(**change)
