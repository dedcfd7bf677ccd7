"""Extrinsic calibration: the fixed offset ``body_T_eye`` between the mocap rigid body and the
headset's eye centre, the clock offset between mocap and headset, and the room alignment.

The data are pairs, at the same instant, of the mocap body's world pose ``A_i = world_T_body``
and the headset's own eye pose ``B_i = track_T_eye``. They satisfy

    world_T_body(t) @ body_T_eye = world_T_track @ track_T_eye(t)        (AX = ZB)

with two unknown constants: ``X = body_T_eye`` and ``Z = world_T_track``. Methods:

``paper``
    The paper's: align the two position trajectories by a similarity transform (Umeyama 1991)
    for an initial ``Z``, average the implied offsets for an initial ``X``, then refine both
    by least squares over all pairs of the Frobenius distance ``|| A_i X - Z B_i ||`` (the
    rotation part weighted by ``rotation_weight_m``), with a robust loss against marker swaps.
``shah``, ``li``
    OpenCV's ``calibrateRobotWorldHandEye`` (AX = ZB in closed form).
``tsai``, ``park``, ``horaud``, ``andreff``, ``daniilidis``
    OpenCV's ``calibrateHandEye`` (AX = XB on relative motions); ``Z`` is then averaged.
``graph``
    The factor graph of :mod:`coloc_fg.backends.gtsam_batch`: ``X`` with a drifting chain for
    ``Z`` (the others assume it constant), robust losses, relocalisations as new segments, and
    the clock offset refined jointly.

The OpenCV methods use ``max_poses`` pairs spread evenly over the recording (they take every
pair they are given as an exact constraint and slow down with many).

The clock offset (mocap clock minus headset clock) is estimated first, by cross-correlating
the two motions (:func:`coloc_fg.metrics.estimate_latency` on capture stamps), unless given.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import geometry as geo
from .errors import AssociationError, ConfigError
from .metrics import estimate_latency, umeyama
from .trajectory import Trajectory

FloatArray = geo.FloatArray

OPENCV_ROBOT_WORLD = ("shah", "li")
OPENCV_HAND_EYE = ("tsai", "park", "horaud", "andreff", "daniilidis")
CALIBRATION_METHODS = ("paper", *OPENCV_ROBOT_WORLD, *OPENCV_HAND_EYE, "graph")


@dataclass(frozen=True)
class CalibrationResult:
    """What a calibration found. Transforms (4, 4); offset [s] = mocap clock - headset clock."""

    method: str
    body_T_eye: FloatArray
    world_T_track: FloatArray
    clock_offset_s: float
    pairs: int
    residual_rmse_m: float  #: position RMS of ``A_i X - Z B_i`` over all pairs [m]

    def errors(self, body_T_eye_true: FloatArray) -> tuple[float, float]:
        """Translation [m] and rotation [deg] error of ``body_T_eye`` against a truth."""
        return offset_error(self.body_T_eye, body_T_eye_true)


def offset_error(estimate: FloatArray, truth: FloatArray) -> tuple[float, float]:
    """Translation [m] and rotation [deg] of ``inv(truth) @ estimate``."""
    d = geo.inverse(truth) @ estimate
    return float(np.linalg.norm(d[:3, 3])), float(np.degrees(geo.rotation_angle(d)))


def _chordal_mean(rotations: FloatArray) -> FloatArray:
    return geo.orthonormalize(np.sum(rotations, axis=0))


def _mean_pose(poses: FloatArray) -> FloatArray:
    return geo.make_pose(_chordal_mean(poses[:, :3, :3]), poses[:, :3, 3].mean(axis=0))


def pair_poses(
    track_T_eye: Trajectory, world_T_body: Trajectory, clock_offset_s: float = 0.0,
    max_gap_s: float = 0.1,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Pairs (A_i, B_i) at the mocap samples' instants on the headset clock.

    The headset is interpolated at ``capture stamp - clock_offset_s``; mocap samples outside
    the headset's span, or inside a gap of it longer than ``max_gap_s``, are dropped.
    Returns (stamps on the headset clock, A (N, 4, 4), B (N, 4, 4)).
    """
    src = track_T_eye.deduplicated()
    t = world_T_body.stamps - clock_offset_s
    inside = (t >= src.stamps[0]) & (t <= src.stamps[-1])
    idx = np.clip(np.searchsorted(src.stamps, t, side="right"), 1, len(src) - 1)
    inside &= (src.stamps[idx] - src.stamps[idx - 1]) <= max_gap_s
    if inside.sum() < 3:
        raise AssociationError(
            f"only {int(inside.sum())} mocap samples of {world_T_body.name} fall inside the "
            f"headset recording {track_T_eye.name} (clock offset {clock_offset_s} s)"
        )
    b = src.interpolate(t[inside]).poses
    return t[inside], world_T_body.poses[inside], b


