"""Runs an experiment config: scenarios x seeds x runs x strategies, on the simulator.

For every user of every run: a calibration recording (the same rigid body, a separate session)
is simulated and calibrated with every method in ``calibration.compare``; the method in
``calibration.method`` (or the simulator's truth) feeds the session. Then every strategy runs
the online session on the same data, and the metrics below are computed over the frames from
the first TRACK on. Outputs (:func:`write_outputs`): ``results.csv`` (tidy), the resolved
config, and top-down figures.

Metrics (unit):
``ate_rmse`` (m)               displayed eye vs ground truth, no alignment: the co-location error
``ate_rmse_paper`` (m)         displayed eye vs the newest mocap eye pose received, the paper's
``latency_estimate`` (ms)      how far the received mocap lags the displayed camera, by
                               cross-correlation, as the paper measured it
``display_latency`` (ms)       how far the displayed eye lags the true eye
``max_step_translation`` (m), ``max_step_rotation`` (deg), ``jumps`` (count)
                               per-frame steps of the applied correction (threshold: ``metrics``)
``jitter`` (m)                 RMS of the displayed position above ``metrics.jitter_cutoff_hz``
``corrections`` (count)        discrete re-alignments (CORRECT states)
``error_frames`` (count)       frames spent in ERROR
``fistbump_hand_error`` (m)    multi-user: mean over fist bumps of the error of the vector from
                               the user's own right hand to the other's, as the user sees them
``remote_head_error`` (m)      multi-user: RMS error of the vector from the user's eye to the
                               other's head, as seen (the other rendered from shared poses)
``calib_translation_error`` (m), ``calib_rotation_error`` (deg), ``clock_offset_error`` (ms)
                               calibration rows, strategy ``calibration/<method>``
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .calibration import calibrate, calibrate_users
from .config import ExperimentConfig, ScenarioSpec, dump_config
from .errors import ColocError
from .metrics import correction_steps, estimate_latency, jitter, relative_vector_error
from .session import SessionResult, State, run_session
from .sharing import receive_indices, render_remote
from .sim import SimConfig, simulate
from .sim.scenario import CALIBRATION, Scenario
from .strategies import make_strategy
from .trajectory import Trajectory

COLUMNS = ("experiment", "scenario", "run", "user", "strategy", "metric", "value", "unit")


@dataclass(frozen=True)
class Row:
    experiment: str
    scenario: str
    run: int
    user: str
    strategy: str
    metric: str
    value: float
    unit: str


@dataclass
class RunOutput:
    """One simulated run with every strategy's sessions (kept for figures)."""

    spec: ScenarioSpec
    seed: int
    run: int
    scenario: Scenario
    sessions: dict[str, list[SessionResult]]  #: strategy column -> one per user


def sim_config(cfg: ExperimentConfig, spec: ScenarioSpec) -> SimConfig:
    multi = spec.motion == "multi_user"
    return SimConfig(rate_hz=cfg.rate_hz, repetitions=spec.repetitions,
                     n_users=spec.users if multi else 1, cycles=spec.cycles,
                     duration_s=spec.duration_s, walk=cfg.walk, headset=cfg.headset,
                     mocap=cfg.mocap)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")


