"""Calibrating by method name: one recording (:func:`calibrate`) or several users' at once in
one factor graph (:func:`calibrate_users`)."""

from __future__ import annotations

import numpy as np

from ..clock import ClockModel, as_clock
from ..trajectory import Trajectory
from .graph import BatchParams, BatchResult
from .graph import calibrate_users as calibrate_users_graph
from .hand_eye import calibrate_pairs
from .inputs import check_inputs, check_pairs, check_residual
from .noise import NoiseFit, fit_noise, noise_summary, params_from_summary
from .pairing import estimate_clock_offset, pair_poses
from .result import CalibrationMethod, CalibrationResult

NOISE_SOURCES = ("data", "model")  #: where the graph's noise comes from


def calibrate(
    track_T_eye: Trajectory,
    world_T_body: Trajectory,
    method: CalibrationMethod | str = CalibrationMethod.PAPER,
    clock_offset_s: ClockModel | float | None = None,
    tracked: np.ndarray | None = None,
    noise: str = "model",
    **options: float | str | int,
) -> CalibrationResult:
    """Calibrate from a headset recording and the reference body's trajectory (capture
    stamps).

    ``clock_offset_s`` (reference clock minus headset clock: a constant [s] or a
    :class:`~coloc_fg.clock.ClockModel`) is estimated when None: by
    cross-correlation for the pair methods, by the graph itself for ``graph``. ``tracked``
    (the headset's flags, per frame) is judged with the other inputs
    (:mod:`~coloc_fg.calibration.inputs`). ``noise`` (the graph's): ``model`` weighs by
    :class:`~coloc_fg.calibration.graph.BatchParams`' constants, ``data`` by the noise this
    recording fits best (:mod:`~coloc_fg.calibration.noise`). Options go to
    :func:`~coloc_fg.calibration.hand_eye.calibrate_pairs`.
    """
    if method == CalibrationMethod.GRAPH_CORNERS:
        raise ValueError("graph_corners calibrates from the corners a headset camera saw, not "
                         "from poses: coloc_fg.aruco.corner_calibration.calibrate_on_corners "
                         "(an experiment with reference: aruco, aruco.setup: headset_camera)")
    if method == CalibrationMethod.GRAPH:
        return calibrate_users([(track_T_eye, world_T_body)], clock_offset_s,
                               tracked=[tracked], noise=noise)[0]
    check_inputs(track_T_eye, world_T_body, tracked)
    clock = as_clock(estimate_clock_offset(track_T_eye, world_T_body)
                     if clock_offset_s is None else clock_offset_s)
    _, a, b = pair_poses(track_T_eye, world_T_body, clock)
    check_pairs(len(a), len(world_T_body), world_T_body.name)
    x, z = calibrate_pairs(a, b, method, **options)  # type: ignore[arg-type]
    resid = np.linalg.norm((a @ x)[:, :3, 3] - (z @ b)[:, :3, 3], axis=1)
    result = CalibrationResult(CalibrationMethod(method), x, z, clock.offset_s, len(a),
                               float(np.sqrt(np.mean(resid**2))), clock.drift_ppm,
                               clock.epoch_s)
    check_residual(result.residual_rmse_m, str(method))
    return result


def calibrate_users(recordings: list[tuple[Trajectory, Trajectory]],
                    clock_offset_s: ClockModel | float | None = None,
                    shared_clock_offset: bool = False,
                    tracked: list[np.ndarray | None] | None = None, noise: str = "model",
                    body_T_eye: list[np.ndarray] | None = None,
                    params: BatchParams | None = None, start_drift_ppm: float = 0.0
                    ) -> list[CalibrationResult]:
    """The ``graph`` calibration of N users' recordings ``(track_T_eye, world_T_body)`` in
    one factor graph; with ``shared_clock_offset`` one clock for all (their headsets on one
    clock), see :func:`coloc_fg.calibration.graph.calibrate_users`. Each user's inputs are
    judged first (``tracked``: their headsets' flags, if known). With ``noise="data"`` the
    graph is solved with ``params``' noise, its noise fitted at that solution, and solved
    again with it. ``body_T_eye`` (per user) holds known calibrations: only the clocks and
    the alignments are estimated (as ``coloc-fg eval`` does on another run), the clocks'
    drift searched from ``start_drift_ppm`` (a result's ``clock_drift_sigma_ppm`` is None
    where the recording does not resolve it, and the drift is the starting one)."""
    if noise not in NOISE_SOURCES:
        raise ValueError(f"noise must be one of {', '.join(NOISE_SOURCES)}, got {noise!r}")
    for (headset, reference), flags in zip(recordings, tracked or [None] * len(recordings),
                                           strict=True):
        check_inputs(headset, reference, flags)
    params = params or BatchParams()

    def solve(p: BatchParams) -> list[BatchResult]:
        return calibrate_users_graph(recordings, clock_offset_s,
                                     shared_clock_offset=shared_clock_offset, params=p,
                                     body_T_eye=body_T_eye, start_drift_ppm=start_drift_ppm)

    results = solve(params)
    fit: NoiseFit | None = None
    if noise == "data":
        fit = fit_noise(recordings, [r.clock for r in results],
                        [r.body_T_eye for r in results], params)
        results = solve(fit.params)
    summary = noise_summary(fit.params if fit is not None else params)
    out = []
    for (_, reference), r in zip(recordings, results, strict=True):
        check_pairs(r.pairs, len(reference), reference.name)
        check_residual(r.residual_rmse_m, "graph")
        sigma = [float(np.sqrt(v)) if 0 < v < np.inf else None for v in np.diag(r.clock_cov)]
        out.append(CalibrationResult(
            CalibrationMethod.GRAPH, r.body_T_eye, r.world_T_track.poses[-1],
            r.clock.offset_s, r.pairs, r.residual_rmse_m, r.clock.drift_ppm, r.clock.epoch_s,
            r.body_T_eye_cov, sigma[0], summary, noise, sigma[1]))
    return out


def reestimate_clock(calibration: CalibrationResult, track_T_eye: Trajectory,
                     world_T_body: Trajectory) -> CalibrationResult:
    """A calibration applied to another run: that run's clock (offset, and drift where the
    run resolves one; else the calibration's), by the graph with ``body_T_eye`` held and
    the noise the calibration was made with (if it says). Two machines' clocks drift apart
    between runs (7 ms in minutes on the Quest Pro / UR5e recordings), so a calibration's
    offset misplaces every pose of a later run by its speed times the difference; while the
    reference streams, the run's own is known."""
    params = (params_from_summary(calibration.noise, BatchParams()) if calibration.noise
              else BatchParams())
    return calibrate_users([(track_T_eye, world_T_body)], body_T_eye=[calibration.body_T_eye],
                           params=params, start_drift_ppm=calibration.clock_drift_ppm)[0]
