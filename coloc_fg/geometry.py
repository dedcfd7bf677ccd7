"""SE(3) on numpy arrays, and the frame conventions at the I/O boundary.

Every function takes a single pose (4, 4) or a stack (N, 4, 4) and broadcasts like numpy.
Rotations are done with :class:`scipy.spatial.transform.Rotation`; no hand-written quaternion
algebra. Quaternions crossing this API are always ``quat_xyzw`` (scalar last, scipy's order).

Internal convention: right-handed, Z up, metres, seconds. Body frames follow ROS REP-103:
x forward, y left, z up, so the *yaw* of a pose is the heading of its x axis about +Z.

Tangent vectors of SE(3) are ordered ``(rx, ry, rz, tx, ty, tz)``, as in GTSAM.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]

# --- construction -------------------------------------------------------------------------


def make_pose(rotation: ArrayLike, translation: ArrayLike) -> FloatArray:
    """Stack rotation matrices (..., 3, 3) and translations (..., 3) into poses (..., 4, 4)."""
    rotation = np.asarray(rotation, dtype=float)
    translation = np.asarray(translation, dtype=float)
    if rotation.ndim == 2 and translation.ndim == 1:  # one pose: no broadcasting to work out
        shape: tuple[int, ...] = ()
    else:
        shape = np.broadcast_shapes(rotation.shape[:-2], translation.shape[:-1])
    poses = np.empty((*shape, 4, 4))
    poses[..., :3, :3] = rotation
    poses[..., :3, 3] = translation
    poses[..., 3, :] = (0.0, 0.0, 0.0, 1.0)
    return poses


def from_pos_quat_xyzw(position: ArrayLike, quat_xyzw: ArrayLike) -> FloatArray:
    """Poses from positions (..., 3) and quaternions (..., 4) in x, y, z, w order.

    Quaternions are normalised; a zero quaternion raises ``ValueError`` (from scipy).
    """
    quat = np.asarray(quat_xyzw, dtype=float)
    flat = quat.reshape(-1, 4)
    rot = Rotation.from_quat(flat).as_matrix().reshape(*quat.shape[:-1], 3, 3)
    return make_pose(rot, position)


def to_pos_quat_xyzw(poses: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Positions (..., 3) and unit quaternions (..., 4) x, y, z, w (w >= 0) of poses."""
    poses = np.asarray(poses, dtype=float)
    rot = poses[..., :3, :3]
    quat = Rotation.from_matrix(rot.reshape(-1, 3, 3)).as_quat(canonical=True)
    return poses[..., :3, 3].copy(), quat.reshape(*rot.shape[:-2], 4)


def rot_z(yaw: ArrayLike) -> FloatArray:
    """Rotation matrices (..., 3, 3) about +Z by ``yaw`` [rad]."""
    yaw = np.asarray(yaw, dtype=float)
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.zeros((*yaw.shape, 3, 3))
    out[..., 0, 0] = c
    out[..., 0, 1] = -s
    out[..., 1, 0] = s
    out[..., 1, 1] = c
    out[..., 2, 2] = 1.0
    return out


def euler_zyx(yaw: ArrayLike, pitch: ArrayLike, roll: ArrayLike) -> FloatArray:
    """``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (..., 3, 3) [rad]: scipy's intrinsic "ZYX" order,
    in closed form (scipy's ``from_euler`` is ~10x slower on large stacks)."""
    cy, sy = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cr, sr = np.cos(roll), np.sin(roll)
    shape = np.broadcast_shapes(np.shape(yaw), np.shape(pitch), np.shape(roll))
    out = np.empty((*shape, 3, 3))
    out[..., 0, 0] = cy * cp
    out[..., 0, 1] = cy * sp * sr - sy * cr
    out[..., 0, 2] = cy * sp * cr + sy * sr
    out[..., 1, 0] = sy * cp
    out[..., 1, 1] = sy * sp * sr + cy * cr
    out[..., 1, 2] = sy * sp * cr - cy * sr
    out[..., 2, 0] = -sp
    out[..., 2, 1] = cp * sr
    out[..., 2, 2] = cp * cr
    return out


