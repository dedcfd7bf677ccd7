"""Third-party plug-ins found through their entry points: the example package in
tests/plugin_example (a strategy, a backend and a reference kind, one file each), installed by
pip and used from an experiment config with no change to coloc-fg."""

import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from coloc_fg.geometry import to_pos_quat_xyzw
from coloc_fg.io import write_trajectory
from coloc_fg.sim import HeadsetModel, SimConfig, simulate

ROOT = Path(__file__).resolve().parents[1]
CONFIG = """experiment: plugins
scenarios: []
figures: false
calibration: {method: paper}
recordings:
  - name: patrol
    headset: {path: headset.tum, format: tum, options: {parent: track, child: eye}}
    reference: {kind: scored_csv, path: tracker.csv, options: {min_score: 0.5}}
strategies:
  - {name: periodic, params: {period_s: 2.0}}
  - {name: smoothed, label: smoothed_newest, params: {backend: newest}}
  - {name: threshold}
"""


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The example package pip-installed into a folder of its own (on PYTHONPATH below)."""
    site = tmp_path_factory.mktemp("site")
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                           "--target", str(site),
                           str(ROOT / "tests" / "plugin_example")],
                          capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        pytest.fail(f"pip could not install the example plug-in package: {proc.stderr}")
    return site


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A simulated patrol written as files: the headset (TUM) and the scored tracker (CSV,
    score 0 where the simulated mocap had no measurement)."""
    folder = tmp_path_factory.mktemp("rec")
    cfg = SimConfig(repetitions=1, headset=HeadsetModel(reloc_per_min=0.0))
    user = simulate("patrol", cfg, seed=3).users[0]
    write_trajectory(folder / "headset.tum", user.headset.track_T_eye, "tum")
    m = user.reference
    poses = np.where(m.measured[:, None, None], m.world_T_body, np.eye(4))
    pos, quat = to_pos_quat_xyzw(poses)
    table = np.column_stack([m.capture_stamps, m.arrival_stamps, pos, quat,
                             m.measured.astype(float)])
    np.savetxt(folder / "tracker.csv", table, delimiter=",", fmt="%.9f",
               header="capture_s,arrival_s,x,y,z,qx,qy,qz,qw,score", comments="")
    (folder / "plugins.yaml").write_text(CONFIG)
    return folder


def _run(installed, *args):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(installed), str(ROOT)])}
    return subprocess.run([sys.executable, "-m", "coloc_fg.cli", *args], capture_output=True,
                          text=True, timeout=600, env=env, cwd=ROOT)


def test_the_three_plug_ins_run_from_a_config(installed, recording, tmp_path):
    out = tmp_path / "out"
    proc = _run(installed, "run", str(recording / "plugins.yaml"), "--out", str(out),
                "--quiet")
    assert proc.returncode == 0, proc.stderr
    with (out / "results.csv").open() as f:
        rows = list(csv.DictReader(f))
    value = {(r["strategy"], r["metric"]): float(r["value"]) for r in rows}
    assert {r["strategy"] for r in rows} == {"periodic", "smoothed_newest", "threshold"}
    # periodic: a re-alignment every 2 s of the ~1 minute patrol
    duration = float(np.ptp(np.loadtxt(recording / "headset.tum")[:, 0]))
    assert abs(value[("periodic", "corrections")] - duration / 2.0) <= 3
    # co-located within centimetres (walking at 1 m/s, 70 ms late: re-aligning costs ~7 cm)
    assert value[("periodic", "ate_rmse")] < 0.1 and value[("threshold", "ate_rmse")] < 0.1
    assert value[("smoothed_newest", "ate_rmse")] < 0.01
    assert value[("smoothed_newest", "jumps")] == 0


def test_an_unknown_plug_in_name_lists_the_installed_ones(installed, recording, tmp_path):
    proc = _run(installed, "run", str(recording / "plugins.yaml"), "--out",
                str(tmp_path / "x"), "--set", "recordings.0.reference.kind=nope")
    assert proc.returncode == 2
    assert "recordings[0].reference.kind: unknown reference kind 'nope'; known: " \
           "aruco_frames, mocap, scored_csv" in proc.stderr
    proc = _run(installed, "run", str(recording / "plugins.yaml"), "--out",
                str(tmp_path / "x"), "--set", "strategies.1.params.backend=nope")
    assert proc.returncode == 2
    assert "strategies[1].params.backend: unknown estimator backend 'nope'; known: " \
           "filterpy_kf, gtsam_fixed_lag, newest" in proc.stderr
