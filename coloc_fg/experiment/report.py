"""What a finished experiment shows and writes: the tables in the shape of the paper's Tables
1 and 2 (one column per strategy), and the output files."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from ..config import ExperimentConfig, dump_config
from .figures import experiment_figures
from .presentation import PER_METHOD, SHOWN
from .rows import CALIBRATION_COLUMNS, COLUMNS, CalibrationRow, Row, rows_csv
from .traces import RunTrace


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


def method_table(rows: list[Row], metric: str, strategies: list[str]
                 ) -> list[tuple[str, dict[str, float]]]:
    """:func:`mean_table` of ``metric`` per rendering method (from ``<metric>@<method>``):
    rows ``<scenario> <user> <method>``."""
    methods = list(dict.fromkeys(r.metric.partition("@")[2] for r in rows
                                 if r.metric.startswith(f"{metric}@")))
    tables = [(m, mean_table(rows, f"{metric}@{m}", strategies)) for m in methods]
    keys = list(dict.fromkeys(key for _, table in tables for key, _ in table))
    return [(f"{key} {m}", vals) for key in keys for m, table in tables
            for k, vals in table if k == key]


def format_tables(rows: list[Row], calibration_rows: list[CalibrationRow],
                  strategies: list[str]) -> str:
    """The tables printed after a run: one column per strategy (means over seeds, runs), the
    multi-user figures per rendering method, then the calibrations (means over users)."""
    lines = []
    by_method = [(dataclasses.replace(shown, title=f"{shown.title}, by rendering method"),
                  method_table(rows, shown.metric, strategies))
                 for shown in SHOWN if shown.metric in PER_METHOD]
    for shown, table in [(s, mean_table(rows, s.metric, strategies)) for s in SHOWN] \
            + by_method:
        if not table:
            continue
        width = max(12, *(len(k) for k, _ in table))
        cols = [max(10, len(s)) for s in strategies]
        lines.append(shown.heading)
        lines.append("  ".join(["".ljust(width), *(s.rjust(c) for s, c in
                                                  zip(strategies, cols, strict=True))]))
        for key, vals in table:
            cells = [shown.fmt.format(vals[s] * shown.scale) if s in vals else "-"
                     for s in strategies]
            lines.append("  ".join([key.ljust(width), *(v.rjust(c) for v, c in
                                                       zip(cells, cols, strict=True))]))
        lines.append("")

    def mean_of(method: str, metric: str, scenario: str | None = None) -> float | None:
        vals = [r.value for r in calibration_rows if r.method == method and r.metric == metric
                and scenario in (None, r.scenario)]
        return float(np.mean(vals)) if vals else None

    methods = sorted({r.method for r in calibration_rows})
    simulated = [m for m in methods if mean_of(m, "calib_translation_error") is not None]
    if simulated:
        lines.append("calibration (mean over users)")
        for m in simulated:
            t = 1000 * (mean_of(m, "calib_translation_error") or 0.0)
            lines.append(f"  {m:<12} error {t:.2f} mm / "
                         f"{mean_of(m, 'calib_rotation_error'):.3f} deg")
        lines.append("")
    lines += mapping_lines((r.scenario, r.method, r.metric, r.value) for r in calibration_rows)
    recorded = sorted({(r.scenario, r.method) for r in calibration_rows
                       if r.metric == "clock_offset"})
    if recorded:
        lines.append("calibration of each recording: the calibration recording's clock, "
                     "the run's own (re-estimated)")
        for scenario, m in recorded:
            def get(metric: str, sc: str = scenario, mm: str = m) -> float:
                return mean_of(mm, metric, sc) or 0.0
            lines.append(
                f"  {scenario:<12} {m:<6} clock offset {get('clock_offset'):.1f} ms (drift "
                f"{get('clock_drift'):.1f} ppm), on the run {get('run_clock_offset'):.1f} ms "
                f"(drift {get('run_clock_drift'):.1f} ppm); residual "
                f"{1000 * get('calib_residual'):.2f} mm")
        lines.append("")
    return "\n".join(lines)


def mapping_lines(items: Iterable[tuple[str, str, str, float]]) -> list[str]:
    """The marker mapping's errors per group (a scenario; with a sweep's values), mean and
    worst over markers and runs, as planned, as mapped and (where it ran) as the
    ``graph_corners`` calibration mapped them along, from ``(group, method, metric, value)``
    of its calibration rows."""
    values: dict[tuple[str, str, str], list[float]] = {}
    for group, method, metric, value in items:
        if metric in ("marker_position_error", "marker_rotation_error"):
            values.setdefault((group, method, metric), []).append(value)
    groups = list(dict.fromkeys(g for g, _, _ in values))
    if not groups:
        return []
    lines = ["marker mapping: error of the markers' positions [mm] and rotations [deg], "
             "mean / worst over the markers mapped in every run (their count)"]
    width = max(12, *(len(g) for g in groups))
    for group in groups:
        cells = []
        for method in ("planned", "mapped", "graph_corners"):
            if (group, method, "marker_position_error") not in values:
                continue  # graph_corners maps them along only where it is compared
            pos = np.array(values[(group, method, "marker_position_error")])
            rot = np.array(values[(group, method, "marker_rotation_error")])
            cells.append(f"{method} {1000 * pos.mean():.2f} / {1000 * pos.max():.2f} mm, "
                         f"{rot.mean():.3f} / {rot.max():.3f} deg")
        count = len(values[(group, "mapped", "marker_position_error")])
        lines.append(f"  {group:<{width}} {count:4d}: " + "; ".join(cells))
    return [*lines, ""]


def write_outputs(folder: Path, cfg: ExperimentConfig, rows: list[Row],
                  calibration_rows: list[CalibrationRow], traces: list[RunTrace],
                  recordings: dict[str, bytes]) -> str:
    """``results.csv``, ``calibration.csv`` (if any calibration ran), ``config.resolved.yaml``,
    ``tables.txt``, the figures (``figures/``, from ``traces``: see :mod:`.figures`) and the
    rerun recordings (``recordings/``) into ``folder``; returns the tables."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "results.csv").write_text(rows_csv(rows, COLUMNS), newline="")
    if calibration_rows:
        (folder / "calibration.csv").write_text(rows_csv(calibration_rows, CALIBRATION_COLUMNS),
                                                newline="")
    (folder / "config.resolved.yaml").write_text(dump_config(cfg))
    tables = format_tables(rows, calibration_rows, [s.column for s in cfg.strategies])
    (folder / "tables.txt").write_text(tables)
    if cfg.figures:
        strategies = [s.column for s in cfg.strategies]
        for name, png in experiment_figures(cfg.experiment, rows, traces, strategies).items():
            (folder / "figures").mkdir(exist_ok=True)
            (folder / "figures" / name).write_bytes(png)
    for name, data in recordings.items():
        (folder / "recordings").mkdir(exist_ok=True)
        (folder / "recordings" / name).write_bytes(data)
    return tables