def pose_from_xyz_yaw(xyz: ArrayLike, yaw: ArrayLike) -> FloatArray:
    """Level poses (..., 4, 4): rotation about +Z by ``yaw`` [rad], translation ``xyz`` [m]."""
    return make_pose(rot_z(yaw), xyz)


# --- group operations ---------------------------------------------------------------------


def inverse(poses: ArrayLike) -> FloatArray:
    """Inverse of rigid transforms, exact (transpose of the rotation)."""
    poses = np.asarray(poses, dtype=float)
    rot_t = np.swapaxes(poses[..., :3, :3], -1, -2)
    trans = -np.einsum("...ij,...j->...i", rot_t, poses[..., :3, 3])
    return make_pose(rot_t, trans)


def compose(*poses: ArrayLike) -> FloatArray:
    """``a_T_b @ b_T_c @ ...`` with broadcasting over leading dimensions."""
    if not poses:
        raise ValueError("compose needs at least one pose")
    out = np.asarray(poses[0], dtype=float)
    for p in poses[1:]:
        out = out @ np.asarray(p, dtype=float)
    return out


def transform_points(poses: ArrayLike, points: ArrayLike) -> FloatArray:
    """Apply ``a_T_b`` (..., 4, 4) to points in b (..., 3); returns points in a."""
    poses = np.asarray(poses, dtype=float)
    points = np.asarray(points, dtype=float)
    return np.einsum("...ij,...j->...i", poses[..., :3, :3], points) + poses[..., :3, 3]


