"""Calibrating by method name: one recording (:func:`calibrate`) or several users' at once in
one factor graph (:func:`calibrate_users`)."""

from __future__ import annotations

import numpy as np

from ..trajectory import Trajectory
from .graph import calibrate_users as calibrate_users_graph
from .hand_eye import calibrate_pairs
from .inputs import check_inputs, check_pairs, check_residual
from .pairing import estimate_clock_offset, pair_poses
from .result import CalibrationMethod, CalibrationResult


def calibrate(
    track_T_eye: Trajectory,
    world_T_body: Trajectory,
    method: CalibrationMethod | str = CalibrationMethod.PAPER,
    clock_offset_s: float | None = None,
    tracked: np.ndarray | None = None,
    **options: float | str | int,
) -> CalibrationResult:
    """Calibrate from a headset recording and the reference body's trajectory (capture
    stamps).

    ``clock_offset_s`` (reference clock minus headset clock) is estimated when None: by
    cross-correlation for the pair methods, by the graph itself for ``graph``. ``tracked``
    (the headset's flags, per frame) is judged with the other inputs
    (:mod:`~coloc_fg.calibration.inputs`). Options go to
    :func:`~coloc_fg.calibration.hand_eye.calibrate_pairs`.
    """
    if method == CalibrationMethod.GRAPH:
        return calibrate_users([(track_T_eye, world_T_body)], clock_offset_s,
                               tracked=[tracked])[0]
    check_inputs(track_T_eye, world_T_body, tracked)
    if clock_offset_s is None:
        clock_offset_s = estimate_clock_offset(track_T_eye, world_T_body)
    _, a, b = pair_poses(track_T_eye, world_T_body, clock_offset_s)
    check_pairs(len(a), len(world_T_body), world_T_body.name)
    x, z = calibrate_pairs(a, b, method, **options)  # type: ignore[arg-type]
    resid = np.linalg.norm((a @ x)[:, :3, 3] - (z @ b)[:, :3, 3], axis=1)
    result = CalibrationResult(CalibrationMethod(method), x, z, float(clock_offset_s), len(a),
                               float(np.sqrt(np.mean(resid**2))))
    check_residual(result.residual_rmse_m, str(method))
    return result


def calibrate_users(recordings: list[tuple[Trajectory, Trajectory]],
                    clock_offset_s: float | None = None, shared_clock_offset: bool = False,
                    tracked: list[np.ndarray | None] | None = None
                    ) -> list[CalibrationResult]:
    """The ``graph`` calibration of N users' recordings ``(track_T_eye, world_T_body)`` in
    one factor graph; with ``shared_clock_offset`` one clock offset for all (their headsets
    on one clock), see :func:`coloc_fg.calibration.graph.calibrate_users`. Each user's inputs
    are judged first (``tracked``: their headsets' flags, if known)."""
    for (headset, reference), flags in zip(recordings, tracked or [None] * len(recordings),
                                           strict=True):
        check_inputs(headset, reference, flags)
    results = calibrate_users_graph(recordings, clock_offset_s,
                                    shared_clock_offset=shared_clock_offset)
    out = []
    for (_, reference), r in zip(recordings, results, strict=True):
        check_pairs(r.pairs, len(reference), reference.name)
        check_residual(r.residual_rmse_m, "graph")
        out.append(CalibrationResult(CalibrationMethod.GRAPH, r.body_T_eye,
                                     r.world_T_track.poses[-1], r.clock_offset_s, r.pairs,
                                     r.residual_rmse_m))
    return out