def session_metrics(res: SessionResult, world_T_eye: Trajectory, cfg: ExperimentConfig,
                    name: str = "user") -> dict[str, tuple[float, str]]:
    """The single-user metrics of one session against the true eye (same stamps)."""
    act = res.active
    if act.sum() < 10:
        raise ColocError(f"{name}: the session never reached TRACK "
                         f"(events: {[e.target for e in res.events]})")
    shown = res.displayed[act]
    truth = world_T_eye[act]
    err = np.linalg.norm(shown.positions - truth.positions, axis=1)
    rec = res.received_world_T_eye[act]
    ok = np.isfinite(rec[:, 0, 3])
    err_paper = np.linalg.norm(shown.positions[ok] - rec[ok, :3, 3], axis=1)
    cam = res.origin_T_camera[act].replace(parent="origin")
    steps = correction_steps(res.world_T_origin[act], cam,
                             cfg.metrics.perceptible_translation_m,
                             cfg.metrics.perceptible_rotation_deg)
    received = Trajectory(shown.stamps[ok], rec[ok], "world", "mocap_eye")
    out = {
        "ate_rmse": (_rms(err), "m"),
        "ate_rmse_paper": (_rms(err_paper), "m"),
        "max_step_translation": (steps.max_translation_m, "m"),
        "max_step_rotation": (steps.max_rotation_deg, "deg"),
        "jumps": (float(steps.jumps), "count"),
        "jitter": (jitter(shown, cfg.metrics.jitter_cutoff_hz), "m"),
        "corrections": (float(len(res.corrections())), "count"),
        "error_frames": (float(np.sum(res.states[act] == State.ERROR)), "count"),
    }
    for key, ref, dly in (("latency_estimate", shown, received),
                          ("display_latency", truth, shown)):
        try:
            out[key] = (estimate_latency(ref, dly, signal="velocity").latency_ms, "ms")
        except ColocError:
            out[key] = (float("nan"), "ms")
    return out


def multi_user_metrics(sc: Scenario, sessions: list[SessionResult], cfg: ExperimentConfig,
                       rng: np.random.Generator) -> dict[str, dict[str, tuple[float, str]]]:
    """Per receiving user: fist-bump hand error and remote head error, as seen."""
    stamps = sc.stamps
    shown_head = [s.displayed.poses for s in sessions]
    shown_hand = [s.world_T_origin.poses @ u.headset.track_T_rhand.poses
                  for s, u in zip(sessions, sc.users, strict=True)]
    out: dict[str, dict[str, tuple[float, str]]] = {}
    bump_idx = np.clip(np.searchsorted(stamps, sc.fistbump_stamps), 0, len(stamps) - 1)
    for i, me in enumerate(sc.users):
        head_err, hand_err = [], []
        for j, other in enumerate(sc.users):
            if i == j:
                continue
            idx = receive_indices(stamps, stamps, cfg.network, rng)
            seen_head = render_remote(shown_head[j], idx)
            seen_hand = render_remote(shown_hand[j], idx)
            both = sessions[i].active & sessions[j].active & np.isfinite(seen_head[:, 0, 3])
            head_err.append(relative_vector_error(
                me.truth.world_T_eye.positions[both], other.truth.world_T_eye.positions[both],
                shown_head[i][both, :3, 3], seen_head[both, :3, 3]))
            k = bump_idx[both[bump_idx]]
            hand_err.append(relative_vector_error(
                me.truth.world_T_rhand.positions[k], other.truth.world_T_rhand.positions[k],
                shown_hand[i][k, :3, 3], seen_hand[k, :3, 3]))
        heads, hands = np.concatenate(head_err), np.concatenate(hand_err)
        out[me.name] = {
            "remote_head_error": (_rms(heads), "m"),
            "fistbump_hand_error": (float(np.mean(hands)) if len(hands) else float("nan"),
                                    "m"),
        }
    return out


