"""Parameter sweeps: checked on load, run on the real engine (results independent of the
worker count), a failing point recorded without stopping the sweep, --resume."""

import csv
import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from coloc_fg.engine import Engine
from coloc_fg.errors import ConfigError
from coloc_fg.io import write_trajectory
from coloc_fg.output_folder import OutputFolder
from coloc_fg.sim import HeadsetModel, SimConfig, simulate
from coloc_fg.sweep import load_sweep, pending_cells, run_sweep

ROOT = Path(__file__).resolve().parents[1]
QUICK = ["calibration.compare=[paper]", "calibration.duration_s=15", "figures=false",
         "scenarios=[{name: patrol, repetitions: 1, duration_s: 20, runs: 2}]",
         "strategies=[{name: one_time}, {name: threshold}]"]


def _sweep(tmp_path: Path, **keys) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"base": None, "set": QUICK, **keys}, sort_keys=False))
    return path


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "coloc_fg.cli", *args], capture_output=True,
                          text=True, timeout=600, cwd=ROOT)


def test_points_are_the_grid_times_the_zip(tmp_path):
    sweep = load_sweep(_sweep(tmp_path, grid={"mocap.latency_ms": [20, 70, 120],
                                              "strategies.1.params.threshold_m": [0.05, 0.1]},
                              zip={"walk.speed_mps": [0.4, 0.6],
                                   "walk.sidestep_speed_mps": [0.3, 0.4]}, seeds=[3, 4]))
    assert sweep.keys == ["mocap.latency_ms", "strategies.1.params.threshold_m",
                          "walk.speed_mps", "walk.sidestep_speed_mps"]
    assert len(sweep.points) == 3 * 2 * 2 == len({p.id for p in sweep.points})
    first = sweep.points[0]
    assert first.values == {"mocap.latency_ms": 20, "strategies.1.params.threshold_m": 0.05,
                            "walk.speed_mps": 0.4, "walk.sidestep_speed_mps": 0.3}
    assert first.config.mocap.latency_ms == 20 and first.config.seeds == [3, 4]
    assert first.config.strategies[1].params["threshold_m"] == 0.05


@pytest.mark.parametrize(("keys", "message"), [
    ({"grdi": {}}, "grdi: unknown key; expected one of base, set, grid, zip, seeds"),
    ({"grid": {"mocap.latency": [1]}}, "grid.mocap.latency: no such key in the config: mocap "
     "has no key 'latency' (it has: rate_hz, latency_ms"),
    ({"grid": {"strategies.7.params.threshold_m": [1]}}, "strategies is a list of 2; '7' is "
     "not an index of it"),
    ({"zip": {"walk.speed_mps": [0.4, 0.6], "walk.sidestep_speed_mps": [0.3]}},
     "zip: the lists must have equal lengths, got walk.speed_mps: 2, "
     "walk.sidestep_speed_mps: 1"),
    ({"grid": {"mocap.latency_ms": [20, -5]}}, "the point {mocap.latency_ms=-5}: mocap: "
     "MocapModel.latency_ms must be in [0, 10000]"),
    ({"grid": {"mocap.latency_ms": []}}, "grid: expected key paths, each with a non-empty list"),
    ({"grid": {"figures": [False, False]}}, "are the same config"),
    ({"base": "nope.yaml"}, "base: "),
])
def test_bad_sweeps_are_errors_on_load(tmp_path, keys, message):
    with pytest.raises(ConfigError) as info:
        load_sweep(_sweep(tmp_path, **keys))
    assert str(info.value).startswith(str(tmp_path / "s.yaml"))
    assert message in str(info.value)


def test_progress_counts_every_cell_as_it_finishes(tmp_path):
    """The progress bar's total is the cells still to run, and each finished cell is seen once;
    on --resume the finished points' cells are not counted."""
    sweep = load_sweep(_sweep(tmp_path, grid={"mocap.latency_ms": [20, 120]}, seeds=[0]))
    folder = OutputFolder.open(tmp_path / "out", kept_cells=True)
    total = pending_cells(sweep, folder)
    assert total == 2 * 2  # two points of two runs each
    seen, points = [], []
    result = run_sweep(sweep, folder, Engine(), on_point=lambda p, e: points.append((p.id, e)),
                       on_cell=lambda cell: seen.append(cell.label))
    assert sorted(seen) == sorted(["patrol seed 0 run 0", "patrol seed 0 run 1"] * 2)
    assert points == [(p.id, None) for p in sweep.points] and result.done == 2
    assert pending_cells(sweep, folder) == 0


