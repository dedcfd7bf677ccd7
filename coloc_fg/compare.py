"""Which strategy wins, and by more than noise: the statistics of a results folder.

For one metric, per group (scenario, or scenario and user for multi-user scenarios, and per
swept value of a sweep), each strategy's mean over its runs (seeds and runs) with a 95 %
bootstrap interval, and its paired difference to the baseline strategy on the same runs, with
a 95 % bootstrap interval and a two-sided Wilcoxon signed-rank p-value (``scipy.stats``). The
p-values of all comparisons in the table are corrected together for multiple comparisons
(Holm 1979); a difference is called significant when the corrected p is below 0.05. With n
pairs the smallest two-sided Wilcoxon p is 2 / 2**n, and Holm multiplies the smallest by the
number m of comparisons: nothing can be significant unless 2**(n - 1) > m / 0.05 (16
comparisons need 10 runs). The table says so when it is the case.

Bootstrap: 2000 resamples of the runs, percentile interval, the generator seeded by the
group and strategy, so a table is the same every time.
"""

from __future__ import annotations

import csv
import io
import math
import zlib
from collections import defaultdict
from dataclasses import astuple, dataclass, fields
from pathlib import Path

import numpy as np

from . import plots
from .errors import ConfigError
from .experiment.report import mapping_lines
from .experiment.rows import CALIBRATION_COLUMNS, COLUMNS
from .statistics import bootstrap_interval, holm, wilcoxon_p

ALPHA = 0.05


@dataclass(frozen=True)
class Comparison:
    """One strategy in one group, against the baseline."""

    group: str  #: e.g. "mocap.latency_ms=70 patrol"
    strategy: str
    n: int  #: runs
    mean: float
    low: float  #: 95 % bootstrap interval of the mean
    high: float
    pairs: int  #: runs with the baseline too
    diff: float  #: mean of (strategy - baseline) over the pairs
    diff_low: float
    diff_high: float
    p: float  #: Wilcoxon signed-rank, two-sided (NaN: no pairs, or the baseline itself)
    p_holm: float

    @property
    def significant(self) -> bool:
        return self.p_holm < ALPHA


def compare_rows(rows: list[dict[str, str]], metric: str, baseline: str,
                 keys: list[str]) -> list[Comparison]:
    """The comparisons of tidy result rows (dicts of ``results.csv``'s columns; ``keys``:
    the swept ones)."""
    multi = {r["scenario"] for r in rows if r["user"] != "user1"}
    data: dict[str, dict[str, dict[tuple[str, str], float]]] = defaultdict(
        lambda: defaultdict(dict))
    for r in rows:
        if r["metric"] != metric:
            continue
        value = float(r["value"])
        if not math.isfinite(value):
            continue
        where = " ".join([*(f"{k}={r[k]}" for k in keys), r["scenario"],
                          *([r["user"]] if r["scenario"] in multi else [])])
        data[where][r["strategy"]][(r["run"], r["user"])] = value
    strategies = sorted({s for by in data.values() for s in by})
    if baseline not in strategies:
        raise ConfigError(f"--baseline {baseline!r}: no such strategy with {metric}; "
                          f"strategies: {', '.join(strategies) or 'none'}")
    out = []
    for group, by in data.items():
        base = by.get(baseline, {})
        for strategy, runs in by.items():
            rng = np.random.default_rng(zlib.crc32(f"{group}|{strategy}".encode()))
            values = np.array(list(runs.values()))
            low, high = bootstrap_interval(values, rng)
            pairs = sorted(set(runs) & set(base)) if strategy != baseline else []
            diffs = np.array([runs[u] - base[u] for u in pairs])
            d_low, d_high = bootstrap_interval(diffs, rng)
            out.append(Comparison(group, strategy, len(values), float(values.mean()), low,
                                  high, len(pairs),
                                  float(diffs.mean()) if len(diffs) else math.nan,
                                  d_low, d_high,
                                  wilcoxon_p(diffs) if strategy != baseline else math.nan,
                                  math.nan))
    corrected = holm([c.p for c in out])
    return [Comparison(*astuple(c)[:-1], q) for c, q in zip(out, corrected, strict=True)]


def read_results(folder: Path) -> tuple[list[dict[str, str]], list[str]]:
    """A results folder's rows and its swept keys (the columns after the tidy ones)."""
    path = folder / "results.csv"
    if not path.is_file():
        raise ConfigError(f"{folder}: no results.csv (a folder of coloc-fg run or sweep)")
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames or []
        if tuple(header[: len(COLUMNS)]) != COLUMNS:
            raise ConfigError(f"{path}: expected the columns {','.join(COLUMNS)} first")
        return list(reader), header[len(COLUMNS):]


@dataclass(frozen=True)
class ComparisonTable:
    metric: str
    baseline: str
    keys: list[str]  #: the swept keys
    comparisons: list[Comparison]
    rows: list[dict[str, str]]  #: the results it was made of


