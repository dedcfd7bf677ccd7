"""The coloc-fg command: eval and simulate, and its one-line errors."""

import json
import subprocess
import sys

import pytest

from coloc_fg.cli import main
from coloc_fg.io import write_trajectory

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
