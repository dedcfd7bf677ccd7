"""Corner reprojection factors: a residual per marker corner an image saw, on the user's
alignment.

The camera that took the image sits at

    world_T_camera = world_T_track @ track_T_eye(c + dt) @ tilt @ eye_T_camera

(the alignment keyframe's ``world_T_track``, the unknown; the headset's own pose at the
capture instant ``c``, interpolated, and the calibrated camera offset, both known; ``tilt``,
a correction of the calibration in the eye's frame, and ``dt``, one of the capture instant:
each the identity or zero, or an unknown of its own). Over ``dt`` the eye moves with its
velocity at ``c`` (:class:`Capture`): ``track_T_eye(c + dt) = track_T_eye(c) @ [exp(dt w),
dt v]`` to first order in the translation. A corner
of a known marker at world point ``P`` is seen at ``x = p[:2] / p[2]`` on the camera's
normalised image plane, ``p = inv(world_T_camera) @ P``; the factor's residual is the miss
of the detected corner there, times the focal length: pixels (the corners are undistorted
once, :mod:`coloc_fg.corners`, so the factor is a pinhole's). Each corner's noise is its pixel
sigma with a robust loss of its own (one wrong corner loses its weight, not the image's):
the factor whitens each corner's residual and scales it and its Jacobian by the square root
of the loss's weight (:func:`coloc_fg.factors.robust_weights`), what a robust noise model on
a factor of its own would do to the linear system (the factor's error is then the weighted
squares rather than the loss; ISAM2's Gauss-Newton steps do not use it). The corners of one
image share one gtsam factor, so that Python is called once per image, not once per corner
(40 corners an image is common).

gtsam's ``GenericProjectionFactor`` takes the landmark as an unknown; these landmarks are
known, and the projection goes through a per-image ``track_T_camera``, so the factor is a
``gtsam.CustomFactor`` with the analytic Jacobians of :func:`reprojection` (tested against
numerical differences in ``tests/backends/test_corner_factors.py``).

Jacobians: gtsam moves a Pose3 ``X`` to ``X @ Exp(xi)``, ``xi = (omega, v)``; the point in the
track frame ``q = inv(X) @ P`` moves to ``Exp(-xi) @ q ~ q + q x omega - v``, so ``dp/dxi =
R_ct @ [skew(q), -I]`` (``R_ct``: the rotation of ``inv(track_T_camera)``); moving ``tilt``
so moves the point in the corrected eye frame ``e``: ``dp/deta = R_ce @ [skew(e), -I]``
(``R_ce``: ``camera_T_eye``'s rotation); ``dt`` moves the point in the eye frame by ``-w x
e - v`` per second; and the projection's
``d(f x)/dp = f / z [[1, 0, -x], [0, 1, -y]]``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import geometry as geo
from ..corners import CornerView
from ..factors import RobustLoss, robust_weights
from ..geometry import FloatArray

MIN_DEPTH_M = 0.05  #: a corner nearer the camera than this (or behind it) is projected here


class Capture(NamedTuple):
    """What a corner factor knows of its image: the headset's pose at the capture instant,
    its velocity then, the calibrated camera offset and the camera's focal lengths."""

    eye_T_track: FloatArray  #: (4, 4) the inverse of ``track_T_eye(c)``
    velocity: FloatArray  #: (6,) the eye's, angular [rad/s] and linear [m/s], in its frame
    camera_T_eye: FloatArray  #: (4, 4)
    focal_px: FloatArray  #: (2,)


