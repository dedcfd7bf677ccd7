"""Running one cell of an experiment: a simulated run, or a recorded session, with every
strategy, evaluated (:mod:`.evaluate`) into rows, and, as the config asks, its trace (for the
figures, :mod:`.traces`) and its rerun recording (:mod:`.rerun_recording`). Needs nothing but
the cell itself, so it runs in this process or in any worker."""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from ..aruco.stream import relocated
from ..calibration import calibrate, reestimate_clock
from ..clock import ClockModel
from ..config import ExperimentConfig, ScenarioSpec
from ..errors import ColocError
from ..io import read_trajectory, references
from ..mocap import MocapStream
from ..params import to_plain
from ..recordings import FileSpec, ReferenceSpec
from ..reference import ReferenceStream
from ..session import run_session
from ..sim import SimConfig, SimUser, simulate
from ..sim.network import simulate_links
from ..sim.paths import ROOM_HALF_SIZE_M
from ..strategies import make_strategy
from ..trajectory import Trajectory
from .calibrations import calibrate_run, noise_source
from .evaluate import multi_user_metrics, receive_links, session_metrics
from .plan import Cell, CellKind
from .rerun_recording import record_run
from .rows import CalibrationRow, Row
from .traces import UserRun, trace_of

#: a recording's headset frames in a longer gap of its reference are not judged against it
MAX_TRUTH_GAP_S = 0.2


@dataclass(frozen=True)
class CellResult:
    """What one cell produced."""

    key: str  #: the cell's key
    rows: list[Row]
    calibration_rows: list[CalibrationRow]
    trace: bytes | None = None  #: its :class:`~.traces.RunTrace` (``figures: true``)
    recording: bytes | None = None  #: its rerun recording (``rerun: true``)
    #: the warnings the cell raised, naming it (re-issued where the results arrive, so that
    #: they show alike from this process and from a worker)
    warnings: tuple[str, ...] = ()


def run_cell(cell: Cell) -> CellResult:
    """Run ``cell`` (a simulated run or a recording) with every strategy of its config; an
    error names the cell.

    BLAS runs on one thread here: OpenBLAS splits a matrix product by its thread count (by
    default the machine's cores), which moves the last digits of a result; with one thread a
    cell gives the same numbers in this process, in a worker, on any machine. (Cells run in
    parallel as processes instead.)"""
    try:
        with warnings.catch_warnings(record=True) as caught, \
                threadpool_limits(limits=1, user_api="blas"):
            warnings.simplefilter("default")
            if cell.kind == CellKind.RECORDING:
                result = run_recording(cell)
            else:
                result = run_simulated(cell)
    except ColocError as exc:
        raise ColocError(f"{cell.label}: {exc}") from exc
    return dataclasses.replace(result, warnings=tuple(
        f"{cell.label}: {w.message}" for w in caught))


def _outputs(cell: Cell, rows: list[Row], cal_rows: list[CalibrationRow],
             users: list[UserRun], room_half_size_m: float | None) -> CellResult:
    """The cell's result, with its trace and recording if the config asks for them."""
    cfg = cell.experiment
    label = f"seed {cell.seed} run {cell.run}" if cell.kind == CellKind.SIMULATED \
        else "recording"
    trace = trace_of(cell.name, label, users, cell.figure).to_bytes() if cfg.figures \
        else None
    recording = record_run(cell.key, users, room_half_size_m) if cfg.rerun else None
    return CellResult(cell.key, rows, cal_rows, trace, recording)


def recording_name(cell: Cell) -> str:
    """The file of a cell's rerun recording, under ``recordings/``."""
    return f"{cell.name}_seed{cell.seed}_run{cell.run}.rrd" \
        if cell.kind == CellKind.SIMULATED else f"{cell.name}.rrd"


class CellWarning(UserWarning):
    """A warning a cell raised (its text names the cell)."""


def reissue(result: CellResult) -> None:
    """Issue the warnings a cell raised, here."""
    for message in result.warnings:
        warnings.warn(message, CellWarning, stacklevel=2)


