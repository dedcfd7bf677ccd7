"""The scripts in experiments/ run and print what they promise."""

import subprocess
import sys
from pathlib import Path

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
