"""One pose of a body carrying markers (a cube on a headset) from fixed cameras that see it.

The ``room_cameras`` setup: each camera, whose room pose ``world_T_camera`` is known,
solves the body's markers as a layout in the body's frame
(:func:`~coloc_fg.aruco.pose.camera_pose` gives ``body_T_camera``);
:func:`body_pose` turns that into ``world_T_body`` with its covariance, and
:func:`fuse_poses` makes one pose of the cameras' estimates: a Gauss-Newton step from the
most certain of them, each weighted by its information, after an estimate that disagrees
with the others beyond ``gate`` (squared Mahalanobis distance, 6 degrees of freedom) is left
out.

Covariances here are in the pose's own (right) tangent, ordered (rx, ry, rz, tx, ty, tz):
``world_T_body @ exp(delta)``.
"""

from __future__ import annotations

import numpy as np

from .. import geometry as geo
from ..geometry import FloatArray
from .pose import CameraPose

#: squared Mahalanobis distance of an estimate from the fused pose before it is left out
#: (chi-square, 6 degrees of freedom, 99.9 %)
GATE = 22.46


def body_pose(pose: CameraPose, world_T_camera: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``world_T_body`` (4, 4) and its covariance (6, 6, right tangent) from a camera's pose
    in the body's frame (``pose.world_T_camera`` is ``body_T_camera``, its covariance as
    :class:`~coloc_fg.aruco.pose.CameraPose` has it) and the camera's room pose.

    ``body_T_camera @ exp(xi)`` inverts to ``camera_T_body @ exp(-Ad(body_T_camera) xi)``;
    the known ``world_T_camera`` on the left leaves the right tangent as it is.
    """
    if pose.world_T_camera is None or pose.covariance is None:
        raise ValueError("body_pose: the camera gave no pose")
    body_T_camera = pose.world_T_camera
    R, t = body_T_camera[:3, :3], body_T_camera[:3, 3]
    to_right = np.eye(6)  # CameraPose's translation is in the body frame: into the camera's
    to_right[3:, 3:] = R.T
    adjoint = np.zeros((6, 6))
    adjoint[:3, :3] = adjoint[3:, 3:] = R
    adjoint[3:, :3] = geo.skew(t) @ R
    jac = adjoint @ to_right
    return world_T_camera @ geo.inverse(body_T_camera), jac @ pose.covariance @ jac.T


def _information(cov: FloatArray) -> FloatArray:
    try:
        return np.linalg.inv(cov)
    except np.linalg.LinAlgError:
        return np.linalg.pinv(cov)


def fuse_poses(poses: FloatArray, covariances: FloatArray, gate: float = GATE
               ) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """One pose (4, 4), its covariance (6, 6) and which estimates it kept (K,) bool from K
    estimates of it (K, 4, 4) with their covariances (K, 6, 6) (module docstring).

    While the estimate furthest from the fused pose is beyond ``gate``, it is left out; of
    two that disagree the more certain one (smaller position variance) is kept.
    """
    poses = np.asarray(poses, float).reshape(-1, 4, 4)
    covariances = np.asarray(covariances, float).reshape(-1, 6, 6)
    if not len(poses) or len(poses) != len(covariances):
        raise ValueError(f"fuse_poses: expected one covariance per pose and at least one, got "
                         f"{len(poses)} poses and {len(covariances)} covariances")
    info = np.array([_information(c) for c in covariances])
    keep = list(range(len(poses)))
    while True:
        best = min(keep, key=lambda k: np.trace(covariances[k][3:, 3:]))
        if len(keep) == 1:
            fused, cov = poses[best], covariances[best]
            break
        start = poses[best]
        delta = geo.log(geo.inverse(start) @ poses[keep])
        H = info[keep].sum(axis=0)
        cov = _information(H)
        fused = start @ geo.exp(cov @ np.einsum("kij,kj->i", info[keep], delta))
        miss = geo.log(geo.inverse(fused) @ poses[keep])
        d2 = np.einsum("ki,kij,kj->k", miss, info[keep], miss)
        worst = int(np.argmax(d2))
        if d2[worst] <= gate:
            break
        keep = [best] if len(keep) == 2 else [k for j, k in enumerate(keep) if j != worst]
    kept = np.zeros(len(poses), bool)
    kept[keep] = True
    return fused, 0.5 * (cov + cov.T), kept
