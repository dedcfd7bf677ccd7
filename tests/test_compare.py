"""The statistics of a results folder: a known difference is found, none is not (at the
stated rate), and the CLI writes its table and figure."""

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

from coloc_fg.compare import compare_rows, mapping_summary
from coloc_fg.experiment import CALIBRATION_COLUMNS, COLUMNS

ROOT = Path(__file__).resolve().parents[1]


def _rows(rng, shift: dict[str, float], runs=20, sd=0.01, extra=None) -> list[dict]:
    """Tidy rows of ate_rmse for a baseline and strategies offset by ``shift`` [m], the same
    run effect for all (so pairing matters)."""
    rows = []
    for run in range(runs):
        level = 0.04 + rng.normal(0, 0.01)  # what the run is like, shared by the strategies
        for strategy, delta in {"threshold": 0.0, **shift}.items():
            value = level + delta + rng.normal(0, sd)
            rows.append({**dict(zip(COLUMNS, ["e", "patrol", str(run), "user1", strategy,
                                             "ate_rmse", repr(value), "m"], strict=True)),
                         **(extra or {})})
    return rows


def test_a_known_difference_is_found_with_its_size():
    table = compare_rows(_rows(np.random.default_rng(0), {"smoothed": -0.03}), "ate_rmse",
                         "threshold", [])
    smoothed = next(c for c in table if c.strategy == "smoothed")
    assert smoothed.significant and smoothed.pairs == 20
    assert smoothed.diff_low < -0.03 < smoothed.diff_high
    assert smoothed.low < smoothed.mean < smoothed.high
    base = next(c for c in table if c.strategy == "threshold")
    assert math.isnan(base.p) and base.pairs == 0


def test_no_difference_is_found_at_most_at_the_stated_rate():
    """200 tables of three strategies equal to the baseline: the Holm-corrected tests call at
    most 5 % of the 600 comparisons significant (allowing 2.7 binomial sigmas)."""
    rng = np.random.default_rng(1)
    found = total = 0
    for _ in range(200):
        table = compare_rows(_rows(rng, {"a": 0.0, "b": 0.0, "c": 0.0}), "ate_rmse",
                             "threshold", [])
        tested = [c for c in table if c.pairs]
        found += sum(c.significant for c in tested)
        total += len(tested)
    assert total == 600 and found <= 0.05 * total + 2.7 * math.sqrt(0.05 * 0.95 * total)


def test_groups_follow_the_swept_values():
    rng = np.random.default_rng(2)
    rows = _rows(rng, {"smoothed": -0.03}, extra={"mocap.latency_ms": "20"}) + \
        _rows(rng, {"smoothed": 0.0}, extra={"mocap.latency_ms": "120"})
    table = compare_rows(rows, "ate_rmse", "threshold", ["mocap.latency_ms"])
    by = {c.group: c for c in table if c.strategy == "smoothed"}
    assert set(by) == {"mocap.latency_ms=20 patrol", "mocap.latency_ms=120 patrol"}
    assert by["mocap.latency_ms=20 patrol"].significant
    assert not by["mocap.latency_ms=120 patrol"].significant


def test_compare_command_prints_and_writes(tmp_path):
    rows = _rows(np.random.default_rng(3), {"smoothed": -0.03},
                 extra={"mocap.latency_ms": "70"})
    with (tmp_path / "results.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, [*COLUMNS, "mocap.latency_ms"])
        writer.writeheader()
        writer.writerows(rows)
    proc = subprocess.run([sys.executable, "-m", "coloc_fg.cli", "compare", str(tmp_path)],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert "mocap.latency_ms=70 patrol  smoothed" in proc.stdout and "  *" in proc.stdout
    assert (tmp_path / "compare_ate_rmse.csv").is_file()
    assert (tmp_path / "compare_ate_rmse.png").stat().st_size > 10_000
    bad = subprocess.run([sys.executable, "-m", "coloc_fg.cli", "compare", str(tmp_path),
                          "--baseline", "nope"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "no such strategy with ate_rmse; strategies: smoothed, " \
        "threshold" in bad.stderr


def test_the_marker_mapping_is_summed_up_per_swept_value(tmp_path):
    """calibration.csv's mapping rows: mean and worst over markers and runs, planned and
    mapped, per scenario and swept value; a folder without them adds nothing."""
    assert mapping_summary(tmp_path, []) == []
    rows = []
    for error_m, mapped_mm in (("0.01", (1.0, 3.0)), ("0.03", (2.0, 6.0))):
        for run, (planned, mapped) in enumerate(zip((0.01, 0.03), mapped_mm, strict=True)):
            for method, value in (("planned", planned), ("mapped", mapped / 1000)):
                for metric, v in (("marker_position_error", value),
                                  ("marker_rotation_error", 10 * value)):
                    rows.append([*("e", "patrol", run, "marker7", method, metric, v, "m"),
                                 error_m])
    rows.append(["e", "patrol", 0, "user1", "paper", "calib_translation_error", 0.002, "m",
                 "0.01"])
    with (tmp_path / "calibration.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([*CALIBRATION_COLUMNS, "aruco.layout.placement_error_m"])
        writer.writerows(rows)
    lines = mapping_summary(tmp_path, ["aruco.layout.placement_error_m"])
    assert lines[0].startswith("marker mapping: error of the markers' positions")
    assert "aruco.layout.placement_error_m=0.01 patrol    2: planned 20.00 / 30.00 mm" \
        in lines[1] and "mapped 2.00 / 3.00 mm, 0.020 / 0.030 deg" in lines[1]
    assert "placement_error_m=0.03 patrol    2: planned" in lines[2] and "mapped 4.00 / 6.00" \
        in lines[2]
