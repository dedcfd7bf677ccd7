"""The README's model-mismatch tables, from the mismatch study.

    coloc-fg sweep configs/mismatch.yaml --out results/mismatch
    python experiments/mismatch.py results/mismatch

Each point of the study moves one thing away from what the estimators assume (the headset's
drift, the mocap's noise, its latency, the relocalisation rate). Printed, as Markdown: every
strategy's co-location error (``ate_rmse``, cm: the mean over scenarios, runs and seeds, and
the worst scenario's mean) and visible jumps (mean per run) at every point; then the issue's
goals per scenario at 4x the drift (``smoothed`` against its oracle, against itself at the
assumed drift, against ``threshold``), and across the study the runs in which ``smoothed``
has more co-location error than ``threshold`` or a visible jump, with whether that jump is a
snap (a relocalisation beyond ``snap_m``, applied at once as a blink would hide it).
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

import numpy as np

#: the study's axes: a swept key, its value at the centre (configs/paper.yaml), how to name it
AXES = (("headset.pos_rw_per_sqrt_m", 0.004, lambda v: f"drift {v / 0.004:g}x"),
        ("mocap.noise_pos_m", 0.0005, lambda v: f"mocap noise {v / 0.0005:g}x"),
        ("mocap.latency_ms", 70.0, lambda v: f"latency {v:g} ms"),
        ("headset.reloc_per_min", 0.05, lambda v: f"relocalisation {v:g}/min"))
CENTRE = "as assumed"


def point_name(row: dict) -> str:
    """The point's name: the axis it moves, or the centre."""
    for key, centre, name in AXES:
        if not np.isclose(float(row[key]), centre):
            return name(float(row[key]))
    return CENTRE


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="the study's output folder")
    args = parser.parse_args()
    # (point, scenario, strategy, metric) -> {(run, user): value}
    values: dict[tuple[str, str, str, str], dict[tuple[str, str], float]] = \
        defaultdict(dict)
    points: list[str] = []
    strategies: list[str] = []
    scenarios: list[str] = []
    with (args.folder / "results.csv").open(newline="") as f:
        for row in csv.DictReader(f):
            if row["metric"] not in ("ate_rmse", "jumps", "corrections"):
                continue
            point = point_name(row)
            for seen, new in ((points, point), (strategies, row["strategy"]),
                              (scenarios, row["scenario"])):
                if new not in seen:
                    seen.append(new)
            run = (row["run"], row["user"])  # runs are numbered across seeds
            values[(point, row["scenario"], row["strategy"], row["metric"])][run] = \
                float(row["value"])
    points.sort(key=lambda p: (p != CENTRE, p))

    def mean(point, scenario, strategy, metric):
        return float(np.mean(list(values[(point, scenario, strategy, metric)].values())))

    n = len(values[(CENTRE, scenarios[0], strategies[0], "ate_rmse")])
    print(f"co-location error (ate_rmse) [cm]: mean over {len(scenarios)} scenarios "
          f"({', '.join(scenarios)}) x {n} runs, (worst scenario's mean); visible jumps per "
          "run\n")
    print("| point | " + " | ".join(strategies) + " |")
    print("| --- |" + " --- |" * len(strategies))
    for point in points:
        cells = []
        for s in strategies:
            per = [mean(point, sc, s, "ate_rmse") for sc in scenarios]
            jumps = np.mean([mean(point, sc, s, "jumps") for sc in scenarios])
            cells.append(f"{100 * np.mean(per):.2f} ({100 * max(per):.2f}) · {jumps:.2g}")
        print(f"| {point} | " + " | ".join(cells) + " |")

    four = "drift 4x"
    if four in points:
        print("\nAt 4x the assumed drift, per scenario (smoothed's ate_rmse, cm; ratios of "
              "means):\n")
        print("| scenario | smoothed | oracle | / oracle | at assumed drift | / assumed | "
              "threshold / smoothed | jumps |")
        print("| --- | --- | --- | --- | --- | --- | --- | --- |")
        for sc in scenarios:
            sm, orc = mean(four, sc, "smoothed", "ate_rmse"), \
                mean(four, sc, "smoothed_oracle", "ate_rmse")
            own, thr = mean(CENTRE, sc, "smoothed", "ate_rmse"), \
                mean(four, sc, "threshold", "ate_rmse")
            jumps = sum(values[(four, sc, "smoothed", "jumps")].values())
            print(f"| {sc} | {100 * sm:.2f} | {100 * orc:.2f} | {sm / orc:.2f} | "
                  f"{100 * own:.2f} | {sm / own:.2f} | {thr / sm:.1f} | {jumps:g} |")

    worse, jumped = [], []
    total = 0
    for point in points:
        for sc in scenarios:
            sm = values[(point, sc, "smoothed", "ate_rmse")]
            th = values[(point, sc, "threshold", "ate_rmse")]
            for run, v in sm.items():
                total += 1
                if v > th[run]:
                    worse.append((point, sc, run, v, th[run]))
                j = values[(point, sc, "smoothed", "jumps")][run]
                if j > 0:
                    snaps = values[(point, sc, "smoothed", "corrections")].get(run, 0.0)
                    jumped.append((point, sc, run, j, snaps))
    print(f"\nAcross the study ({total} runs): smoothed has more co-location error than "
          f"threshold in {len(worse)}; a visible jump in {len(jumped)}")
    for point, sc, run, v, t in worse:
        print(f"- worse: {point}, {sc}, run/user {'/'.join(run)}: {100 * v:.2f} cm vs "
              f"{100 * t:.2f} cm")
    for point, sc, run, j, snaps in jumped:
        print(f"- jump: {point}, {sc}, run/user {'/'.join(run)}: {j:g} visible, "
              f"{snaps:g} snaps (relocalisations beyond snap_m)")


if __name__ == "__main__":
    main()
