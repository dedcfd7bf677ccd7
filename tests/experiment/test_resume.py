"""Interrupted runs resume: finished cells are kept, a rerun with --resume computes only the
rest, and the results equal an uninterrupted run's, row for row."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from coloc_fg.config import load_config
from coloc_fg.errors import ColocError, OutputError
from coloc_fg.experiment import CellStore, plan, run_experiment
from coloc_fg.experiment import cell as cell_module
from coloc_fg.output_folder import CELLS, PARTIAL, OutputFolder

ROOT = Path(__file__).resolve().parents[2]
QUICK = ["calibration.compare=[paper]", "calibration.duration_s=20", "figures=false",
         "scenarios=[{name: patrol, repetitions: 1, duration_s: 25, runs: 4}]",
         "strategies=[{name: one_time}, {name: threshold}]"]
ARGS = [a for s in QUICK for a in ("--set", s)]


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "coloc_fg.cli", *args], capture_output=True,
                          text=True, timeout=600, cwd=ROOT)


def test_an_interrupted_run_resumes_to_the_same_results(tmp_path):
    whole = tmp_path / "whole"
    assert _cli("run", "--out", str(whole), "--quiet", *ARGS).returncode == 0
    out = tmp_path / "cut"
    proc = subprocess.Popen([sys.executable, "-m", "coloc_fg.cli", "run", "--out", str(out),
                             "--quiet", *ARGS], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    cells = out / PARTIAL / CELLS
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (
            cells.is_dir() and [c for c in cells.iterdir() if not c.name.startswith(".")]):
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    kept = [c.name for c in cells.iterdir()]
    assert 1 <= len(kept) < 4 and not any(k.startswith(".") for k in kept)
    assert "cells finished are kept" in err and "--resume" in err
    assert not (out / "results.csv").exists()
    # without --resume the folder is refused, with it the run finishes
    refused = _cli("run", "--out", str(out), "--quiet", *ARGS)
    assert refused.returncode == 2 and "--resume to finish it" in refused.stderr
    resumed = _cli("run", "--out", str(out), "--quiet", "--resume", *ARGS)
    assert resumed.returncode == 0, resumed.stderr
    assert f"resumed: {len(kept)} of 4 cells reused" in resumed.stderr
    for name in ("results.csv", "calibration.csv"):
        assert (out / name).read_bytes() == (whole / name).read_bytes()
    assert not (out / PARTIAL).exists()


def test_resume_refuses_another_config_and_force_together(tmp_path):
    out = tmp_path / "out"
    folder = OutputFolder.open(out)
    folder.begin("experiment: a\n")
    folder.write_cell("k", {"rows.csv": b"x"})
    folder.abandon()
    with pytest.raises(OutputError, match="another config"):
        OutputFolder.open(out, resume=True).begin("experiment: b\n")
    with pytest.raises(OutputError, match="give one of them"):
        OutputFolder.open(out, resume=True, force=True)
    again = OutputFolder.open(out, resume=True)
    again.begin("experiment: a\n")
    assert again.finished_cells() == ["k"]


def test_a_failing_cell_keeps_the_cells_before_it(tmp_path, monkeypatch):
    cfg = load_config(None, QUICK)
    folder = OutputFolder.open(tmp_path / "out")
    folder.begin("x")
    store = CellStore(folder)
    calls = []
    real = cell_module.run_cell

    def flaky(cell):
        calls.append(cell.key)
        if len(calls) == 3:
            raise ColocError("bad input in cell 3")
        return real(cell)

    monkeypatch.setattr("coloc_fg.experiment.run_cell", flaky)
    with pytest.raises(ColocError, match="cell 3"):
        run_experiment(cfg, store=store)
    assert folder.abandon() == 2
    # the kept cells load back as they were computed
    cells = plan(cfg)
    first = store.load(cells[0])
    assert first is not None and list(map(repr, first.rows)) == list(
        map(repr, real(cells[0]).rows))
    assert store.load(cells[2]) is None


def test_a_kept_cell_keeps_its_trace_and_recording(tmp_path):
    """What the figures and the recordings of a resumed run are made of comes back as it
    was computed."""
    cfg = load_config(None, [*QUICK, "figures=true", "rerun=true"])
    cell = plan(cfg)[0]
    result = cell_module.run_cell(cell)
    assert result.trace and result.recording
    folder = OutputFolder.open(tmp_path / "out")
    folder.begin("x")
    store = CellStore(folder)
    store.save(cell, result)
    back = store.load(cell)
    assert back.trace == result.trace and back.recording == result.recording
    assert store.load(plan(load_config(None, QUICK))[0]) is None  # another config
