"""How the paper's threshold trades co-location error against visible jumps.

    python experiments/threshold_sweep.py [--seeds 0 1] [--scenario patrol] [--quick]

Runs the paper's protocol settings (configs/paper.yaml) for one scenario with the threshold
strategy at several thresholds, next to the smoothed strategy, and prints per threshold the
mean co-location error (ate_rmse), the paper's measure (ate_rmse_paper), visible jumps and the
largest correction step.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from coloc_fg.config import load_config
from coloc_fg.experiment import run_experiment

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--scenario", default="patrol",
                        choices=["line", "patrol", "circle", "multi_user"])
    parser.add_argument("--thresholds", type=float, nargs="+",
                        default=[0.02, 0.05, 0.10, 0.20])
    parser.add_argument("--quick", action="store_true", help="3 repetitions instead of 10")
    args = parser.parse_args()
    reps = 3 if args.quick else 10
    strategies = [f"{{name: threshold, label: 'threshold {t:g} m', params: {{threshold_m: {t}}}}}"
                  for t in args.thresholds] + ["{name: smoothed}"]
    cfg = load_config(ROOT / "configs" / "paper.yaml", [
        f"seeds={args.seeds}", "calibration.compare=[]", "figures=false",
        f"scenarios=[{{name: {args.scenario}, repetitions: {reps}, runs: 1}}]",
        f"strategies=[{', '.join(strategies)}]"])
    rows = run_experiment(cfg).rows
    print(f"{'strategy':<20} {'ate_rmse [cm]':>14} {'paper [cm]':>11} {'jumps':>6} "
          f"{'max step [cm]':>14}")
    for s in cfg.strategies:
        def mean(metric: str, column: str = s.column) -> float:
            return float(np.mean([r.value for r in rows
                                  if r.strategy == column and r.metric == metric]))

        print(f"{s.column:<20} {100 * mean('ate_rmse'):>14.2f} "
              f"{100 * mean('ate_rmse_paper'):>11.2f} {mean('jumps'):>6.1f} "
              f"{100 * mean('max_step_translation'):>14.2f}")


if __name__ == "__main__":
    main()
