"""OpenCV's detector on the real photographs of OpenCV's tutorials, and each marker's pose."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.aruco.camera import Camera, read_camera
from coloc_fg.aruco.detect import (
    DetectionLog,
    Detections,
    detect_markers,
    make_detector,
    marker_poses,
    read_image,
)
from coloc_fg.aruco.markers import marker_corners
from coloc_fg.errors import ColocError

from ..conftest import data_file


def test_the_six_markers_of_the_photo_are_found_with_their_ids():
    image = read_image(data_file("aruco_opencv", "singlemarkersoriginal.jpg"))
    det = detect_markers(image, make_detector("DICT_6X6_250"))
    assert det.ids.tolist() == [23, 40, 62, 98, 124, 203]
    assert det.corners.shape == (6, 4, 2)
    assert np.all((det.corners >= 0) & (det.corners < [640, 480]))


def test_poses_of_the_photos_markers_with_the_tutorial_camera():
    """No ground truth exists for the photo: the poses must at least be coherent, the six
    markers lying on one sheet of paper (one plane, one normal) in front of the camera."""
    image = read_image(data_file("aruco_opencv", "singlemarkersoriginal.jpg"))
    cam = read_camera(data_file("aruco_opencv", "tutorial_camera_params.yml"))
    poses = marker_poses(detect_markers(image, make_detector("DICT_6X6_250")), cam, 0.05)
    best = np.array([p.camera_T_marker[0] for p in poses])
    assert np.all(best[:, 2, 3] > 0.3) and np.all(best[:, 2, 3] < 2.0)
    normals = best[:, :3, 2]
    assert np.degrees(np.arccos(np.clip(normals @ normals.mean(axis=0)
                                        / np.linalg.norm(normals.mean(axis=0)), -1, 1))).max() < 10
    centres = best[:, :3, 3]
    plane = np.linalg.svd(centres - centres.mean(axis=0))[2][-1]
    assert np.abs((centres - centres.mean(axis=0)) @ plane).max() < 0.01  # within 1 cm
    assert all(p.reprojection_px[0] < 0.5 and p.ambiguity < 0.5 for p in poses)


def test_marker_poses_recover_a_known_pose_and_give_both_flips():
    cam = Camera.pinhole(640, 480, 600.0)
    camera_T_marker = geo.make_pose(geo.euler_zyx(0.3, 0.4, -0.2)[:3, :3], [0.05, -0.02, 0.8])
    px = cam.project(geo.transform_points(camera_T_marker, marker_corners(0.1)))
    (mp,) = marker_poses(Detections(np.array([3]), px[None]), cam, 0.1)
    np.testing.assert_allclose(mp.camera_T_marker[0], camera_T_marker, atol=1e-6)
    assert mp.reprojection_px[0] < 1e-6 < mp.reprojection_px[1]
    assert geo.rotation_angle(mp.camera_T_marker[0][:3, :3].T
                              @ mp.camera_T_marker[1][:3, :3]) > np.radians(5)


def test_no_marker_is_an_empty_detection():
    det = detect_markers(np.full((120, 160), 128, np.uint8), make_detector("DICT_4X4_50"))
    assert len(det) == 0 and det.corners.shape == (0, 4, 2)


def test_unreadable_images_are_named(tmp_path):
    bad = tmp_path / "x.png"
    bad.write_text("not a png")
    with pytest.raises(ColocError, match="x.png: not an image"):
        read_image(bad)
    with pytest.raises(ColocError, match="no such image"):
        read_image(tmp_path / "missing.png")


def test_a_log_of_detections_gives_each_image_back():
    rng = np.random.default_rng(0)
    images = [Detections(np.array([3, 7]), rng.normal(size=(2, 4, 2))), Detections.empty(),
              Detections(np.array([1]), rng.normal(size=(1, 4, 2)))]
    log = DetectionLog.from_images(images)
    assert len(log) == 3 and list(log.offsets) == [0, 2, 2, 3]
    for k, d in enumerate(images):
        np.testing.assert_array_equal(log.image(k).ids, d.ids)
        np.testing.assert_array_equal(log.image(k).corners, d.corners)
    assert len(DetectionLog.from_images([])) == 0
    with pytest.raises(ValueError, match="DetectionLog: expected offsets"):
        DetectionLog(np.array([0, 2]), np.zeros(1, int), np.zeros((1, 4, 2)))
