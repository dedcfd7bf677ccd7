"""coloc-fg calibrate and eval --calibration, on the Quest Pro / UR5e recordings."""

import json

import pytest

from coloc_fg.calibration import load_calibration
from coloc_fg.cli import main
from coloc_fg.errors import ConfigError

from .conftest import data_file


def test_calibrate_on_calib_then_evaluate_traj1(tmp_path, capsys):
    headset = data_file("quest_pro_ur5e", "center_eye_data_calib.txt")
    bag = data_file("quest_pro_ur5e", "tcp_bags_calib.bag")
    cal = tmp_path / "cal.yaml"
    with pytest.warns(UserWarning, match="cut off"):
        assert main(["calibrate", str(headset), str(bag), "--headset-format", "quest-raw",
                     "--mocap-format", "rosbag:/my_ur5e/endeffpos", "--out", str(cal)]) == 0
    res = load_calibration(cal)
    assert res.method == "graph" and abs(res.clock_offset_s) < 0.5
    assert res.residual_rmse_m < 0.001
    capsys.readouterr()
    traj1 = data_file("quest_pro_ur5e", "center_eye_data_traj1.txt")
    tool = data_file("quest_pro_ur5e", "tcp_bags_traj1.bag")
    out = {}
    for align in ("se3", "posyaw", "none"):
        with pytest.warns(UserWarning, match="cut off"):
            assert main(["eval", str(tool), str(traj1), "--ref-format",
                         "rosbag:/my_ur5e/endeffpos", "--est-format", "quest-raw",
                         "--calibration", str(cal), "--align", align, "--json"]) == 0
        out[align] = json.loads(capsys.readouterr().out)
    # the authors' own pipeline: 3.50 mm after their calibration and an SE(3) fit
    assert out["se3"]["rmse_m"] < 0.0035 and out["se3"]["matched"] > 3000
    assert out["posyaw"]["rmse_m"] < 0.0035
    # traj1 re-centred the headset's tracking origin: the calib run's room alignment is off
    assert out["none"]["rmse_m"] > 0.1


def test_bad_calibration_files_name_the_key(tmp_path):
    bad = tmp_path / "c.yaml"
    bad.write_text("method: x\nbody_T_eye: {matrix: [[1, 0], [0, 1]]}\n")
    with pytest.raises(ConfigError, match=r"c.yaml: body_T_eye.matrix: expected a rigid 4x4"):
        load_calibration(bad)
    with pytest.raises(ConfigError, match="no such file"):
        load_calibration(tmp_path / "none.yaml")
