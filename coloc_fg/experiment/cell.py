"""Running one cell of an experiment: a simulated run, or a recorded session, with every
strategy, evaluated (:mod:`.evaluate`) into rows. Needs nothing but the cell itself, so it
runs in this process or in any worker."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..calibration import calibrate
from ..config import ExperimentConfig, ScenarioSpec
from ..errors import ColocError
from ..io import read_trajectory, references
from ..mocap import MocapStream
from ..recordings import FileSpec, RecordingSpec, ReferenceSpec
from ..reference import ReferenceStream
from ..session import SessionResult, run_session
from ..sim import SimConfig, simulate
from ..strategies import make_strategy
from ..trajectory import Trajectory
from .calibrations import calibrate_run
from .evaluate import multi_user_metrics, session_metrics
from .figures import trajectory_figure
from .plan import Cell, CellKind
from .rows import CalibrationRow, Row


@dataclass(frozen=True)
class CellResult:
    """What one cell produced."""

    key: str  #: the cell's key
    rows: list[Row]
    calibration_rows: list[CalibrationRow]
    figure_png: bytes | None = None  #: the top-down figure, if the cell draws one


def run_cell(cell: Cell) -> CellResult:
    """Run ``cell`` (a simulated run or a recording) with every strategy of its config; an
    error names the cell."""
    try:
        if cell.kind == CellKind.RECORDING:
            rows, cal_rows = run_recording(cell.experiment, cell.recording)
            return CellResult(cell.key, rows, cal_rows)
        return run_simulated(cell)
    except ColocError as exc:
        raise ColocError(f"{cell.label}: {exc}") from exc


def sim_config(cfg: ExperimentConfig, spec: ScenarioSpec) -> SimConfig:
    """What the simulator needs of a config for one scenario."""
    multi = spec.motion == "multi_user"
    return SimConfig(rate_hz=cfg.rate_hz, repetitions=spec.repetitions,
                     n_users=spec.users if multi else 1, cycles=spec.cycles,
                     duration_s=spec.duration_s, walk=cfg.walk, headset=cfg.headset,
                     mocap=cfg.mocap)


def run_simulated(cell: Cell) -> CellResult:
    """Simulate one run and evaluate every strategy on it."""
    cfg, spec, run_id = cell.experiment, cell.scenario, cell.run_id
    sc = simulate(spec.motion or spec.name, sim_config(cfg, spec), seed=cell.seed,
                  run=cell.run)
    calibrations, cal_rows = calibrate_run(cfg, spec, sc, cell.seed, cell.run, run_id)
    rows: list[Row] = []
    sessions: dict[str, list[SessionResult]] = {}
    for k, sspec in enumerate(cfg.strategies):
        per_user = []
        for i, user in enumerate(sc.users):
            strategy = make_strategy(sspec.name, sspec.params, f"strategies[{k}].params")
            body_T_eye, clock_offset = calibrations[i]
            res = run_session(user.headset.track_T_eye, user.headset.tracked, user.mocap,
                              strategy, body_T_eye, clock_offset,
                              cfg.session.loss_timeout_s)
            per_user.append(res)
            for metric, (value, unit) in session_metrics(res, user.truth.world_T_eye,
                                                         cfg.metrics, user.name).items():
                rows.append(Row(cfg.experiment, spec.name, run_id, user.name, sspec.column,
                                metric, value, unit))
        sessions[sspec.column] = per_user
        if len(sc.users) > 1:
            rng = np.random.default_rng([cell.seed, cell.run, k, 7])
            for uname, metrics in multi_user_metrics(sc, per_user, cfg, rng).items():
                for metric, (value, unit) in metrics.items():
                    rows.append(Row(cfg.experiment, spec.name, run_id, uname, sspec.column,
                                    metric, value, unit))
    figure = trajectory_figure(sc, spec.name, sessions) if cell.figure else None
    return CellResult(cell.key, rows, cal_rows, figure)


def _read(spec: FileSpec) -> Trajectory:
    return read_trajectory(spec.path, spec.format, **spec.options)


def _reference(spec: ReferenceSpec | FileSpec, arrival: FileSpec | None = None,
               latency_ms: float = 0.0) -> ReferenceStream:
    """A recorded reference, stamps as recorded (on the reference's clock): a reference kind's,
    or a mocap trajectory arriving at ``arrival``'s stamps or ``latency_ms`` after capture."""
    if isinstance(spec, ReferenceSpec):
        return references.get(spec.kind)(spec.path, **spec.options)
    body = _read(spec)
    if arrival is None:
        return MocapStream.of_trajectory(body, body.stamps + latency_ms / 1000.0)
    arrived = _read(arrival)
    if len(arrived) != len(body):
        raise ColocError(f"{arrival.path}: {len(arrived)} samples, the mocap file {spec.path} "
                         f"{len(body)}; mocap_arrival must be the same stream")
    return MocapStream.of_trajectory(body, arrived.stamps)


def run_recording(cfg: ExperimentConfig, rec: RecordingSpec
                  ) -> tuple[list[Row], list[CalibrationRow]]:
    """Every strategy on one recorded session (see :class:`~coloc_fg.config.RecordingSpec`).

    The calibration (``calibration.method``, on the calibration recording if given) yields
    ``body_T_eye`` and the clock offset; the reference eye, for ``ate_rmse``, is the
    reference's body at the headset's instants (clock offset applied) carrying that offset.
    """
    headset = _read(rec.headset)
    recorded = _reference(rec.reference or rec.mocap, rec.mocap_arrival, rec.latency_ms)
    body = recorded.trajectory("capture")
    method = cfg.calibration.method  # not "truth": the config refuses it with recordings
    if rec.calibration_headset is not None:
        cal_ref = _reference(rec.calibration_reference or rec.calibration_mocap)
        cal = calibrate(_read(rec.calibration_headset), cal_ref.trajectory("capture"), method)
    else:
        cal = calibrate(headset, body, method)
    cal_rows = [CalibrationRow(cfg.experiment, rec.name, 0, "user1", str(method), metric,
                               value, unit) for metric, value, unit in (
        ("clock_offset", 1000 * cal.clock_offset_s, "ms"),
        ("calib_residual", cal.residual_rmse_m, "m"))]
    stream = recorded.with_arrival_stamps(
        np.maximum.accumulate(recorded.arrival_stamps - cal.clock_offset_s))
    # only headset frames the reference covers (on the headset clock) are evaluated
    t_ref = body.stamps - cal.clock_offset_s
    headset = headset[(headset.stamps >= t_ref[0]) & (headset.stamps <= t_ref[-1])]
    truth = body.shifted(-cal.clock_offset_s).interpolate(headset.stamps) \
        .compose(cal.body_T_eye, child="eye")
    tracked = np.ones(len(headset), dtype=bool)
    rows = []
    for k, sspec in enumerate(cfg.strategies):
        strategy = make_strategy(sspec.name, sspec.params, f"strategies[{k}].params")
        res = run_session(headset, tracked, stream, strategy, cal.body_T_eye,
                          cal.clock_offset_s, cfg.session.loss_timeout_s)
        for metric, (value, unit) in session_metrics(res, truth, cfg.metrics,
                                                     rec.name).items():
            rows.append(Row(cfg.experiment, rec.name, 0, "user1", sspec.column, metric, value,
                            unit))
    return rows, cal_rows
