"""``body_T_eye`` and ``world_T_track`` from pose pairs (AX = ZB): the paper's method and
OpenCV's hand-eye calibrations. All assume the room alignment ``Z`` constant over the
recording (the factor graph, :mod:`coloc_fg.calibration.graph`, lets it drift).

``paper``
    Align the two position trajectories by a similarity transform (Umeyama 1991) for an
    initial ``Z``, average the implied offsets for an initial ``X``, then refine both by least
    squares over all pairs of the Frobenius distance ``|| A_i X - Z B_i ||`` (the rotation part
    weighted by ``rotation_weight_m``), with a robust loss against marker swaps.
``shah``, ``li``
    OpenCV's ``calibrateRobotWorldHandEye`` (AX = ZB in closed form).
``tsai``, ``park``, ``horaud``, ``andreff``, ``daniilidis``
    OpenCV's ``calibrateHandEye`` (AX = XB on relative motions); ``Z`` is then averaged.

The OpenCV methods use ``max_poses`` pairs spread evenly over the recording (they take every
pair they are given as an exact constraint and slow down with many).
"""

from __future__ import annotations

import numpy as np
from threadpoolctl import threadpool_limits

from .. import geometry as geo
from ..alignment import umeyama
from ..errors import ConfigError
from .result import CalibrationMethod

FloatArray = geo.FloatArray

OPENCV_ROBOT_WORLD = (CalibrationMethod.SHAH, CalibrationMethod.LI)
OPENCV_HAND_EYE = (CalibrationMethod.TSAI, CalibrationMethod.PARK, CalibrationMethod.HORAUD,
                   CalibrationMethod.ANDREFF, CalibrationMethod.DANIILIDIS)


def _chordal_mean(rotations: FloatArray) -> FloatArray:
    return geo.orthonormalize(np.sum(rotations, axis=0))


def _mean_pose(poses: FloatArray) -> FloatArray:
    return geo.make_pose(_chordal_mean(poses[:, :3, :3]), poses[:, :3, 3].mean(axis=0))


def _refine(a: FloatArray, b: FloatArray, x0: FloatArray, z0: FloatArray,
            rotation_weight_m: float, loss: str, f_scale_m: float
            ) -> tuple[FloatArray, FloatArray]:
    from scipy.optimize import least_squares

    def residuals(params: FloatArray) -> FloatArray:
        x = x0 @ geo.exp(params[:6])
        z = geo.exp(params[6:]) @ z0
        lhs = a @ x
        rhs = z @ b
        r_pos = lhs[:, :3, 3] - rhs[:, :3, 3]
        r_rot = (lhs[:, :3, :3] - rhs[:, :3, :3]).reshape(len(a), 9) * rotation_weight_m
        return np.concatenate([r_pos, r_rot], axis=1).ravel()

    sol = least_squares(residuals, np.zeros(12), loss=loss, f_scale=f_scale_m, x_scale=1.0,
                        method="trf")
    return x0 @ geo.exp(sol.x[:6]), geo.exp(sol.x[6:]) @ z0


def _even_subset(n: int, k: int) -> np.ndarray:
    return np.unique(np.linspace(0, n - 1, min(n, k)).round().astype(int))


def calibrate_pairs(
    a: FloatArray,
    b: FloatArray,
    method: CalibrationMethod | str = CalibrationMethod.PAPER,
    rotation_weight_m: float = 0.1,
    loss: str = "huber",
    f_scale_m: float = 0.005,
    max_poses: int = 300,
) -> tuple[FloatArray, FloatArray]:
    """``(body_T_eye, world_T_track)`` from pairs ``A_i = world_T_body``, ``B_i = track_T_eye``.

    ``loss`` is scipy's least-squares loss for the paper's refinement (``linear`` for plain
    least squares, ``huber``, ``soft_l1``, ``cauchy``), ``f_scale_m`` where it turns robust.
    """
    pair_methods = [m.value for m in CalibrationMethod if m.uses_pairs]
    if method not in pair_methods:
        raise ConfigError(f"unknown pair calibration method {method!r}; known: "
                          f"{', '.join(pair_methods)} (graph needs trajectories: use calibrate)")
    method = CalibrationMethod(method)
    if method == CalibrationMethod.PAPER:
        rot, trans, _ = umeyama(b[:, :3, 3], a[:, :3, 3], with_scale=True)
        z0 = geo.make_pose(rot, trans)
        x0 = _mean_pose(geo.inverse(a) @ z0 @ b)
        return _refine(a, b, x0, z0, rotation_weight_m, loss, f_scale_m)

    import cv2

    # one thread (OpenCV's pool, and the OpenBLAS it brings along): the same numbers in any
    # process on any machine (see coloc_fg.experiment.cell.run_cell)
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        with threadpool_limits(limits=1, user_api="blas"):
            return _opencv(cv2, a, b, method, max_poses)
    finally:
        cv2.setNumThreads(threads)


def _opencv(cv2, a: FloatArray, b: FloatArray, method: CalibrationMethod, max_poses: int
            ) -> tuple[FloatArray, FloatArray]:
    sel = _even_subset(len(a), max_poses)
    a_s, b_s = a[sel], b[sel]
    if method in OPENCV_ROBOT_WORLD:
        eye_T_track = geo.inverse(b_s)
        body_T_world = geo.inverse(a_s)
        flag = {CalibrationMethod.SHAH: cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH,
                CalibrationMethod.LI: cv2.CALIB_ROBOT_WORLD_HAND_EYE_LI}[method]
        r_b2w, t_b2w, r_g2c, t_g2c = cv2.calibrateRobotWorldHandEye(
            list(eye_T_track[:, :3, :3]), list(eye_T_track[:, :3, 3, None]),
            list(body_T_world[:, :3, :3]), list(body_T_world[:, :3, 3, None]), method=flag)
        x = geo.inverse(geo.make_pose(geo.orthonormalize(r_g2c), np.ravel(t_g2c)))
        z = geo.inverse(geo.make_pose(geo.orthonormalize(r_b2w), np.ravel(t_b2w)))
        return x, z
    flag = {CalibrationMethod.TSAI: cv2.CALIB_HAND_EYE_TSAI,
            CalibrationMethod.PARK: cv2.CALIB_HAND_EYE_PARK,
            CalibrationMethod.HORAUD: cv2.CALIB_HAND_EYE_HORAUD,
            CalibrationMethod.ANDREFF: cv2.CALIB_HAND_EYE_ANDREFF,
            CalibrationMethod.DANIILIDIS: cv2.CALIB_HAND_EYE_DANIILIDIS}[method]
    eye_T_track = geo.inverse(b_s)
    r, t = cv2.calibrateHandEye(list(a_s[:, :3, :3]), list(a_s[:, :3, 3]),
                                list(eye_T_track[:, :3, :3]), list(eye_T_track[:, :3, 3]),
                                method=flag)
    x = geo.make_pose(geo.orthonormalize(r), np.ravel(t))
    z = _mean_pose(a @ x @ geo.inverse(b))
    return x, z
