"""The camera's pose in the room from the markers of a layout that one image shows.

An image needs ``min_markers`` of them (2 by default). Two or more markers: all their corners
in one PnP (``SOLVEPNP_SQPNP`` refined by Levenberg-Marquardt), which has no flip
ambiguity; a marker whose corners miss that pose by more than ``max_marker_px`` is left out
and the pose solved again (a wrong id, wrong corners). One marker: both planar solutions
(``SOLVEPNP_IPPE_SQUARE``); after a recent pose (``previous``) the solution that turned less
from it is taken if it turned less than ``max_turn_deg``, else the better one only when the
other is clearly worse (ambiguity below ``max_ambiguity``). The covariance of every pose
comes from the Jacobian of its corners' projections; a pose whose position is less certain
than ``max_position_sigma_m`` is not used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import geometry as geo
from ..errors import ConfigError
from ..geometry import FloatArray
from .camera import Camera
from .detect import Detections, marker_poses, pose_of, rvec_tvec
from .markers import MarkerLayout

MAX_AMBIGUITY = 0.6  #: better error over the other's, at most, for a lone marker's pose
MAX_MARKER_PX = 4.0  #: RMS miss of one marker's corners [px] before it is left out
#: the least corner noise a pose's covariance assumes [px] (a few corners' residuals
#: understate it)
CORNER_SIGMA_PX = 0.3
MAX_POSITION_SIGMA_M = 0.02  #: a pose whose position sigma is above this is not used [m]
MAX_TURN_DEG = 15.0  #: a lone marker's pose may turn this far from the previous one


@dataclass(frozen=True)
class PoseLimits:
    """What :func:`camera_pose` accepts (see the module docstring)."""

    max_ambiguity: float = MAX_AMBIGUITY
    max_marker_px: float = MAX_MARKER_PX
    max_position_sigma_m: float = MAX_POSITION_SIGMA_M
    max_turn_deg: float = MAX_TURN_DEG
    #: markers an image needs for a pose: 1 lets a lone marker give one (its flip picked as
    #: above); at a few metres its position is off by decimetres (the orientation of one
    #: small square is poorly seen, and the distance levers it), so 2 by default
    min_markers: int = 2

    def __post_init__(self) -> None:
        if self.min_markers not in (1, 2, 3, 4):
            raise ConfigError(f"PoseLimits.min_markers must be 1-4, got {self.min_markers}")
        for name, most in (("max_ambiguity", 1.0), ("max_marker_px", 1000.0),
                           ("max_position_sigma_m", 100.0), ("max_turn_deg", 180.0)):
            v = getattr(self, name)
            if not 0 < v <= most:
                raise ConfigError(f"PoseLimits.{name} must be in (0, {most:g}], got {v}")


@dataclass(frozen=True)
class CameraPose:
    """``world_T_camera`` from one image's markers, or None where they do not give one."""

    world_T_camera: FloatArray | None
    markers: int  #: markers of the layout it rests on
    reprojection_px: float  #: RMS distance of their corners to their projections [px]
    ambiguous: bool  #: a lone marker whose flip could not be told apart (rejected)
    #: (6, 6) covariance of the pose in its tangent (rx, ry, rz, tx, ty, tz; rotation in the
    #: camera frame, translation in the world) from the PnP Jacobian; None without a pose
    covariance: FloatArray | None = None
    #: the corners it rests on: their points in the layout's frame (K, 3) [m] and where the
    #: image has them (K, 2) [px]; None without a pose
    world_points: FloatArray | None = None
    image_points: FloatArray | None = None

    def corners(self, camera: Camera) -> tuple[FloatArray, FloatArray] | None:
        """The corners it rests on, as :class:`coloc_fg.corners.Corners` keeps them: their
        points and where ``camera`` saw them on its normalised plane; None without a pose."""
        if self.world_T_camera is None:
            return None
        return self.world_points, camera.normalise(self.image_points)

    @property
    def position_sigma_m(self) -> float:
        """The largest sigma of the camera's position [m] (inf without a pose)."""
        if self.covariance is None:
            return float("inf")
        return float(np.sqrt(np.linalg.eigvalsh(self.covariance[3:, 3:])[-1]))


def pose_covariance(world_points: FloatArray, world_T_camera: FloatArray, camera: Camera,
                    sigma_px: float) -> FloatArray:
    """Covariance of ``world_T_camera`` (tangent as in :class:`CameraPose`) from the Jacobian
    of the points' projections, each pixel coordinate of sigma ``sigma_px``.

    Moving the camera by ``exp(delta)`` in its own frame moves a point ``p`` it sees to ``p +
    p x omega - rho``; OpenCV's Jacobian with respect to the translation is the projection's
    own with respect to ``p`` (lens distortion included).
    """
    import cv2

    camera_T_world = geo.inverse(world_T_camera)
    pts = np.asarray(world_points, float).reshape(-1, 3)
    _, jac = cv2.projectPoints(pts, *rvec_tvec(camera_T_world), camera.camera_matrix,
                               camera.distortion)
    d_pixel_d_point = jac[:, 3:6].reshape(-1, 2, 3)
    p = geo.transform_points(camera_T_world, pts)
    d_point = np.concatenate([geo.skew(p), np.broadcast_to(-np.eye(3), (len(p), 3, 3))],
                             axis=2)
    J = np.einsum("kij,kjl->kil", d_pixel_d_point, d_point).reshape(-1, 6)
    cov = np.linalg.pinv(J.T @ J) * sigma_px ** 2
    # the tangent's translation is in the camera frame: rotated to the world
    T = np.eye(6)
    T[3:, 3:] = world_T_camera[:3, :3]
    return T @ cov @ T.T


