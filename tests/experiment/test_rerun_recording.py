"""``coloc-fg run --rerun`` on a short multi-user run: one valid recording per run, every
entity path of the issue with as many rows as frames, samples and events; ``coloc-fg view``
without a display says how to open them."""

import csv
import os
import subprocess
import sys

import pytest

from coloc_fg.config import load_config
from coloc_fg.experiment.cell import sim_config
from coloc_fg.rrd import entity_rows, verify
from coloc_fg.sim import simulate

QUICK = ["seeds=[3]", "calibration.compare=[paper]", "calibration.duration_s=20",
         "figures=false", "scenarios=[{name: multi_user, cycles: 1, runs: 2}]",
         "strategies=[{name: threshold}, {name: smoothed, params: {backend: filterpy_kf}}]"]


def _cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "coloc_fg.cli", *args], capture_output=True,
                          text=True, timeout=600, env=env)


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    out = tmp_path_factory.mktemp("rr") / "out"
    args = [a for s in QUICK for a in ("--set", s)]
    proc = _cli("run", "--rerun", "--out", str(out), "--workers", "1", "--quiet", *args)
    assert proc.returncode == 0, proc.stderr
    assert "recordings/multi_user_seed3_run0.rrd" in proc.stdout.splitlines()[-1]
    return out


def test_one_recording_per_run(out):
    names = sorted(p.name for p in (out / "recordings").iterdir())
    assert names == ["multi_user_seed3_run0.rrd", "multi_user_seed3_run1.rrd"]


def test_the_recording_has_every_entity_with_its_rows(out):
    path = out / "recordings" / "multi_user_seed3_run1.rrd"
    verify(path)
    rows = entity_rows(path)
    cfg = load_config(None, QUICK)
    sc = simulate("multi_user", sim_config(cfg, cfg.scenarios[0]), seed=3, run=1)
    with (out / "results.csv").open(newline="") as f:
        corrections = {(r["user"], r["strategy"]): float(r["value"]) for r in csv.DictReader(f)
                       if r["metric"] == "corrections" and r["run"] == "1"}
    n = len(sc.stamps)
    assert rows["world/room"]["LineStrips3D"] == 1
    for user in sc.users:
        u = user.name
        for part in ("eye", "left_hand", "right_hand"):
            assert rows[f"world/{u}/truth/{part}"]["Transform3D"] == n
        measured = int(user.reference.measured.sum())
        assert rows[f"world/{u}/reference"]["Transform3D"] == measured
        assert rows[f"world/{u}/reference_arrived"]["Transform3D"] == measured
        for strategy in ("threshold", "smoothed"):
            assert rows[f"world/{u}/{strategy}/eye"]["Transform3D"] == n
            assert rows[f"world/{u}/{strategy}/origin"]["Transform3D"] == n
            ate = rows[f"errors/{u}/{strategy}/ate"]["Scalars"]
            assert 0.8 * n < ate <= n  # the frames from the first TRACK on
            assert rows[f"errors/{u}/{strategy}/correction_step"]["Scalars"] == ate - 1
            # START -> CALIBRATE -> TRACK, then a CORRECT and its return per correction
            events = rows[f"events/{u}/{strategy}"]["TextLog"]
            assert events >= 2 + 2 * corrections[(u, strategy)]
    assert not [e for e in rows if e.startswith("world/user3")]


def test_view_without_a_display_says_how_to_open_them(out):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = _cli("view", str(out), env=env)
    assert proc.returncode == 0, proc.stderr
    assert "no display" in proc.stdout
    assert "multi_user_seed3_run0.rrd" in proc.stdout and "rerun " in proc.stdout


def test_view_refuses_what_is_not_a_recording(tmp_path):
    (tmp_path / "x.txt").write_text("hello\n")
    proc = _cli("view", str(tmp_path / "x.txt"))
    assert proc.returncode == 2 and "x.txt: not a .rrd file" in proc.stderr
    proc = _cli("view", str(tmp_path))
    assert proc.returncode == 2 and "no recordings" in proc.stderr
