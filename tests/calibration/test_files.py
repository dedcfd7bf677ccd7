"""Calibration files: every key written is read back; older files still read; bad values
name their key."""

import numpy as np
import pytest
import yaml

from coloc_fg import geometry as geo
from coloc_fg.calibration import (
    CalibrationMethod,
    CalibrationResult,
    load_calibration,
    save_calibration,
)
from coloc_fg.errors import ConfigError


def _result() -> CalibrationResult:
    x = geo.make_pose(geo.euler_zyx(0.3, -0.1, 0.05), np.array([0.01, 0.1, 0.25]))
    return CalibrationResult(CalibrationMethod.GRAPH, x, np.eye(4), 0.024, 6882, 0.0002,
                             -33.0, 1706709085.73, np.diag(np.arange(1.0, 7.0) * 1e-8),
                             1e-4, {"meas_pos_m": 4e-5, "meas_rot_deg": 0.0034}, "data", 1.8)


def test_round_trip(tmp_path):
    path = tmp_path / "cal.yaml"
    res = _result()
    save_calibration(path, res, {"headset": "h.txt"})
    back = load_calibration(path)
    np.testing.assert_allclose(back.body_T_eye, res.body_T_eye, atol=1e-15)
    np.testing.assert_allclose(back.body_T_eye_cov, res.body_T_eye_cov)
    assert back.clock == res.clock and back.clock.drift_ppm == -33.0
    assert (back.clock_offset_sigma_s, back.clock_drift_sigma_ppm) == (1e-4, 1.8)
    assert back.noise == res.noise and back.noise_source == "data"


def test_a_file_without_the_newer_keys_is_a_constant_offset(tmp_path):
    path = tmp_path / "old.yaml"
    eye = {"matrix": np.eye(4).tolist()}
    path.write_text(yaml.safe_dump({"method": "paper", "body_T_eye": eye,
                                    "world_T_track": eye, "clock_offset_s": 0.0244}))
    res = load_calibration(path)
    assert res.clock_drift_ppm == 0.0 and res.body_T_eye_cov is None
    assert res.clock.offset_at(1e9) == 0.0244


@pytest.mark.parametrize(("key", "value", "message"), [
    ("clock_drift_ppm", "fast", r"clock_drift_ppm: expected a number, got 'fast'"),
    ("clock_epoch_s", float("inf"), r"clock_epoch_s: expected a finite number"),
    ("body_T_eye_covariance", [[1.0, 2.0]], r"body_T_eye_covariance: expected a 6x6"),
    ("noise", {"meas_pos_m": "x"}, r"noise: expected a mapping of names to numbers"),
    ("noise", {"meas_pos_m": 0.0}, r"noise: BatchParams.meas_pos_m must be a finite number > 0"),
    ("noise", {"drift_yaw_per_sqrt_s_deg": -1.0}, r"noise: yaw_rw_per_sqrt_s_deg must be finite "
     r"and >= 0"),
    ("noise", {"mocap_pos_m": 0.001}, r"noise: unknown key\(s\) mocap_pos_m; known: "),
])
def test_bad_values_name_their_key(tmp_path, key, value, message):
    path = tmp_path / "cal.yaml"
    save_calibration(path, _result())
    data = yaml.safe_load(path.read_text())
    data[key] = value
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"cal.yaml: " + message):
        load_calibration(path)
