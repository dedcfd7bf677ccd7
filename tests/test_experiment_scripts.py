"""The scripts in experiments/ run and print what they promise."""

import re
import subprocess
import sys
from pathlib import Path

from coloc_fg.sim.detection_fit import load_cell_stats

ROOT = Path(__file__).resolve().parents[1]


def test_batch_keyframes_runs():
    proc = subprocess.run([sys.executable, str(ROOT / "experiments" / "batch_keyframes.py"),
                           "--seeds", "0", "--keyframes", "0.05", "0.3"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[0].startswith("1 recordings") and lines[1].split()[:2] == ["keyframe", "[s]"]
    rows = [line.split() for line in lines[2:]]
    assert [float(r[0]) for r in rows] == [0.05, 0.3]
    assert all(float(r[1]) < 1.5 for r in rows)  # mean error, mm


def test_fit_detection_model_compares_and_saves_the_rendered_cells(tmp_path):
    """A few views a cell (the figures mean nothing at that size): both comparisons print
    their worst cell, and the rendered cells are written as the test of the fast mode reads
    them."""
    cells = tmp_path / "cells.csv"
    proc = subprocess.run([sys.executable, str(ROOT / "experiments" / "fit_detection_model.py"),
                           "--no-fit", "--compare-per-cell", "2", "--noise-floor",
                           "--save-rendered", str(cells)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    worst = [line for line in proc.stdout.splitlines() if line.startswith("worst cell")]
    assert len(worst) == 2 and "rendered" in worst[0] and "fast" in worst[0] \
        and "again" in worst[1]
    stats = load_cell_stats(cells)
    assert len(stats) == 25 and all(c.detected <= 2 for c in stats)
    assert cells.read_text().startswith("# rendered views, 2 a cell, seed 1: python ")


def test_corner_calibration_compares_the_two_graphs():
    """One seed, one placement, a 20 s recording on one worker, graph_corners' keyframes as
    given: both calibrations' errors, their NEES and the markers' (the figures mean little
    at that size)."""
    proc = subprocess.run([sys.executable, str(ROOT / "experiments" / "corner_calibration.py"),
                           "--seeds", "0", "--placements", "0.03", "--seconds", "20",
                           "--workers", "1", "--keyframe-s", "0.25"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[0].startswith("eye_T_camera of 20 s calibration recordings, seeds 0 "
                               "(graph_corners' keyframes 0.25 s)")
    assert lines[1] == "markers placed 3 cm, 3 deg off:"
    errors = {line.split()[0]: float(re.search(r"[\d.]+ / ([\d.]+) mm", line).group(1))
              for line in lines[2:4]}  # the worst, mm
    assert set(errors) == {"graph", "graph_corners"} and max(errors.values()) < 5.0
    nees = re.fullmatch(r"  NEES \(3 if honest\), translation / rotation: graph ([\d.]+) / "
                        r"([\d.]+), graph_corners ([\d.]+) / ([\d.]+)", lines[4])
    assert nees and all(float(v) > 0 for v in nees.groups())
    assert "markers, two-step map" in lines[5] and "markers, graph_corners" in lines[6]
    assert lines[7].startswith("  seconds a recording: graph ")


def test_learned_corner_sigma_prints_each_runs_sigma():
    """One seed, line repeated once: each backend's sigma learned from the corners' misses is
    about the detector's (0.2-1.5 px; measured: 0.54 and 0.46 px), its clock and the
    calibration's, and the summary lines."""
    proc = subprocess.run([sys.executable, str(ROOT / "experiments" / "learned_corner_sigma.py"),
                           "--seeds", "0", "--set", "scenarios=[{name: line, repetitions: 1}]",
                           "--set", "calibration.compare=[]"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[0].startswith("the corners' sigma learned [px]") and len(lines) == 4
    calibrated = re.match(r"line seed 0: calibrated clock ([+-][\d.]+) ms;", lines[1])
    found = re.findall(r"(gtsam_fixed_lag|filterpy_kf) ([\d.]+) px, clock ([+-][\d.]+) ms "
                       r"\(([\d.]+)\)", lines[1])
    assert calibrated and [f[0] for f in found] == ["gtsam_fixed_lag", "filterpy_kf"]
    assert all(0.2 < float(sigma) < 1.5 and float(ate) < 1.5 for _, sigma, _, ate in found)
    # the corners mend the clock: each backend's closer to the simulated than the calibration
    # (measured: -5.1 ms calibrated, -3.2 and -3.1 ms at the end)
    assert all(abs(float(left)) < abs(float(calibrated.group(1))) for _, _, left, _ in found)
    assert lines[2].startswith(f"gtsam_fixed_lag: mean {found[0][1]} px")
    assert lines[3].endswith("over 1 runs")
