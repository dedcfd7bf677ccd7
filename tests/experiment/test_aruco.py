"""configs/aruco.yaml: the paper's protocol with printed markers, every strategy, both modes."""

import numpy as np
import pytest

from coloc_fg.config import load_config
from coloc_fg.errors import ConfigError
from coloc_fg.experiment import run_experiment
from coloc_fg.experiment.report import format_tables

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
                                                  "smoothed_corners", "smoothed_kf_corners"]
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


@pytest.mark.parametrize("override", ["reference=mocap", "aruco.setup=room_cameras"])
def test_markers_are_mapped_only_from_a_headset_camera(override):
    assert load_config(ROOT / "configs" / "aruco.yaml",
                       ["calibration.map_markers=true"]).calibration.map_markers
    with pytest.raises(ConfigError, match="calibration.map_markers: markers are mapped from "
                       "a headset camera's images"):
        load_config(ROOT / "configs" / "aruco.yaml", ["calibration.map_markers=true", override])


@pytest.mark.parametrize("override, named", [
    ("calibration.compare=[paper, graph_corners]", "calibration.compare"),
    ("calibration.method=graph_corners", "calibration.method"),
])
@pytest.mark.parametrize("setup", ["reference=mocap", "aruco.setup=room_cameras"])
def test_graph_corners_only_with_a_headset_camera(override, named, setup):
    assert load_config(ROOT / "configs" / "aruco.yaml", [override])
    with pytest.raises(ConfigError, match=f"{named}: graph_corners calibrates from the "
                       "corners a headset camera saw"):
        load_config(ROOT / "configs" / "aruco.yaml", [override, setup])


def test_a_bad_mapping_setting_names_the_key():
    with pytest.raises(ConfigError, match="calibration.mapping: MappingParams: every must be"):
        load_config(ROOT / "configs" / "aruco.yaml", ["calibration.mapping.every=0"])


def test_hand_placed_markers_are_mapped_before_the_run():
    """Markers 3 cm / 3 degrees off their plan (2 mm off the wall), mapped from SMALL's 30 s
    calibration recordings with a 5 mm wall prior: each within 5 mm (measured: 1.5 mm mean,
    3.9 mm worst on patrol's one recording; 1.3 / 3.5 mm from multi_user's two), then by
    graph_corners along with eye_T_camera, on whose map and calibration the run's poses are
    solved; smoothed within 1.5 cm; the mapping's rows in calibration.csv and its table."""
    cfg = load_config(ROOT / "configs" / "aruco.yaml", [
        *SMALL, "aruco.layout.placement_error_m=0.03", "aruco.layout.placement_error_deg=3",
        "aruco.layout.wall_error_m=0.002", "calibration.mapping.wall_sigma_m=0.005",
        "calibration.map_markers=true", "calibration.compare=[paper, graph_corners]",
        "calibration.method=graph_corners",
        "strategies=[{name: threshold}, {name: smoothed}]"])
    result = run_experiment(cfg)
    cal = result.calibration_rows
    planned = cfg.aruco.layout.build()

    def values(method, metric, scenario="patrol"):
        return np.array([r.value for r in cal if (r.method, r.metric, r.scenario)
                         == (method, metric, scenario)])

    for scenario in ("patrol", "multi_user"):
        assert values("mapped", "markers_mapped", scenario).tolist() == [52]
        mapped = values("mapped", "marker_position_error", scenario)
        assert len(mapped) == 52 and mapped.max() < 0.005 and mapped.mean() < 0.002
        assert values("planned", "marker_position_error", scenario).mean() > 0.02
        assert np.all(values("mapped", "marker_position_sigma", scenario) > 0)
        corners = values("graph_corners", "marker_position_error", scenario)
        assert len(corners) == 52 and corners.max() < 0.005 and corners.mean() < 0.002
    assert {r.user for r in cal if r.metric == "marker_position_error"} \
        == {f"marker{i}" for i, anchor in zip(planned.ids, planned.anchor, strict=True)
            if not anchor}
    ate = [r.value for r in result.rows if r.strategy == "smoothed" and r.metric == "ate_rmse"]
    assert len(ate) == 3 and max(ate) < 0.015
    cal_paper = [r.value for r in cal if r.metric == "calib_translation_error"
                 and r.method == "paper"]
    assert len(cal_paper) == 3 and max(cal_paper) < 0.01
    on_corners = [r.value for r in cal if r.metric == "calib_translation_error"
                  and r.method == "graph_corners"]
    assert len(on_corners) == 3 and max(on_corners) < 0.003
    tables = format_tables(result.rows, cal, ["threshold", "smoothed"])
    assert "marker mapping: error of the markers' positions" in tables
    assert "patrol         52: planned" in tables and "; graph_corners " in tables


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


@pytest.mark.parametrize("corners, poses", [("smoothed_corners", "smoothed"),
                                            ("smoothed_kf_corners", "smoothed_kf")])
def test_the_corners_keep_the_users_as_close_as_the_poses(result, corners, poses):
    """The corners (in the graph: smoothed_corners; in the Kalman filter:
    smoothed_kf_corners) within 1.5 cm without a visible jump, and within 20 % of the same
    backend on the poses on SMALL's runs."""
    rows = {(r.scenario, r.user, r.strategy, r.metric): r.value for r in result.rows}
    for scenario, user in (("patrol", "user1"), ("multi_user", "user1"),
                           ("multi_user", "user2")):
        error = rows[(scenario, user, corners, "ate_rmse")]
        assert rows[(scenario, user, corners, "jumps")] == 0
        assert error < 0.015
        assert error < 1.2 * rows[(scenario, user, poses, "ate_rmse")]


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
