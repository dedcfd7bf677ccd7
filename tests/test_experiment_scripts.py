"""The scripts in experiments/ run and print what they promise."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_threshold_sweep_runs():
    proc = subprocess.run([sys.executable, str(ROOT / "experiments" / "threshold_sweep.py"),
                           "--quick", "--thresholds", "0.05", "0.2"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[0].split()[:2] == ["strategy", "ate_rmse"]
    assert [l_.split()[0] for l_ in lines[1:]] == ["threshold", "threshold", "smoothed"]
    ate = [float(l_.split()[-4]) for l_ in lines[1:]]
    assert ate[2] < min(ate[:2]) / 3  # smoothed: far below either threshold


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
