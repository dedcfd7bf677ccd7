"""The camera's pose from a layout's markers: exact without noise, within its covariance with
noise; lone markers' flips; markers that do not fit left out."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.aruco.camera import Camera
from coloc_fg.aruco.detect import Detections, marker_poses
from coloc_fg.aruco.markers import room_layout
from coloc_fg.aruco.pose import PoseLimits, PoseTracker, camera_pose
from coloc_fg.errors import ConfigError
from coloc_fg.sim.camera import EYE_R_OPENCV

CAM = Camera.pinhole()
LAYOUT = room_layout()


def _looking(position, yaw: float, pitch: float = 0.0) -> np.ndarray:
    """world_T_camera of a camera at ``position`` heading ``yaw`` (OpenCV axes)."""
    eye = geo.euler_zyx(yaw, pitch, 0.0)[:3, :3]
    return geo.make_pose(eye @ EYE_R_OPENCV, position)


def _seen(world_T_camera, sigma_px=0.0, rng=None, only=None) -> Detections:
    camera_T_world = geo.inverse(world_T_camera)
    pts = geo.transform_points(camera_T_world, LAYOUT.world_corners())
    front = np.all(pts[..., 2] > 0.1, axis=1)
    px = np.full((len(LAYOUT), 4, 2), np.nan)
    px[front] = CAM.project(pts[front])
    inside = front & np.all((px[..., 0] > 0) & (px[..., 0] < 1279) & (px[..., 1] > 0)
                            & (px[..., 1] < 959), axis=1)
    ids = np.asarray(LAYOUT.ids)[inside]
    corners = px[inside]
    if sigma_px:
        corners = corners + rng.normal(0, sigma_px, corners.shape)
    if only is not None:
        keep = np.isin(ids, only)
        ids, corners = ids[keep], corners[keep]
    return Detections(ids, corners)


def test_noise_free_corners_give_the_pose_exactly():
    truth = _looking([0.5, -0.3, 1.6], 0.2, -0.1)
    det = _seen(truth)
    assert len(det) >= 4
    pose = camera_pose(det, LAYOUT, CAM)
    assert pose.markers == len(det)
    np.testing.assert_allclose(pose.world_T_camera, truth, atol=1e-6)
    assert pose.reprojection_px < 1e-6


def test_with_noise_the_error_is_within_the_covariance():
    """0.3 px of corner noise: the normalised error squared averages 6 (a chi-square of 6
    degrees of freedom) within 20 % over 300 images."""
    rng = np.random.default_rng(0)
    nees, pos_err = [], []
    for _ in range(300):
        truth = _looking(rng.uniform(-2, 2, 3) * [1, 1, 0] + [0, 0, 1.6],
                         rng.uniform(-np.pi, np.pi), rng.uniform(-0.3, 0.1))
        det = _seen(truth, 0.3, rng)
        if len(det) < 2:
            continue
        pose = camera_pose(det, LAYOUT, CAM, PoseLimits(max_position_sigma_m=1.0))
        err = geo.log(geo.inverse(truth) @ pose.world_T_camera)
        # covariance tangent: rotation in the camera frame, translation in the world
        e = np.r_[err[:3], pose.world_T_camera[:3, 3] - truth[:3, 3]]
        nees.append(e @ np.linalg.solve(pose.covariance, e))
        pos_err.append(np.linalg.norm(e[3:]))
    assert len(nees) > 250
    assert np.mean(nees) == pytest.approx(6.0, rel=0.2)
    assert np.median(pos_err) < 0.01


def test_a_marker_with_wrong_corners_is_left_out():
    truth = _looking([0.0, 0.0, 1.6], 0.0)
    det = _seen(truth)
    corners = det.corners.copy()
    corners[0] += 25.0  # a wrong id's corners, 25 px off
    pose = camera_pose(Detections(det.ids, corners), LAYOUT, CAM)
    assert pose.markers == len(det) - 1
    np.testing.assert_allclose(pose.world_T_camera[:3, 3], truth[:3, 3], atol=1e-6)


def test_lone_markers_are_not_used_by_default_and_their_flip_is_picked_by_the_last_pose():
    truth = _looking([2.0, 0.3, 1.3], 0.1)  # close to the wall at +x
    det = _seen(truth)
    lone = Detections(det.ids[:1], det.corners[:1])
    assert camera_pose(lone, LAYOUT, CAM).world_T_camera is None  # min_markers 2
    limits = PoseLimits(min_markers=1, max_position_sigma_m=1.0)
    pose = camera_pose(lone, LAYOUT, CAM, limits)
    np.testing.assert_allclose(pose.world_T_camera, truth, atol=1e-5)  # no noise: no doubt
    tracker = PoseTracker(LAYOUT, CAM, limits)
    rng = np.random.default_rng(1)
    assert tracker.update(0.0, det).markers == len(det)  # all markers: the pose is known
    right = told = 0
    for k in range(1, 300):
        noisy = _seen(truth, 1.0, rng, only=det.ids[:1])
        (mp,) = marker_poses(noisy, CAM, LAYOUT.size_m)
        candidates = LAYOUT.world_T_marker[0] @ geo.inverse(mp.camera_T_marker)
        turn = geo.rotation_angle(np.swapaxes(candidates[:, :3, :3], 1, 2) @ truth[:3, :3])
        pose = tracker.update(k / 30, noisy)
        if pose.world_T_camera is None or abs(np.degrees(turn[1] - turn[0])) < 10:
            continue  # no pose, or the two solutions too alike to tell apart
        told += 1
        picked = int(np.argmin(np.abs(candidates - pose.world_T_camera).sum(axis=(1, 2))))
        right += picked == int(np.argmin(turn))
    assert told > 100 and right == told  # the flip is never taken


def test_limits_are_checked():
    with pytest.raises(ConfigError, match="max_ambiguity"):
        PoseLimits(max_ambiguity=0.0)
    with pytest.raises(ConfigError, match="min_markers"):
        PoseLimits(min_markers=0)
