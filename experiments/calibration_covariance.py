"""Does a calibration's covariance predict its error? The README's table, from a run.

    coloc-fg run configs/paper.yaml --out results/paper
    python experiments/calibration_covariance.py results/paper

For every method that reports covariances (the graph) over the run's simulated calibration
recordings: the actual errors of ``body_T_eye`` and of the clock offset (mean, RMS and worst)
beside what the covariances predict (the RMS of each error's length: the root of the trace),
and the normalised estimation error squared (NEES) with its 95 % chi-square band: for N
independent recordings the mean NEES of a 6-DoF error lies in ``chi2(0.025, 6N) / N`` to
``chi2(0.975, 6N) / N`` if the covariances are honest (1 degree of freedom for the clock).
(The recordings of one seed and run share their walk and their noise draws, each with its
user's own offset, so their errors are alike: the band assumes independent ones, and is
narrower than it should be.)
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy.stats import chi2


def recordings(path: Path) -> dict[str, list[dict[str, float]]]:
    """Per method that reports covariances, a mapping of metric to value per calibration
    recording."""
    per: dict[tuple, dict[str, float]] = defaultdict(dict)
    with path.open() as f:
        for row in csv.DictReader(f):
            key = (row["method"], row["scenario"], row["run"], row["user"])
            per[key][row["metric"]] = float(row["value"])
    out: dict[str, list[dict[str, float]]] = defaultdict(list)
    for (method, *_), metrics in per.items():
        if "calib_nees" in metrics:
            out[method].append(metrics)
    return out


def band(n: int, dof: int) -> tuple[float, float]:
    return chi2.ppf(0.025, dof * n) / n, chi2.ppf(0.975, dof * n) / n


def table(method: str, rows: list[dict[str, float]]) -> str:
    def col(key: str) -> np.ndarray:
        return np.array([r[key] for r in rows if key in r])

    n = len(rows)
    t, r, c = col("calib_translation_error"), col("calib_rotation_error"), \
        np.abs(col("clock_offset_error"))
    lines = [f"{method}: {n} calibration recordings", "",
             "| quantity | actual: mean | RMS | worst | predicted RMS (mean) | NEES mean "
             "| 95 % band |", "| --- | --- | --- | --- | --- | --- | --- |"]
    lo, hi = band(n, 6)
    lines.append(f"| `body_T_eye` translation [mm] | {1000 * t.mean():.2f} | "
                 f"{1000 * np.sqrt(np.mean(t**2)):.2f} | {1000 * t.max():.2f} | "
                 f"{1000 * col('calib_translation_sigma').mean():.2f} | "
                 f"{col('calib_nees').mean():.2f} (6-DoF) | {lo:.2f}-{hi:.2f} |")
    lines.append(f"| `body_T_eye` rotation [deg] | {r.mean():.4f} | "
                 f"{np.sqrt(np.mean(r**2)):.4f} | {r.max():.4f} | "
                 f"{col('calib_rotation_sigma').mean():.4f} | | |")
    nees = col("clock_offset_nees")
    lo, hi = band(len(nees), 1)
    lines.append(f"| clock offset [ms] | {c.mean():.3f} | {np.sqrt(np.mean(c**2)):.3f} | "
                 f"{c.max():.3f} | {col('clock_offset_sigma').mean():.3f} | "
                 f"{nees.mean():.2f} | {lo:.2f}-{hi:.2f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="a coloc-fg run's output folder")
    args = parser.parse_args()
    found = recordings(args.results / "calibration.csv")
    if not found:
        raise SystemExit(f"{args.results / 'calibration.csv'}: no calibration with "
                         "covariances (is graph in calibration.compare?)")
    for method, rows in sorted(found.items()):
        print(table(method, rows))
        print()


if __name__ == "__main__":
    main()