def compare_folder(folder: Path, metric: str, baseline: str) -> ComparisonTable:
    rows, keys = read_results(folder)
    metrics = sorted({r["metric"] for r in rows})
    if metric not in metrics:
        raise ConfigError(f"--metric {metric!r}: not in {folder / 'results.csv'}; metrics: "
                          f"{', '.join(metrics)}")
    return ComparisonTable(metric, baseline, keys, compare_rows(rows, metric, baseline, keys),
                           rows)


def format_comparison(table: ComparisonTable) -> str:
    lines = [f"{table.metric}: mean [95 % interval] over runs; difference to {table.baseline} "
             "on the same runs, Wilcoxon p (Holm-corrected)"]
    width = max(len(c.group) for c in table.comparisons)
    swidth = max(len(c.strategy) for c in table.comparisons)
    for c in sorted(table.comparisons, key=lambda c: (c.group, c.strategy)):
        text = f"{c.group:<{width}}  {c.strategy:<{swidth}}  n={c.n:<3} {c.mean:10.4g} " \
               f"[{c.low:.4g}, {c.high:.4g}]"
        if c.strategy == table.baseline:
            text += "  (baseline)"
        elif c.pairs:
            mark = "  *" if c.significant else ""
            text += f"  diff {c.diff:+.4g} [{c.diff_low:+.4g}, {c.diff_high:+.4g}] " \
                    f"p={c.p:.3g} p_holm={c.p_holm:.3g}{mark}"
        lines.append(text)
    lines.append(f"* p_holm < {ALPHA}")
    tested = [c for c in table.comparisons if c.pairs]
    if tested and min(2.0 / 2**c.pairs for c in tested) * len(tested) >= ALPHA:
        n = max(c.pairs for c in tested)
        lines.append(f"(with {n} runs a pair and {len(tested)} comparisons no difference can "
                     f"reach p_holm < {ALPHA}: the smallest Wilcoxon p is 2/2**{n}; run more "
                     "seeds)")
    return "\n".join(lines)


def mapping_summary(folder: Path, keys: list[str]) -> list[str]:
    """The marker mapping of a results folder (``calibration.csv``'s rows of
    ``calibration.map_markers``), per scenario and swept value; nothing without one."""
    path = folder / "calibration.csv"
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        if tuple((reader.fieldnames or [])[: len(CALIBRATION_COLUMNS)]) != CALIBRATION_COLUMNS:
            raise ConfigError(f"{path}: expected the columns {','.join(CALIBRATION_COLUMNS)} "
                              "first")
        return mapping_lines((" ".join([*(f"{k}={r[k]}" for k in keys), r["scenario"]]),
                              r["method"], r["metric"], float(r["value"])) for r in reader)


def write_comparison(folder: Path, table: ComparisonTable) -> list[Path]:
    """``compare_<metric>.csv`` and ``compare_<metric>.png`` into ``folder``."""
    out = io.StringIO(newline="")
    writer = csv.writer(out)
    writer.writerow([f.name for f in fields(Comparison)] + ["significant"])
    for c in table.comparisons:
        writer.writerow([*astuple(c), c.significant])
    path = folder / f"compare_{table.metric}.csv"
    path.write_text(out.getvalue(), newline="")
    figure = folder / f"compare_{table.metric}.png"
    _figure(figure, table.rows, table.keys, table.metric)
    return [path, figure]


def _figure(path: Path, rows: list[dict[str, str]], keys: list[str], metric: str) -> None:
    """The metric against each swept key (or per group, for a run), a line per strategy with
    its 95 % interval band."""
    chosen = [r for r in rows if r["metric"] == metric and math.isfinite(float(r["value"]))]
    unit = chosen[0]["unit"] if chosen else ""
    axes_keys = keys or ["scenario"]
    fig, axes = plots.figure(1, len(axes_keys), (5.5, 4.2))
    strategies = sorted({r["strategy"] for r in chosen})
    for ax, key in zip(axes[0], axes_keys, strict=True):
        xs = sorted({r[key] for r in chosen}, key=_sort_key)
        for k, strategy in enumerate(strategies):
            mean, low, high = [], [], []
            for x in xs:
                v = np.array([float(r["value"]) for r in chosen
                              if r[key] == x and r["strategy"] == strategy])
                lo, hi = bootstrap_interval(v, np.random.default_rng(k))
                mean.append(v.mean() if len(v) else np.nan)
                low.append(lo)
                high.append(hi)
            pos = np.arange(len(xs))
            ax.plot(pos, mean, "o-", color=f"C{k}", label=strategy)
            ax.fill_between(pos, low, high, color=f"C{k}", alpha=0.2)
        plots.auto_scale(ax, np.array([float(r["value"]) for r in chosen]))
        ax.set_xticks(np.arange(len(xs)), xs)
        ax.set_xlabel(key)
        ax.set_ylabel(f"{metric} [{unit}]")
        ax.grid(alpha=0.3)
        ax.legend(loc="best")
    plots.save(fig, path)


def _sort_key(value: str) -> tuple[int, float | str]:
    try:
        return 0, float(value)
    except ValueError:
        return 1, value
