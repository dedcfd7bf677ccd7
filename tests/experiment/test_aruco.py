"""configs/aruco.yaml: the paper's protocol with printed markers, every strategy, both modes."""

import numpy as np
import pytest

from coloc_fg.config import load_config
from coloc_fg.errors import ConfigError
from coloc_fg.experiment import run_experiment

from ..test_config import ROOT

SMALL = ["seeds=[0]", "figures=false", "calibration.compare=[paper]",
         "calibration.duration_s=30", "sharing.compare=[]",
         "scenarios=[{name: patrol, repetitions: 1}, {name: multi_user, cycles: 1}]"]


def test_the_config_is_the_paper_protocol_with_markers():
    cfg = load_config(ROOT / "configs" / "aruco.yaml")
    assert cfg.reference == "aruco" and cfg.aruco.setup == "headset_camera"
    assert cfg.aruco.mode == "fast"
    assert [s.name for s in cfg.scenarios] == ["line", "patrol", "circle", "multi_user"]
    assert [s.column for s in cfg.strategies] == ["one_time", "continuous", "threshold",
                                                  "smoothed", "smoothed_kf",
                                                  "smoothed_corners"]
    assert load_config(ROOT / "configs" / "aruco.yaml",
                       ["aruco.mode=rendered"]).aruco.mode == "rendered"


@pytest.mark.parametrize("override, message", [
    ("aruco.mode=painted", "aruco.mode"),
    ("aruco.layout.dictionary=DICT_9", "unknown ArUco dictionary"),
    ("aruco.pose_limits.min_markers=9", "min_markers"),
    ("reference=vicon", "reference"),
])
def test_bad_marker_settings_name_the_key(override, message):
    with pytest.raises(ConfigError, match=message):
        load_config(ROOT / "configs" / "aruco.yaml", [override])


def test_the_oracle_is_refused_with_markers():
    with pytest.raises(ConfigError, match="oracle"):
        load_config(ROOT / "configs" / "aruco.yaml",
                    ["strategies.3.params={backend: gtsam_fixed_lag, oracle: true}"])


@pytest.fixture(scope="module")
def result():
    return run_experiment(load_config(ROOT / "configs" / "aruco.yaml", SMALL))


def test_every_strategy_runs_on_markers_and_smoothed_leads(result):
    """On markers as on mocap: smoothed keeps the users co-located without a visible jump,
    and closer than the paper's threshold re-alignment."""
    assert_smoothed_leads(result)


def test_the_corners_keep_the_users_as_close_as_the_poses(result):
    """smoothed_corners (the corners in the graph) within 1.5 cm without a visible jump, and
    within 20 % of smoothed (the poses) on SMALL's runs."""
    rows = {(r.scenario, r.user, r.strategy, r.metric): r.value for r in result.rows}
    for scenario, user in (("patrol", "user1"), ("multi_user", "user1"),
                           ("multi_user", "user2")):
        corners = rows[(scenario, user, "smoothed_corners", "ate_rmse")]
        assert rows[(scenario, user, "smoothed_corners", "jumps")] == 0
        assert corners < 0.015
        assert corners < 1.2 * rows[(scenario, user, "smoothed", "ate_rmse")]


# the paper's calibration of this run misses by 20.1 mm and says so (the README's text)
@pytest.mark.filterwarnings("ignore:multi_user seed 0 run 0. paper. the calibrated model")
def test_the_corners_run_through_many_relocalisations():
    """The multi-user run of seed 0, where the gate sees a dozen relocalisations in two
    minutes: gtsam's smoother once failed on it ("Asking to remove variables from the
    variable index that are not unused") while the calibration's tilt and clock were
    stamped only with the images that used them; now they are stamped at every update."""
    cfg = load_config(ROOT / "configs" / "aruco.yaml", [
        "seeds=[0]", "figures=false", "calibration.compare=[]", "sharing.compare=[]",
        "scenarios=[{name: multi_user, users: 2, cycles: 4, runs: 1}]",
        "strategies=[{name: smoothed, label: smoothed_corners, params: {backend_params: "
        "{factors: corners}}}]"])
    rows = [r for r in run_experiment(cfg).rows if r.strategy == "smoothed_corners"]
    ate = [r.value for r in rows if r.metric == "ate_rmse"]
    assert len(ate) == 2 and max(ate) < 0.015
    assert all(r.value == 0 for r in rows if r.metric == "jumps")


def assert_smoothed_leads(result):
    """Every strategy scores on SMALL's runs; smoothed within 1.5 cm without a visible jump
    and at least twice as close as threshold; the paper's calibration within 1 cm."""
    rows = {(r.scenario, r.user, r.strategy, r.metric): r.value for r in result.rows}
    for scenario, user in (("patrol", "user1"), ("multi_user", "user1"),
                           ("multi_user", "user2")):
        for strategy in ("one_time", "continuous", "threshold", "smoothed", "smoothed_kf"):
            assert np.isfinite(rows[(scenario, user, strategy, "ate_rmse")])
        assert rows[(scenario, user, "smoothed", "jumps")] == 0
        assert rows[(scenario, user, "smoothed", "ate_rmse")] < 0.015
        assert rows[(scenario, user, "smoothed", "ate_rmse")] \
            < rows[(scenario, user, "threshold", "ate_rmse")] / 2
    cal = [r for r in result.calibration_rows if r.metric == "calib_translation_error"]
    assert cal and all(r.value < 0.01 for r in cal)  # eye_T_camera within 1 cm (paper)
