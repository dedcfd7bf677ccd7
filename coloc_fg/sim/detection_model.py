"""The fast mode: a model of what OpenCV's ArUco detector does with a marker.

:class:`DetectionModel` gives a marker's detection probability and its corners' noise from its
size in the image, the angle it is seen at and its motion blur; :class:`FastDetector` applies
it to a layout's projected corners. Its constants are fitted to the rendered mode
(:mod:`coloc_fg.sim.detection_fit`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import expit

from .. import geometry as geo
from ..aruco.camera import Camera
from ..aruco.detect import Detections
from ..aruco.markers import MarkerLayout
from ..errors import ConfigError

FloatArray = geo.FloatArray



@dataclass(frozen=True)
class DetectionModel:
    """OpenCV's detector on one marker, as the fast mode models it.

    A marker of mean image edge ``s`` px, seen ``theta`` off its normal, whose centre moves
    ``b`` px during the exposure, is found with probability ``sigmoid((s * cos(theta)^q -
    min_side_px) / side_width_px) * sigmoid((max_blur_ratio - b / s) / blur_ratio_width)``
    (``q``: ``side_cos_power``). Each of its corners is off by a Gaussian of sigma
    ``hypot(sigma(s) * gain(theta), blur * b)`` px per axis: ``sigma`` interpolated in log
    ``s`` between ``sigma_at_side_px`` at ``side_nodes_px``, ``gain`` between ``angle_gain``
    at ``angle_nodes_deg`` (both held beyond their ends). At steep angles the detector's
    sub-pixel refinement sometimes runs off, more often on large markers: with probability
    ``sigmoid((theta - wrong_angle_deg) / wrong_angle_width_deg + wrong_side_slope * log(s /
    64))`` one corner is off by a further Gaussian of
    sigma ``wrong_sigma_px``. The detector's corner errors of one marker are not independent:
    of their variance only a fraction lies in the two directions that an affine map of the
    square cannot make (the ones that tell a planar flip; independent errors put 2/8 there),
    ``projective_fraction``. The defaults are :func:`fit_detection_model`'s on 1280x960,
    f = 800 px, 0.2 m markers of ``DICT_4X4_100`` (``python
    experiments/fit_detection_model.py`` prints them).
    """

    min_side_px: float = 1.46
    side_width_px: float = 0.615
    side_cos_power: float = 1.86
    max_blur_ratio: float = 0.229
    blur_ratio_width: float = 0.0391
    side_nodes_px: tuple[float, ...] = (16, 24, 32, 48, 64, 128, 256, 512)
    sigma_at_side_px: tuple[float, ...] = (0.319, 0.376, 0.224, 0.188, 0.167, 0.18, 0.134,
                                           0.078)
    angle_nodes_deg: tuple[float, ...] = (0, 20, 40, 50, 60, 70, 80)
    angle_gain: tuple[float, ...] = (1.0, 1.04, 1.1, 1.05, 1.24, 1.61, 3.6)
    blur: float = 0.0705
    wrong_angle_deg: float = 81.1
    wrong_angle_width_deg: float = 7.26
    wrong_side_slope: float = -0.0251
    wrong_sigma_px: float = 3.04
    projective_fraction: float = 0.0998

    def __post_init__(self) -> None:
        if len(self.side_nodes_px) != len(self.sigma_at_side_px) or len(
                self.angle_nodes_deg) != len(self.angle_gain):
            raise ConfigError("DetectionModel: one value per node (side_nodes_px and "
                              "sigma_at_side_px, angle_nodes_deg and angle_gain)")
        if min(self.sigma_at_side_px) <= 0 or min(self.angle_gain) <= 0:
            raise ConfigError("DetectionModel: sigma_at_side_px and angle_gain must be > 0")
        if np.any(np.diff(self.side_nodes_px) <= 0) or np.any(
                np.diff(self.angle_nodes_deg) <= 0) or min(self.side_nodes_px) <= 0:
            raise ConfigError("DetectionModel: side_nodes_px (> 0) and angle_nodes_deg must "
                              "rise")
        if not 0.0 < self.projective_fraction < 1.0:
            raise ConfigError(f"DetectionModel.projective_fraction must be in (0, 1), got "
                              f"{self.projective_fraction}")

    def wrong_probability(self, side: FloatArray, tan_theta: FloatArray) -> FloatArray:
        """Of a marker, that one of its corners ran off."""
        return expit((np.degrees(np.arctan(tan_theta)) - self.wrong_angle_deg)
                     / self.wrong_angle_width_deg
                     + self.wrong_side_slope * np.log(np.asarray(side) / 64.0))

    def probability(self, side: FloatArray, tan_theta: FloatArray, blur: FloatArray
                    ) -> FloatArray:
        cos = 1.0 / np.sqrt(1.0 + np.square(tan_theta))
        return expit((side * cos ** self.side_cos_power - self.min_side_px)
                     / self.side_width_px) * expit(
            (self.max_blur_ratio - blur / side) / self.blur_ratio_width)

    def corner_sigma(self, side: FloatArray, tan_theta: FloatArray, blur: FloatArray
                     ) -> FloatArray:
        still = np.interp(np.log(side), np.log(self.side_nodes_px), self.sigma_at_side_px)
        gain = np.interp(np.degrees(np.arctan(tan_theta)), self.angle_nodes_deg,
                         self.angle_gain)
        return np.hypot(still * gain, self.blur * blur)


@dataclass(frozen=True)
class Projected:
    """The markers in front of a camera, as it would image them without noise."""

    rows: np.ndarray  #: (K,) rows of the layout
    corners: FloatArray  #: (K, 4, 2) [px]
    side: FloatArray  #: (K,) mean edge [px]
    tan_theta: FloatArray  #: (K,) tangent of the viewing angle
    inside: np.ndarray  #: (K,) every corner inside the image (3 px from its border)


def _in_front(layout: MarkerLayout, camera_T_world: FloatArray
              ) -> tuple[np.ndarray, np.ndarray, FloatArray, FloatArray]:
    """The layout's markers that face each camera pose (N, 4, 4) and lie in front of it,
    frame after frame (the markers of one frame in the layout's order): ``(frame, rows,
    points, cos)``, each one's pose (K,), its row of the layout (K,), its corners in the
    camera frame (K, 4, 3) [m] and the cosine of the angle it is seen at (K,)."""
    corners = layout.world_corners()
    centres = layout.world_T_marker[:, :3, 3]
    normals = layout.world_T_marker[:, :3, 2]
    to_camera = geo.inverse(camera_T_world)[:, None, :3, 3] - centres
    cos = np.einsum("nmj,mj->nm", to_camera, normals) / np.linalg.norm(to_camera, axis=2)
    # no corner is deeper than its marker's centre by more than ``reach``: a marker whose
    # centre is less deep than 0.05 - reach has a corner behind 0.05 and is not transformed
    depth = camera_T_world[:, None, 2, :3] @ centres.T + camera_T_world[:, 2, 3, None, None]
    reach = np.linalg.norm(corners - centres[:, None], axis=2).max()
    frame, rows = np.nonzero((cos > 0.05) & (depth[:, 0] > 0.05 - reach - 1e-9))
    pts = geo.transform_points(camera_T_world[frame, None], corners[rows])  # (K, 4, 3)
    front = np.all(pts[..., 2] > 0.05, axis=1)
    frame, rows = frame[front], rows[front]
    return frame, rows, pts[front], cos[frame, rows]


def _image(camera: Camera, rows: np.ndarray, points: FloatArray, cos: FloatArray
           ) -> Projected:
    """The markers (rows of the layout) whose corners are ``points`` (K, 4, 3) in the camera
    frame, seen at ``cos``, as the camera images them."""
    px = camera.project(points) if len(rows) else np.zeros((0, 4, 2))
    edges = np.linalg.norm(np.roll(px, -1, axis=1) - px, axis=2)
    w, h = camera.width, camera.height
    inside = np.all((px[..., 0] >= 3) & (px[..., 0] <= w - 4) & (px[..., 1] >= 3)
                    & (px[..., 1] <= h - 4), axis=1)
    return Projected(rows, px, edges.mean(axis=1),
                     np.sqrt(np.maximum(1.0 - cos ** 2, 0.0)) / np.maximum(cos, 1e-3), inside)


def _may_be_inside(camera: Camera, points: FloatArray) -> np.ndarray:
    """(K,) False for the markers (corners ``points`` (K, 4, 3) in the camera frame) that
    cannot have all four corners inside the image. Without lens distortion the projection
    is projective: a marker's centre, where its diagonals cross, is imaged inside its convex
    quad, so a centre 1 px outside the image's inner border rules the marker out; with
    distortion no marker is ruled out."""
    if np.any(camera.distortion):
        return np.ones(len(points), bool)
    centre = points.mean(axis=1)
    k = camera.camera_matrix
    u = k[0, 0] * centre[:, 0] / centre[:, 2] + k[0, 2]
    v = k[1, 1] * centre[:, 1] / centre[:, 2] + k[1, 2]
    return (u >= 2) & (u <= camera.width - 3) & (v >= 2) & (v <= camera.height - 3)


def project_layout(camera: Camera, layout: MarkerLayout, camera_T_world: FloatArray
                   ) -> Projected:
    """The layout's markers that face the camera and lie in front of it, projected."""
    _, rows, points, cos = _in_front(layout, np.asarray(camera_T_world, float)[None])
    return _image(camera, rows, points, cos)