def _calibrations(cfg: ExperimentConfig, spec: ScenarioSpec, sc: Scenario, seed: int,
                  run: int, run_id: int) -> tuple[list[tuple[np.ndarray, float]], list[Row]]:
    """Per user: the (body_T_eye, clock offset) the session uses, and the comparison rows."""
    rows: list[Row] = []
    chosen = []
    methods = list(dict.fromkeys(
        [*cfg.calibration.compare,
         *([cfg.calibration.method] if cfg.calibration.method != "truth" else [])]))
    cal_cfg = SimConfig(rate_hz=cfg.rate_hz, duration_s=cfg.calibration.duration_s,
                        walk=cfg.walk, headset=cfg.headset, mocap=cfg.mocap)
    recordings = [] if not methods else [
        simulate(CALIBRATION, cal_cfg, seed=seed, run=1000 * run + i + 1,
                 body_T_eye=[user.truth.body_T_eye]).users[0]
        for i, user in enumerate(sc.users)]
    joint = None
    if "graph" in methods and len(sc.users) > 1 and cfg.calibration.shared_clock_offset:
        joint = calibrate_users([(c.headset.track_T_eye, c.mocap.trajectory("capture"))
                                 for c in recordings], shared_clock_offset=True)
    for i, user in enumerate(sc.users):
        truth = user.truth.body_T_eye
        if not methods:
            chosen.append((truth, cfg.mocap.clock_offset_s))
            continue
        cal = recordings[i]
        results = {}
        offset = None
        for method in methods:
            # the clock offset is estimated once and shared; the graph estimates its own
            res = joint[i] if method == "graph" and joint is not None else calibrate(
                cal.headset.track_T_eye, cal.mocap.trajectory("capture"), method,
                clock_offset_s=None if method == "graph" else offset)
            if method != "graph":
                offset = res.clock_offset_s
            results[method] = res
            t_err, r_err = res.errors(truth)
            for metric, value, unit in (
                ("calib_translation_error", t_err, "m"),
                ("calib_rotation_error", r_err, "deg"),
                ("clock_offset_error",
                 1000 * (res.clock_offset_s - cfg.mocap.clock_offset_s), "ms"),
            ):
                if method in cfg.calibration.compare:
                    rows.append(Row(cfg.experiment, spec.name, run_id, user.name,
                                    f"calibration/{method}", metric, value, unit))
        if cfg.calibration.method == "truth":
            chosen.append((truth, cfg.mocap.clock_offset_s))
        else:
            best = results[cfg.calibration.method]
            chosen.append((best.body_T_eye, best.clock_offset_s))
    return chosen, rows


def iter_runs(cfg: ExperimentConfig) -> Iterator[tuple[ScenarioSpec, int, int]]:
    for seed in cfg.seeds:
        for spec in cfg.scenarios:
            for run in range(spec.runs):
                yield spec, seed, run


def run_one(cfg: ExperimentConfig, spec: ScenarioSpec, seed: int, run: int
            ) -> tuple[list[Row], RunOutput]:
    """Simulate one run and evaluate every strategy on it."""
    sc = simulate(spec.motion or spec.name, sim_config(cfg, spec), seed=seed, run=run)
    run_id = run + spec.runs * cfg.seeds.index(seed)  # runs numbered across seeds
    calibrations, rows = _calibrations(cfg, spec, sc, seed, run, run_id)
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
            for metric, (value, unit) in session_metrics(res, user.truth.world_T_eye, cfg,
                                                         user.name).items():
                rows.append(Row(cfg.experiment, spec.name, run_id, user.name, sspec.column,
                                metric, value, unit))
        sessions[sspec.column] = per_user
        if len(sc.users) > 1:
            rng = np.random.default_rng([seed, run, k, 7])
            for uname, metrics in multi_user_metrics(sc, per_user, cfg, rng).items():
                for metric, (value, unit) in metrics.items():
                    rows.append(Row(cfg.experiment, spec.name, run_id, uname, sspec.column,
                                    metric, value, unit))
    return rows, RunOutput(spec, seed, run, sc, sessions)


def run_experiment(cfg: ExperimentConfig,
                   on_run: Callable[[RunOutput], None] | None = None) -> list[Row]:
    """Every run of the experiment; ``on_run`` sees each run's output (figures, progress)."""
    rows: list[Row] = []
    for spec, seed, run in iter_runs(cfg):
        new_rows, output = run_one(cfg, spec, seed, run)
        rows.extend(new_rows)
        if on_run:
            on_run(output)
    for rec in cfg.recordings:
        rows.extend(run_recording(cfg, rec))
    return rows


def _read(spec) -> Trajectory:
    from .io import read_trajectory

    return read_trajectory(spec.path, spec.format, **spec.options)