def test_a_point_writes_the_figures_and_recordings_its_config_asks_for(tmp_path):
    sweep = load_sweep(_sweep(tmp_path, set=[*QUICK, "figures=true", "rerun=true"],
                              grid={"mocap.latency_ms": [70]}, seeds=[0]))
    folder = OutputFolder.open(tmp_path / "out", kept_cells=True)
    assert run_sweep(sweep, folder, Engine()).done == 1
    point = folder.cells / sweep.points[0].id
    assert sorted(p.name for p in (point / "figures").iterdir()) == [
        "patrol_error.png", "patrol_topdown.png", "summary.png"]
    assert sorted(p.name for p in (point / "recordings").iterdir()) == [
        "patrol_seed0_run0.rrd", "patrol_seed0_run1.rrd"]


def _read(path: Path) -> list[list[str]]:
    with path.open(newline="") as f:
        return list(csv.reader(f))


def test_results_do_not_depend_on_the_worker_count(tmp_path):
    sweep = _sweep(tmp_path, grid={"mocap.latency_ms": [20, 120]}, seeds=[0])
    one, two = tmp_path / "one", tmp_path / "two"
    a = _cli("sweep", str(sweep), "--out", str(one), "--workers", "1", "--quiet")
    b = _cli("sweep", str(sweep), "--out", str(two), "--workers", "2", "--quiet")
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    assert "on 2 local worker processes" in b.stdout and "on this process" in a.stdout
    rows = _read(one / "results.csv")
    assert rows == _read(two / "results.csv")
    assert rows[0][-1] == "mocap.latency_ms" and {r[-1] for r in rows[1:]} == {"20", "120"}
    points = _read(one / "points.csv")
    assert [p[-2] for p in points[1:]] == ["ok", "ok"]
    for pid, *_ in points[1:]:
        assert (one / "cells" / pid / "config.resolved.yaml").is_file()
    assert yaml.safe_load((one / "sweep.resolved.yaml").read_text())["grid"] == {
        "mocap.latency_ms": [20, 120]}


