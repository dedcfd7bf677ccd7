"""A small experiment end to end: results.csv, resolved config, figures, the CLI."""

import csv
import subprocess
import sys

import pytest

from coloc_fg.cli import main
from coloc_fg.config import load_config
from coloc_fg.experiment import CALIBRATION_COLUMNS, COLUMNS, run_experiment
from coloc_fg.experiment.report import format_tables
from coloc_fg.sharing import RenderMethod

SMALL = ["seeds=[0]", "calibration.compare=[paper]", "calibration.duration_s=30",
         "scenarios=[{name: patrol, repetitions: 1}, {name: multi_user, cycles: 1}]"]

SINGLE = {"ate_rmse", "ate_rmse_paper", "latency_estimate", "display_latency",
          "max_step_translation", "max_step_rotation", "jumps", "jitter", "corrections",
          "error_frames"}


REMOTE = {"remote_head_error", "remote_hand_error", "remote_jitter", "remote_delay"}


@pytest.fixture(scope="module")
def result():
    return run_experiment(load_config(None, SMALL))


def test_every_user_and_strategy_has_every_metric(result):
    by = {}
    for r in result.rows:
        by.setdefault((r.scenario, r.user, r.strategy), set()).add(r.metric)
    for strategy in ("one_time", "continuous", "threshold"):
        assert SINGLE <= by[("patrol", "user1", strategy)]
        for user in ("user1", "user2"):
            assert SINGLE | {"fistbump_hand_error"} | REMOTE | {
                f"{m}@{k}" for m in REMOTE for k in RenderMethod} \
                == by[("multi_user", user, strategy)]
    calib = {}
    for r in result.calibration_rows:
        calib.setdefault((r.scenario, r.user, r.method), set()).add(r.metric)
    for user in ("user1", "user2"):
        assert calib[("multi_user", user, "paper")] == {
            "calib_translation_error", "calib_rotation_error", "clock_offset_error"}


def test_strategies_differ_as_they_should(result):
    def val(metric, strategy, scenario="patrol"):
        return next(r.value for r in result.rows if r.metric == metric
                    and r.strategy == strategy and r.scenario == scenario
                    and r.user == "user1")

    assert val("display_latency", "continuous") > 60.0
    assert abs(val("display_latency", "threshold")) < 10.0
    assert val("corrections", "one_time") == 0
    assert val("ate_rmse_paper", "continuous") < val("ate_rmse_paper", "one_time")
    cal = next(r.value for r in result.calibration_rows
               if r.metric == "calib_translation_error" and r.method == "paper")
    assert cal < 0.01


def test_remote_users_are_seen_where_they_are_now(result):
    """The default network (lan): the default rendering (kalman) of a smoothed user within
    1 cm (head) and 1.5 cm (hands), better and smoother than the newest packet, on time."""
    def val(metric, user, strategy="smoothed"):
        return next(r.value for r in result.rows if r.metric == metric and r.user == user
                    and r.strategy == strategy and r.scenario == "multi_user")

    for user in ("user1", "user2"):
        assert val("remote_head_error", user) == val("remote_head_error@kalman", user)
        assert val("remote_head_error", user) < 0.01
        assert val("remote_hand_error", user) < 0.015
        for metric in ("remote_head_error", "remote_hand_error", "remote_jitter"):
            assert val(f"{metric}@kalman", user) < val(f"{metric}@newest", user)
        assert 15 < val("remote_delay@newest", user) < 40  # 15 ms latency + 10 ms sending
        assert abs(val("remote_delay@kalman", user)) < 5
        assert 90 < val("remote_delay@interpolate", user) < 110  # its 100 ms buffer
    tables = format_tables(result.rows, [], ["threshold", "smoothed"])
    assert "head-to-head vector error, as seen, by rendering method [cm]" in tables
    assert "multi_user user2 interpolate" in tables


def test_cli_run_writes_outputs_and_keeps_existing_results(tmp_path):
    out = tmp_path / "res"
    args = ["run", "--out", str(out), "--quiet"] + [a for s in SMALL for a in ("--set", s)]
    proc = subprocess.run([sys.executable, "-m", "coloc_fg.cli", *args], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "ATE RMSE vs the reference as received" in proc.stdout
    assert "one_time" in proc.stdout and "threshold" in proc.stdout
    with (out / "results.csv").open() as f:
        reader = csv.reader(f)
        assert tuple(next(reader)) == COLUMNS
        body = list(reader)
    assert len(body) > 50 and all(len(r) == len(COLUMNS) for r in body)
    with (out / "calibration.csv").open() as f:
        assert tuple(next(csv.reader(f))) == CALIBRATION_COLUMNS
    assert (out / "config.resolved.yaml").read_text().startswith("experiment: paper")
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert figures == ["multi_user_error.png", "multi_user_topdown.png", "patrol_error.png",
                       "patrol_topdown.png", "summary.png"]
    assert (out / "figures" / "patrol_topdown.png").stat().st_size > 10_000
    # the final line names every file written, and only those
    named = proc.stdout.splitlines()[-1].split("files: ")[1].split(", ")
    assert sorted(named) == sorted(str(p) for p in out.rglob("*") if p.is_file()
                                   and p.name != ".coloc-fg")
    before = (out / "results.csv").read_bytes()
    # a second run into the same folder is refused and loses nothing
    assert main(args) == 2
    assert (out / "results.csv").read_bytes() == before


def test_bad_config_is_one_line_and_status_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenarios:\n  - {name: line, runs: 0}\n")
    proc = subprocess.run([sys.executable, "-m", "coloc_fg.cli", "run", str(bad), "--out",
                           str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip() == \
        f"coloc-fg: error: {bad}: scenarios[0]: runs must be in 1-1000, got 0"
    assert not (tmp_path / "o").exists()


def test_multi_user_graph_calibration_can_share_one_clock_offset():
    """calibration.shared_clock_offset: the users' recordings in one graph, one clock offset
    (the simulator's users share the mocap's clock); without it each has its own."""
    base = ["seeds=[0]", "calibration.compare=[graph]", "calibration.method=graph",
            "calibration.duration_s=30", "strategies=[{name: one_time}]",
            "scenarios=[{name: multi_user, cycles: 1, runs: 1}]",
            "mocap.clock_offset_s=0.137"]

    def offsets(extra):
        cal = run_experiment(load_config(None, base + extra)).calibration_rows
        return {r.user: r.value for r in cal if r.method == "graph"
                and r.metric == "clock_offset_error"}

    shared = offsets(["calibration.shared_clock_offset=true"])
    apart = offsets([])
    assert set(shared) == set(apart) == {"user1", "user2"}
    assert shared["user1"] == shared["user2"] and abs(shared["user1"]) < 1.0  # ms
    assert apart["user1"] != apart["user2"]


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_cells_warning_is_one_line_naming_the_cell(tmp_path, workers):
    """Warnings travel back with a cell's result, from this process or from a worker."""
    proc = subprocess.run(
        [sys.executable, "-m", "coloc_fg.cli", "run", "--out", str(tmp_path / "o"), "--quiet",
         "--workers", workers, "--set", "mocap.noise_pos_m=0.02",
         "--set", "calibration.compare=[paper]", "--set", "calibration.duration_s=20",
         "--set", "scenarios=[{name: patrol, repetitions: 1, duration_s: 20}]",
         "--set", "strategies=[{name: one_time}]"],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("coloc-fg: warning: patrol seed 0 run 0: paper: the calibrated "
                               "model misses the reference by")
