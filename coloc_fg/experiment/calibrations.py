"""The calibration step of a simulated run: every user's separate calibration recording,
calibrated by every method of ``calibration.compare``, and the calibration the sessions use.

The clock offset the pair methods use is estimated once per recording (cross-correlation),
the same for all of them; the graph estimates its own. With markers as the reference and
``calibration.map_markers``, the markers but the anchors are first mapped from all users'
calibration recordings of the run together, and every pose (the recordings', the run's) is
solved again on the map. ``graph_corners`` (markers seen by a headset camera) starts from the
``graph``'s results and solves all users' recordings in one graph of their corners, the
markers mapped along with ``calibration.map_markers``; when it is the method the sessions
use, their poses are solved on its map.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from .. import geometry as geo
from ..aruco.corner_calibration import CornerRecording, calibrate_on_corners
from ..aruco.mapping import MarkerMap, map_markers
from ..aruco.markers import MarkerLayout
from ..aruco.stream import relocated
from ..calibration import (
    CalibrationMethod,
    CalibrationResult,
    calibrate,
    calibrate_users,
    estimate_clock_offset,
)
from ..calibration.graph import BatchParams
from ..calibration.inputs import check_inputs
from ..clock import ClockModel
from ..config import ExperimentConfig, ScenarioSpec
from ..geometry import FloatArray
from ..sim import SimConfig, simulate
from ..sim.scenario import CALIBRATION, Scenario, SimUser, placed_layout
from .rows import CalibrationRow

Calibration = tuple[FloatArray, ClockModel]  #: body_T_eye and the clock a session uses


def _recordings(cfg: ExperimentConfig, sc: Scenario, seed: int, run: int) -> list[SimUser]:
    """Each user's 60 s calibration recording: the same rigid body, a separate session."""
    cal_cfg = SimConfig(rate_hz=cfg.rate_hz, duration_s=cfg.calibration.duration_s,
                        walk=cfg.walk, headset=cfg.headset, mocap=cfg.mocap,
                        reference=cfg.reference, aruco=cfg.aruco)
    return [simulate(CALIBRATION, cal_cfg, seed=seed, run=1000 * run + i + 1,
                     body_T_eye=[user.truth.body_T_eye]).users[0]
            for i, user in enumerate(sc.users)]


def noise_source(cfg: ExperimentConfig, recorded: bool) -> str:
    """Where the graph's noise comes from (``calibration.noise``; ``auto``: ``data`` for
    recordings, for markers, and for simulations whose noise and drift are not the graph's
    constants)."""
    if cfg.calibration.noise != "auto":
        return cfg.calibration.noise
    if cfg.reference != "mocap":
        return "data"  # the constants are the mocap's
    p = BatchParams()
    truth = (cfg.mocap.noise_pos_m, cfg.mocap.noise_rot_deg, cfg.headset.noise_pos_m,
             cfg.headset.noise_rot_deg, cfg.headset.drift)
    model = (p.meas_pos_m, p.meas_rot_deg, p.headset_pos_m, p.headset_rot_deg, p.drift)
    return "data" if recorded or truth != model else "model"


def _calibrate_all(cfg: ExperimentConfig, recordings: list[SimUser],
                   methods: list[CalibrationMethod]) -> list[dict[str, CalibrationResult]]:
    """Per user, the result of every method."""
    noise = noise_source(cfg, recorded=False)
    joint = None
    if CalibrationMethod.GRAPH_CORNERS in methods and CalibrationMethod.GRAPH not in methods:
        methods = [*methods, CalibrationMethod.GRAPH]  # its start
    methods = [m for m in methods if not m.needs_corners]
    if CalibrationMethod.GRAPH in methods and len(recordings) > 1 \
            and cfg.calibration.shared_clock_offset:
        joint = calibrate_users([(r.headset.track_T_eye, r.reference.trajectory("capture"))
                                 for r in recordings], shared_clock_offset=True,
                                tracked=[r.headset.tracked for r in recordings], noise=noise)
    out = []
    for i, rec in enumerate(recordings):
        headset, reference = rec.headset.track_T_eye, rec.reference.trajectory("capture")
        tracked = rec.headset.tracked
        check_inputs(headset, reference, tracked)  # before the clock offset is estimated
        offset = (estimate_clock_offset(headset, reference)
                  if any(m.uses_pairs for m in methods) else None)
        results = {}
        for method in methods:
            if method == CalibrationMethod.GRAPH:
                results[method] = joint[i] if joint is not None else calibrate(
                    headset, reference, method, tracked=tracked, noise=noise)
            else:
                results[method] = calibrate(headset, reference, method, clock_offset_s=offset,
                                            tracked=tracked)
        out.append(results)
    return out


