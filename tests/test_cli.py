"""The coloc-fg command: eval (its figures, plot and recording) and simulate, and its one-line
errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.cli import main
from coloc_fg.io import write_trajectory
from coloc_fg.rrd import entity_rows, verify

from .conftest import data_file, random_trajectory


def test_eval_json_has_the_promised_keys(tmp_path, capsys):
    ref = random_trajectory(0, n=300)
    write_trajectory(tmp_path / "ref.txt", ref, "tum")
    write_trajectory(tmp_path / "est.txt", ref.shifted(0.002), "tum")
    assert main(["eval", str(tmp_path / "ref.txt"), str(tmp_path / "est.txt"), "--json",
                 "--align", "sim3"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("rmse_m", "mean_m", "median_m", "max_m", "matched", "align", "scale"):
        assert key in out
    assert out["matched"] == 300 and out["align"] == "sim3"
    assert out["scale"] == pytest.approx(1.0, abs=1e-3)


def test_eval_on_real_data_prints_evo_like_summary(capsys):
    gt = data_file("euroc_v102", "V102_groundtruth.csv")
    est = data_file("euroc_v102", "V102.txt")
    assert main(["eval", str(gt), str(est), "--ref-format", "euroc", "--align", "se3"]) == 0
    out = capsys.readouterr().out
    assert "(with SE(3) Umeyama alignment)" in out
    assert "rmse\t0.0917" in out
    assert "matched 798 pose pairs" in out


def test_eval_time_offset_and_max_diff(tmp_path, capsys):
    ref = random_trajectory(1, n=300)
    write_trajectory(tmp_path / "ref.txt", ref, "tum")
    write_trajectory(tmp_path / "est.txt", ref.shifted(5.0), "tum")
    assert main(["eval", str(tmp_path / "ref.txt"), str(tmp_path / "est.txt"), "--json",
                 "--t-offset", "-5.0", "--t-max-diff", "0.001"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["matched"] == 300 and out["rmse_m"] < 1e-6


def test_eval_writes_a_plot_and_a_recording(tmp_path, capsys):
    ref = random_trajectory(2, n=300)
    write_trajectory(tmp_path / "ref.txt", ref, "tum")
    write_trajectory(tmp_path / "est.txt", ref.premultiply(geo.make_pose(np.eye(3),
                                                                         [0.02, 0, 0]),
                                                           ref.parent), "tum")
    plot, rec = tmp_path / "ape.png", tmp_path / "ape.rrd"
    assert main(["eval", str(tmp_path / "ref.txt"), str(tmp_path / "est.txt"), "--json",
                 "--plot", str(plot), "--rerun", str(rec)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["files"] == [str(plot), str(rec)] and out["rmse_m"] == pytest.approx(0.02)
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and plot.stat().st_size > 30_000
    verify(rec)
    rows = entity_rows(rec)
    for entity in ("world/reference/pose", "world/estimate/pose"):
        assert rows[entity]["Transform3D"] == 300
    assert rows["errors/translation"]["Scalars"] == rows["errors/rotation_deg"]["Scalars"] == 300
    assert main(["eval", str(tmp_path / "ref.txt"), str(tmp_path / "est.txt")]) == 0
    assert "wrote" not in capsys.readouterr().out  # no file unless asked


@pytest.mark.parametrize(("flag", "name", "message"), [
    ("--plot", "ape.jpg", "--plot {}: expected a file name ending in .png or .pdf or .svg"),
    ("--rerun", "ape.png", "--rerun {}: expected a file name ending in .rrd"),
    ("--plot", "nowhere/ape.png", "--plot {}: not a file in an existing folder"),
])
def test_eval_outputs_are_checked_before_the_work(tmp_path, flag, name, message):
    ref = random_trajectory(3, n=50)
    write_trajectory(tmp_path / "ref.txt", ref, "tum")
    target = str(tmp_path / name)
    proc = _run_cli("eval", str(tmp_path / "ref.txt"), str(tmp_path / "nope.txt"), flag, target)
    assert proc.returncode == 2 and message.format(target) in proc.stderr


def _run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "coloc_fg.cli", *args], capture_output=True,
                          text=True, timeout=120)


def test_malformed_file_gives_one_line_and_status_2(tmp_path):
    good = tmp_path / "good.txt"
    write_trajectory(good, random_trajectory(0, n=20), "tum")
    bad = tmp_path / "bad.txt"
    bad.write_text("0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 oops 1\n")
    proc = _run_cli("eval", str(good), str(bad))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1
    assert f"{bad}:2:" in lines[0] and "not a number" in lines[0]
    assert "Traceback" not in proc.stderr


def test_mismatched_files_give_one_line_and_status_2(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    write_trajectory(a, random_trajectory(0, n=20), "tum")
    write_trajectory(b, random_trajectory(0, n=20).shifted(100.0), "tum")
    proc = _run_cli("eval", str(a), str(b))
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "no matching timestamps" in proc.stderr
    proc = _run_cli("eval", str(a), str(b), "--ref-format", "nope")
    assert proc.returncode == 2 and "known: biglog, euroc, optitrack-csv" in proc.stderr


def test_simulate_prints_a_row_per_user(capsys):
    assert main(["simulate", "--repetitions", "1", "--json", "--scenario", "line",
                 "--scenario", "multi_user"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.strip().splitlines()]
    assert [(r["scenario"], r["user"]) for r in rows] == [
        ("line", "user1"), ("multi_user", "user1"), ("multi_user", "user2")]
    assert all(60 < r["latency_estimate_ms"] < 80 for r in rows)


def test_simulate_table(capsys):
    assert main(["simulate", "--repetitions", "1", "--scenario", "patrol"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "SLAM ATE pos+yaw [cm]" in out[0] and "patrol" in out[1]


def test_unknown_scenario_is_a_one_line_error(capsys):
    assert main(["simulate", "--scenario", "walk"]) == 2
    err = capsys.readouterr().err
    assert "unknown scenario 'walk'" in err and "line, patrol, circle, multi_user" in err


QUAT_1E308 = "0 0 0 0 0 0 0 1\n0.1 0 0 0 1e308 0 0 1\n"
POS_1E308 = "0 0 0 0 0 0 0 1\n0.1 1e308 0 0 0 0 0 1\n"
EUROC_Q_1E308 = "#h\n1000,0,0,0,1,0,0,0\n2000,0,0,0,1e308,0,0,0\n"


@pytest.mark.parametrize(("content", "fmt", "message"), [
    (QUAT_1E308, "tum", ":2: quaternion [1e+308, 0.0, 0.0, 1.0] is zero, not finite or "
     "absurdly large"),
    (POS_1E308, "tum", ":2: position [1e+308, 0.0, 0.0] m is not finite or beyond +-1e+07 m"),
    (EUROC_Q_1E308, "euroc", ":3: quaternion"),
    ("0 0 0 0 0 0 0 1e-5\n0.1 0 0 0 0 0 0 1\n", "tum", ":1: quaternion norm 1e-05 differs "
     "from 1 by more than 0.001"),
])
def test_absurd_values_are_one_line_and_status_2(tmp_path, content, fmt, message):
    """Regressions: a quaternion of 1e308 raised IndexError; a position of 1e308 printed
    'rmse inf'; a quaternion of norm 1e-5 was normalised silently."""
    bad = tmp_path / "bad.txt"
    bad.write_text(content)
    good = tmp_path / "good.txt"
    write_trajectory(good, random_trajectory(0, n=20), "tum")
    proc = _run_cli("eval", str(good), str(bad), "--est-format", fmt)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr
    assert proc.stdout == ""


def test_normalize_quaternions_accepts_them(tmp_path, capsys):
    bad = tmp_path / "n.txt"
    bad.write_text("0 0 0 0 0 0 0 1e-5\n0.1 0 0 0 0 0 0 3\n")
    assert main(["eval", str(bad), str(bad), "--normalize-quaternions", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["rmse_m"] == 0.0


@pytest.mark.parametrize(("args", "message"), [
    (["--port", "70000"], "--port 70000: expected a TCP port, 0-65535"),
    (["--speed", "-1"], "--speed -1.0: expected 0"),
    (["--rate-hz", "-10"], "--rate-hz -10.0: expected a frame rate in (0, 10000] Hz"),
])
def test_replay_refuses_bad_arguments_in_one_line(tmp_path, args, message):
    rec = tmp_path / "r.txt"
    write_trajectory(rec, random_trajectory(0, n=20), "tum")
    proc = _run_cli("replay", str(rec), "--format", "tum", *args)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert proc.stderr.startswith(f"coloc-fg: error: {message}")


#: runs that fail in a cell: one on two Dask workers, the others in this process, where
#: they stop at the first cell (the same message, without a cluster to start)
IN_PROCESS = ["--workers", "1"]


@pytest.mark.parametrize(("sets", "message", "engine"), [
    (["seeds=[-1]"], "seeds: expected distinct integers >= 0, got [-1]", []),
    (["seeds=[0,0]"], "seeds: expected distinct integers >= 0, got [0, 0]", []),
    (["seeds=[0,1"], "the value is not valid YAML (expected ',' or ']'", []),
    (["mocap.dropout_fraction=0.999", "mocap.dropout_mean_s=100",
      "calibration.compare=[paper]"], "samples; a calibration needs at least 100",
     ["--workers", "2"]),
    (["mocap.stream_start_s=1000", "calibration.compare=[paper]"],
     "world_T_user1 has 0 measured samples; a calibration needs at least 100", IN_PROCESS),
    (["headset.reloc_per_min=6000", "headset.loss_s=[1000,1000]",
      "calibration.compare=[paper]"], "of the headset's frames are tracked; a calibration "
     "needs 50 %", IN_PROCESS),
])
def test_bad_runs_are_one_line_and_status_2(tmp_path, sets, message, engine):
    args = ["run", "--quiet", "--out", str(tmp_path / "o"), *engine]
    for s in sets:
        args += ["--set", s]
    proc = _run_cli(*args)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and message in proc.stderr, proc.stderr
    assert not (tmp_path / "o").exists()


def test_an_empty_config_says_it_runs_the_defaults(tmp_path):
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    proc = _run_cli("run", str(empty), "--out", str(tmp_path / "o"), "--set", "seeds=[-1]")
    assert f"coloc-fg: warning: {empty} holds no settings: running the built-in defaults" \
        in proc.stderr