def image_motion(camera: Camera, layout: MarkerLayout, start: FloatArray, end: FloatArray
                  ) -> FloatArray:
    """(..., M, 2) each marker centre's image motion between two ``camera_T_world`` (...,
    4, 4) [px] (zero for a marker behind the camera at either instant)."""
    centres = layout.world_T_marker[:, :3, 3]
    start, end = np.asarray(start, float), np.asarray(end, float)
    a = geo.transform_points(start[..., None, :, :], centres)
    b = geo.transform_points(end[..., None, :, :], centres)
    ok = (a[..., 2] > 0.05) & (b[..., 2] > 0.05)
    motion = np.zeros((*ok.shape, 2))
    if ok.any():
        motion[ok] = camera.project(b[ok]) - camera.project(a[ok])
    return motion


def split_affine(corners: FloatArray, errors: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Corner errors (K, 4, 2) split into what an affine map of each quad (K, 4, 2) could
    make (6 of the 8 directions) and the rest (the projective part)."""
    centred = corners - corners.mean(axis=1, keepdims=True)
    scale = np.maximum(np.abs(centred).max(axis=(1, 2)), 1e-9)[:, None]
    k = len(corners)
    basis = np.zeros((k, 8, 6))
    for axis in range(2):
        for j, column in enumerate((np.ones((k, 4)), centred[..., 0] / scale,
                                    centred[..., 1] / scale)):
            basis[:, axis::2, 3 * axis + j] = column
    q, _ = np.linalg.qr(basis)
    flat = errors.reshape(k, 8)
    affine = np.einsum("kij,kj->ki", q, np.einsum("kji,kj->ki", q, flat))
    return affine.reshape(errors.shape), (flat - affine).reshape(errors.shape)


class FastDetector:
    """The detection model applied to a layout's projected corners. Every marker in front of
    the camera takes its draws; only those that can be in the image are projected, and only
    those found get their corner noise."""

    #: camera poses projected at once (bounds the memory of a long run's frames)
    CHUNK = 512

    def __init__(self, camera: Camera, layout: MarkerLayout, model: DetectionModel):
        self.camera, self.layout, self.model = camera, layout, model

    def detect(self, camera_T_world: FloatArray, motion_px: FloatArray,
               rng: np.random.Generator) -> Detections:
        """What the detector would find in the image; ``motion_px`` (M, 2): each marker's
        image motion during the exposure."""
        return self.detect_frames(np.asarray(camera_T_world, float)[None],
                                  np.asarray(motion_px, float)[None], rng)[0]

    def detect_frames(self, camera_T_world: FloatArray, motion_px: FloatArray,
                      rng: np.random.Generator) -> list[Detections]:
        """:meth:`detect` of each camera pose (N, 4, 4) with its markers' motion (N, M, 2),
        in order: the same draws as one call after the other, the geometry done at once."""
        out: list[Detections] = []
        for lo in range(0, len(camera_T_world), self.CHUNK):
            hi = min(lo + self.CHUNK, len(camera_T_world))
            out += self._detect_chunk(camera_T_world[lo:hi], motion_px[lo:hi], rng)
        return out

    def _detect_chunk(self, camera_T_world: FloatArray, motion_px: FloatArray,
                      rng: np.random.Generator) -> list[Detections]:
        frame, rows, points, cos = _in_front(self.layout, camera_T_world)
        counts = np.bincount(frame, minlength=len(camera_T_world))
        # each frame's draws, in the order it takes them, for every marker in front (in the
        # image or not); in flat sizes, by the calls that give the same values with less
        # overhead
        draws = [[], [], [], [], []]
        for k in counts[counts > 0].tolist():
            draws[0].append(rng.random(k))  # uniform(size=k)'s values
            draws[1].append(rng.standard_normal(8 * k))  # normal(size=(k, 4, 2))'s
            draws[2].append(rng.random(k))
            draws[3].append(rng.integers(0, 4, k))
            draws[4].append(self.model.wrong_sigma_px * rng.standard_normal(2 * k))
        if not len(frame):
            return [Detections.empty() for _ in counts]
        found_u, normal, wrong_u, which, run_off = (np.concatenate(d) for d in draws)
        # only a marker inside the image can be found: the others are not projected
        seen = np.flatnonzero(_may_be_inside(self.camera, points))
        p = _image(self.camera, rows[seen], points[seen], cos[seen])
        blur = np.hypot(*motion_px[frame[seen], p.rows].T)
        hit = found_u[seen] < self.model.probability(p.side, p.tan_theta, blur) * p.inside
        found = seen[hit]  # (F,) of the K markers in front
        side, tan_theta, blur = p.side[hit], p.tan_theta[hit], blur[hit]
        corners = p.corners[hit]
        affine, projective = split_affine(corners, normal.reshape(-1, 4, 2)[found])
        share = self.model.projective_fraction
        noise = affine * np.sqrt((1 - share) / 0.75) + projective * np.sqrt(share / 0.25)
        sigma = self.model.corner_sigma(side, tan_theta, blur)
        noisy = corners + noise * sigma[:, None, None]
        wrong = np.flatnonzero(wrong_u[found] < self.model.wrong_probability(side, tan_theta))
        noisy[wrong, which[found[wrong]]] += run_off.reshape(-1, 2)[found[wrong]]
        ids = np.asarray(self.layout.ids)[rows[found]]
        edges = np.r_[0, np.cumsum(np.bincount(frame[found], minlength=len(counts)))].tolist()
        return [Detections(ids[a:b], noisy[a:b])
                for a, b in zip(edges[:-1], edges[1:], strict=True)]
