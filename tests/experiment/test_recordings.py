"""Experiments on recorded data: configs/quest_pro_ur5e.yaml on ../shared/data."""

import pytest

from coloc_fg.config import load_config
from coloc_fg.errors import ConfigError
from coloc_fg.experiment import run_experiment, write_outputs
from coloc_fg.rrd import entity_rows, verify

from ..conftest import data_file

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]


def test_quest_pro_ur5e_config_runs_every_strategy_on_the_recording(tmp_path):
    data_file("quest_pro_ur5e", "center_eye_data_traj1.txt")
    cfg = load_config(ROOT / "configs" / "quest_pro_ur5e.yaml", ["figures=true", "rerun=true"])
    with pytest.warns(UserWarning, match="last row is cut off"):
        result = run_experiment(cfg)
    # a recording gets the figures and the recording a simulated run gets
    write_outputs(tmp_path, cfg, result.rows, result.calibration_rows, result.traces,
                  result.recordings)
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == [
        "summary.png", "traj1_error.png", "traj1_topdown.png"]
    verify(tmp_path / "recordings" / "traj1.rrd")
    rows = entity_rows(tmp_path / "recordings" / "traj1.rrd")
    frames = rows["world/user1/truth/eye"]["Transform3D"]
    assert frames > 1000 and rows["world/user1/threshold/eye"]["Transform3D"] == frames
    assert rows["world/user1/reference"]["Transform3D"] > 1000
    value = {(r.strategy, r.metric): r.value for r in result.rows}
    calib = {(r.method, r.metric): r.value for r in result.calibration_rows}
    for strategy in ("one_time", "continuous", "threshold", "smoothed", "smoothed_kf"):
        assert value[(strategy, "ate_rmse")] < 0.01  # a robot arm in a lab: mm, not cm
    # smoothed follows the drift without a visible jump, and better than threshold
    assert value[("smoothed", "jumps")] == 0
    assert value[("smoothed", "ate_rmse")] < value[("threshold", "ate_rmse")]
    # the clock: the calib run's (offset at its middle, drifting apart from the robot's) and
    # traj1's own, minutes later and 7 ms on, with the calibration's body_T_eye held
    assert 20.0 < calib[("graph", "clock_offset")] < 28.0
    assert -50.0 < calib[("graph", "clock_drift")] < -10.0
    assert 15.0 < calib[("graph", "run_clock_offset")] < 19.0
    assert calib[("graph", "calib_residual")] < 0.001
    # the bag's receive time is ~0.1 ms after the stamp: continuous is hardly late here
    assert abs(value[("continuous", "display_latency")]) < 30.0


def test_quest_optitrack_config_runs_every_strategy(tmp_path):
    """The Quest + OptiTrack example (14 s, calibrated on itself): every strategy runs and
    stays within a centimetre of the OptiTrack's eye."""
    data_file("quest_optitrack_example", "opti.csv")
    cfg = load_config(ROOT / "configs" / "quest_optitrack.yaml")
    result = run_experiment(cfg)
    value = {(r.strategy, r.metric): r.value for r in result.rows}
    assert {s.column for s in cfg.strategies} == {"one_time", "continuous", "threshold",
                                                  "smoothed", "smoothed_kf"}
    for strategy in ("one_time", "continuous", "threshold", "smoothed", "smoothed_kf"):
        assert value[(strategy, "ate_rmse")] < 0.01
    calib = {(r.method, r.metric): r.value for r in result.calibration_rows}
    assert calib[("graph", "clock_offset")] == calib[("graph", "run_clock_offset")]


def test_missing_recording_is_a_config_error(tmp_path):
    cfg = tmp_path / "rec.yaml"
    cfg.write_text("scenarios: []\nrecordings:\n  - name: r\n"
                   "    headset: {path: nope.txt, format: quest-raw}\n"
                   "    mocap: {path: nope.bag, format: 'rosbag:/t'}\n")
    with pytest.raises(ConfigError, match=r"recordings\[0\].headset.path: no such file: .*nope"):
        load_config(cfg)
