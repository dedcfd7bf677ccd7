"""ChArUco boards: the real photos' board found and its corners interpolated; a camera
calibrated from rendered views recovers the camera that rendered them."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.aruco.charuco import board_size, calibrate_camera, detect_board, make_board
from coloc_fg.aruco.detect import read_image
from coloc_fg.errors import ColocError, ConfigError

from ..conftest import data_file


def _tutorial_board():
    return make_board(5, 7, 0.04, 0.02, "DICT_6X6_250")


def test_the_photos_board_and_its_occluded_view():
    board = _tutorial_board()
    plain = detect_board(read_image(data_file("aruco_opencv", "choriginal.jpg")), board)
    assert len(plain.marker_ids) == 17 and len(plain.corner_ids) == 24  # every one of them
    hidden = detect_board(read_image(data_file("aruco_opencv", "chocclusion_original.jpg")),
                          board)
    # the hand hides markers; the corners between those still seen are interpolated
    assert 6 <= len(hidden.corner_ids) < 24 and len(hidden.marker_ids) < 17
    assert set(hidden.corner_ids) <= set(range(24))
    assert np.all((plain.corners > 0) & (plain.corners < [640, 480]))


def _render_views(board, k: np.ndarray, n: int = 8, seed: int = 0) -> list[np.ndarray]:
    """The board seen by camera ``k`` (no distortion) from n tilted poses."""
    import cv2

    ppm = 4000  # board image pixels per metre
    cols, rows = board.getChessboardSize()
    w_m, h_m = cols * board.getSquareLength(), rows * board.getSquareLength()
    art = board.generateImage((int(w_m * ppm), int(h_m * ppm)), marginSize=0)
    rng = np.random.default_rng(seed)
    views = []
    for _ in range(n):
        rot = geo.euler_zyx(rng.uniform(-0.4, 0.4), rng.uniform(-0.5, 0.5),
                            rng.uniform(-0.5, 0.5))[:3, :3]
        t = np.array([rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), rng.uniform(0.35, 0.5)])
        # board pixel (u, v) -> board metres (u / ppm - w/2, v / ppm - h/2, 0) -> camera
        to_plane = np.array([[1 / ppm, 0, -w_m / 2], [0, 1 / ppm, -h_m / 2], [0, 0, 1]])
        h = k @ np.column_stack([rot[:, 0], rot[:, 1], t]) @ to_plane
        views.append(cv2.warpPerspective(art, h, (640, 480), flags=cv2.INTER_AREA,
                                         borderValue=255))
    return views


def test_calibration_recovers_the_rendering_camera(tmp_path):
    import cv2

    board = make_board(5, 7, 0.04, 0.02, "DICT_6X6_250")
    k = np.array([[600.0, 0, 321.0], [0, 600.0, 238.0], [0, 0, 1]])
    paths = []
    for i, view in enumerate(_render_views(board, k)):
        paths.append(tmp_path / f"view{i}.png")
        cv2.imwrite(str(paths[-1]), view)
    cal = calibrate_camera(paths, board)
    assert len(cal.views_used) >= 6
    assert cal.avg_reprojection_error < 0.5
    np.testing.assert_allclose(cal.camera.camera_matrix[[0, 1], [0, 1]], 600.0, rtol=0.01)
    np.testing.assert_allclose(cal.camera.camera_matrix[:2, 2], [321.0, 238.0], atol=5.0)
    assert (cal.camera.width, cal.camera.height) == (640, 480)


def test_board_size_and_bad_boards():
    assert board_size("5x7") == (5, 7)
    for text in ("5", "5x", "1x7", "ax7"):
        with pytest.raises(ConfigError, match="COLSxROWS"):
            board_size(text)
    with pytest.raises(ConfigError, match="smaller than the square"):
        make_board(5, 7, 0.02, 0.04, "DICT_6X6_250")


def test_no_usable_view_is_an_error(tmp_path):
    import cv2

    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((480, 640), 200, np.uint8))
    with pytest.raises(ColocError, match="no image shows at least 6 corners"):
        calibrate_camera([blank], _tutorial_board())
