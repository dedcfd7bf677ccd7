"""Experiments on recorded data: configs/quest_pro_ur5e.yaml on ../shared/data."""

import pytest

from coloc_fg.config import load_config
from coloc_fg.errors import ConfigError
from coloc_fg.experiment import run_experiment

from ..conftest import data_file

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]


def test_quest_pro_ur5e_config_runs_every_strategy_on_the_recording():
    data_file("quest_pro_ur5e", "center_eye_data_traj1.txt")
    cfg = load_config(ROOT / "configs" / "quest_pro_ur5e.yaml")
    with pytest.warns(UserWarning, match="last row is cut off"):
        result = run_experiment(cfg)
    value = {(r.strategy, r.metric): r.value for r in result.rows}
    calib = {(r.method, r.metric): r.value for r in result.calibration_rows}
    for strategy in ("one_time", "continuous", "threshold"):
        assert value[(strategy, "ate_rmse")] < 0.01  # a robot arm in a lab: mm, not cm
    # the clock offset between headset and robot is estimated, and a fraction of a second
    assert abs(calib[("paper", "clock_offset")]) < 500.0
    assert calib[("paper", "calib_residual")] < 0.005
    # the bag's receive time is ~0.1 ms after the stamp: continuous is hardly late here
    assert abs(value[("continuous", "display_latency")]) < 30.0


def test_missing_recording_is_a_config_error(tmp_path):
    cfg = tmp_path / "rec.yaml"
    cfg.write_text("scenarios: []\nrecordings:\n  - name: r\n"
                   "    headset: {path: nope.txt, format: quest-raw}\n"
                   "    mocap: {path: nope.bag, format: 'rosbag:/t'}\n")
    with pytest.raises(ConfigError, match=r"recordings\[0\].headset.path: no such file: .*nope"):
        load_config(cfg)
