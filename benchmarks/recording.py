"""What writing rerun recordings adds to a run, as ratios measured in one run.

    python benchmarks/recording.py [--json] [--repeat N]

For each cell of the built-in defaults (the paper's four scenarios, every strategy, one seed;
the figures off, so that only the recording differs), the cell is run in this process with
``rerun: false`` and with ``rerun: true``, alternately, ``--repeat`` times (default 2), and the
fastest of each kept. Prints per cell the two times, their ratio and the recording's size, and
the ratio over all cells (the issue's goal: at most 1.25), plus the time the figures of the
same run take to draw.
"""

from __future__ import annotations

import argparse
import json
import time

from coloc_fg.config import load_config
from coloc_fg.experiment import cell as cell_module
from coloc_fg.experiment import plan, run_cell, run_experiment
from coloc_fg.experiment.figures import experiment_figures

WRITING: list[float] = []


def _timed_record_run(*args, **kwargs):
    t0 = time.perf_counter()
    out = _record_run(*args, **kwargs)
    WRITING.append(time.perf_counter() - t0)
    return out


_record_run = cell_module.record_run
cell_module.record_run = _timed_record_run  # the cells' own call, timed


def _timed(cell) -> tuple[float, object]:
    t0 = time.perf_counter()
    result = run_cell(cell)
    return time.perf_counter() - t0, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    plain = plan(load_config(None, ["figures=false"]))
    recorded = plan(load_config(None, ["figures=false", "rerun=true"]))
    cells, total_plain, total_rerun, total_writing = [], 0.0, 0.0, 0.0
    for a, b in zip(plain, recorded, strict=True):
        t_plain = t_rerun = writing = float("inf")
        for _ in range(args.repeat):  # alternately, so that a slow spell hits both
            t_plain = min(t_plain, _timed(a)[0])
            t, res = _timed(b)
            t_rerun = min(t_rerun, t)
            writing = min(writing, WRITING[-1])
        size = len(res.recording)
        total_plain += t_plain
        total_rerun += t_rerun
        total_writing += writing
        cells.append({"cell": a.label, "plain_s": round(t_plain, 2),
                      "rerun_s": round(t_rerun, 2), "ratio": round(t_rerun / t_plain, 3),
                      "writing_s": round(writing, 2),
                      "writing_ratio": round((t_plain + writing) / t_plain, 3),
                      "recording_mb": round(size / 1e6, 1)})
    cfg = load_config(None, [])
    result = run_experiment(cfg)
    t0 = time.perf_counter()
    experiment_figures(cfg.experiment, result.rows, result.traces,
                       [s.column for s in cfg.strategies])
    figures_s = time.perf_counter() - t0
    out = {"cells": cells, "plain_s": round(total_plain, 1), "rerun_s": round(total_rerun, 1),
           "ratio_rerun_over_plain": round(total_rerun / total_plain, 3),
           "worst_cell_ratio": max(c["ratio"] for c in cells),
           "writing_s": round(total_writing, 1),
           "ratio_with_writing": round((total_plain + total_writing) / total_plain, 3),
           "worst_cell_ratio_with_writing": max(c["writing_ratio"] for c in cells),
           "recordings_mb": round(sum(c["recording_mb"] for c in cells), 1),
           "figures_s": round(figures_s, 1)}
    if args.json:
        print(json.dumps(out))
        return
    for c in cells:
        print(f"{c['cell']:<28} {c['plain_s']:7.2f} s  {c['rerun_s']:7.2f} s  "
              f"x{c['ratio']:.3f}  writing {c['writing_s']:.2f} s (x{c['writing_ratio']:.3f})"
              f"  {c['recording_mb']:6.1f} MB")
    for key in ("plain_s", "rerun_s", "ratio_rerun_over_plain", "worst_cell_ratio",
                "writing_s", "ratio_with_writing", "worst_cell_ratio_with_writing",
                "recordings_mb", "figures_s"):
        print(f"{key:>24}: {out[key]}")


if __name__ == "__main__":
    main()
