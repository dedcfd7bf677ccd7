"""The README's remote-users tables, from the network sweep.

    coloc-fg sweep configs/sweeps/network.yaml --out results/network
    python experiments/remote_users.py results/network

For every network preset and rendering method: each strategy's mean ``remote_head_error`` and
``remote_hand_error`` over seeds, runs and users ("head / hands" in cm), the worst of them for
``smoothed``, the rendered head's jitter and delay (means over the same, ``smoothed``), how
often each method is worse than the newest packet, and the runs in which ``smoothed`` with
``kalman`` exceeds 1 cm / 1.5 cm, beside the same run over the ideal network.
Markdown, as the README shows it.
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

import numpy as np

METHODS = ("newest", "interpolate", "extrapolate", "kalman")


def _pair(values: dict, preset: str, method: str, strategy: str, reduce) -> str:
    """``head / hands`` [cm] of one cell of the table."""
    head = reduce(values[(preset, method, strategy, "remote_head_error")])
    hand = reduce(values[(preset, method, strategy, "remote_hand_error")])
    return f"{100 * head:.2f} / {100 * hand:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="the sweep's output folder")
    parser.add_argument("--strategy", default="smoothed",
                        help="the strategy whose worst case and jitter are shown")
    args = parser.parse_args()
    values: dict[tuple[str, str, str, str], list[float]] = defaultdict(list)
    paired: dict[tuple[str, str, str, str], dict[tuple[str, str, str], float]] = \
        defaultdict(dict)
    strategies: list[str] = []
    with (args.folder / "results.csv").open(newline="") as f:
        for row in csv.DictReader(f):
            metric, _, method = row["metric"].partition("@")
            if not method:
                continue
            if row["strategy"] not in strategies:
                strategies.append(row["strategy"])
            key = (row["network.preset"], method, row["strategy"], metric)
            values[key].append(float(row["value"]))
            paired[key][(row["scenario"], row["run"], row["user"])] = float(row["value"])
    presets = list(dict.fromkeys(k[0] for k in values))
    n = len(values[(presets[0], METHODS[0], args.strategy, "remote_head_error")])
    print(f"remote_head_error / remote_hand_error [cm], mean over {n} users x runs x seeds; "
          f"worst for {args.strategy}\n")
    print("| network | method | " + " | ".join(strategies) + f" | {args.strategy} worst |")
    print("| --- | --- |" + " --- |" * (len(strategies) + 1))
    for preset in presets:
        for method in METHODS:
            cells = [_pair(values, preset, method, s, np.mean) for s in strategies] \
                + [_pair(values, preset, method, args.strategy, np.max)]
            print(f"| {preset} | {method} | " + " | ".join(cells) + " |")
    print(f"\n{args.strategy}: the remote head's jitter [mm] (worst) and delay [ms] (mean)\n")
    print("| network | " + " | ".join(METHODS) + " |")
    print("| --- |" + " --- |" * len(METHODS))
    for preset in presets:
        cells = []
        for method in METHODS:
            jit = values[(preset, method, args.strategy, "remote_jitter")]
            delay = values[(preset, method, args.strategy, "remote_delay")]
            cells.append(f"{1000 * np.mean(jit):.2f} ({1000 * np.max(jit):.2f}), "
                         f"{np.mean(delay):.1f} ms")
        print(f"| {preset} | " + " | ".join(cells) + " |")
    print(f"\n{args.strategy}: runs x users in which a method is worse than newest "
          f"(head, hands, jitter)\n")
    print("| network | " + " | ".join(METHODS[1:]) + " |")
    print("| --- |" + " --- |" * (len(METHODS) - 1))
    for preset in presets:
        cells = []
        for method in METHODS[1:]:
            worse = []
            for metric in ("remote_head_error", "remote_hand_error", "remote_jitter"):
                new = paired[(preset, "newest", args.strategy, metric)]
                it = paired[(preset, method, args.strategy, metric)]
                worse.append(sum(it[k] > new[k] for k in new))
            cells.append(", ".join(map(str, worse)) + f" of {n}")
        print(f"| {preset} | " + " | ".join(cells) + " |")
    method = METHODS[-1]
    head = {p: paired[(p, method, args.strategy, "remote_head_error")] for p in presets}
    hand = {p: paired[(p, method, args.strategy, "remote_hand_error")] for p in presets}
    print(f"\n{args.strategy} with {method}: the runs x users above 1 cm (head) or 1.5 cm "
          f"(hands), and the same with the ideal network\n")
    print("| network | scenario, run, user | head / hands | with the ideal network |")
    print("| --- | --- | --- | --- |")
    for preset in presets:
        for key in sorted(head[preset], key=lambda k: -head[preset][k]):
            if head[preset][key] <= 0.01 and hand[preset][key] <= 0.015:
                continue
            ideal = (f"{100 * head['ideal'][key]:.2f} / {100 * hand['ideal'][key]:.2f}"
                     if "ideal" in head else "-")
            print(f"| {preset} | {', '.join(key)} | {100 * head[preset][key]:.2f} / "
                  f"{100 * hand[preset][key]:.2f} | {ideal} |")


if __name__ == "__main__":
    main()