def run_recording(cfg: ExperimentConfig, rec) -> list[Row]:
    """Every strategy on one recorded session (see :class:`~coloc_fg.config.RecordingSpec`).

    The calibration (``calibration.method``, on the calibration recording if given) yields
    ``body_T_eye`` and the clock offset; the reference eye, for ``ate_rmse``, is the mocap
    body at the headset's instants (clock offset applied) carrying that offset.
    """
    from .mocap import MocapStream

    headset = _read(rec.headset).replace(parent="track", child="eye")
    mocap = _read(rec.mocap)
    if rec.mocap_arrival is not None:
        arrival_traj = _read(rec.mocap_arrival)
        if len(arrival_traj) != len(mocap):
            raise ColocError(f"recording {rec.name}: mocap_arrival has {len(arrival_traj)} "
                             f"samples, mocap {len(mocap)}; they must be the same stream")
        arrival_mocap_clock = arrival_traj.stamps
    else:
        arrival_mocap_clock = mocap.stamps + rec.latency_ms / 1000.0
    method = cfg.calibration.method  # not "truth": the config refuses it with recordings
    if rec.calibration_headset is not None:
        cal = calibrate(_read(rec.calibration_headset), _read(rec.calibration_mocap), method)
    else:
        cal = calibrate(headset, mocap, method)
    rows = [Row(cfg.experiment, rec.name, 0, "user1", f"calibration/{method}", metric, value,
                unit) for metric, value, unit in (
        ("clock_offset", 1000 * cal.clock_offset_s, "ms"),
        ("calib_residual", cal.residual_rmse_m, "m"))]
    n = len(mocap)
    arrival = np.maximum.accumulate(arrival_mocap_clock - cal.clock_offset_s)
    stream = MocapStream(mocap.child, mocap.stamps, arrival, mocap.poses, np.ones(n, bool),
                         np.zeros(n, bool), np.zeros(n, bool))
    # only headset frames the mocap covers (on the headset clock) are evaluated
    t_mocap = mocap.stamps - cal.clock_offset_s
    inside = (headset.stamps >= t_mocap[0]) & (headset.stamps <= t_mocap[-1])
    headset = headset[inside]
    reference = mocap.shifted(-cal.clock_offset_s).interpolate(headset.stamps) \
        .compose(cal.body_T_eye, child="eye")
    tracked = np.ones(len(headset), dtype=bool)
    for k, sspec in enumerate(cfg.strategies):
        strategy = make_strategy(sspec.name, sspec.params, f"strategies[{k}].params")
        res = run_session(headset, tracked, stream, strategy, cal.body_T_eye,
                          cal.clock_offset_s, cfg.session.loss_timeout_s)
        for metric, (value, unit) in session_metrics(res, reference, cfg, rec.name).items():
            rows.append(Row(cfg.experiment, rec.name, 0, "user1", sspec.column, metric, value,
                            unit))
    return rows


# --- outputs ------------------------------------------------------------------------------


def write_results_csv(path: Path, rows: list[Row]) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([r.experiment, r.scenario, r.run, r.user, r.strategy, r.metric,
                        repr(float(r.value)), r.unit])


def write_config(path: Path, cfg: ExperimentConfig) -> None:
    path.write_text(dump_config(cfg))


def mean_table(rows: list[Row], metric: str, strategies: list[str]
               ) -> list[tuple[str, dict[str, float]]]:
    """Mean of ``metric`` per (scenario or user of a multi-user scenario) and strategy."""
    cells: dict[tuple[str, str], list[float]] = {}
    order: list[str] = []
    multi = {r.scenario for r in rows if r.user != "user1"}
    for r in rows:
        if r.metric != metric or r.strategy not in strategies:
            continue
        key = f"{r.scenario} {r.user}" if r.scenario in multi else r.scenario
        if key not in order:
            order.append(key)
        cells.setdefault((key, r.strategy), []).append(r.value)

    def mean(values: list[float]) -> float:
        finite = [v for v in values if np.isfinite(v)]
        return float(np.mean(finite)) if finite else float("nan")

    return [(key, {s: mean(cells[(key, s)]) for s in strategies if (key, s) in cells})
            for key in order]


