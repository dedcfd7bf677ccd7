"""configs/aruco_room_cameras.yaml: the paper's protocol with cameras in the room that see a
cube of markers on each headset, every strategy."""

import pytest

from coloc_fg.config import load_config
from coloc_fg.errors import ConfigError
from coloc_fg.experiment import run_experiment

from ..test_config import ROOT
from .test_aruco import SMALL, assert_smoothed_leads

CONFIG = ROOT / "configs" / "aruco_room_cameras.yaml"


def test_the_config_is_the_paper_protocol_with_room_cameras():
    cfg = load_config(CONFIG)
    assert cfg.reference == "aruco" and cfg.aruco.setup == "room_cameras"
    assert cfg.aruco.mode == "fast" and len(cfg.aruco.room.positions(7.0)) == 4
    assert [s.name for s in cfg.scenarios] == ["line", "patrol", "circle", "multi_user"]
    assert [s.column for s in cfg.strategies] == ["one_time", "continuous", "threshold",
                                                  "smoothed", "smoothed_kf", "smoothed_corners",
                                                  "smoothed_corners_held", "smoothed_kf_corners"]
    assert load_config(CONFIG, ["aruco.mode=rendered"]).aruco.mode == "rendered"


@pytest.mark.parametrize("override, message", [
    ("scenarios=[{name: multi_user, users: 21}]", "aruco.cube: user 21's cube needs ids"),
    ("aruco.cube.cube_m=0.13", "aruco.cube: .*a white cell around each marker"),
    ("aruco.room.pose_error_deg=90", "aruco.room: .*pose_error_deg"),
    ("aruco.setup=ceiling", "aruco.setup"),
])
def test_bad_settings_name_the_key(override, message):
    with pytest.raises(ConfigError, match=message):
        load_config(CONFIG, [override])


def test_every_strategy_runs_and_smoothed_leads():
    """As with the headset camera, with the config's 60 s calibration recordings (on SMALL's
    30 s ones multi-user's user 1 clock offset comes out 45 ms off and smoothed 1.8 cm: the
    cube's orientation, which the offset is found from, is noisy, and every missing image set
    cuts 0.5 s out of the comparison); and the corners closer than the poses."""
    result = run_experiment(load_config(CONFIG, [*SMALL, "calibration.duration_s=60"]))
    assert_smoothed_leads(result)
    rows = {(r.scenario, r.user, r.strategy, r.metric): r.value for r in result.rows}
    for scenario, user in (("patrol", "user1"), ("multi_user", "user1"),
                           ("multi_user", "user2")):
        # the corners, the cameras refined, closer than the poses and than the corners on
        # the cameras as calibrated, without a jump (measured: 0.34-0.51 cm, 0.66-0.81 and
        # 0.60-0.76)
        corners = rows[(scenario, user, "smoothed_corners", "ate_rmse")]
        assert rows[(scenario, user, "smoothed_corners", "jumps")] == 0
        assert corners < rows[(scenario, user, "smoothed", "ate_rmse")]
        assert corners < rows[(scenario, user, "smoothed_corners_held", "ate_rmse")]
        # and so in the Kalman filter
        assert rows[(scenario, user, "smoothed_kf_corners", "jumps")] == 0
        assert rows[(scenario, user, "smoothed_kf_corners", "ate_rmse")] < \
            rows[(scenario, user, "smoothed_kf", "ate_rmse")]