def sim_config(cfg: ExperimentConfig, spec: ScenarioSpec) -> SimConfig:
    """What the simulator needs of a config for one scenario."""
    multi = spec.motion == "multi_user"
    head = _read(spec.head_motion) if spec.head_motion is not None else None
    return SimConfig(rate_hz=cfg.rate_hz, repetitions=spec.repetitions,
                     n_users=spec.users if multi else 1, cycles=spec.cycles,
                     duration_s=spec.duration_s, walk=cfg.walk, headset=cfg.headset,
                     mocap=cfg.mocap, reference=cfg.reference, aruco=cfg.aruco,
                     head_motion=head)


def run_simulated(cell: Cell) -> CellResult:
    """Simulate one run and evaluate every strategy on it."""
    cfg, spec, run_id = cell.experiment, cell.scenario, cell.run_id
    sc = simulate(spec.motion or spec.name, sim_config(cfg, spec), seed=cell.seed,
                  run=cell.run)
    calibrations, cal_rows, layout = calibrate_run(cfg, spec, sc, cell.seed, cell.run, run_id)
    if layout is not None:  # the markers mapped: the run's poses solved on the map
        camera = cfg.aruco.camera()
        sc = dataclasses.replace(sc, users=[dataclasses.replace(
            u, reference=relocated(u.reference, layout, camera, cfg.aruco.pose_limits))
            for u in sc.users])
    rows: list[Row] = []
    users = [_user_run(user, cfg.reference_model.clock) for user in sc.users]
    links = receive_links(simulate_links(sc.stamps, len(sc.users), cfg.network,
                                         cfg.sharing.ping_hz, [cell.seed, cell.run, 7]),
                          cfg.sharing) if len(sc.users) > 1 else {}
    for k, sspec in enumerate(cfg.strategies):
        per_user = []
        params = with_oracle(sspec.params, cfg)
        for i, user in enumerate(sc.users):
            strategy = make_strategy(sspec.name, params, f"strategies[{k}].params")
            body_T_eye, clock_offset = calibrations[i]
            res = run_session(user.headset.track_T_eye, user.headset.tracked, user.reference,
                              strategy, body_T_eye, clock_offset,
                              cfg.session.loss_timeout_s)
            per_user.append(res)
            users[i].sessions[sspec.column] = res
            for metric, (value, unit) in session_metrics(res, user.truth.world_T_eye,
                                                         cfg.metrics, user.name).items():
                rows.append(Row(cfg.experiment, spec.name, run_id, user.name, sspec.column,
                                metric, value, unit))
        if len(sc.users) > 1:
            for uname, metrics in multi_user_metrics(sc, per_user, cfg, links).items():
                for metric, (value, unit) in metrics.items():
                    rows.append(Row(cfg.experiment, spec.name, run_id, uname, sspec.column,
                                    metric, value, unit))
    return _outputs(cell, rows, cal_rows, users, ROOM_HALF_SIZE_M)


def with_oracle(params: dict, cfg: ExperimentConfig) -> dict:
    """A strategy's params, with the simulator's truth handed to its backend if they ask for
    the oracle (``oracle: true``; see :class:`~coloc_fg.strategies.smoothed.Smoothed`): the
    headset's true drift and the true noise of a measurement (the mocap's and the headset's
    white noise; the mocap's rotation noise moves the eye by the body-to-eye lever), fixed
    (not ``adaptive``)."""
    if not params.get("oracle"):
        return params
    backend = params["backend_params"]
    mocap, headset = cfg.mocap, cfg.headset
    lever_m = float(np.linalg.norm(mocap.offset_pos_m))
    truth = {
        "drift": to_plain(headset.drift), "adaptive": False,
        # (a noise-free simulation still gets a sigma a backend can take)
        "meas_pos_m": max(math.sqrt(mocap.noise_pos_m**2 + headset.noise_pos_m**2
                                    + (math.radians(mocap.noise_rot_deg) * lever_m) ** 2), 1e-5),
        "meas_yaw_deg": max(math.hypot(mocap.noise_rot_deg, headset.noise_rot_deg), 1e-4)}
    handed = {**backend, **{k: v for k, v in truth.items() if k in backend}}
    return {**params, "backend_params": handed}