def estimate_clock_offset(track_T_eye: Trajectory, world_T_body: Trajectory,
                          max_offset_s: float = 0.5, max_span_s: float | None = None) -> float:
    """Mocap clock minus headset clock [s], by cross-correlating the two motions.

    With ``max_span_s``, a longer recording is cut to the window of that length in which the
    headset turns most (the signal is its angular velocity), which costs a fraction of the
    whole and is as good for a constant offset.
    """
    if max_span_s is not None and track_T_eye.duration > max_span_s:
        stamps = track_T_eye.stamps
        turned = np.r_[0.0, np.cumsum(geo.rotation_angle(
            np.swapaxes(track_T_eye.rotations[:-1], 1, 2) @ track_T_eye.rotations[1:]))]
        end = np.searchsorted(stamps, stamps + max_span_s, side="right") - 1
        start = int(np.argmax(turned[end] - turned))
        t0, t1 = stamps[start], stamps[end[start]]
        track_T_eye = track_T_eye[(stamps >= t0) & (stamps <= t1)]
        mocap = world_T_body.stamps
        world_T_body = world_T_body[(mocap >= t0 - max_offset_s) & (mocap <= t1 + max_offset_s)]
    return estimate_latency(track_T_eye, world_T_body, max_lag_s=max_offset_s).latency_s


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
    method: str = "paper",
    rotation_weight_m: float = 0.1,
    loss: str = "huber",
    f_scale_m: float = 0.005,
    max_poses: int = 300,
) -> tuple[FloatArray, FloatArray]:
    """``(body_T_eye, world_T_track)`` from pairs ``A_i = world_T_body``, ``B_i = track_T_eye``.

    ``loss`` is scipy's least-squares loss for the paper's refinement (``linear`` for plain
    least squares, ``huber``, ``soft_l1``, ``cauchy``), ``f_scale_m`` where it turns robust.
    """
    if method not in CALIBRATION_METHODS or method == "graph":
        raise ConfigError(f"unknown pair calibration method {method!r}; known: "
                          f"{', '.join(CALIBRATION_METHODS[:-1])} (graph needs trajectories: "
                          "use calibrate)")
    if method == "paper":
        rot, trans, _ = umeyama(b[:, :3, 3], a[:, :3, 3], with_scale=True)
        z0 = geo.make_pose(rot, trans)
        x0 = _mean_pose(geo.inverse(a) @ z0 @ b)
        return _refine(a, b, x0, z0, rotation_weight_m, loss, f_scale_m)

    import cv2

    sel = _even_subset(len(a), max_poses)
    a_s, b_s = a[sel], b[sel]
    if method in OPENCV_ROBOT_WORLD:
        eye_T_track = geo.inverse(b_s)
        body_T_world = geo.inverse(a_s)
        flag = {"shah": cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH,
                "li": cv2.CALIB_ROBOT_WORLD_HAND_EYE_LI}[method]
        r_b2w, t_b2w, r_g2c, t_g2c = cv2.calibrateRobotWorldHandEye(
            list(eye_T_track[:, :3, :3]), list(eye_T_track[:, :3, 3, None]),
            list(body_T_world[:, :3, :3]), list(body_T_world[:, :3, 3, None]), method=flag)
        x = geo.inverse(geo.make_pose(geo.orthonormalize(r_g2c), np.ravel(t_g2c)))
        z = geo.inverse(geo.make_pose(geo.orthonormalize(r_b2w), np.ravel(t_b2w)))
        return x, z
    flag = {"tsai": cv2.CALIB_HAND_EYE_TSAI, "park": cv2.CALIB_HAND_EYE_PARK,
            "horaud": cv2.CALIB_HAND_EYE_HORAUD, "andreff": cv2.CALIB_HAND_EYE_ANDREFF,
            "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS}[method]
    eye_T_track = geo.inverse(b_s)
    r, t = cv2.calibrateHandEye(list(a_s[:, :3, :3]), list(a_s[:, :3, 3]),
                                list(eye_T_track[:, :3, :3]), list(eye_T_track[:, :3, 3]),
                                method=flag)
    x = geo.make_pose(geo.orthonormalize(r), np.ravel(t))
    z = _mean_pose(a @ x @ geo.inverse(b))
    return x, z


def calibrate(
    track_T_eye: Trajectory,
    world_T_body: Trajectory,
    method: str = "paper",
    clock_offset_s: float | None = None,
    **options: float | str | int,
) -> CalibrationResult:
    """Calibrate from a headset recording and the mocap body's trajectory (capture stamps).

    ``clock_offset_s`` (mocap clock minus headset clock) is estimated when None. Options go
    to :func:`calibrate_pairs`.
    """
    if method == "graph":
        return calibrate_users([(track_T_eye, world_T_body)], clock_offset_s)[0]
    if clock_offset_s is None:
        clock_offset_s = estimate_clock_offset(track_T_eye, world_T_body)
    _, a, b = pair_poses(track_T_eye, world_T_body, clock_offset_s)
    x, z = calibrate_pairs(a, b, method, **options)  # type: ignore[arg-type]
    resid = np.linalg.norm((a @ x)[:, :3, 3] - (z @ b)[:, :3, 3], axis=1)
    return CalibrationResult(method, x, z, float(clock_offset_s), len(a),
                             float(np.sqrt(np.mean(resid**2))))


def calibrate_users(recordings: list[tuple[Trajectory, Trajectory]],
                    clock_offset_s: float | None = None, shared_clock_offset: bool = False
                    ) -> list[CalibrationResult]:
    """The ``graph`` calibration of N users' recordings ``(track_T_eye, world_T_body)`` in
    one factor graph; with ``shared_clock_offset`` one clock offset for all (their headsets
    on one clock), see :func:`coloc_fg.backends.gtsam_batch.calibrate_users`."""
    from .backends import gtsam_batch

    results = gtsam_batch.calibrate_users(recordings, clock_offset_s,
                                          shared_clock_offset=shared_clock_offset)
    return [CalibrationResult("graph", r.body_T_eye, r.world_T_track.poses[-1],
                              r.clock_offset_s, r.pairs, r.residual_rmse_m) for r in results]


def save_calibration(path, result: CalibrationResult, extra: dict | None = None) -> None:
    """Write a calibration as YAML: ``body_T_eye`` and ``world_T_track`` as 4x4 row lists
    (and as position + ``quat_xyzw``), the clock offset [s], the method and its residual."""
    import yaml

    def pose(m: FloatArray) -> dict:
        pos, quat = geo.to_pos_quat_xyzw(m)
        return {"matrix": np.asarray(m).tolist(), "position_m": pos.tolist(),
                "quat_xyzw": quat.tolist()}

    data = {"method": result.method, "body_T_eye": pose(result.body_T_eye),
            "world_T_track": pose(result.world_T_track),
            "clock_offset_s": float(result.clock_offset_s), "pairs": int(result.pairs),
            "residual_rmse_m": float(result.residual_rmse_m), **(extra or {})}
    from pathlib import Path

    Path(path).write_text(yaml.safe_dump(data, sort_keys=False))


def load_calibration(path) -> CalibrationResult:
    """Read what :func:`save_calibration` wrote; errors name the file and the key."""
    from pathlib import Path

    import yaml

    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such file") from None
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"{p}: not a readable calibration ({exc})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: expected a mapping (a file written by coloc-fg calibrate)")

    def matrix(key: str) -> FloatArray:
        try:
            m = np.array(data[key]["matrix"], dtype=float)
        except (KeyError, TypeError, ValueError):
            raise ConfigError(f"{p}: {key}.matrix: expected a 4x4 list of numbers") from None
        if m.shape != (4, 4) or not geo.is_rotation(m[:3, :3], atol=1e-6):
            raise ConfigError(f"{p}: {key}.matrix: expected a rigid 4x4 transform")
        return m

    body_T_eye, world_T_track = matrix("body_T_eye"), matrix("world_T_track")
    try:
        offset = float(data["clock_offset_s"])
    except (KeyError, TypeError, ValueError):
        raise ConfigError(f"{p}: clock_offset_s: expected a number of seconds") from None
    return CalibrationResult(str(data.get("method", "?")), body_T_eye, world_T_track, offset,
                             int(data.get("pairs", 0)),
                             float(data.get("residual_rmse_m", float("nan"))))
