"""coloc-fg calibrate and eval --calibration, on the Quest Pro / UR5e recordings."""

import json
import re

import pytest

from coloc_fg.calibration import load_calibration
from coloc_fg.cli import main
from coloc_fg.errors import ConfigError

from .conftest import data_file


@pytest.fixture(scope="module")
def calibrations(tmp_path_factory):
    """``coloc-fg calibrate`` on the calib run and on traj1 (each some tens of seconds), once."""
    folder = tmp_path_factory.mktemp("calibrations")
    return {run: _calibrate(folder, run) for run in ("calib", "traj1")}


def _calibrate(tmp_path, run: str):
    headset = data_file("quest_pro_ur5e", f"center_eye_data_{run}.txt")
    bag = data_file("quest_pro_ur5e", f"tcp_bags_{run}.bag")
    cal = tmp_path / f"cal_{run}.yaml"
    with pytest.warns(UserWarning, match="cut off"):
        assert main(["calibrate", str(headset), str(bag), "--headset-format", "quest-raw",
                     "--mocap-format", "rosbag:/my_ur5e/endeffpos", "--out", str(cal)]) == 0
    return cal


def _eval(capsys, run: str, cal, align: str = "se3", *extra: str) -> dict:
    capsys.readouterr()
    with pytest.warns(UserWarning, match="cut off"):
        assert main(["eval", str(data_file("quest_pro_ur5e", f"tcp_bags_{run}.bag")),
                     str(data_file("quest_pro_ur5e", f"center_eye_data_{run}.txt")),
                     "--ref-format", "rosbag:/my_ur5e/endeffpos", "--est-format", "quest-raw",
                     "--calibration", str(cal), "--align", align, "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


def test_calibrate_on_calib_then_evaluate_traj1(calibrations, capsys):
    """The calib run's calibration (the graph, its noise fitted to that run, the clock's
    offset and drift) applied to traj1, whose clock has moved on by 7 ms: eval re-estimates
    traj1's clock (within 1 ms of traj1's own calibration), and the ATE after an SE(3) fit
    is 1.80 mm (2.34 mm before the clock was re-estimated and the noise fitted; traj1's own
    calibration, in-sample, 1.49 mm: the goal of 10 % above it is not reached, see the
    README). The other way round (traj1's calibration on the calib run) it is within 10 %."""
    cal, own = calibrations["calib"], calibrations["traj1"]
    res = load_calibration(cal)
    assert res.method == "graph" and res.noise_source == "data"
    assert res.residual_rmse_m < 0.001 and res.body_T_eye_cov is not None
    assert -50.0 < res.clock_drift_ppm < -10.0  # the two machines' clocks drift apart
    traj1 = load_calibration(own)
    out = _eval(capsys, "traj1", cal)
    assert out["clock_reestimated"] is True
    mid = traj1.clock_epoch_s
    assert out["clock_offset_s"] == pytest.approx(traj1.clock.offset_at(mid), abs=0.001)
    assert abs(out["clock_offset_s"] - res.clock_offset_s) > 0.005  # 7 ms apart
    assert out["rmse_m"] < 0.00185 and out["matched"] > 3000
    in_sample = _eval(capsys, "traj1", own)["rmse_m"]
    assert in_sample < out["rmse_m"] < 1.25 * in_sample
    kept = _eval(capsys, "traj1", cal, "se3", "--keep-clock-offset")
    assert kept["clock_reestimated"] is False and kept["rmse_m"] < 0.0019
    # the authors' own pipeline: 3.50 mm after their calibration and an SE(3) fit
    assert _eval(capsys, "traj1", cal, "posyaw")["rmse_m"] < 0.0035
    # traj1 re-centred the headset's tracking origin: the calib run's room alignment is off
    assert _eval(capsys, "traj1", cal, "none")["rmse_m"] > 0.1
    # the other way round
    reverse = _eval(capsys, "calib", own)["rmse_m"]
    assert reverse < 1.1 * _eval(capsys, "calib", cal)["rmse_m"]


def test_eval_says_which_clock_it_used(calibrations, capsys):
    cal = calibrations["calib"]
    capsys.readouterr()
    args = ["eval", str(data_file("quest_pro_ur5e", "tcp_bags_traj1.bag")),
            str(data_file("quest_pro_ur5e", "center_eye_data_traj1.txt")), "--ref-format",
            "rosbag:/my_ur5e/endeffpos", "--est-format", "quest-raw", "--calibration",
            str(cal), "--align", "se3"]
    with pytest.warns(UserWarning, match="cut off"):
        assert main(args) == 0
    assert re.search(r"clock offset 1[67]\.\d\d ms in the middle of EST, drift -?\d+\.\d ppm "
                     r"\(re-estimated on these files", capsys.readouterr().out)
    with pytest.warns(UserWarning, match="cut off"):
        assert main([*args, "--keep-clock-offset"]) == 0
    assert "(the calibration's)" in capsys.readouterr().out
    assert main(["eval", "a.txt", "b.txt", "--keep-clock-offset"]) == 2
    assert "--keep-clock-offset needs --calibration" in capsys.readouterr().err


def test_bad_calibration_files_name_the_key(tmp_path):
    bad = tmp_path / "c.yaml"
    bad.write_text("method: x\nbody_T_eye: {matrix: [[1, 0], [0, 1]]}\n")
    with pytest.raises(ConfigError, match=r"c.yaml: body_T_eye.matrix: expected a rigid 4x4"):
        load_calibration(bad)
    with pytest.raises(ConfigError, match="no such file"):
        load_calibration(tmp_path / "none.yaml")
