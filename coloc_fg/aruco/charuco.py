"""Camera intrinsics from photos of a ChArUco board (OpenCV's ``CharucoDetector`` and
``calibrateCamera``).

A board of ``cols x rows`` squares (as ``cv2.aruco.CharucoBoard((cols, rows), ...)`` counts
them) has ``(cols - 1) x (rows - 1)`` inner chessboard corners; the detector finds its
markers and interpolates the corners between them, so a partly hidden board still counts.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ColocError, ConfigError, FormatError
from ..geometry import FloatArray
from .camera import Camera
from .detect import read_image
from .markers import dictionary

MIN_CORNERS = 6  #: a view with fewer interpolated corners is left out of a calibration


def board_size(text: str) -> tuple[int, int]:
    """``"5x7"`` as (columns, rows) of squares, each at least 2."""
    cols, sep, rows = text.lower().partition("x")
    if not sep or not cols.isdigit() or not rows.isdigit() or min(int(cols), int(rows)) < 2:
        raise ConfigError(f"--charuco {text!r}: expected COLSxROWS squares, e.g. 5x7 (each "
                          "at least 2)")
    return int(cols), int(rows)


def make_board(cols: int, rows: int, square_m: float, marker_m: float, dictionary_name: str):
    """OpenCV's ``CharucoBoard`` of ``cols x rows`` squares."""
    import cv2

    if not 0 < marker_m < square_m:
        raise ConfigError(f"ChArUco board: the marker ({marker_m} m) must be smaller than "
                          f"the square ({square_m} m)")
    return cv2.aruco.CharucoBoard((cols, rows), square_m, marker_m, dictionary(dictionary_name))


@dataclass(frozen=True)
class BoardView:
    """What the detector found of the board in one image."""

    corner_ids: np.ndarray  #: (K,) chessboard corner ids
    corners: FloatArray  #: (K, 2) [px], sub-pixel
    marker_ids: np.ndarray  #: (L,) the board's markers found
    image_size: tuple[int, int]  #: (width, height) [px]


def detect_board(image: np.ndarray, board) -> BoardView:
    """The board's markers and interpolated chessboard corners in ``image``."""
    import cv2

    corners, ids, _, marker_ids = cv2.aruco.CharucoDetector(board).detectBoard(image)
    h, w = image.shape[:2]
    if ids is None or len(ids) == 0:
        return BoardView(np.zeros(0, int), np.zeros((0, 2)),
                         np.zeros(0, int) if marker_ids is None else np.ravel(marker_ids),
                         (w, h))
    return BoardView(np.ravel(ids).astype(int), np.asarray(corners, float).reshape(-1, 2),
                     np.ravel(marker_ids).astype(int), (w, h))


@dataclass(frozen=True)
class CameraCalibration:
    camera: Camera
    avg_reprojection_error: float  #: RMS over every corner used [px]
    views_used: list[str]
    views_skipped: list[str]  #: too few corners, or in line


def calibrate_camera(images: Sequence[str | Path], board) -> CameraCalibration:
    """Intrinsics and distortion from ChArUco photos (every image of one size)."""
    import cv2

    obj_points, img_points, used, skipped = [], [], [], []
    size = None
    for path in images:
        view = detect_board(read_image(path), board)
        if size is not None and view.image_size != size:
            raise FormatError(path, f"{view.image_size[0]}x{view.image_size[1]} px, the "
                              f"other images are {size[0]}x{size[1]}: one camera, one size")
        size = view.image_size
        if len(view.corner_ids) < MIN_CORNERS or board.checkCharucoCornersCollinear(
                view.corner_ids.reshape(-1, 1)):
            skipped.append(str(path))
            continue
        obj, img = board.matchImagePoints(view.corners.reshape(-1, 1, 2).astype(np.float32),
                                          view.corner_ids.reshape(-1, 1))
        obj_points.append(obj)
        img_points.append(img)
        used.append(str(path))
    if not used:
        raise ColocError(f"no image shows at least {MIN_CORNERS} corners of the board "
                         f"(skipped: {', '.join(skipped)})")
    # one view cannot separate the focal length from the distance: then fix the principal
    # point and the higher distortion terms (as OpenCV's tutorials do for few views)
    flags = 0 if len(used) >= 3 else (cv2.CALIB_FIX_PRINCIPAL_POINT | cv2.CALIB_FIX_K3
                                      | cv2.CALIB_ZERO_TANGENT_DIST)
    rms, k, d, _, _ = cv2.calibrateCamera(obj_points, img_points, size, None, None,
                                          flags=flags)
    camera = Camera(k, np.ravel(d), int(size[0]), int(size[1]))
    return CameraCalibration(camera, float(rms), used, skipped)