def normalised_errors(res: CalibrationResult, truth: FloatArray) -> tuple[float, float, float]:
    """The normalised estimation errors squared of a calibration with a covariance: of its
    6-DoF error ``Log(inverse(body_T_eye) @ truth)`` (chi-square with 6 degrees of freedom if
    the covariance is honest), of its translation and of its rotation (each in its own block
    of the covariance: 3)."""
    cov = np.asarray(res.body_T_eye_cov)
    err = geo.log(geo.inverse(res.body_T_eye) @ truth)
    return (float(err @ np.linalg.solve(cov, err)),
            float(err[3:] @ np.linalg.solve(cov[3:, 3:], err[3:])),
            float(err[:3] @ np.linalg.solve(cov[:3, :3], err[:3])))


def predicted_errors(res: CalibrationResult, truth: FloatArray, clock_error_s: float
                     ) -> list[tuple[str, float, str]]:
    """What a calibration with covariances (the graph) predicts of its own error, and how
    its actual error compares: the sigmas of ``body_T_eye``'s translation and rotation (the
    root of the trace of each block: the RMS of the error's length) and of the clock offset,
    and the normalised estimation errors squared (``calib_nees``: the 6-DoF error in the
    covariance's tangent, chi-square with 6 degrees of freedom if the covariance is honest;
    ``clock_offset_nees``: with 1)."""
    if res.body_T_eye_cov is None:
        return []
    cov = np.asarray(res.body_T_eye_cov)
    rows = [("calib_translation_sigma", float(np.sqrt(np.trace(cov[3:, 3:]))), "m"),
            ("calib_rotation_sigma", float(np.degrees(np.sqrt(np.trace(cov[:3, :3])))), "deg"),
            ("calib_nees", normalised_errors(res, truth)[0], "1")]
    if res.clock_offset_sigma_s:
        rows += [("clock_offset_sigma", 1000 * res.clock_offset_sigma_s, "ms"),
                 ("clock_offset_nees", float((clock_error_s / res.clock_offset_sigma_s) ** 2),
                  "1")]
    return rows


class RunCalibration(NamedTuple):
    """What the calibration step gives a run."""

    users: list[Calibration]  #: per user, the calibration the session uses
    rows: list[CalibrationRow]  #: the comparison's (and the marker mapping's)
    #: the mapped markers the run's poses are to be solved on (None: as simulated)
    layout: MarkerLayout | None = None


def _map(cfg: ExperimentConfig, spec: ScenarioSpec, recordings: list[SimUser], seed: int,
         run_id: int) -> tuple[list[SimUser], MarkerLayout, list[CalibrationRow]]:
    """The markers mapped from the calibration recordings (``calibration.map_markers``), the
    recordings' poses solved again on them, and the rows of the mapping: per mapped marker
    (the user column names it), its error as planned and as mapped."""
    model = cfg.aruco
    camera, planned = model.camera(), model.layout.build()
    found = map_markers([(r.reference.detections, camera) for r in recordings], planned,
                        cfg.calibration.mapping)
    rows = [CalibrationRow(cfg.experiment, spec.name, run_id, "room", "mapped", metric,
                           value, unit)
            for metric, value, unit in (("markers_mapped", int(found.mapped.sum()), "1"),
                                        ("mapping_reprojection", found.reprojection_px, "px"))]
    rows += _marker_rows(cfg, spec, seed, run_id, found, "mapped", with_planned=True)
    moved = [dataclasses.replace(r, reference=relocated(r.reference, found.layout, camera,
                                                        model.pose_limits))
             for r in recordings]
    return moved, found.layout, rows