def _user_run(user: SimUser, clock: ClockModel) -> UserRun:
    truth = user.truth
    return UserRun(user.name, truth.world_T_eye, {"left_hand": truth.world_T_lhand,
                                                  "right_hand": truth.world_T_rhand},
                   user.reference, clock, user.headset.recovery_stamps)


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


def run_recording(cell: Cell) -> CellResult:
    """Every strategy on one recorded session (see :class:`~coloc_fg.config.RecordingSpec`).

    The calibration (``calibration.method``, on the calibration recording if given) yields
    ``body_T_eye`` and the clock (offset and drift); the sessions run with those, as they
    would live. The run's own clock is then estimated with that ``body_T_eye`` held
    (:func:`~coloc_fg.calibration.reestimate_clock`: the two machines' clocks drift apart
    between runs), and the reference eye, for ``ate_rmse``, is the reference's body at the
    headset's instants on that clock, carrying the offset, where the reference has no gap of
    more than ``MAX_TRUTH_GAP_S``. Both clocks are reported.
    """
    cfg, rec = cell.experiment, cell.recording
    headset = _read(rec.headset)
    recorded = _reference(rec.reference or rec.mocap, rec.mocap_arrival, rec.latency_ms)
    body = recorded.trajectory("capture")
    method = cfg.calibration.method  # not "truth": the config refuses it with recordings
    noise = noise_source(cfg, recorded=True)
    if rec.calibration_headset is not None:
        cal_ref = _reference(rec.calibration_reference or rec.calibration_mocap)
        cal = calibrate(_read(rec.calibration_headset), cal_ref.trajectory("capture"), method,
                        noise=noise)
        run_clock = reestimate_clock(cal, headset, body).clock
    else:
        cal = calibrate(headset, body, method, noise=noise)
        run_clock = cal.clock
    mid = 0.5 * (headset.stamps[0] + headset.stamps[-1])
    cal_rows = [CalibrationRow(cfg.experiment, rec.name, 0, "user1", str(method), metric,
                               value, unit) for metric, value, unit in (
        ("clock_offset", 1000 * cal.clock_offset_s, "ms"),
        ("clock_drift", cal.clock_drift_ppm, "ppm"),
        ("run_clock_offset", 1000 * float(run_clock.offset_at(mid)), "ms"),
        ("run_clock_drift", run_clock.drift_ppm, "ppm"),
        ("calib_residual", cal.residual_rmse_m, "m"))]
    # the reference arrives when it does: on the headset clock by the run's own clock
    stream = recorded.with_arrival_stamps(
        np.maximum.accumulate(run_clock.to_headset(recorded.arrival_stamps)))
    # only headset frames the reference covers (on the headset clock) are evaluated
    t_ref = run_clock.to_headset(body.stamps)
    headset = headset[(headset.stamps >= t_ref[0]) & (headset.stamps <= t_ref[-1])]
    truth = Trajectory(t_ref, body.poses, body.parent, body.child) \
        .interpolate(headset.stamps).compose(cal.body_T_eye, child="eye")
    # in a gap of the reference (markers out of sight) the interpolation is no truth
    after = np.clip(np.searchsorted(t_ref, headset.stamps), 1, len(t_ref) - 1)
    known = t_ref[after] - t_ref[after - 1] <= MAX_TRUTH_GAP_S
    tracked = np.ones(len(headset), dtype=bool)
    rows = []
    user = UserRun("user1", truth, {}, stream, run_clock, np.zeros(0))
    for k, sspec in enumerate(cfg.strategies):
        strategy = make_strategy(sspec.name, sspec.params, f"strategies[{k}].params")
        res = run_session(headset, tracked, stream, strategy, cal.body_T_eye,
                          cal.clock, cfg.session.loss_timeout_s)
        user.sessions[sspec.column] = res
        for metric, (value, unit) in session_metrics(res, truth, cfg.metrics,
                                                     rec.name, known).items():
            rows.append(Row(cfg.experiment, rec.name, 0, "user1", sspec.column, metric, value,
                            unit))
    return _outputs(cell, rows, cal_rows, [user], None)
