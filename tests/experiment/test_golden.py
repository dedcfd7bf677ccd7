"""The built-in defaults give the same results, row for row, as the stored ones (made by the
code before the architecture refactor; see tests/data/default_run/README.md): every field
identical but the numbers, which on another processor can differ in their eighth digit (its
BLAS kernels sum in another order), so within 1e-6 relative. The figures are left out: they
are drawn from the results and change none (tests/experiment/test_figures.py draws them)."""

import csv
import importlib.metadata
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "tests" / "data" / "default_run"


def _rows(path: Path) -> list[list[str]]:
    with path.open(newline="") as f:
        return list(csv.reader(f))


def _versions() -> str:
    lines = (GOLDEN / "versions.txt").read_text().splitlines()
    now = [f"{line.split()[0]} {importlib.metadata.version(line.split()[0])}" for line in lines]
    return f"made with: {', '.join(lines)}; installed: {', '.join(now)}"


def test_default_run_is_identical_row_for_row(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "coloc_fg.cli", "run", "--out", str(out),
                           "--quiet", "--set", "figures=false"], capture_output=True, text=True,
                          timeout=1200, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    for name in ("results.csv", "calibration.csv"):
        want, got = _rows(GOLDEN / name), _rows(out / name)
        assert len(got) == len(want), f"{name}: {len(got)} rows, expected {len(want)}"
        for i, (w, g) in enumerate(zip(want, got, strict=True)):
            assert _same(w, g), f"{name} row {i}: {g} != {w} ({_versions()})"


#: how far a number may be from the stored one, relative: seen 9.4e-8 on a processor other
#: than the one that made them (an AMD EPYC), against 0 on the same; a change of the code's
#: results moves them by far more
RELATIVE = 1e-6


def _same(want: list[str], got: list[str]) -> bool:
    if len(want) != len(got):
        return False
    for w, g in zip(want, got, strict=True):
        if w == g:
            continue
        try:
            if not math.isclose(float(w), float(g), rel_tol=RELATIVE, abs_tol=1e-12):
                return False
        except ValueError:  # a field that is no number, and differs
            return False
    return True