def _marker_rows(cfg: ExperimentConfig, spec: ScenarioSpec, seed: int, run_id: int,
                 found: MarkerMap, method: str, with_planned: bool = False
                 ) -> list[CalibrationRow]:
    """Per mapped marker (the user column names it), its error as ``method`` mapped it (and,
    ``with_planned``, as planned) and its sigma."""
    planned, truth = cfg.aruco.layout.build(), placed_layout(cfg.aruco, seed)
    rows = []
    for row in np.flatnonzero(found.mapped):
        name = f"marker{planned.ids[row]}"
        for name_of, layout in ((("planned", planned),) if with_planned else ()) \
                + ((method, found.layout),):
            miss = geo.inverse(layout.world_T_marker[row]) @ truth.world_T_marker[row]
            rows += [CalibrationRow(cfg.experiment, spec.name, run_id, name, name_of, metric,
                                    value, unit) for metric, value, unit in (
                ("marker_position_error", float(np.linalg.norm(miss[:3, 3])), "m"),
                ("marker_rotation_error", float(np.degrees(geo.rotation_angle(miss))), "deg"))]
        rows.append(CalibrationRow(cfg.experiment, spec.name, run_id, name, method,
                                   "marker_position_sigma", float(found.position_sigma_m[row]),
                                   "m"))
    return rows


def _on_corners(cfg: ExperimentConfig, recordings: list[SimUser],
                graph: list[CalibrationResult], layout: MarkerLayout | None
                ) -> tuple[list[CalibrationResult], MarkerMap | None]:
    """``graph_corners``: every user's recording in one graph of its corners, started from
    the ``graph``'s results (and the two-step map, ``layout``, if the markers were mapped)."""
    camera = cfg.aruco.camera()
    out = calibrate_on_corners(
        [CornerRecording(r.headset.track_T_eye, r.reference, camera, g)
         for r, g in zip(recordings, graph, strict=True)], cfg.aruco.layout.build(),
        cfg.calibration.mapping, map_markers=cfg.calibration.map_markers, start_layout=layout,
        shared_clock=cfg.calibration.shared_clock_offset)
    return out.results, out.markers


def calibrate_run(cfg: ExperimentConfig, spec: ScenarioSpec, sc: Scenario, seed: int,
                  run: int, run_id: int) -> RunCalibration:
    """Per user: the calibration the session uses, and the rows of the comparison; with
    ``calibration.map_markers``, the markers mapped first."""
    chosen_method = cfg.calibration.method
    methods = list(dict.fromkeys(
        [*cfg.calibration.compare,
         *([chosen_method] if chosen_method != "truth" else [])]))
    truth_clock = cfg.reference_model.clock
    mapping = cfg.calibration.map_markers
    if not methods and not mapping:
        return RunCalibration([(u.truth.body_T_eye, truth_clock) for u in sc.users], [])
    rows: list[CalibrationRow] = []
    chosen = []
    recordings = _recordings(cfg, sc, seed, run)
    layout = None
    if mapping:
        recordings, layout, rows = _map(cfg, spec, recordings, seed, run_id)
    per_user = _calibrate_all(cfg, recordings, methods) if methods \
        else [{} for _ in recordings]
    if CalibrationMethod.GRAPH_CORNERS in methods:
        on_corners, markers = _on_corners(
            cfg, recordings, [r[CalibrationMethod.GRAPH] for r in per_user], layout)
        for results, res in zip(per_user, on_corners, strict=True):
            results[CalibrationMethod.GRAPH_CORNERS] = res
        if markers is not None:
            rows += _marker_rows(cfg, spec, seed, run_id, markers, "graph_corners")
            if chosen_method == CalibrationMethod.GRAPH_CORNERS:
                layout = markers.layout
    for user, results in zip(sc.users, per_user, strict=True):
        for method, res in results.items():
            if method not in cfg.calibration.compare:
                continue
            t_err, r_err = res.errors(user.truth.body_T_eye)
            clock_err = res.clock_offset_s - truth_clock.offset_at(res.clock_epoch_s)
            for metric, value, unit in (
                ("calib_translation_error", t_err, "m"),
                ("calib_rotation_error", r_err, "deg"),
                ("clock_offset_error", 1000 * clock_err, "ms"),
                *predicted_errors(res, user.truth.body_T_eye, clock_err),
            ):
                rows.append(CalibrationRow(cfg.experiment, spec.name, run_id, user.name,
                                           str(method), metric, value, unit))
        if chosen_method == "truth":
            chosen.append((user.truth.body_T_eye, truth_clock))
        else:
            best = results[chosen_method]
            chosen.append((best.body_T_eye, best.clock))
    return RunCalibration(chosen, rows, layout)

