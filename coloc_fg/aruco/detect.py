"""Markers found in an image by OpenCV's detector, and each marker's pose.

:func:`detect_markers` runs ``cv2.aruco.ArucoDetector`` (sub-pixel corner refinement by
default). :func:`marker_poses` gives each marker's ``camera_T_marker`` by
``cv2.solvePnPGeneric(..., SOLVEPNP_IPPE_SQUARE)``, which returns both solutions of the planar
ambiguity and their reprojection errors. The camera's pose from a layout's markers is
:mod:`coloc_fg.aruco.pose`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import geometry as geo
from ..errors import FormatError
from ..geometry import FloatArray
from .camera import Camera
from .markers import dictionary, marker_corners


@dataclass(frozen=True)
class Detections:
    """Markers found in one image: ids (K,) and corners (K, 4, 2) [px] in detector order."""

    ids: np.ndarray
    corners: FloatArray

    def __len__(self) -> int:
        return len(self.ids)

    @classmethod
    def empty(cls) -> Detections:
        return cls(np.zeros(0, int), np.zeros((0, 4, 2)))


@dataclass(frozen=True)
class DetectionLog:
    """What the detector found in each image of a stream, stored flat: image ``k``'s markers
    are rows ``offsets[k]:offsets[k + 1]`` of ``ids`` (M,) and ``corners`` (M, 4, 2) [px].
    Kept so that the poses can be solved again on another layout (a mapped one,
    :mod:`coloc_fg.aruco.mapping`)."""

    offsets: np.ndarray  #: (N + 1,)
    ids: np.ndarray  #: (M,)
    corners: FloatArray  #: (M, 4, 2) [px]

    def __post_init__(self) -> None:
        off = np.asarray(self.offsets, dtype=np.int64)
        if off.ndim != 1 or off.size < 1 or off[0] != 0 or np.any(np.diff(off) < 0) \
                or np.shape(self.ids) != (off[-1],) \
                or np.shape(self.corners) != (off[-1], 4, 2):
            raise ValueError("DetectionLog: expected offsets (N + 1,) rising from 0 to M, ids "
                             f"(M,) and corners (M, 4, 2); got {np.shape(self.offsets)}, "
                             f"{np.shape(self.ids)}, {np.shape(self.corners)}")
        object.__setattr__(self, "offsets", off)

    @classmethod
    def from_images(cls, images: list[Detections]) -> DetectionLog:
        counts = [len(d) for d in images]
        ids = np.concatenate([d.ids for d in images]).astype(int) if images else np.zeros(0, int)
        corners = np.concatenate([d.corners for d in images]) if images \
            else np.zeros((0, 4, 2))
        return cls(np.concatenate([[0], np.cumsum(counts)]), ids, corners)

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def image(self, k: int) -> Detections:
        a, b = self.offsets[k], self.offsets[k + 1]
        return Detections(self.ids[a:b], self.corners[a:b])


def read_image(path, grey: bool = True) -> np.ndarray:
    """An image file as OpenCV reads it (grey by default); errors name the file."""
    import cv2

    p = Path(path)
    if not p.is_file():
        raise FormatError(p, "no such image")
    image = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE if grey else cv2.IMREAD_COLOR)
    if image is None:
        raise FormatError(p, "not an image OpenCV can read")
    return image


def make_detector(dictionary_name: str, parameters=None, subpixel: bool = True):
    """OpenCV's ``ArucoDetector`` for a dictionary; sub-pixel corners unless told not."""
    import cv2

    params = parameters if parameters is not None else cv2.aruco.DetectorParameters()
    if parameters is None and subpixel:
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    return cv2.aruco.ArucoDetector(dictionary(dictionary_name), params)


def detect_markers(image: np.ndarray, detector) -> Detections:
    """The markers ``detector`` finds in ``image`` (grey or BGR), sorted by id."""
    corners, ids, _ = detector.detectMarkers(image)
    if ids is None or len(ids) == 0:
        return Detections.empty()
    ids = np.asarray(ids, int).ravel()
    order = np.argsort(ids, kind="stable")
    return Detections(ids[order], np.asarray(corners, float).reshape(-1, 4, 2)[order])


@dataclass(frozen=True)
class MarkerPose:
    """One marker's pose from its corners: both planar solutions, the better first."""

    marker_id: int
    camera_T_marker: FloatArray  #: (2, 4, 4)
    reprojection_px: FloatArray  #: (2,) RMS reprojection error of each solution

    @property
    def ambiguity(self) -> float:
        """Better error over the other's: near 1 when the flip cannot be told apart."""
        worse = float(self.reprojection_px[1])
        return float(self.reprojection_px[0]) / worse if worse > 0 else 1.0


def pose_of(rvec: np.ndarray, tvec: np.ndarray) -> FloatArray:
    import cv2

    return geo.make_pose(cv2.Rodrigues(np.asarray(rvec, float))[0], np.ravel(tvec))


def rvec_tvec(camera_T_world: FloatArray) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's rotation and translation vectors of a pose."""
    import cv2

    return cv2.Rodrigues(camera_T_world[:3, :3])[0], camera_T_world[:3, 3].copy()


def marker_poses(detections: Detections, camera: Camera, size_m: float) -> list[MarkerPose]:
    """Each detected marker's ``camera_T_marker``, both IPPE solutions (module docstring)."""
    import cv2

    obj = marker_corners(size_m)
    out = []
    for marker_id, px in zip(detections.ids, detections.corners, strict=True):
        n, rvecs, tvecs, errors = cv2.solvePnPGeneric(
            obj, px, camera.camera_matrix, camera.distortion, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        poses = [pose_of(r, t) for r, t in zip(rvecs, tvecs, strict=True)]
        err = np.ravel(errors).astype(float)
        if n == 1:
            poses, err = poses * 2, np.r_[err, np.inf]
        order = np.argsort(err[:2])
        out.append(MarkerPose(int(marker_id), np.array(poses)[order], err[order]))
    return out
