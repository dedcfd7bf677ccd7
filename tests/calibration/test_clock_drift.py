"""The graph follows a drifting clock: offset and drift of a long recording, and a
calibration's clock re-estimated on another run with its body_T_eye held."""

import dataclasses

import numpy as np
import pytest

from coloc_fg.calibration import calibrate, offset_error, reestimate_clock
from coloc_fg.calibration.graph import calibrate_graph
from coloc_fg.clock import ClockModel
from coloc_fg.sim import HeadsetModel, MocapModel, SimConfig, simulate

QUIET = HeadsetModel(noise_pos_m=0, noise_rot_deg=0, reloc_per_min=0)
EXACT = MocapModel(noise_pos_m=0, noise_rot_deg=0, outlier_rate=0, dropout_fraction=0,
                   latency_jitter_ms=0)


def _recording(mocap: MocapModel, duration: float, seed: int, headset=QUIET):
    cfg = SimConfig(duration_s=duration, headset=headset, mocap=mocap)
    return simulate("calibration", cfg, seed=seed).users[0]


@pytest.mark.parametrize("noisy", [False, True])
def test_offset_and_drift_of_a_long_recording(noisy):
    """150 s, the mocap clock 137 ms ahead and drifting by 40 ppm (6 ms over the
    recording): without noise the offset (in the middle) within 0.2 ms and the drift within
    3 ppm; with the default noise within 0.5 ms and 6 ppm. A constant offset would be off
    by 3 ms at the ends."""
    mocap = dataclasses.replace(MocapModel() if noisy else EXACT, clock_offset_s=0.137,
                                clock_drift_ppm=40.0)
    user = _recording(mocap, 150.0, seed=3, headset=HeadsetModel() if noisy else QUIET)
    res = calibrate_graph(user.headset.track_T_eye, user.reference.trajectory())
    truth = mocap.clock
    tol_offset, tol_drift = (0.0005, 6.0) if noisy else (0.0002, 3.0)
    assert res.clock.offset_s == pytest.approx(truth.offset_at(res.clock.epoch_s),
                                               abs=tol_offset)
    assert res.clock.drift_ppm == pytest.approx(40.0, abs=tol_drift)
    assert np.isfinite(res.clock_cov[1, 1]) and res.clock_cov[1, 1] > 0
    assert offset_error(res.body_T_eye, user.truth.body_T_eye)[0] < 0.0015


def test_short_recordings_keep_a_constant_offset():
    """Under ``drift_min_span_s`` (90 s) the drift is not estimated: 0, its variance inf."""
    user = _recording(dataclasses.replace(EXACT, clock_offset_s=0.05), 40.0, seed=1)
    res = calibrate_graph(user.headset.track_T_eye, user.reference.trajectory())
    assert res.clock.drift_ppm == 0.0 and res.clock_cov[1, 1] == np.inf
    assert res.clock_offset_s == pytest.approx(0.05, abs=0.0005)


def test_a_calibration_applied_to_another_run_finds_that_runs_clock():
    """Calibrated on one recording (offset 137 ms), applied to another of the same rig whose
    clock has moved on to 130 ms: with body_T_eye held, that run's offset is found as well
    as that run's own calibration finds it (within 0.1 ms of it; both within 1 ms of the
    truth, default noise), and body_T_eye is not changed."""
    cal_user = _recording(dataclasses.replace(MocapModel(), clock_offset_s=0.137), 60.0, 4,
                          HeadsetModel())
    cal = calibrate(cal_user.headset.track_T_eye, cal_user.reference.trajectory(), "graph")
    cfg = SimConfig(duration_s=60.0, mocap=dataclasses.replace(MocapModel(),
                                                               clock_offset_s=0.130))
    run = simulate("calibration", cfg, seed=5, body_T_eye=[cal_user.truth.body_T_eye],
                   run=7).users[0]
    res = reestimate_clock(cal, run.headset.track_T_eye, run.reference.trajectory())
    own = calibrate(run.headset.track_T_eye, run.reference.trajectory(), "graph")
    assert res.clock_offset_s == pytest.approx(own.clock_offset_s, abs=0.0001)
    assert res.clock_offset_s == pytest.approx(0.130, abs=0.001)
    np.testing.assert_allclose(res.body_T_eye, cal.body_T_eye, atol=1e-6)


def test_in_session_pair_calibration_takes_a_clock_model():
    """The pair methods pair at a drifting clock as given (100 ppm: 6 ms over the minute),
    and report it: without noise and SLAM drift, the clock's line gives body_T_eye within
    0.01 mm (the pairs' interpolation), the constant offset ten times worse."""
    mocap = dataclasses.replace(EXACT, clock_offset_s=0.02, clock_drift_ppm=100.0)
    still = dataclasses.replace(QUIET, pos_rw_per_sqrt_s=0.0, pos_rw_per_sqrt_m=0.0,
                                yaw_rw_per_sqrt_s_deg=0.0, yaw_rw_per_sqrt_m_deg=0.0)
    user = _recording(mocap, 60.0, seed=2, headset=still)
    headset, reference = user.headset.track_T_eye, user.reference.trajectory()
    res = calibrate(headset, reference, "tsai", clock_offset_s=ClockModel(0.02, 100.0, 0.0))
    assert res.clock_drift_ppm == 100.0 and res.clock_epoch_s == 0.0
    constant = calibrate(headset, reference, "tsai", clock_offset_s=0.02)
    err = res.errors(user.truth.body_T_eye)[0]
    assert err < 1e-5 and 10 * err < constant.errors(user.truth.body_T_eye)[0]
