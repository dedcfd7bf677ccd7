"""Aligning frames: the XR origin onto the reference, and one trajectory onto another.

**The XR origin.** Unity renders the camera at ``world_T_track @ track_T_eye``: the XR Origin's
world pose (the paper's ``T_XRO``, here ``world_T_track``: where the headset's tracking frame
is put in the room) times the headset's own tracking (``T_Cam``, here ``track_T_eye``). Given
the eye pose the reference implies, ``world_T_eye = world_T_body @ body_T_eye``, the paper
solves for the origin:

    world_T_track = world_T_eye @ inv(track_T_eye)

That full 6-DoF solution inherits the head's pitch and roll at that instant and tilts the whole
tracking space, so users walk "into the floor". The paper's fix, :func:`align_origin` with
``level=True`` (the default), keeps only position and yaw: the origin is turned about the
vertical by the yaw between the camera's and the eye's horizontal forward vectors, then
shifted so the camera lands exactly on the eye position.

**Trajectories** (:class:`AlignMode`, for ATE; ``est`` is moved onto ``ref``):

``none``    no alignment: the error of the trajectories as given (the co-location error).
``se3``     rigid Umeyama alignment of the positions (evo ``--align``).
``sim3``    Umeyama with scale (evo ``--align --correct_scale``).
``posyaw``  position + yaw only, roll and pitch kept: the paper's level-floor alignment.
``origin``  the first matched pose of ``est`` is put on the first of ``ref`` (evo
            ``--align_origin``).
"""

from __future__ import annotations

import enum

import numpy as np
from numpy.typing import ArrayLike

from . import geometry as geo
from .errors import AssociationError
from .trajectory import Trajectory

FloatArray = geo.FloatArray


class AlignMode(enum.StrEnum):
    """How one trajectory is fitted onto another before an error is taken (see above)."""

    NONE = "none"
    SE3 = "se3"
    SIM3 = "sim3"
    POSYAW = "posyaw"
    ORIGIN = "origin"


def align_origin(world_T_eye: ArrayLike, track_T_eye: ArrayLike, level: bool = True
                 ) -> FloatArray:
    """The XR origin ``world_T_track`` (4, 4) (or a stack) that puts the headset's eye (its
    camera) on ``world_T_eye``.

    ``level=True``: rotation about +Z only (floor stays level), camera position exactly on
    the eye position; ``level=False``: the full 6-DoF solution (tilts the tracking space).
    """
    world_T_eye = np.asarray(world_T_eye, dtype=float)
    track_T_eye = np.asarray(track_T_eye, dtype=float)
    if not level:
        return world_T_eye @ geo.inverse(track_T_eye)
    d_yaw = geo.yaw_of(world_T_eye) - geo.yaw_of(track_T_eye)
    rot = geo.rot_z(d_yaw)
    trans = world_T_eye[..., :3, 3] - np.einsum("...ij,...j->...i", rot,
                                                track_T_eye[..., :3, 3])
    return geo.make_pose(rot, trans)


def tilt_deg(world_T_track: ArrayLike) -> FloatArray:
    """How far [deg] an XR origin tilts the tracking space away from level."""
    origin = np.asarray(world_T_track, dtype=float)
    z_axis = origin[..., :3, 2]
    return np.degrees(np.arccos(np.clip(z_axis[..., 2], -1.0, 1.0)))


def umeyama(
    src: FloatArray, dst: FloatArray, with_scale: bool = False
) -> tuple[FloatArray, FloatArray, float]:
    """Least-squares ``dst ~ s R src + t`` for point sets (N, 3) (Umeyama 1991)."""
    if len(src) < 3:
        raise AssociationError(f"alignment needs at least 3 matched positions, got {len(src)}")
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    xs, xd = src - mu_s, dst - mu_d
    cov = xd.T @ xs / len(src)
    u, d, vt = np.linalg.svd(cov)
    s_mat = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s_mat[2, 2] = -1.0
    rot = u @ s_mat @ vt
    scale = float(np.trace(np.diag(d) @ s_mat) / np.mean(np.sum(xs**2, axis=1))) \
        if with_scale else 1.0
    trans = mu_d - scale * rot @ mu_s
    return rot, trans, scale


def posyaw_alignment(src: FloatArray, dst: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Least-squares ``dst ~ Rz(yaw) src + t``: rotation about +Z only (closed form)."""
    if len(src) < 2:
        raise AssociationError(f"alignment needs at least 2 matched positions, got {len(src)}")
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - mu_s, dst - mu_d
    yaw = np.arctan2(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]),
                     np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]))
    rot = geo.rot_z(yaw)
    return rot, mu_d - rot @ mu_s


def alignment_transform(ref: Trajectory, est: Trajectory, align: AlignMode
                        ) -> tuple[FloatArray, float]:
    """The (4, 4) transform and scale that move matched ``est`` onto ``ref``."""
    align = AlignMode(align)
    if align == "none":
        return np.eye(4), 1.0
    if align in ("se3", "sim3"):
        rot, trans, scale = umeyama(est.positions, ref.positions, with_scale=align == "sim3")
        return geo.make_pose(rot, trans), scale
    if align == "posyaw":
        rot, trans = posyaw_alignment(est.positions, ref.positions)
        return geo.make_pose(rot, trans), 1.0
    return ref.poses[0] @ geo.inverse(est.poses[0]), 1.0  # origin


def apply_alignment(traj: Trajectory, transform: FloatArray, scale: float = 1.0) -> Trajectory:
    """``transform`` applied to every pose, positions scaled by ``scale`` first (Sim(3))."""
    poses = np.array(traj.poses)
    poses[:, :3, 3] *= scale
    return traj.replace(poses=transform @ poses)
