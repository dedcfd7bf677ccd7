"""Corner reprojection factors: a residual per marker corner an image saw, on the user's
alignment.

The reference's body (the headset camera, or the cube of markers on the headset) sits at

    world_T_body = world_T_track @ track_T_eye(c + dt) @ tilt @ eye_T_body

(the alignment keyframe's ``world_T_track``, the unknown; the headset's own pose at the
capture instant ``c``, interpolated, and the calibrated offset, both known; ``tilt``, a
correction of the calibration in the eye's frame, and ``dt``, one of the capture instant:
each the identity or zero, or an unknown of its own). Over ``dt`` the eye moves with its
velocity at ``c`` (:class:`Capture`): ``track_T_eye(c + dt) = track_T_eye(c) @ [exp(dt w),
dt v]`` to first order in the translation. The camera that took the image is the body
itself (``headset_camera``: a corner of a marker in the room at world point ``P`` is at ``p =
inv(world_T_body) @ P`` in the camera frame) or a fixed camera in the room
(``room_cameras``: a corner of a marker on the cube at ``Q`` in the cube's frame is at ``p =
camera_T_world @ world_T_body @ Q``, the camera's calibrated pose known or corrected by an
unknown of its own, ``K @ camera_T_world``). Either is seen at
``x = p[:2] / p[2]`` on the camera's normalised image plane; the factor's residual is the miss
of the detected corner there, times the focal length: pixels (the corners are undistorted
once, :mod:`coloc_fg.corners`, so the factor is a pinhole's). Each corner's noise is its pixel
sigma with a robust loss of its own (one wrong corner loses its weight, not the image's):
the factor whitens each corner's residual and scales it and its Jacobian by the square root
of the loss's weight (:func:`coloc_fg.factors.robust_weights`), what a robust noise model on
a factor of its own would do to the linear system (the factor's error is then the weighted
squares rather than the loss; ISAM2's Gauss-Newton steps do not use it). The corners of one
image (or one set of the room cameras' images) share one gtsam factor, so that Python is
called once per image, not once per corner (40 corners an image is common).

gtsam's ``GenericProjectionFactor`` takes the landmark as an unknown; these landmarks are
known, and the projection goes through a per-image pose of the body, so the factor is a
``gtsam.CustomFactor`` with the analytic Jacobians of :func:`reprojection` (tested against
numerical differences in ``tests/backends/test_corner_factors.py`` and
``tests/backends/test_room_corner_factors.py``).

Jacobians: gtsam moves a Pose3 ``X`` to ``X @ Exp(xi)``, ``xi = (omega, v)``. A point ``y``
that ``X`` maps into the world (``y`` in the track frame: a fixed camera's view) moves to
``Exp(xi) @ y ~ y - y x omega + v``, so ``dp/dxi = R @ [-skew(y), I]`` (``R``: the rotation
from the track frame to the camera's); a point that ``inv(X)`` maps out of the world (``q =
inv(X) @ P``: the headset camera's view) moves to ``Exp(-xi) @ q ~ q + q x omega - v``, so
``dp/dxi = R_ct @ [skew(q), -I]`` (``R_ct``: the rotation of ``inv(track_T_camera)``). The
tilt and a fixed camera's correction are such poses in the chain (the point in the frame
they map from: ``e``, and the point in the calibrated camera); ``dt`` moves the point in
the eye frame by ``w x e + v`` per second (``-w x e - v`` seen from the headset camera); and
the projection's ``d(f x)/dp = f / z [[1, 0, -x], [0, 1, -y]]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np
from scipy.spatial.transform import Rotation

from .. import geometry as geo
from ..corners import CornerView
from ..factors import RobustLoss, robust_weights
from ..geometry import FloatArray

MIN_DEPTH_M = 0.05  #: a corner nearer the camera than this (or behind it) is projected here


class Capture(NamedTuple):
    """What a corner factor knows of its image: the headset's pose at the capture instant,
    its velocity then, the calibrated offset of the body (the headset camera, or the cube)
    and the camera's focal lengths."""

    eye_T_track: FloatArray  #: (4, 4) the inverse of ``track_T_eye(c)``
    velocity: FloatArray  #: (6,) the eye's, angular [rad/s] and linear [m/s], in its frame
    body_T_eye: FloatArray  #: (4, 4) ``camera_T_eye`` (``room_cameras``: ``cube_T_eye``)
    focal_px: FloatArray  #: (2,)


