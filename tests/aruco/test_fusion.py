"""A body's pose from fixed cameras that see its markers: each camera's pose of it exact
without noise and within its covariance with noise; the cameras' poses fused by their
information, one that disagrees left out."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.aruco.camera import Camera
from coloc_fg.aruco.detect import Detections
from coloc_fg.aruco.fusion import body_pose, fuse_poses
from coloc_fg.aruco.pose import PoseLimits, camera_pose
from coloc_fg.sim.room_cameras import MarkerCube, RoomCameras

CAM = Camera.pinhole()
CUBE = MarkerCube().layout(0)
RIG = RoomCameras().build(7.0)
LIMITS = PoseLimits(max_position_sigma_m=100.0)


def _seen(camera_T_cube, sigma_px=0.0, rng=None) -> Detections:
    """The cube's markers that face the camera, their corners projected (and noisy)."""
    pts = geo.transform_points(camera_T_cube, CUBE.world_corners())
    normals = camera_T_cube[:3, :3] @ CUBE.world_T_marker[:, :3, 2].T
    facing = np.einsum("ij,ji->i", pts.mean(axis=1), normals) < -0.1 * np.linalg.norm(
        pts.mean(axis=1), axis=1)
    corners = CAM.project(pts[facing])
    if sigma_px:
        corners = corners + rng.normal(0, sigma_px, corners.shape)
    return Detections(np.asarray(CUBE.ids)[facing], corners)


def _cube_at(rng) -> np.ndarray:
    return geo.make_pose(geo.euler_zyx(rng.uniform(-np.pi, np.pi), rng.normal(0, 0.2),
                                       rng.normal(0, 0.2))[:3, :3],
                         [rng.uniform(-2, 2), rng.uniform(-2, 2), 1.85])


def _estimates(world_T_cube, sigma_px=0.0, rng=None):
    poses, covs = [], []
    for world_T_camera in RIG.world_T_camera:
        det = _seen(geo.inverse(world_T_camera) @ world_T_cube, sigma_px, rng)
        pose = camera_pose(det, CUBE, CAM, LIMITS)
        if pose.world_T_camera is not None:
            p, c = body_pose(pose, world_T_camera)
            poses.append(p)
            covs.append(c)
    return np.array(poses), np.array(covs)


def _nees(estimate, cov, truth) -> float:
    d = geo.log(geo.inverse(truth) @ estimate)
    return float(d @ np.linalg.solve(cov, d))


def test_noise_free_corners_give_the_body_pose_exactly():
    truth = _cube_at(np.random.default_rng(1))
    poses, covs = _estimates(truth)
    assert len(poses) >= 3
    for p in poses:
        np.testing.assert_allclose(p, truth, atol=1e-6)
    fused, _, kept = fuse_poses(poses, covs)
    assert kept.all()
    np.testing.assert_allclose(fused, truth, atol=1e-6)


def test_with_noise_each_camera_and_the_fused_pose_are_within_their_covariance():
    """0.3 px of independent corner noise: the normalised error squared of each camera's
    pose and of the fused one averages 6 (a chi-square of 6) within 20 % over 300 cubes,
    and fused the position is at least 4x closer than the most certain camera's (one
    camera sees depth poorly, the others see that direction across)."""
    rng = np.random.default_rng(0)
    single, fused_nees, single_err, fused_err = [], [], [], []
    for _ in range(300):
        truth = _cube_at(rng)
        poses, covs = _estimates(truth, 0.3, rng)
        if len(poses) < 2:
            continue
        single += [_nees(p, c, truth) for p, c in zip(poses, covs, strict=True)]
        fused, cov, _ = fuse_poses(poses, covs)
        fused_nees.append(_nees(fused, cov, truth))
        best = int(np.argmin(np.trace(covs[:, 3:, 3:], axis1=1, axis2=2)))
        single_err.append(np.linalg.norm(poses[best][:3, 3] - truth[:3, 3]))
        fused_err.append(np.linalg.norm(fused[:3, 3] - truth[:3, 3]))
    assert len(fused_nees) > 250
    assert np.mean(single) == pytest.approx(6.0, rel=0.2)
    assert np.mean(fused_nees) == pytest.approx(6.0, rel=0.2)
    assert np.sqrt(np.mean(np.square(fused_err))) < 0.25 * np.sqrt(np.mean(np.square(
        single_err)))


def test_fusing_weighs_by_information():
    """Estimates that differ in position only: the fused position is their mean weighted by
    the inverse covariances, and its covariance the inverse of the summed information."""
    truth = geo.make_pose(geo.rot_z(0.3)[:3, :3], [1.0, 2.0, 1.5])
    offsets = np.array([[0.01, 0.0, 0.0], [-0.02, 0.01, 0.0], [0.0, 0.0, 0.03]])
    poses = np.array([truth @ geo.make_pose(np.eye(3), o) for o in offsets])
    sig = np.array([[1, 1, 1], [2, 2, 1], [4, 4, 8]]) * 0.01
    covs = np.array([np.diag(np.r_[1e-4, 1e-4, 1e-4, s ** 2]) for s in sig])
    fused, cov, kept = fuse_poses(poses, covs)
    assert kept.all()
    w = 1.0 / sig ** 2
    expected = (w * offsets).sum(axis=0) / w.sum(axis=0)
    np.testing.assert_allclose(geo.inverse(truth) @ fused,
                               geo.make_pose(np.eye(3), expected), atol=1e-12)
    np.testing.assert_allclose(np.diag(cov)[3:], 1.0 / w.sum(axis=0), rtol=1e-9)


def test_an_estimate_that_disagrees_is_left_out():
    truth = geo.make_pose(np.eye(3), [0.0, 0.0, 1.8])
    covs = np.array([np.diag([1e-5] * 3 + [1e-6] * 3)] * 3)
    poses = np.array([truth, truth @ geo.make_pose(np.eye(3), [0.001, 0, 0]),
                      truth @ geo.make_pose(geo.rot_z(0.5)[:3, :3], [0.3, 0, 0])])
    fused, _, kept = fuse_poses(poses, covs)
    assert kept.tolist() == [True, True, False]
    assert np.linalg.norm(fused[:3, 3] - truth[:3, 3]) < 0.001
    # of two that disagree, the more certain one
    covs[0] *= 4
    fused, cov, kept = fuse_poses(poses[[0, 2]], covs[[0, 2]])
    assert kept.tolist() == [False, True]
    np.testing.assert_array_equal(fused, poses[2])
    np.testing.assert_array_equal(cov, covs[2])


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="at least one"):
        fuse_poses(np.zeros((0, 4, 4)), np.zeros((0, 6, 6)))
    with pytest.raises(ValueError, match="one covariance per pose"):
        fuse_poses(np.eye(4)[None].repeat(2, 0), np.eye(6)[None])
    with pytest.raises(ValueError, match="no pose"):
        body_pose(camera_pose(Detections.empty(), CUBE, CAM), np.eye(4))