def test_a_failing_point_is_recorded_and_resume_reruns_it(tmp_path):
    """One point's headset file is broken: the sweep records its error, finishes the other,
    exits with status 1; once the file is mended, --resume reruns only the failed point."""
    user = simulate("patrol", SimConfig(duration_s=30.0, headset=HeadsetModel(
        reloc_per_min=0.0)), seed=2).users[0]
    good, bad = tmp_path / "good.tum", tmp_path / "bad.tum"
    write_trajectory(good, user.headset.track_T_eye, "tum")
    bad.write_text(good.read_text().replace("\n", "\nnot a pose\n", 3000)[:-1])
    write_trajectory(tmp_path / "mocap.tum", user.reference.trajectory(), "tum")
    base = tmp_path / "rec.yaml"
    base.write_text(yaml.safe_dump({
        "scenarios": [], "figures": False, "strategies": [{"name": "one_time"}],
        "recordings": [{"name": "r", "headset": {"path": "good.tum", "format": "tum"},
                        "mocap": {"path": "mocap.tum", "format": "tum"}, "latency_ms": 70}]}))
    sweep = tmp_path / "s.yaml"
    sweep.write_text(yaml.safe_dump({"base": "rec.yaml", "grid": {
        "recordings.0.headset.path": [str(good), str(bad)]}}))
    out = tmp_path / "out"
    first = _cli("sweep", str(sweep), "--out", str(out), "--workers", "2", "--quiet")
    assert first.returncode == 1
    assert "1 computed, 0 finished before, 1 failed" in first.stdout
    assert "failed: recording r: " in first.stderr and "bad.tum:2:" in first.stderr
    points = _read(out / "points.csv")
    assert [p[-2] for p in points[1:]] == ["ok", "failed"] and "bad.tum:2:" in points[2][-1]
    assert {r[-1] for r in _read(out / "results.csv")[1:]} == {str(good)}
    again = _cli("sweep", str(sweep), "--out", str(out), "--quiet")
    assert again.returncode == 2 and "--force to replace it" in again.stderr
    bad.write_text(good.read_text())
    resumed = _cli("sweep", str(sweep), "--out", str(out), "--resume", "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    assert "1 computed, 1 finished before, 0 failed" in resumed.stdout
    assert {r[-1] for r in _read(out / "results.csv")[1:]} == {str(good), str(bad)}


@pytest.mark.parametrize("path", sorted((ROOT / "configs" / "sweeps").glob("*.yaml")),
                         ids=lambda p: p.stem)
def test_the_example_sweeps_load(path):
    """Ten seeds, so that compare can find a difference; mocap against markers
    (reference.yaml), the hand-placed markers (mapping.yaml, and its graph calibrations alone,
    mapping_corners.yaml), the weighing of marker poses (pose_noise.yaml) and of corners
    (corner_sigma.yaml) and the room cameras' calibration (room_calibration.yaml) the three
    of their ArUco configs, the README's tables."""
    sweep = load_sweep(path)
    assert len(sweep.points) >= 2 and sweep.keys
    seeds = ([0, 1, 2] if path.stem in ("reference", "mapping", "mapping_corners",
                                         "pose_noise", "room_calibration", "corner_sigma")
             else list(range(10)))
    assert all(p.config.seeds == seeds for p in sweep.points)


def test_the_mapping_sweeps_graph_half_is_its_mapped_half():
    """configs/sweeps/mapping_corners.yaml repeats mapping.yaml's settings: each of its points
    is one of mapping.yaml's mapped points, in order, but for the calibrations compared and
    the strategies (so that the README's two sets of figures are of the same runs)."""
    sweeps = ROOT / "configs" / "sweeps"
    mapped = [p.config for p in load_sweep(sweeps / "mapping.yaml").points
              if p.config.calibration.map_markers]
    graphs = [p.config for p in load_sweep(sweeps / "mapping_corners.yaml").points]
    assert len(graphs) == len(mapped) == 3
    for full, alone in zip(mapped, graphs, strict=True):
        assert [str(m) for m in alone.calibration.compare] == ["graph", "graph_corners"]
        assert [s.column for s in alone.strategies] == ["threshold"]
        assert dataclasses.replace(full, strategies=alone.strategies, calibration=dataclasses
                                   .replace(full.calibration,
                                            compare=alone.calibration.compare)) == alone


def test_the_mismatch_study_moves_one_thing_at_a_time():
    """configs/mismatch.yaml: the centre (the paper's protocol) and ten points, each moving
    one axis of the study (the drift's four random walks together, the mocap's noise in
    position and rotation together, the latency, the relocalisation rate)."""
    sweep = load_sweep(ROOT / "configs" / "mismatch.yaml")
    assert len(sweep.points) == 11
    axes = {"drift": ("headset.pos_rw_per_sqrt_s", "headset.pos_rw_per_sqrt_m",
                      "headset.yaw_rw_per_sqrt_s_deg", "headset.yaw_rw_per_sqrt_m_deg"),
            "noise": ("mocap.noise_pos_m", "mocap.noise_rot_deg"),
            "latency": ("mocap.latency_ms",), "reloc": ("headset.reloc_per_min",)}
    centre = {"headset.pos_rw_per_sqrt_s": 0.001, "headset.pos_rw_per_sqrt_m": 0.004,
              "headset.yaw_rw_per_sqrt_s_deg": 0.01, "headset.yaw_rw_per_sqrt_m_deg": 0.05,
              "mocap.noise_pos_m": 0.0005, "mocap.noise_rot_deg": 0.1,
              "mocap.latency_ms": 70, "headset.reloc_per_min": 0.05}
    moved = []
    for point in sweep.points:
        assert point.config.seeds == list(range(10))
        assert point.config.calibration.method.value == "graph"
        assert {s.column for s in point.config.strategies} >= {
            "threshold", "smoothed", "smoothed_fixed", "smoothed_oracle"}
        off = {name for name, keys in axes.items()
               if any(point.values[k] != centre[k] for k in keys)}
        assert len(off) <= 1, point.values
        moved.extend(off)
        for name in off:  # an axis moves its keys together, by one factor
            ratios = {point.values[k] / centre[k] for k in axes[name]}
            assert len(ratios) == 1 or name in ("latency", "reloc"), point.values
    assert sorted(moved) == sorted(["drift"] * 3 + ["noise"] * 2 + ["latency"] * 2
                                   + ["reloc"] * 3)


def test_an_existing_cluster_gives_the_same_results(tmp_path):
    """--scheduler: the same code path on a cluster that was running already."""
    import logging

    from distributed import LocalCluster

    sweep = _sweep(tmp_path, grid={"mocap.latency_ms": [20, 120]}, seeds=[0])
    alone = _cli("sweep", str(sweep), "--out", str(tmp_path / "alone"), "--workers", "1",
                 "--quiet")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0", silence_logs=logging.CRITICAL) as cluster:
        there = _cli("sweep", str(sweep), "--out", str(tmp_path / "there"), "--scheduler",
                     cluster.scheduler_address, "--quiet")
    assert alone.returncode == there.returncode == 0, there.stderr
    assert f"on the Dask scheduler at {cluster.scheduler_address}" in there.stdout
    assert _read(tmp_path / "alone" / "results.csv") == _read(tmp_path / "there" /
                                                              "results.csv")


@pytest.mark.parametrize(("args", "message"), [
    (["--slurm", "jobs=2"], "--slurm needs dask-jobqueue: pip install 'coloc-fg[slurm]'"),
    (["--slurm", "nonsense"], "--slurm 'nonsense': expected KEY=VALUE"),
    (["--workers", "0"], "--workers 0: expected at least 1"),
])
def test_engine_arguments_are_checked(tmp_path, args, message):
    proc = _cli("sweep", str(_sweep(tmp_path, grid={"mocap.latency_ms": [20, 70]})),
                "--out", str(tmp_path / "o"), "--quiet", *args)
    assert proc.returncode == 2 and proc.stderr == f"coloc-fg: error: {message}\n"
    assert not (tmp_path / "o").exists()