def skew(v: ArrayLike) -> FloatArray:
    """Cross-product matrices (..., 3, 3) of vectors (..., 3): ``skew(a) @ b == a x b``."""
    v = np.asarray(v, dtype=float)
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def _left_jacobian_coeffs(theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Coefficients a, b of V = I + a [w] + b [w]^2 (series near zero)."""
    small = theta < 1e-5
    t = np.where(small, 1.0, theta)
    a = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(t)) / t**2)
    b = np.where(small, 1.0 / 6.0 - theta**2 / 120.0, (t - np.sin(t)) / t**3)
    return a, b


def exp(xi: ArrayLike) -> FloatArray:
    """SE(3) exponential of tangent vectors (..., 6) ordered (rx, ry, rz, tx, ty, tz)."""
    xi = np.asarray(xi, dtype=float)
    omega, rho = xi[..., :3], xi[..., 3:]
    flat = omega.reshape(-1, 3)
    rot = Rotation.from_rotvec(flat).as_matrix().reshape(*omega.shape[:-1], 3, 3)
    theta = np.linalg.norm(omega, axis=-1)
    a, b = _left_jacobian_coeffs(theta)
    w = skew(omega)
    v = np.eye(3) + a[..., None, None] * w + b[..., None, None] * (w @ w)
    return make_pose(rot, np.einsum("...ij,...j->...i", v, rho))


def log(poses: ArrayLike) -> FloatArray:
    """SE(3) logarithm (..., 6), ordered (rx, ry, rz, tx, ty, tz); inverse of :func:`exp`."""
    poses = np.asarray(poses, dtype=float)
    rot = poses[..., :3, :3]
    omega = Rotation.from_matrix(rot.reshape(-1, 3, 3)).as_rotvec().reshape(*rot.shape[:-2], 3)
    theta = np.linalg.norm(omega, axis=-1)
    small = theta < 1e-5
    t = np.where(small, 1.0, theta)
    # V^-1 = I - 1/2 [w] + c [w]^2, c = (1 - (t/2) cot(t/2)) / t^2 (as gtsam writes it: the
    # form t sin t / (2 (1 - cos t)) of the same ratio loses digits to 1 - cos t at small t)
    c = np.where(
        small,
        1.0 / 12.0 + theta**2 / 720.0,
        (1.0 - 0.5 * t / np.tan(0.5 * t)) / t**2,
    )
    w = skew(omega)
    v_inv = np.eye(3) - 0.5 * w + c[..., None, None] * (w @ w)
    rho = np.einsum("...ij,...j->...i", v_inv, poses[..., :3, 3])
    return np.concatenate([omega, rho], axis=-1)


def rotation_angle(rotations_or_poses: ArrayLike) -> FloatArray:
    """Angle [rad] in [0, pi] of rotation matrices (..., 3, 3) or poses (..., 4, 4)."""
    m = np.asarray(rotations_or_poses, dtype=float)[..., :3, :3]
    flat = m.reshape(-1, 3, 3)
    return Rotation.from_matrix(flat).magnitude().reshape(m.shape[:-2])


def interpolate_pairs(pose_a: ArrayLike, pose_b: ArrayLike, alpha: ArrayLike) -> FloatArray:
    """Pose between ``pose_a`` (alpha 0) and ``pose_b`` (alpha 1): linear position, SLERP rotation.

    All three broadcast; alpha outside [0, 1] extrapolates.
    """
    pose_a = np.asarray(pose_a, dtype=float)
    pose_b = np.asarray(pose_b, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    shape = np.broadcast_shapes(pose_a.shape[:-2], pose_b.shape[:-2], alpha.shape)
    ra = np.broadcast_to(pose_a[..., :3, :3], (*shape, 3, 3)).reshape(-1, 3, 3)
    rb = np.broadcast_to(pose_b[..., :3, :3], (*shape, 3, 3)).reshape(-1, 3, 3)
    al = np.broadcast_to(alpha, shape).reshape(-1)
    rel = Rotation.from_matrix(np.swapaxes(ra, -1, -2) @ rb).as_rotvec()
    rot = ra @ Rotation.from_rotvec(rel * al[:, None]).as_matrix()
    pa = pose_a[..., :3, 3]
    pb = pose_b[..., :3, 3]
    pos = pa + (pb - pa) * alpha[..., None]
    return make_pose(rot.reshape(*shape, 3, 3), np.broadcast_to(pos, (*shape, 3)))


def is_rotation(matrices: ArrayLike, atol: float = 1e-6) -> NDArray[np.bool_]:
    """Whether each (..., 3, 3) matrix is a proper rotation (orthonormal, det +1)."""
    m = np.asarray(matrices, dtype=float)
    shape = m.shape[:-2]
    flat = m.reshape(-1, 3, 3)
    ok = np.empty(len(flat), dtype=bool)
    # blocks small enough that the temporaries stay in cache: ~3x faster on 60k poses
    for start in range(0, len(flat), _ROTATION_CHECK_BLOCK):
        block = slice(start, start + _ROTATION_CHECK_BLOCK)
        ok[block] = _is_rotation_block(flat[block], atol)
    return ok.reshape(shape)


_ROTATION_CHECK_BLOCK = 8192


def _is_rotation_block(m: FloatArray, atol: float) -> NDArray[np.bool_]:
    # elementwise arithmetic on the nine entries (strided views, no copies) is far faster
    # than reductions over the small trailing axes of an (N, 3, 3) stack
    c0, c1, c2 = ((m[:, 0, j], m[:, 1, j], m[:, 2, j]) for j in range(3))

    def dot(a: tuple, b: tuple) -> FloatArray:
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]

    ok = np.abs(dot(c0, c0) - 1.0) <= atol
    ok &= np.abs(dot(c1, c1) - 1.0) <= atol
    ok &= np.abs(dot(c2, c2) - 1.0) <= atol
    ok &= np.abs(dot(c0, c1)) <= atol
    ok &= np.abs(dot(c0, c2)) <= atol
    ok &= np.abs(dot(c1, c2)) <= atol
    cross = (c1[1] * c2[2] - c1[2] * c2[1], c1[2] * c2[0] - c1[0] * c2[2],
             c1[0] * c2[1] - c1[1] * c2[0])
    ok &= np.abs(dot(c0, cross) - 1.0) <= atol
    return ok


def orthonormalize(rotations: ArrayLike) -> FloatArray:
    """Closest rotation matrices (by SVD) to nearly orthonormal matrices (..., 3, 3)."""
    m = np.asarray(rotations, dtype=float)
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    u[..., :, 2] *= d[..., None]
    return u @ vt


# --- yaw and level ------------------------------------------------------------------------


def yaw_of(rotations_or_poses: ArrayLike) -> FloatArray:
    """Yaw [rad] about +Z of the x (forward) axis, in (-pi, pi]."""
    m = np.asarray(rotations_or_poses, dtype=float)
    return np.arctan2(m[..., 1, 0], m[..., 0, 0])


def heading(pose: ArrayLike) -> float:
    """Yaw [rad] of one pose or rotation, as a float (:func:`yaw_of` for stacks)."""
    return math.atan2(pose[1][0], pose[0][0])


def wrap_angle(angle: ArrayLike) -> FloatArray:
    """Angles [rad] wrapped to [-pi, pi) (a float stays a float)."""
    return (angle + np.pi) % (2 * np.pi) - np.pi


def rotate_z(yaw: float, v: ArrayLike) -> FloatArray:
    """The 3-vector ``v`` turned about +Z by ``yaw`` [rad] (one vector; fast for scalars)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


def roll_pitch_of(rotations_or_poses: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Roll and pitch [rad] of an intrinsic Z-Y-X (yaw, pitch, roll) decomposition."""
    m = np.asarray(rotations_or_poses, dtype=float)[..., :3, :3]
    euler = Rotation.from_matrix(m.reshape(-1, 3, 3)).as_euler("ZYX")
    euler = euler.reshape(*m.shape[:-2], 3)
    return euler[..., 2], euler[..., 1]


def level(poses: ArrayLike) -> FloatArray:
    """Keep position and yaw only: the closest floor-level pose (roll = pitch = 0)."""
    poses = np.asarray(poses, dtype=float)
    return pose_from_xyz_yaw(poses[..., :3, 3], yaw_of(poses))


# --- frame conventions at the boundary ----------------------------------------------------

#: Maps Unity coordinates (x right, y up, z forward; left-handed) to internal ones
#: (x forward, y left, z up; right-handed): internal = UNITY_TO_INTERNAL @ unity.
UNITY_TO_INTERNAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: QTM with a Y-up axis setup, as the paper's Unity plug-in expects it (right-handed,
#: x right, y up, z backward): internal = QTM_YUP_TO_INTERNAL @ qtm.
QTM_YUP_TO_INTERNAL = UNITY_TO_INTERNAL @ np.diag([-1.0, 1.0, 1.0])


def _change_basis(poses: FloatArray, basis: FloatArray, scale: float = 1.0) -> FloatArray:
    """``basis`` maps the old axes to the new ones (may be a reflection)."""
    rot = basis @ poses[..., :3, :3] @ basis.T
    trans = np.einsum("ij,...j->...i", basis, poses[..., :3, 3]) * scale
    return make_pose(rot, trans)


def unity_to_internal(poses_unity: ArrayLike) -> FloatArray:
    """Unity poses (left-handed, Y up, metres) to internal ones (right-handed, Z up, metres).

    Both the parent and the child frame are converted, so a Unity camera looking along its
    +z maps to an internal pose looking along its +x.
    """
    return _change_basis(np.asarray(poses_unity, dtype=float), UNITY_TO_INTERNAL)


def internal_to_unity(poses: ArrayLike) -> FloatArray:
    """Inverse of :func:`unity_to_internal`."""
    return _change_basis(np.asarray(poses, dtype=float), UNITY_TO_INTERNAL.T)


def unity_pos_quat_to_internal(position: ArrayLike, quat_xyzw: ArrayLike) -> FloatArray:
    """Unity position [m] and quaternion (x, y, z, w, left-handed) to internal poses.

    A left-handed quaternion's matrix is the same matrix Unity uses, so the conversion is
    the basis change of that matrix.
    """
    return unity_to_internal(from_pos_quat_xyzw(position, quat_xyzw))


def internal_to_unity_pos_quat(poses: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Internal poses to Unity position [m] and quaternion ``quat_xyzw``."""
    return to_pos_quat_xyzw(internal_to_unity(poses))


def qualisys_to_internal(position_mm: ArrayLike, quat_xyzw: ArrayLike) -> FloatArray:
    """Qualisys (right-handed, Z up, millimetres) to internal poses (metres).

    QTM with its default Z-up axis setup has the same axes as the internal frame, so only
    the unit changes.
    """
    return from_pos_quat_xyzw(np.asarray(position_mm, dtype=float) / 1000.0, quat_xyzw)


def internal_to_qualisys(poses: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Internal poses to Qualisys position [mm] and ``quat_xyzw``."""
    pos, quat = to_pos_quat_xyzw(poses)
    return pos * 1000.0, quat


def qtm_plugin_to_unity(
    position_mm: ArrayLike, quat_xyzw: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """The paper's Unity plug-in mapping from QTM (Y-up axis setup, mm) to Unity (m).

    Position (x, y, z) -> (-x, y, z) / 1000 and quaternion (x, y, z, w) -> (-x, y, z, -w),
    as listed in ``shared/paper/REFERENCE.md``: a reflection of the x axis.
    """
    p = np.asarray(position_mm, dtype=float)
    q = np.asarray(quat_xyzw, dtype=float)
    sign_p = np.array([-1.0, 1.0, 1.0])
    sign_q = np.array([-1.0, 1.0, 1.0, -1.0])
    return p * sign_p / 1000.0, q * sign_q


def unity_to_qtm_plugin(
    position_unity: ArrayLike, quat_xyzw: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Inverse of :func:`qtm_plugin_to_unity`: Unity (m) back to QTM Y-up (mm)."""
    p = np.asarray(position_unity, dtype=float)
    q = np.asarray(quat_xyzw, dtype=float)
    return p * np.array([-1.0, 1.0, 1.0]) * 1000.0, q * np.array([-1.0, 1.0, 1.0, -1.0])


def qtm_yup_to_internal(position_mm: ArrayLike, quat_xyzw: ArrayLike) -> FloatArray:
    """QTM with a Y-up axis setup (mm) to internal poses (m)."""
    poses = from_pos_quat_xyzw(position_mm, quat_xyzw)
    return _change_basis(poses, QTM_YUP_TO_INTERNAL, scale=1.0 / 1000.0)


def yup_to_internal(poses: ArrayLike, scale: float = 1.0) -> FloatArray:
    """Poses in a right-handed Y-up frame (QTM's or OptiTrack's Y-up setup: x right, y up,
    z towards the viewer) to internal Z-up ones: a cyclic permutation of the axes."""
    return _change_basis(np.asarray(poses, dtype=float), QTM_YUP_TO_INTERNAL, scale)


#: right-handed frames by their up axis: the proper rotation that turns that axis onto +Y
UP_AXES = {"y": np.eye(3), "-y": np.diag([1.0, -1.0, -1.0]), "z": QTM_YUP_TO_INTERNAL.T}


def up_axis_to_internal(poses: ArrayLike, up: str) -> FloatArray:
    """Poses in a right-handed frame whose up axis is ``up`` (a key of :data:`UP_AXES`) to
    internal Z-up ones (both frames turned alike, so each body keeps its own axes)."""
    flip = UP_AXES[up]
    p = np.asarray(poses, dtype=float)
    turned = make_pose(flip @ p[:, :3, :3] @ flip.T, p[:, :3, 3] @ flip.T)
    return yup_to_internal(turned)