def reprojection(world_T_track: FloatArray, tilt: FloatArray, dt: float, capture: Capture,
                 points: FloatArray, seen: FloatArray
                 ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The corners' misses (K, 2) [px] and their Jacobians with respect to ``world_T_track``
    and ``tilt`` (K, 2, 6; gtsam's tangent) and ``dt`` (K, 2, 1) (module docstring): the
    corners at world ``points`` (K, 3), seen at ``seen`` (K, 2) on the normalised plane of
    the camera at ``world_T_track @ track_T_eye(c + dt) @ tilt @ inv(camera_T_eye)``."""
    eye_T_track, velocity, camera_T_eye, focal = capture
    omega, linear = velocity[:3], velocity[3:]
    r_et, r_d, r_c = eye_T_track[:3, :3], tilt[:3, :3], camera_T_eye[:3, :3]
    turn = geo.exp(np.r_[-dt * omega, 0.0, 0.0, 0.0])[:3, :3]  # eye(c + dt)_R_eye(c)
    q = (points - world_T_track[:3, 3]) @ world_T_track[:3, :3]  # inv(X) @ P, track frame
    turned = (q @ r_et.T + eye_T_track[:3, 3]) @ turn.T  # in the eye, turned to c + dt
    et = (turned - dt * linear - tilt[:3, 3]) @ r_d  # in the tilted eye
    p = et @ r_c.T + camera_T_eye[:3, 3]
    z = np.maximum(p[:, 2], MIN_DEPTH_M)
    xy = p[:, :2] / z[:, None]
    d_proj = np.zeros((len(p), 2, 3))
    d_proj[:, 0, 0] = d_proj[:, 1, 1] = 1.0 / z
    d_proj[:, :, 2] = -xy / z[:, None]
    d_proj *= np.asarray(focal, float)[None, :, None]
    d_et = d_proj @ r_c
    d_e = d_et @ r_d.T
    d_x = (d_e @ (turn @ r_et)) @ _moved(q)
    d_dt = d_e @ (-np.cross(omega, turned) - linear)[:, :, None]
    return focal * (xy - seen), d_x, d_et @ _moved(et), d_dt


def alignment_covariance(world_T_track: FloatArray, capture: Capture, corners: CornerView,
                         sigma_px: float) -> FloatArray:
    """Covariance (6, 6) in gtsam's tangent of ``world_T_track`` of the pose PnP makes of an
    image's corners, each pixel coordinate of sigma ``sigma_px``: the inverse of the
    information of the corners' misses (:func:`reprojection`'s Jacobian) at
    ``world_T_track``, the tilt and the capture instant as calibrated."""
    _, d_x, _, _ = reprojection(world_T_track, np.eye(4), 0.0, capture, corners.world_xyz,
                                corners.normalised)
    J = d_x.reshape(-1, 6)
    return np.linalg.pinv(J.T @ J) * sigma_px**2


def _moved(q: FloatArray) -> FloatArray:
    """d/dxi of ``Exp(-xi) @ q`` at 0, for points (K, 3): ``[skew(q), -I]`` (K, 3, 6)."""
    return np.concatenate([geo.skew(q), np.broadcast_to(-np.eye(3), (len(q), 3, 3))], axis=2)


class Unknown(NamedTuple):
    """A state of the graph, by its key, where a corner factor may take a known value."""

    key: int


def corner_factor(key: int, corners: CornerView, capture: Capture, tilt: FloatArray | Unknown,
                  dt: float | Unknown, sigma_px: float, loss: RobustLoss):
    """The corners of one image as one ``gtsam.CustomFactor`` (module docstring) on the Pose3
    ``key`` (``world_T_track``), and on ``tilt`` (a Pose3) and ``dt`` (a Vector1 of seconds)
    where they are :class:`Unknown` rather than a pose (4, 4) and a time [s]."""
    import gtsam

    tilt_is_key, dt_is_key = isinstance(tilt, Unknown), isinstance(dt, Unknown)
    keys = [key] + ([tilt.key] if tilt_is_key else []) + ([dt.key] if dt_is_key else [])
    points, seen = corners.world_xyz, corners.normalised

    def error(this, values, H):
        t = values.atPose3(keys[1]).matrix() if tilt_is_key else tilt
        d = float(values.atVector(keys[-1])[0]) if dt_is_key else dt
        r, d_x, d_tilt, d_dt = reprojection(values.atPose3(key).matrix(), t, d, capture,
                                            points, seen)
        # each corner whitened and weighed by the loss, as by a robust noise model of its own
        r = r / sigma_px
        root = np.sqrt(robust_weights(loss, np.linalg.norm(r, axis=1)))
        if H is not None:
            scale = (root / sigma_px)[:, None, None]
            H[0] = (d_x * scale).reshape(-1, 6)
            if tilt_is_key:
                H[1] = (d_tilt * scale).reshape(-1, 6)
            if dt_is_key:
                H[len(keys) - 1] = (d_dt * scale).reshape(-1, 1)
        return (r * root[:, None]).ravel()

    return gtsam.CustomFactor(gtsam.noiseModel.Unit.Create(2 * len(points)), keys, error)
