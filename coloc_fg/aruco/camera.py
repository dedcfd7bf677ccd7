"""A camera as OpenCV models it: intrinsics, distortion, resolution; files in OpenCV's format.

A camera file is OpenCV FileStorage YAML (``%YAML:1.0``) with ``camera_matrix`` (3x3),
``distortion_coefficients`` (4, 5, 8, 12 or 14 values), and optionally ``image_width``,
``image_height`` and ``avg_reprojection_error``, as ``cv2.FileStorage`` reads and writes it
(and OpenCV's samples and calibration tools produce). Camera frames are OpenCV's: x right,
y down, z forward; pixels have their origin at the top-left pixel's centre.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import FormatError
from ..geometry import FloatArray

_DISTORTION_SIZES = (0, 4, 5, 8, 12, 14)


@dataclass(frozen=True)
class Camera:
    """A pinhole camera with OpenCV's distortion model [px]."""

    camera_matrix: FloatArray  #: (3, 3) fx, fy, cx, cy
    distortion: FloatArray  #: (k,) OpenCV's k1, k2, p1, p2[, k3, ...]
    width: int | None = None  #: image size [px]; None where a file does not say it
    height: int | None = None

    def __post_init__(self) -> None:
        k = np.asarray(self.camera_matrix, dtype=float)
        d = np.asarray(self.distortion, dtype=float).ravel()
        if k.shape != (3, 3) or not np.all(np.isfinite(k)) or k[0, 0] <= 0 or k[1, 1] <= 0 \
                or not np.allclose(k[2], (0, 0, 1)):
            raise ValueError(f"camera_matrix: expected [[fx,0,cx],[0,fy,cy],[0,0,1]] with "
                             f"fx, fy > 0, got {k.tolist()}")
        if d.size not in _DISTORTION_SIZES or not np.all(np.isfinite(d)):
            raise ValueError(f"distortion: expected {', '.join(map(str, _DISTORTION_SIZES))} "
                             f"finite coefficients, got {d.tolist()}")
        if (self.width is None) != (self.height is None) or (
                self.width is not None and not (1 <= self.width <= 100_000
                                                and 1 <= self.height <= 100_000)):
            raise ValueError(f"image size: expected both of 1-100000 px, got "
                             f"{self.width}x{self.height}")
        object.__setattr__(self, "camera_matrix", k)
        object.__setattr__(self, "distortion", d)

    @classmethod
    def pinhole(cls, width: int = 1280, height: int = 960, focal_px: float = 800.0,
                distortion: tuple[float, ...] = ()) -> Camera:
        """A camera with square pixels and its principal point at the image centre."""
        k = np.array([[focal_px, 0.0, (width - 1) / 2.0], [0.0, focal_px, (height - 1) / 2.0],
                      [0.0, 0.0, 1.0]])
        return cls(k, np.asarray(distortion, float), width, height)

    def project(self, camera_points: FloatArray) -> FloatArray:
        """Pixels (..., 2) of points (..., 3) in the camera frame (in front of it), as
        ``cv2.projectPoints`` gives them. Without distortion or skew, its steps in numpy:
        bit for bit the same, without the Jacobians OpenCV works out too (the fast mode's
        detector projects a run's markers through here)."""
        pts = np.asarray(camera_points, float)
        k = self.camera_matrix
        if not np.any(self.distortion) and k[0, 1] == 0:
            z = pts[..., 2]
            inv = np.divide(1.0, z, out=np.ones_like(z), where=z != 0)
            return np.stack([pts[..., 0] * inv * k[0, 0] + k[0, 2],
                             pts[..., 1] * inv * k[1, 1] + k[1, 2]], axis=-1)
        import cv2

        flat = pts.reshape(-1, 3)
        px, _ = cv2.projectPoints(flat, np.zeros(3), np.zeros(3), self.camera_matrix,
                                  self.distortion)
        return px.reshape(*pts.shape[:-1], 2)

    def normalise(self, pixels: FloatArray) -> FloatArray:
        """Where pixels (..., 2) lie on the normalised image plane (x/z, y/z), undistorted
        (OpenCV's iteration run to 1e-12, not its default five steps)."""
        import cv2

        px = np.asarray(pixels, float)
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)
        flat = cv2.undistortPoints(px.reshape(-1, 1, 2), self.camera_matrix, self.distortion,
                                   None, None, None, criteria)
        return flat.reshape(px.shape)

    @property
    def focal_px(self) -> FloatArray:
        """(fx, fy) [px]."""
        return self.camera_matrix[[0, 1], [0, 1]]


def read_camera(path: str | Path) -> Camera:
    """A camera file in OpenCV's FileStorage format (see the module docstring)."""
    import cv2

    p = Path(path)
    if not p.is_file():
        raise FormatError(p, "no such camera file")
    try:
        fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:  # OpenCV's parser raises either
        cause = str(exc.__cause__ or exc).strip().splitlines()[-1]
        raise FormatError(p, f"not an OpenCV FileStorage file ({cause})") from None
    try:
        if not fs.isOpened():
            raise FormatError(p, "not an OpenCV FileStorage file")
        k = fs.getNode("camera_matrix").mat()
        if k is None:
            raise FormatError(p, "camera_matrix: missing (expected a 3x3 !!opencv-matrix)")
        d = fs.getNode("distortion_coefficients").mat()
        if d is None:
            raise FormatError(p, "distortion_coefficients: missing (expected an "
                              "!!opencv-matrix of 4, 5, 8, 12 or 14 values)")
        w, h = fs.getNode("image_width"), fs.getNode("image_height")
        # OpenCV's tutorial files leave the size out
        width = None if w.empty() else int(w.real())
        height = None if h.empty() else int(h.real())
    finally:
        fs.release()
    try:
        return Camera(k, d, width, height)
    except ValueError as exc:
        raise FormatError(p, str(exc)) from None


def write_camera(path: str | Path, camera: Camera,
                 avg_reprojection_error: float | None = None) -> None:
    """Write ``camera`` as OpenCV FileStorage YAML (OpenCV reads it back)."""
    import cv2

    p = Path(path)
    tmp = p.with_name(p.name + ".tmp.yaml")  # FileStorage picks the format from the suffix
    fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE)
    try:
        if camera.width is not None:
            fs.write("image_width", int(camera.width))
            fs.write("image_height", int(camera.height))
        fs.write("camera_matrix", camera.camera_matrix)
        d = camera.distortion if camera.distortion.size else np.zeros(5)  # none: zeros
        fs.write("distortion_coefficients", d.reshape(-1, 1))
        if avg_reprojection_error is not None:
            fs.write("avg_reprojection_error", float(avg_reprojection_error))
    finally:
        fs.release()
    tmp.replace(p)  # never a half-written camera file under the real name
