"""The figures of an experiment, drawn from its cells' traces (:mod:`.traces`) and rows:

``figures/<scenario>_error.png``    co-location error over time, a panel per run (and user), a
                                    line per strategy, corrections as ticks on the lines and
                                    the headset's relocalisations as dashed lines;
``figures/<scenario>_topdown.png``  the first run from above, a panel per strategy (and user):
                                    the displayed path coloured by its error, the truth in grey,
                                    an inset zoomed on the largest error;
``figures/summary.png``             each metric per strategy and scenario: every run as a point,
                                    the mean with its 95 % bootstrap interval, and the paper's
                                    published figure where it has one.
"""

from __future__ import annotations

import math
import zlib
from typing import TYPE_CHECKING

import numpy as np

from .. import plots
from ..metrics import rms
from ..statistics import bootstrap_interval
from .presentation import SHOWN
from .rows import Row
from .traces import RunTrace

if TYPE_CHECKING:
    from matplotlib.figure import Figure

MAX_PANELS = 24  #: error panels per figure (the first runs; a figure stays readable)
ENVELOPE_S = 0.2  #: runs over a minute are drawn as the largest error in each 0.2 s
#: the paper's ATE RMSE of its threshold re-alignment, against the mocap as received [m]
#: (co-located-vr-paper.tex, as listed in shared/paper/REFERENCE.md)
PAPER_ATE_RMSE_M = {"line": 0.03410, "patrol": 0.03102, "circle": 0.04880,
                    "multi_user user1": 0.05192, "multi_user user2": 0.05184}

def _color(strategies: list[str], name: str) -> str:
    return f"C{strategies.index(name) % 10}"


def error_figure(scenario: str, traces: list[RunTrace]) -> Figure:
    """Co-location error over time for every run of ``scenario`` (small multiples)."""
    strategies = list(dict.fromkeys(s for t in traces for s in t.strategies))
    every = [(t, u) for t in traces for u in t.users]
    panels = every[:MAX_PANELS]
    cols = 1 if len(panels) == 1 else 2
    rows = math.ceil(len(panels) / cols)
    fig, axes = plots.figure(rows, cols, (11.0, 3.4) if cols == 1 else (7.0, 2.9))
    longest = max(s.stamps[-1] - s.stamps[0] for t in traces for s in t.series
                  if len(s.stamps))
    bin_s = ENVELOPE_S if longest > 60.0 else 0.0
    for ax, (trace, user) in zip(axes.flat, panels, strict=False):
        for s in trace.series:
            if s.user == user:
                plots.error_over_time(ax, s.stamps, s.error_m, s.strategy,
                                      _color(strategies, s.strategy), s.corrections, bin_s)
        plots.mark_events(ax, trace.relocalisations.get(user, []), "relocalisation")
        plots.log_axis(ax)
        ax.set_ylim(bottom=0.03)
        who = f", {user}" if len(trace.users) > 1 else ""
        ax.set_title(f"{scenario}: {trace.label}{who}")
    plots.hide_unused(axes, len(panels))
    more = f" (the first {MAX_PANELS} of {len(every)})" if len(every) > MAX_PANELS else ""
    how = f"the largest in each {bin_s:g} s; " if bin_s else ""
    plots.legend_below(fig, axes, f"{scenario}: co-location error over time, every run{more} "
                       f"({how}ticks: corrections)")
    return fig


