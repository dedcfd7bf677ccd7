"""XR-origin alignment: where to put the headset's tracking space so its camera sits on the eye.

Unity renders the camera at ``world_T_origin @ origin_T_camera``, with ``origin_T_camera`` the
headset's own tracking. Given the eye pose the mocap implies, ``world_T_eye = world_T_body @
body_T_eye``, the paper solves for the origin:

    world_T_origin = world_T_eye @ inv(origin_T_camera)

That full 6-DoF solution inherits the head's pitch and roll at that instant and tilts the whole
tracking space, so users walk "into the floor". The paper's fix, :func:`align_origin` with
``level=True`` (the default), keeps only position and yaw: the origin is turned about the
vertical by the yaw between the camera's and the eye's horizontal forward vectors, then
shifted so the camera lands exactly on the eye position.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import geometry as geo

FloatArray = geo.FloatArray


def align_origin(world_T_eye: ArrayLike, origin_T_camera: ArrayLike, level: bool = True
                 ) -> FloatArray:
    """The XR origin ``world_T_origin`` (4, 4) (or a stack) putting the camera on the eye.

    ``level=True``: rotation about +Z only (floor stays level), camera position exactly on
    the eye position; ``level=False``: the full 6-DoF solution (tilts the tracking space).
    """
    world_T_eye = np.asarray(world_T_eye, dtype=float)
    origin_T_camera = np.asarray(origin_T_camera, dtype=float)
    if not level:
        return world_T_eye @ geo.inverse(origin_T_camera)
    d_yaw = geo.yaw_of(world_T_eye) - geo.yaw_of(origin_T_camera)
    rot = geo.rot_z(d_yaw)
    trans = world_T_eye[..., :3, 3] - np.einsum("...ij,...j->...i", rot,
                                                origin_T_camera[..., :3, 3])
    return geo.make_pose(rot, trans)


def eye_from_body(world_T_body: ArrayLike, body_T_eye: ArrayLike) -> FloatArray:
    """``world_T_eye = world_T_body @ body_T_eye``."""
    return np.asarray(world_T_body, dtype=float) @ np.asarray(body_T_eye, dtype=float)


def tilt_deg(world_T_origin: ArrayLike) -> FloatArray:
    """How far [deg] an origin tilts the tracking space away from level."""
    origin = np.asarray(world_T_origin, dtype=float)
    z_axis = origin[..., :3, 2]
    return np.degrees(np.arccos(np.clip(z_axis[..., 2], -1.0, 1.0)))
