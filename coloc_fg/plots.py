"""Figure primitives (matplotlib, headless): an error over time, a top-down path coloured by
its error with a zoomed inset around the largest error, a value per group with its spread.
The experiment figures (:mod:`coloc_fg.experiment.figures`) and ``coloc-fg eval --plot``
compose them. Sizes are chosen to be legible at 100 % zoom: 10 pt text, 9 pt legends, every
axis with a unit.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .geometry import FloatArray

if TYPE_CHECKING:  # matplotlib is imported when a figure is drawn: ``import coloc_fg`` stays light
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

STYLE = {"font.size": 10, "axes.titlesize": 10, "axes.labelsize": 10, "legend.fontsize": 9,
         "xtick.labelsize": 9, "ytick.labelsize": 9, "figure.dpi": 110}
DPI = 110
CMAP = "viridis"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # headless: no display needed
    import matplotlib.pyplot as plt

    return plt


def figure(rows: int, cols: int, panel: tuple[float, float] = (5.0, 3.2)
           ) -> tuple[Figure, np.ndarray]:
    """A figure of ``rows`` x ``cols`` panels (an array of axes, always 2-D), laid out by
    matplotlib's constrained layout (room for a legend and a title above the panels)."""
    plt = _pyplot()
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(rows, cols, figsize=(panel[0] * cols, panel[1] * rows + 0.6),
                                 squeeze=False, layout="constrained")
    return fig, axes


def legend_below(fig: Figure, axes: np.ndarray, title: str) -> None:
    """One legend for every panel (each label once) below them, and the figure's title."""
    handles, labels = [], []
    for ax in axes.flat:
        if not ax.get_visible():
            continue
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    fig.suptitle(title, fontsize=11)
    if labels:
        fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 7),
                   frameon=False)


def hide_unused(axes: np.ndarray, used: int) -> None:
    for ax in list(axes.flat)[used:]:
        ax.set_visible(False)


def error_colorbar(fig: Figure, lines: object, axes: object, vmax_cm: float, label: str
                   ) -> None:
    """The colour bar of :func:`colored_path` (ticks in plain centimetres)."""
    bar = fig.colorbar(lines, ax=axes, shrink=0.7, label=label)
    ticks = [t for t in (0.1, 0.3, 1, 3, 10, 30, 100) if t <= max(vmax_cm, 0.2)]
    bar.set_ticks(ticks, labels=[f"{t:g}" for t in ticks])