def topdown_figure(scenario: str, trace: RunTrace) -> Figure:
    """The drawn run from above, a panel per strategy and user."""
    drawn = [s for s in trace.series if s.xy is not None and len(s.xy) > 1]
    vmax = max(1.0, float(np.percentile(np.concatenate([100 * s.error_m for s in drawn]),
                                        99.5)))
    # one user: up to three panels a row; several: a row per user, a column per strategy
    cols = min(len(drawn), 3) if len(trace.users) == 1 else len(trace.strategies)
    rows = math.ceil(len(drawn) / cols)
    fig, axes = plots.figure(rows, cols, (4.6, 4.4) if cols <= 3 else (4.0, 3.6))
    lines = None
    for ax, s in zip(axes.flat, drawn, strict=False):
        who = f" {s.user}" if len(trace.users) > 1 else ""
        lines = plots.topdown(ax, s.xy, s.truth_xy, s.error_m, vmax,
                              f"{s.strategy}{who}: RMSE {100 * rms(s.error_m):.2f} cm")
    plots.hide_unused(axes, len(drawn))
    if lines is not None:
        plots.error_colorbar(fig, lines, axes, vmax, "co-location error [cm]")
    fig.suptitle(f"{scenario}, {trace.label}: the displayed path coloured by its co-location "
                 "error (grey: the truth); insets: around the largest error", fontsize=11)
    return fig


def _group(row: Row, multi: set[str]) -> str:
    return f"{row.scenario} {row.user}" if row.scenario in multi else row.scenario


def summary_figure(experiment: str, rows: list[Row], strategies: list[str]) -> Figure:
    """Each metric per strategy and scenario: the runs, their mean and its 95 % interval."""
    multi = {r.scenario for r in rows if r.user != "user1"}
    metrics = [m for m in SHOWN if any(r.metric == m.metric for r in rows)]
    cols = min(2, len(metrics))
    nrows = math.ceil(len(metrics) / cols)
    fig, axes = plots.figure(nrows, cols, (7.5, 3.1))
    width = 0.8 / len(strategies)
    for ax, shown in zip(axes.flat, metrics, strict=False):
        metric, scale = shown.metric, shown.scale
        chosen = [r for r in rows if r.metric == metric and math.isfinite(r.value)]
        groups = list(dict.fromkeys(_group(r, multi) for r in chosen))
        for g, group in enumerate(groups):
            for k, strategy in enumerate(strategies):
                values = np.array([scale * r.value for r in chosen if r.strategy == strategy
                                   and _group(r, multi) == group])
                rng = np.random.default_rng(zlib.crc32(f"{metric}|{group}|{strategy}".encode()))
                plots.spread(ax, g - 0.4 + width * (k + 0.5), values,
                             bootstrap_interval(values, rng), _color(strategies, strategy),
                             strategy, width=width * 0.3)
            paper = PAPER_ATE_RMSE_M.get(group)
            if metric == "ate_rmse_paper" and paper is not None and "threshold" in strategies:
                x = g - 0.4 + width * (strategies.index("threshold") + 0.5)
                ax.plot([x], [scale * paper], marker="*", color="k", ms=11, ls="none",
                        label="the paper (threshold)")
        ax.set_xticks(range(len(groups)), groups)
        ax.set_ylabel(f"{metric} [{shown.unit}]")
        ax.set_title(shown.title)
        ax.grid(alpha=0.3, axis="y")
        plots.auto_scale(ax, np.array([scale * r.value for r in chosen]))
    plots.hide_unused(axes, len(metrics))
    plots.legend_below(fig, axes, f"{experiment}: every run (points), the mean and its 95 % "
                       "bootstrap interval (bars)")
    return fig


def experiment_figures(experiment: str, rows: list[Row], traces: list[RunTrace],
                       strategies: list[str]) -> dict[str, bytes]:
    """Every figure of an experiment by file name (``figures/`` relative)."""
    out: dict[str, bytes] = {}
    by_scenario: dict[str, list[RunTrace]] = {}
    for t in traces:
        by_scenario.setdefault(t.scenario, []).append(t)
    for scenario, ts in by_scenario.items():
        out[f"{scenario}_error.png"] = plots.png(error_figure(scenario, ts))
        drawn = next((t for t in ts if t.drawn), None)
        if drawn is not None:
            out[f"{scenario}_topdown.png"] = plots.png(topdown_figure(scenario, drawn))
    if rows:
        out["summary.png"] = plots.png(summary_figure(experiment, rows, strategies))
    return out
