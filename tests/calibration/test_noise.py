"""The graph's noise from the recording itself (restricted maximum likelihood)."""

import dataclasses

import numpy as np
import pytest

from coloc_fg.calibration import calibrate, offset_error
from coloc_fg.calibration.graph import BatchParams, calibrate_graph
from coloc_fg.calibration.noise import fit_noise, params_from_summary
from coloc_fg.sim import HeadsetModel, MocapModel, SimConfig, simulate


def _fit(headset: HeadsetModel, mocap: MocapModel, seed: int):
    cfg = SimConfig(duration_s=60.0, headset=headset, mocap=mocap)
    user = simulate("calibration", cfg, seed=seed).users[0]
    rec = (user.headset.track_T_eye, user.reference.trajectory())
    first = calibrate_graph(*rec)
    return user, rec, fit_noise([rec], [first.clock], [first.body_T_eye])


def _eye_position_sigma(p: BatchParams) -> float:
    return float(np.hypot(p.meas_pos_m, p.headset_pos_m))


def test_the_noise_it_finds_is_the_simulated_one():
    """The mocap three times noisier than the graph's constants and the SLAM drifting four
    times faster (60 s, no relocalisation): the eye's position noise, the mocap's rotation
    noise and the drift come out within the stated 35 %; the headset's small rotation noise,
    hidden under the mocap's, is not asserted."""
    headset = HeadsetModel(pos_rw_per_sqrt_s=0.004, pos_rw_per_sqrt_m=0.016,
                           yaw_rw_per_sqrt_s_deg=0.04, yaw_rw_per_sqrt_m_deg=0.2,
                           reloc_per_min=0)
    mocap = MocapModel(noise_pos_m=0.0015, noise_rot_deg=0.3)
    _, _, fit = _fit(headset, mocap, seed=1)
    p = fit.params
    truth = float(np.hypot(0.0015, 0.0003))
    assert _eye_position_sigma(p) == pytest.approx(truth, rel=0.35)
    assert p.meas_rot_deg == pytest.approx(0.3, rel=0.35)
    assert fit.scales[3] == pytest.approx(4.0, rel=0.35)  # the drift's sigmas, together
    assert p.drift.yaw_rw_per_sqrt_s_deg == pytest.approx(0.04, rel=0.35)


def test_at_the_constants_it_stays_near_them():
    """Where the simulator's noise is the graph's constants, the fit moves them by less
    than the stated 35 % (the identifiable ones), and the calibration with the fitted noise
    is as good as with the constants (within 0.3 mm)."""
    user, rec, fit = _fit(HeadsetModel(reloc_per_min=0), MocapModel(), seed=3)
    for k in (0, 1, 3):
        assert fit.scales[k] == pytest.approx(1.0, rel=0.35)
    model = calibrate(*rec, "graph")
    data = calibrate_graph(*rec, params=fit.params)  # what noise="data" solves with
    truth = user.truth.body_T_eye
    assert offset_error(data.body_T_eye, truth)[0] < model.errors(truth)[0] + 0.0003


def test_a_summary_round_trips_and_unknown_keys_are_named():
    p = dataclasses.replace(BatchParams(), meas_rot_deg=0.05)
    summary = {"meas_rot_deg": 0.05, "drift_yaw_per_sqrt_m_deg": 0.2}
    back = params_from_summary(summary, BatchParams())
    assert back.meas_rot_deg == p.meas_rot_deg and back.drift.yaw_rw_per_sqrt_m_deg == 0.2
    with pytest.raises(ValueError, match="unknown key.*meas_yaw.*known: drift_pos"):
        params_from_summary({"meas_yaw": 1.0}, BatchParams())


def test_noise_data_is_what_calibrate_reports():
    """``calibrate(..., noise="data")`` says where its noise came from and what it was."""
    cfg = SimConfig(duration_s=30.0, headset=HeadsetModel(reloc_per_min=0))
    user = simulate("calibration", cfg, seed=4).users[0]
    res = calibrate(user.headset.track_T_eye, user.reference.trajectory(), "graph", noise="data")
    assert res.noise_source == "data" and set(res.noise) >= {"meas_pos_m", "meas_rot_deg"}
    assert res.noise["meas_rot_deg"] != BatchParams().meas_rot_deg
    with pytest.raises(ValueError, match="noise must be one of data, model"):
        calibrate(user.headset.track_T_eye, user.reference.trajectory(), "graph", noise="guess")
