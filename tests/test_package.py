"""Package-level promises: light import, lint-clean sources."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_import_pulls_in_no_heavy_dependency():
    code = ("import sys, coloc_fg, coloc_fg.cli, coloc_fg.io; "
            "heavy = [m for m in ('gtsam', 'cv2', 'rerun', 'matplotlib', 'filterpy') "
            "if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == ""


def test_ruff_is_clean():
    ruff = shutil.which("ruff")
    if ruff is None:
        pytest.skip("ruff is not installed (it is in the test extras)")
    folders = [d for d in ("coloc_fg", "tests", "benchmarks", "experiments")
               if (ROOT / d).is_dir()]
    proc = subprocess.run([ruff, "check", *folders], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