TABLES = (
    ("ate_rmse_paper", "ATE RMSE vs mocap as received (the paper's measure) [cm]", 100, "{:.2f}"),
    ("ate_rmse", "ATE RMSE vs ground truth (co-location error) [cm]", 100, "{:.2f}"),
    ("jumps", "visible jumps (per-frame steps above threshold) [count]", 1, "{:.0f}"),
    ("max_step_translation", "largest per-frame correction step [cm]", 100, "{:.1f}"),
    ("display_latency", "displayed pose behind the true head [ms]", 1, "{:.1f}"),
    ("jitter", "jitter above the cutoff [mm]", 1000, "{:.2f}"),
    ("fistbump_hand_error", "fist-bump hand-to-hand vector error [cm]", 100, "{:.2f}"),
    ("remote_head_error", "head-to-head vector error, as seen [cm]", 100, "{:.2f}"),
)


def format_tables(rows: list[Row], strategies: list[str]) -> str:
    """The tables printed after a run: one column per strategy (means over seeds, runs)."""
    lines = []
    for metric, title, scale, fmt in TABLES:
        table = mean_table(rows, metric, strategies)
        if not table:
            continue
        width = max(12, *(len(k) for k, _ in table))
        cols = [max(10, len(s)) for s in strategies]
        lines.append(title)
        lines.append("  ".join(["".ljust(width), *(s.rjust(c) for s, c in
                                                  zip(strategies, cols, strict=True))]))
        for key, vals in table:
            cells = [fmt.format(vals[s] * scale) if s in vals else "-" for s in strategies]
            lines.append("  ".join([key.ljust(width), *(v.rjust(c) for v, c in
                                                       zip(cells, cols, strict=True))]))
        lines.append("")

    def mean_of(strategy: str, metric: str) -> float | None:
        vals = [r.value for r in rows if r.strategy == strategy and r.metric == metric]
        return float(np.mean(vals)) if vals else None

    methods = sorted({r.strategy for r in rows if r.strategy.startswith("calibration/")})
    if methods:
        lines.append("calibration (mean over users)")
        for m in methods:
            parts = []
            t = mean_of(m, "calib_translation_error")
            if t is not None:
                parts.append(f"error {1000 * t:.2f} mm / {mean_of(m, 'calib_rotation_error'):.3f}"
                             " deg")
            off = mean_of(m, "clock_offset")
            if off is not None:
                parts.append(f"clock offset {off:.1f} ms, residual "
                             f"{1000 * (mean_of(m, 'calib_residual') or 0):.2f} mm")
            lines.append(f"  {m.split('/', 1)[1]:<12} " + "; ".join(parts))
        lines.append("")
    return "\n".join(lines)


def trajectory_figure(path: Path, output: RunOutput) -> None:
    """Top-down view of one run, a panel per strategy: the truth, each user's displayed eye
    and the corrections."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n_users = len(output.scenario.users)
    strategies = list(output.sessions)
    fig, axes = plt.subplots(1, len(strategies), figsize=(4.2 * len(strategies), 4.4),
                             squeeze=False)
    for ax, name in zip(axes[0], strategies, strict=True):
        for i in range(n_users):
            user = output.scenario.users[i]
            res = output.sessions[name][i]
            act = res.active
            truth = user.truth.world_T_eye.positions[act]
            shown = res.displayed.positions[act]
            ax.plot(truth[:, 0], truth[:, 1], color="0.6", lw=2.5,
                    label="ground truth" if i == 0 else None)
            ax.plot(shown[:, 0], shown[:, 1], lw=0.8, color=f"C{i}",
                    label=f"{user.name} displayed")
            k = [e.frame for e in res.corrections()]
            if k:
                ax.plot(res.displayed.positions[k, 0], res.displayed.positions[k, 1], "x",
                        color="k", ms=4, label="corrections" if i == 0 else None)
        ax.set_title(f"{output.spec.name}: {name}")
        ax.set_aspect("equal")
        ax.set_xlim(-3.5, 3.5)
        ax.set_ylim(-3.5, 3.5)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_outputs(out_dir: Path, cfg: ExperimentConfig, rows: list[Row]) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    write_results_csv(out_dir / "results.csv", rows)
    write_config(out_dir / "config.resolved.yaml", cfg)


__all__ = ["COLUMNS", "Row", "RunOutput", "format_tables", "run_experiment", "run_one",
           "trajectory_figure", "write_outputs"]
