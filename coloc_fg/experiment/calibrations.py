"""The calibration step of a simulated run: every user's separate calibration recording,
calibrated by every method of ``calibration.compare``, and the calibration the sessions use.

The clock offset the pair methods use is estimated once per recording (cross-correlation),
the same for all of them; the graph estimates its own.
"""

from __future__ import annotations

import numpy as np

from .. import geometry as geo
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
from ..sim.scenario import CALIBRATION, Scenario, SimUser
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
    err = geo.log(geo.inverse(res.body_T_eye) @ truth)
    rows = [("calib_translation_sigma", float(np.sqrt(np.trace(cov[3:, 3:]))), "m"),
            ("calib_rotation_sigma", float(np.degrees(np.sqrt(np.trace(cov[:3, :3])))), "deg"),
            ("calib_nees", float(err @ np.linalg.solve(cov, err)), "1")]
    if res.clock_offset_sigma_s:
        rows += [("clock_offset_sigma", 1000 * res.clock_offset_sigma_s, "ms"),
                 ("clock_offset_nees", float((clock_error_s / res.clock_offset_sigma_s) ** 2),
                  "1")]
    return rows


def calibrate_run(cfg: ExperimentConfig, spec: ScenarioSpec, sc: Scenario, seed: int,
                  run: int, run_id: int) -> tuple[list[Calibration], list[CalibrationRow]]:
    """Per user: the calibration the session uses, and the rows of the comparison."""
    chosen_method = cfg.calibration.method
    methods = list(dict.fromkeys(
        [*cfg.calibration.compare,
         *([chosen_method] if chosen_method != "truth" else [])]))
    truth_clock = cfg.reference_model.clock
    if not methods:
        return [(u.truth.body_T_eye, truth_clock) for u in sc.users], []
    rows = []
    chosen = []
    per_user = _calibrate_all(cfg, _recordings(cfg, sc, seed, run), methods)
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
    return chosen, rows

