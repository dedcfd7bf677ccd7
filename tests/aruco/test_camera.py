"""Camera files in OpenCV's FileStorage format: read, written, read back by OpenCV."""

import numpy as np
import pytest

from coloc_fg.aruco.camera import Camera, read_camera, write_camera
from coloc_fg.errors import FormatError

from ..conftest import data_file


def test_the_tutorial_camera_file_is_read():
    cam = read_camera(data_file("aruco_opencv", "tutorial_camera_params.yml"))
    np.testing.assert_allclose(cam.camera_matrix, [[628.158, 0, 324.099], [0, 628.156, 260.908],
                                                   [0, 0, 1]])
    np.testing.assert_allclose(cam.distortion, [0.0995485, -0.206384, 0.00754589, 0.00336531,
                                                0])
    assert cam.width is None and cam.height is None  # the file does not say


def test_written_files_read_back_by_opencv_and_by_us(tmp_path):
    import cv2

    cam = Camera.pinhole(1280, 960, 800.0, (0.1, -0.05, 0.001, 0.0, 0.01))
    path = tmp_path / "cam.yaml"
    write_camera(path, cam, 0.25)
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    np.testing.assert_array_equal(fs.getNode("camera_matrix").mat(), cam.camera_matrix)
    assert fs.getNode("avg_reprojection_error").real() == 0.25
    assert int(fs.getNode("image_width").real()) == 1280
    fs.release()
    back = read_camera(path)
    np.testing.assert_array_equal(back.distortion, cam.distortion)
    assert (back.width, back.height) == (1280, 960)
    assert not list(tmp_path.glob("*.tmp*"))


@pytest.mark.parametrize("text, message", [
    ("%YAML:1.0\ndistortion_coefficients: !!opencv-matrix\n   rows: 4\n   cols: 1\n   dt: d\n"
     "   data: [0, 0, 0, 0]\n", "camera_matrix: missing"),
    ("%YAML:1.0\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
     "   data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n", "distortion_coefficients: missing"),
    ("%YAML:1.0\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
     "   data: [-5, 0, 0, 0, 1, 0, 0, 0, 1]\ndistortion_coefficients: !!opencv-matrix\n"
     "   rows: 4\n   cols: 1\n   dt: d\n   data: [0, 0, 0, 0]\n", "fx, fy > 0"),
    ("this is not: [a camera", "not an OpenCV FileStorage file"),
])
def test_bad_camera_files_name_the_file_and_the_key(tmp_path, text, message):
    path = tmp_path / "bad.yml"
    path.write_text(text)
    with pytest.raises(FormatError, match=message) as info:
        read_camera(path)
    assert str(path) in str(info.value)


def test_a_missing_camera_file():
    with pytest.raises(FormatError, match="no such camera file"):
        read_camera("/nonexistent/cam.yaml")


def test_projection_with_distortion_round_trips_through_opencvs_undistortion():
    import cv2

    cam = Camera.pinhole(640, 480, 500.0, (0.1, -0.2, 0.0, 0.0))
    pts = np.array([[0.1, -0.05, 1.0], [-0.3, 0.2, 2.0]])
    px = cam.project(pts)
    assert np.abs(px - Camera.pinhole(640, 480, 500.0).project(pts)).max() > 0.1  # distorted
    rays = cv2.undistortPoints(px.reshape(-1, 1, 2), cam.camera_matrix, cam.distortion)
    np.testing.assert_allclose(rays.reshape(-1, 2), pts[:, :2] / pts[:, 2:], atol=1e-6)


@pytest.mark.parametrize("camera", [
    Camera.pinhole(),
    Camera.pinhole(640, 480, 400.0, (0.0, 0.0, 0.0, 0.0, 0.0)),
    Camera(np.array([[612.3, 0.0, 301.7], [0.0, 611.9, 244.1], [0.0, 0.0, 1.0]]), np.zeros(0)),
    Camera.pinhole(640, 480, 500.0, (0.1, -0.2, 0.001, 0.0)),  # OpenCV's own
    Camera(np.array([[600.0, 2.0, 320.0], [0.0, 600.0, 240.0], [0.0, 0.0, 1.0]]), np.zeros(4)),
], ids=["pinhole", "zero-distortion", "no-distortion", "distorted", "skewed"])
def test_the_projection_is_opencvs_bit_for_bit(camera):
    """Without distortion or skew the projection is done in numpy: the pixels are exactly
    those of ``cv2.projectPoints``, near and far, on the optical axis's plane (z = 0, which
    OpenCV projects as at z = 1) and behind the camera, in any stack shape."""
    import cv2

    rng = np.random.default_rng(4)
    pts = rng.normal(size=(3, 20000, 3)) * rng.choice([0.01, 1.0, 100.0], size=(3, 20000, 1))
    pts[0, :10, 2] = 0.0
    want, _ = cv2.projectPoints(pts.reshape(-1, 3), np.zeros(3), np.zeros(3),
                                camera.camera_matrix, camera.distortion)
    got = camera.project(pts)
    assert got.shape == (3, 20000, 2)
    assert np.array_equal(got.reshape(-1, 2), want.reshape(-1, 2))