def _noise_px(sum_sq: float, corners: int) -> float:
    """The corners' noise per pixel axis from the residuals of a 6-DoF fit (their squared
    distances summed over ``corners``), at least CORNER_SIGMA_PX."""
    return max(float(np.sqrt(sum_sq / max(2 * corners - 6, 1))), CORNER_SIGMA_PX)


def _gated(pose: CameraPose, limits: PoseLimits) -> CameraPose:
    if pose.position_sigma_m <= limits.max_position_sigma_m:
        return pose
    return CameraPose(None, pose.markers, pose.reprojection_px, False, pose.covariance)


def _lone_marker(detections: Detections, row: int, layout: MarkerLayout, camera: Camera,
                 limits: PoseLimits, previous: FloatArray | None) -> CameraPose:
    (mp,) = marker_poses(detections, camera, layout.size_m)
    world_T_marker = layout.world_T_marker[row]
    candidates = world_T_marker @ geo.inverse(mp.camera_T_marker)  # (2, 4, 4)
    k = 0
    if previous is not None:
        turn = geo.rotation_angle(np.swapaxes(candidates[:, :3, :3], 1, 2)
                                  @ previous[:3, :3])
        k = int(np.argmin(turn))
        if np.degrees(turn[k]) > limits.max_turn_deg:
            previous = None  # too far from it to tell: as without one
            k = 0
    if previous is None and mp.ambiguity > limits.max_ambiguity:
        return CameraPose(None, 1, float("nan"), True)
    rms = float(mp.reprojection_px[k])
    world = layout.world_corners()[row]
    cov = pose_covariance(world, candidates[k], camera, _noise_px(4 * rms ** 2, 4))
    return _gated(CameraPose(candidates[k], 1, rms, False, cov, world,
                             detections.corners[0].reshape(4, 2)), limits)


def camera_pose(detections: Detections, layout: MarkerLayout, camera: Camera,
                limits: PoseLimits | None = None, previous: FloatArray | None = None
                ) -> CameraPose:
    """The camera's pose in the room from the layout's markers in one image (module
    docstring); ``previous``: a recent ``world_T_camera`` that picks a lone marker's flip."""
    import cv2

    limits = limits or PoseLimits()
    index = layout.index()
    known = [k for k, m in enumerate(detections.ids) if int(m) in index]
    if len(known) < max(limits.min_markers, 1):
        return CameraPose(None, len(known), float("nan"), False)
    rows = [index[int(detections.ids[k])] for k in known]
    if len(known) == 1:
        return _lone_marker(Detections(detections.ids[known], detections.corners[known]),
                            rows[0], layout, camera, limits, previous)
    corners = layout.world_corners()
    keep = list(range(len(known)))
    while True:  # the worst marker out while one does not fit
        obj = corners[[rows[k] for k in keep]].reshape(-1, 3)
        img = detections.corners[[known[k] for k in keep]].reshape(-1, 2)
        ok, rvec, tvec = cv2.solvePnP(obj, img, camera.camera_matrix, camera.distortion,
                                      flags=cv2.SOLVEPNP_SQPNP)
        if not ok:
            return CameraPose(None, len(keep), float("nan"), False)
        rvec, tvec = cv2.solvePnPRefineLM(obj, img, camera.camera_matrix, camera.distortion,
                                          rvec, tvec)
        proj, _ = cv2.projectPoints(obj, rvec, tvec, camera.camera_matrix, camera.distortion)
        sq = np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1).reshape(-1, 4)
        per_marker = np.sqrt(sq.mean(axis=1))
        worst = int(np.argmax(per_marker))
        if per_marker[worst] <= limits.max_marker_px or len(keep) == 2:
            break
        del keep[worst]
    if per_marker[worst] > limits.max_marker_px:  # two that disagree: neither is trusted
        return CameraPose(None, 2, float("nan"), False)
    rms = float(np.sqrt(sq.mean()))
    world_T_camera = geo.inverse(pose_of(rvec, tvec))
    cov = pose_covariance(obj, world_T_camera, camera, _noise_px(float(sq.sum()), sq.size))
    return _gated(CameraPose(world_T_camera, len(keep), rms, False, cov, obj, img), limits)


class PoseTracker:
    """Camera poses image after image: a lone marker's flip is picked by the last pose if it
    came less than ``memory_s`` before."""

    def __init__(self, layout: MarkerLayout, camera: Camera, limits: PoseLimits | None = None,
                 memory_s: float = 0.5):
        self.layout, self.camera = layout, camera
        self.limits = limits or PoseLimits()
        self.memory_s = memory_s
        self._last: tuple[float, FloatArray] | None = None

    def update(self, stamp: float, detections: Detections) -> CameraPose:
        previous = None
        if self._last is not None and stamp - self._last[0] <= self.memory_s:
            previous = self._last[1]
        pose = camera_pose(detections, self.layout, self.camera, self.limits, previous)
        if pose.world_T_camera is not None:
            self._last = (stamp, pose.world_T_camera)
        return pose
