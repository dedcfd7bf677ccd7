"""What a finished experiment shows and writes: the tables in the shape of the paper's Tables
1 and 2 (one column per strategy), and the output files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..config import ExperimentConfig, dump_config
from .rows import CALIBRATION_COLUMNS, COLUMNS, CalibrationRow, Row, rows_csv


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


def format_tables(rows: list[Row], calibration_rows: list[CalibrationRow],
                  strategies: list[str]) -> str:
    """The tables printed after a run: one column per strategy (means over seeds, runs), then
    the calibrations (means over users)."""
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

    def mean_of(method: str, metric: str) -> float | None:
        vals = [r.value for r in calibration_rows if r.method == method and r.metric == metric]
        return float(np.mean(vals)) if vals else None

    methods = sorted({r.method for r in calibration_rows})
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
            lines.append(f"  {m:<12} " + "; ".join(parts))
        lines.append("")
    return "\n".join(lines)


def write_outputs(folder: Path, cfg: ExperimentConfig, rows: list[Row],
                  calibration_rows: list[CalibrationRow], figures: dict[str, bytes]) -> str:
    """``results.csv``, ``calibration.csv`` (if any calibration ran), ``config.resolved.yaml``,
    ``tables.txt`` and ``figures/<scenario>.png`` into ``folder``; returns the tables."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "results.csv").write_text(rows_csv(rows, COLUMNS), newline="")
    if calibration_rows:
        (folder / "calibration.csv").write_text(rows_csv(calibration_rows, CALIBRATION_COLUMNS),
                                                newline="")
    (folder / "config.resolved.yaml").write_text(dump_config(cfg))
    tables = format_tables(rows, calibration_rows, [s.column for s in cfg.strategies])
    (folder / "tables.txt").write_text(tables)
    for name, png in figures.items():
        (folder / "figures").mkdir(exist_ok=True)
        (folder / "figures" / f"{name}.png").write_bytes(png)
    return tables