def log_axis(ax: Axes) -> None:
    """A logarithmic y axis labelled in plain numbers (0.1, 1, 10)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())


def auto_scale(ax: Axes, values: FloatArray) -> None:
    """A logarithmic y axis where the values span more than 30x (symmetric-log if some are
    zero or negative), so that one strategy far above the others does not flatten them."""
    from matplotlib.ticker import FuncFormatter

    positive = values[values > 0]
    if not len(positive) or positive.max() < 30 * positive.min():
        return
    if np.all(values > 0):
        log_axis(ax)
        return
    ax.set_yscale("symlog", linthresh=max(positive.min(), 1e-3 * positive.max()))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    low = float(values.min())
    ax.set_ylim(0 if low >= 0 else 1.5 * low, 1.5 * float(values.max()))


def upper_envelope(stamps: FloatArray, values: FloatArray, bin_s: float
                   ) -> tuple[FloatArray, FloatArray]:
    """The largest value in each ``bin_s`` of time (at the bin's first stamp): a long series
    drawn legibly, its peaks kept."""
    if bin_s <= 0 or len(stamps) < 2:
        return stamps, values
    idx = np.floor((stamps - stamps[0]) / bin_s + 1e-9).astype(np.int64)  # 0.6 / 0.2 is 2.99..
    starts = np.flatnonzero(np.r_[True, np.diff(idx) > 0])
    return stamps[starts], np.maximum.reduceat(values, starts)


def png(fig: Figure) -> bytes:
    """The figure as PNG bytes (and closed)."""
    plt = _pyplot()
    buf = io.BytesIO()
    with plt.rc_context(STYLE):
        fig.savefig(buf, format="png", dpi=DPI)
    plt.close(fig)
    return buf.getvalue()


def save(fig: Figure, path) -> None:
    """Write the figure to ``path`` (the format from its suffix) and close it."""
    plt = _pyplot()
    with plt.rc_context(STYLE):
        fig.savefig(path, dpi=DPI)
    plt.close(fig)


def error_over_time(ax: Axes, stamps: FloatArray, error_m: FloatArray, label: str,
                    color: str, marks: FloatArray | None = None, bin_s: float = 0.0) -> None:
    """An error [cm] against time [s] (with ``bin_s``, its upper envelope); ``marks``
    (stamps) drawn as ticks on the line."""
    t, err = upper_envelope(stamps, error_m, bin_s)
    ax.plot(t, 100 * err, lw=0.9, color=color, label=label)
    if marks is not None and len(marks) and len(t):
        ax.plot(marks, np.interp(marks, t, 100 * err), "|", color=color, ms=9, mew=1.4)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("error [cm]")
    ax.grid(alpha=0.3)


def mark_events(ax: Axes, stamps: Sequence[float], label: str, color: str = "0.35") -> None:
    """Vertical dashed lines at ``stamps`` (e.g. relocalisations), labelled once."""
    for i, t in enumerate(stamps):
        ax.axvline(t, color=color, ls="--", lw=0.8, label=label if i == 0 else None)


def colored_path(ax: Axes, xy: FloatArray, error_m: FloatArray, vmax_cm: float):
    """The path ``xy`` (N, 2) [m], each segment coloured by its error [cm] on a logarithmic
    scale from 0.1 cm to ``vmax_cm`` (millimetres and decimetres both told apart)."""
    from matplotlib.collections import LineCollection
    from matplotlib.colors import LogNorm

    segments = np.stack([xy[:-1], xy[1:]], axis=1)
    norm = LogNorm(0.1, max(vmax_cm, 0.2), clip=True)
    lines = LineCollection(segments, cmap=CMAP, norm=norm, lw=1.4)
    lines.set_array(100 * error_m[1:])
    ax.add_collection(lines)
    return lines


def topdown(ax: Axes, xy: FloatArray, truth_xy: FloatArray, error_m: FloatArray,
            vmax_cm: float, title: str, inset_half_m: float = 0.25) -> object:
    """A top-down view: the true path in grey, the displayed one coloured by its error, and an
    inset zoomed on the largest error (with the true and displayed positions there)."""
    step = max(1, len(xy) // MAX_SEGMENTS)  # drawn decimated, each piece its largest error
    starts = np.arange(0, len(xy), step)
    ax.plot(truth_xy[starts, 0], truth_xy[starts, 1], color="0.75", lw=3.0,
            label="ground truth")
    lines = colored_path(ax, xy[starts], np.maximum.reduceat(error_m, starts), vmax_cm)
    ax.set_aspect("equal")
    lo = np.minimum(xy.min(axis=0), truth_xy.min(axis=0)) - 0.3
    hi = np.maximum(xy.max(axis=0), truth_xy.max(axis=0)) + 0.3
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    k = int(np.argmax(error_m))
    half = max(inset_half_m, 1.5 * error_m[k])
    inset = ax.inset_axes(_emptiest((xy[starts] - lo) / (hi - lo)))
    near = np.all(np.abs(xy - xy[k]) < 2 * half, axis=1)  # the inset, at full resolution
    for run in np.split(np.flatnonzero(near), np.flatnonzero(np.diff(np.flatnonzero(near)) > 1)
                        + 1):
        inset.plot(truth_xy[run, 0], truth_xy[run, 1], color="0.75", lw=3.0)
        if len(run) > 1:
            colored_path(inset, xy[run], error_m[run], vmax_cm)
    inset.plot(*truth_xy[k], "o", color="k", ms=4)
    inset.plot(*xy[k], "x", color="r", ms=6, mew=1.5)
    inset.set_xlim(xy[k, 0] - half, xy[k, 0] + half)
    inset.set_ylim(xy[k, 1] - half, xy[k, 1] + half)
    inset.set_aspect("equal")
    inset.set_xticks([])
    inset.set_yticks([])
    inset.text(0.5, 0.03, f"largest: {100 * error_m[k]:.1f} cm", transform=inset.transAxes,
               ha="center", va="bottom", fontsize=9,
               bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none", "pad": 1})
    ax.indicate_inset_zoom(inset, edgecolor="0.3")
    return lines


INSET_SIZE = 0.36
MAX_SEGMENTS = 4000  #: a path is drawn with at most about this many segments
_INSET_PLACES = ((0.32, 0.32), (0.62, 0.62), (0.02, 0.62), (0.62, 0.02), (0.02, 0.02))


def _emptiest(unit_xy: FloatArray) -> tuple[float, float, float, float]:
    """Where in the axes (fractions) an inset covers the fewest points of the path: the
    centre (a loop's inside) or a corner."""
    def covered(place: tuple[float, float]) -> int:
        x0, y0 = place
        inside = ((unit_xy[:, 0] > x0) & (unit_xy[:, 0] < x0 + INSET_SIZE)
                  & (unit_xy[:, 1] > y0) & (unit_xy[:, 1] < y0 + INSET_SIZE))
        return int(inside.sum())

    x0, y0 = min(_INSET_PLACES, key=covered)
    return x0, y0, INSET_SIZE, INSET_SIZE


def spread(ax: Axes, position: float, values: FloatArray, interval: tuple[float, float],
           color: str, label: str | None, width: float = 0.12) -> None:
    """The values at ``position`` as points (spread sideways, deterministically), their mean
    as a bar and its interval as an error bar."""
    values = np.asarray(values, dtype=float)
    if not len(values):
        return
    offsets = np.linspace(-width, width, len(values)) if len(values) > 1 else np.zeros(1)
    ax.plot(position + offsets, values, "o", color=color, ms=3, alpha=0.55)
    mean = float(np.mean(values))
    low, high = interval
    err = None if not np.isfinite(low) else [[mean - low], [high - mean]]
    ax.errorbar([position], [mean], yerr=err, fmt="_", color=color, ms=14, mew=2.0,
                capsize=4, label=label)