def reprojection(world_T_track: FloatArray, tilt: FloatArray, dt: float, capture: Capture,
                 points: FloatArray, seen: FloatArray, camera_T_world: FloatArray | None = None
                 ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The corners' misses (K, 2) [px] and their Jacobians with respect to ``world_T_track``
    and ``tilt`` (K, 2, 6; gtsam's tangent) and ``dt`` (K, 2, 1) (module docstring): the
    corners at ``points`` (K, 3), seen at ``seen`` (K, 2) on a camera's normalised plane.
    Without ``camera_T_world`` the camera is the body, at ``world_T_track @ track_T_eye(c +
    dt) @ tilt @ inv(body_T_eye)``, and the points are in the world; with it (K, 4, 4), the
    fixed camera that saw each corner, and the points are on the body."""
    if camera_T_world is not None:
        return _fixed_reprojection(world_T_track, tilt, dt, capture, points, seen,
                                   camera_T_world)[:4]
    eye_T_track, velocity, camera_T_eye, focal = capture
    omega, linear = velocity[:3], velocity[3:]
    r_et, r_d, r_c = eye_T_track[:3, :3], tilt[:3, :3], camera_T_eye[:3, :3]
    turn = Rotation.from_rotvec(-dt * omega).as_matrix()  # eye(c + dt)_R_eye(c)
    q = (points - world_T_track[:3, 3]) @ world_T_track[:3, :3]  # inv(X) @ P, track frame
    turned = (q @ r_et.T + eye_T_track[:3, 3]) @ turn.T  # in the eye, turned to c + dt
    et = (turned - dt * linear - tilt[:3, 3]) @ r_d  # in the tilted eye
    p = et @ r_c.T + camera_T_eye[:3, 3]
    xy, d_proj = _projection(p, focal)
    d_et = d_proj @ r_c
    d_e = d_et @ r_d.T
    d_x = (d_e @ (turn @ r_et)) @ _moved(q)
    d_dt = d_e @ (-_cross(omega, turned) - linear)[:, :, None]
    return focal * (xy - seen), d_x, d_et @ _moved(et), d_dt


def _fixed_reprojection(world_T_track: FloatArray, tilt: FloatArray, dt: float,
                        capture: Capture, points: FloatArray, seen: FloatArray,
                        camera_T_world: FloatArray, correction: FloatArray | None = None
                        ) -> tuple[FloatArray, ...]:
    """:func:`reprojection` for fixed cameras (``camera_T_world`` (K, 4, 4)) that see
    ``points`` on the body: ``p = correction @ camera_T_world @ world_T_track @ track_T_eye(c +
    dt) @ tilt @ inv(body_T_eye) @ Q``, and the Jacobian (K, 2, 6) with respect to the
    camera's ``correction`` (K, 4, 4; the identity without one)."""
    eye_T_track, velocity, body_T_eye, focal = capture
    omega, linear = velocity[:3], velocity[3:]
    track_T_eye, eye_T_body = geo.inverse(eye_T_track), geo.inverse(body_T_eye)
    r_x, r_e, r_d = world_T_track[:3, :3], track_T_eye[:3, :3], tilt[:3, :3]
    turn = Rotation.from_rotvec(dt * omega).as_matrix()  # eye(c)_R_eye(c + dt)
    e = points @ eye_T_body[:3, :3].T + eye_T_body[:3, 3]  # in the tilt's frame
    m = e @ r_d.T + tilt[:3, 3] + dt * linear  # in the eye at c + dt, moved on by v dt
    y = m @ (r_e @ turn).T + track_T_eye[:3, 3]  # in the track frame
    if correction is None:
        correction = np.broadcast_to(np.eye(4), camera_T_world.shape)
    calibrated = np.einsum("kij,kj->ki", camera_T_world[:, :3, :3],
                           y @ r_x.T + world_T_track[:3, 3]) + camera_T_world[:, :3, 3]
    r_k = correction[:, :3, :3]
    p = np.einsum("kij,kj->ki", r_k, calibrated) + correction[:, :3, 3]
    xy, d_proj = _projection(p, focal)
    d_calibrated = d_proj @ r_k
    d_w = d_calibrated @ camera_T_world[:, :3, :3]  # d p / d (the point in the world)
    d_y = d_w @ r_x
    d_x = d_y @ _moving(y)
    d_m = d_y @ (r_e @ turn)
    d_tilt = (d_m @ r_d) @ _moving(e)
    d_dt = d_y @ (r_e @ turn @ (_cross(omega, m) + linear)[:, :, None])
    return focal * (xy - seen), d_x, d_tilt, d_dt, d_calibrated @ _moving(calibrated)


def misses(world_T_track: FloatArray, tilt: FloatArray, dt: float, capture: Capture,
           corners: CornerView, correction: FloatArray | None = None
           ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray | None]:
    """An image's (or image set's) corners' misses [px] and their Jacobians, as
    :func:`reprojection`'s, and with fixed cameras the Jacobian (K, 2, 6) with respect to
    each corner's camera's ``correction`` (K, 4, 4; the identity without one); None for the
    headset camera."""
    if corners.camera_T_world is None:
        return (*reprojection(world_T_track, tilt, dt, capture, corners.points_xyz,
                              corners.normalised), None)
    return _fixed_reprojection(world_T_track, tilt, dt, capture, corners.points_xyz,
                               corners.normalised, corners.camera_T_world, correction)


def _projection(p: FloatArray, focal: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Points ``p`` (K, 3) in a camera's frame on its normalised plane (K, 2), and ``d(f
    x)/dp`` (K, 2, 3) (depths below MIN_DEPTH_M held there)."""
    z = np.maximum(p[:, 2], MIN_DEPTH_M)
    xy = p[:, :2] / z[:, None]
    d_proj = np.zeros((len(p), 2, 3))
    d_proj[:, 0, 0] = d_proj[:, 1, 1] = 1.0 / z
    d_proj[:, :, 2] = -xy / z[:, None]
    d_proj *= np.asarray(focal, float)[None, :, None]
    return xy, d_proj


def alignment_covariance(world_T_track: FloatArray, capture: Capture, corners: CornerView,
                         sigma_px: float) -> FloatArray:
    """Covariance (6, 6) in gtsam's tangent of ``world_T_track`` of the pose PnP makes of an
    image's corners, each pixel coordinate of sigma ``sigma_px``: the inverse of the
    information of the corners' misses (:func:`reprojection`'s Jacobian) at
    ``world_T_track``, the tilt and the capture instant as calibrated."""
    _, d_x, _, _ = reprojection(world_T_track, np.eye(4), 0.0, capture, corners.points_xyz,
                                corners.normalised, corners.camera_T_world)
    J = d_x.reshape(-1, 6)
    return np.linalg.pinv(J.T @ J) * sigma_px**2


def level_alignment(world_T_track: FloatArray, tilt: FloatArray, dt: float, capture: Capture,
                    corners: CornerView, correction: FloatArray | None = None,
                    steps: int = 2) -> tuple[FloatArray, float]:
    """The level alignment (x, y, z, yaw) that fixed cameras' ``corners`` alone put, by
    ``steps`` Gauss-Newton steps from ``world_T_track`` (level) on its position and yaw, the
    tilt, the capture instant and the cameras' ``correction`` (K, 4, 4) as given: what their
    pose would be on the corners' model of the cameras."""
    x = np.array(world_T_track, float)
    for _ in range(steps):
        r, d_x, _, _, _ = _fixed_reprojection(x, tilt, dt, capture, corners.points_xyz,
                                              corners.normalised, corners.camera_T_world,
                                              correction)
        # a level pose's yaw turns about its own z, the world's; its position moves in its frame
        J = d_x.reshape(-1, 6)[:, 2:]
        step = np.linalg.lstsq(J, -r.ravel(), rcond=None)[0]
        x = x @ geo.make_pose(geo.rot_z(step[0]), step[1:])
    return x[:3, 3].copy(), geo.heading(x)


def _moved(q: FloatArray, sign: float = 1.0) -> FloatArray:
    """d/dxi of ``Exp(-xi) @ q`` at 0, for points (K, 3): ``[skew(q), -I]`` (K, 3, 6) (times
    ``sign``), written entry by entry (the factors' hot path)."""
    out = np.zeros((len(q), 3, 6))
    x, y, z = q[:, 0], q[:, 1], q[:, 2]
    if sign < 0:
        x, y, z = -x, -y, -z
    out[:, 0, 1], out[:, 0, 2] = -z, y
    out[:, 1, 0], out[:, 1, 2] = z, -x
    out[:, 2, 0], out[:, 2, 1] = -y, x
    out[:, 0, 3] = out[:, 1, 4] = out[:, 2, 5] = -sign
    return out


def _moving(y: FloatArray) -> FloatArray:
    """d/dxi of ``Exp(xi) @ y`` at 0, for points (K, 3): ``[-skew(y), I]`` (K, 3, 6)."""
    return _moved(y, -1.0)


def _cross(w: FloatArray, points: FloatArray) -> FloatArray:
    """``w x p`` (K, 3) of one vector ``w`` (3,) and points (K, 3), as ``np.cross`` computes
    it (the same products and differences), without its generality's overhead."""
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    return np.stack([w[1] * z - w[2] * y, w[2] * x - w[0] * z, w[0] * y - w[1] * x], axis=1)


class Unknown(NamedTuple):
    """A state of the graph, by its key, where a corner factor may take a known value."""

    key: int


def corner_factor(key: int, corners: CornerView, capture: Capture, tilt: FloatArray | Unknown,
                  dt: float | Unknown, sigma_px: float, loss: RobustLoss,
                  cameras: Mapping[int, Unknown] | None = None):
    """The corners of one image as one ``gtsam.CustomFactor`` (module docstring) on the Pose3
    ``key`` (``world_T_track``), and on ``tilt`` (a Pose3) and ``dt`` (a Vector1 of seconds)
    where they are :class:`Unknown` rather than a pose (4, 4) and a time [s]; with fixed
    cameras, on ``cameras``: each camera's (by its index) correction of its calibrated pose, a
    Pose3 ``K`` (``camera_T_world = K @ calibrated``; a camera not there as calibrated)."""
    import gtsam

    tilt_is_key, dt_is_key = isinstance(tilt, Unknown), isinstance(dt, Unknown)
    keys = [key] + ([tilt.key] if tilt_is_key else []) + ([dt.key] if dt_is_key else [])
    points, fixed = corners.points_xyz, corners.camera_T_world
    # the refined cameras this image set saw, each with its corners
    refined = [] if fixed is None or not cameras else \
        [(cameras[c].key, corners.camera == c) for c in np.unique(corners.camera)
         if c in cameras]
    first_camera = len(keys)
    keys += [k for k, _ in refined]

    def error(this, values, H):
        t = values.atPose3(keys[1]).matrix() if tilt_is_key else tilt
        d = float(values.atVector(keys[first_camera - 1])[0]) if dt_is_key else dt
        correction = None
        if refined:
            correction = np.tile(np.eye(4), (len(points), 1, 1))
            for k, rows in refined:
                correction[rows] = values.atPose3(k).matrix()
        r, d_x, d_tilt, d_dt, d_cam = misses(values.atPose3(key).matrix(), t, d, capture,
                                             corners, correction)
        # each corner whitened and weighed by the loss, as by a robust noise model of its own
        r = r / sigma_px
        root = np.sqrt(robust_weights(loss, np.linalg.norm(r, axis=1)))
        if H is not None:
            scale = (root / sigma_px)[:, None, None]
            H[0] = (d_x * scale).reshape(-1, 6)
            if tilt_is_key:
                H[1] = (d_tilt * scale).reshape(-1, 6)
            if dt_is_key:
                H[first_camera - 1] = (d_dt * scale).reshape(-1, 1)
            for j, (_, rows) in enumerate(refined):
                H[first_camera + j] = (d_cam * scale * rows[:, None, None]).reshape(-1, 6)
        return (r * root[:, None]).ravel()

    return gtsam.CustomFactor(gtsam.noiseModel.Unit.Create(2 * len(points)), keys, error)
