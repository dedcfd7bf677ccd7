"""The online backends follow a drifting reference clock: given its drift, and, with
self-calibration, by fitting it from their re-calibrations."""

import numpy as np
import pytest

from coloc_fg.backends import make_backend
from coloc_fg.backends.measurements import LevelMeasurements
from coloc_fg.backends.self_calibration import DRIFT_SPAN_S, SelfCalibration
from coloc_fg.clock import ClockModel
from coloc_fg.drift import DriftModel
from coloc_fg.sim import HeadsetModel, MocapModel, SimConfig, simulate


def test_a_measurement_is_paired_at_the_drifting_instant():
    lm = LevelMeasurements()
    clock = ClockModel(0.1, 500.0, 0.0)
    lm.calibrate(np.eye(4), clock)
    for t in np.arange(0.0, 20.0, 0.01):
        pose = np.eye(4)
        pose[0, 3] = t  # moving at 1 m/s along x
        lm.add_frame(float(t), pose)
    m = lm.measure(19.5 + clock.offset_at(19.5), np.eye(4))  # 9.75 ms later than at t=0
    assert m is not None and m.t == pytest.approx(19.5, abs=1e-9)
    assert m.xyz[0] == pytest.approx(-19.5, abs=1e-6)  # the eye was at x = 19.5 then
    assert lm.clock_offset_s == 0.1


@pytest.mark.parametrize("name", ["filterpy_kf", "gtsam_fixed_lag"])
def test_a_backend_given_the_drift_tracks_as_well_as_without_any(name):
    """A mocap clock drifting by 100 ppm (24 ms over a 4-minute patrol, noise-free mocap):
    told the clock's line, a backend tracks the alignment as well as on a steady clock
    (RMS within 10 %); told only the offset at the start, it is worse by the head's speed
    times up to 24 ms."""
    def run(drift_ppm: float, told: ClockModel | float) -> float:
        mocap = MocapModel(noise_pos_m=0.0, noise_rot_deg=0.0, outlier_rate=0.0,
                           dropout_fraction=0.0, latency_jitter_ms=0.0,
                           clock_offset_s=0.05, clock_drift_ppm=drift_ppm)
        cfg = SimConfig(repetitions=2, headset=HeadsetModel(reloc_per_min=0.0), mocap=mocap)
        user = simulate("patrol", cfg, seed=4).users[0]
        backend = make_backend(name, {"adaptive": False})
        backend.reset(user.truth.body_T_eye, told)
        hs, m = user.headset, user.reference
        meas = np.flatnonzero(m.measured)
        counts = np.searchsorted(m.arrival_stamps[meas], hs.track_T_eye.stamps, side="right")
        errs, prev = [], 0
        for k, cnt in enumerate(counts):
            t = float(hs.track_T_eye.stamps[k])
            backend.add_frame(t, hs.track_T_eye.poses[k])
            for j in meas[prev:cnt]:
                backend.add_observation(float(m.capture_stamps[j]), m.world_T_body[j])
            prev = cnt
            est = backend.estimate()
            if est is not None and t > 20.0:
                truth = hs.world_T_track.poses[k]
                errs.append(np.linalg.norm((est @ hs.track_T_eye.poses[k])[:3, 3]
                                           - (truth @ hs.track_T_eye.poses[k])[:3, 3]))
        return float(np.sqrt(np.mean(np.square(errs))))

    steady = run(0.0, ClockModel(0.05))
    followed = run(100.0, ClockModel(0.05, 100.0, 0.0))
    constant = run(100.0, 0.05)
    assert followed < 1.1 * steady
    assert constant > 1.2 * followed


def test_self_calibration_fits_the_drift_from_its_offsets():
    """The offsets of re-calibrations over half of ``DRIFT_SPAN_S`` or more give the drift;
    fewer or shorter keep the newest offset alone."""
    sc = SelfCalibration(60.0, 10.0, DriftModel())
    out = None
    for epoch in np.arange(30.0, 30.0 + DRIFT_SPAN_S, 10.0):
        out = sc._clock(ClockModel(0.02 + 40e-6 * epoch, 0.0, float(epoch)))
        if epoch - 30.0 < 0.5 * DRIFT_SPAN_S:
            assert out.drift_ppm == 0.0
    assert out is not None and out.drift_ppm == pytest.approx(40.0, rel=1e-6)
    assert out.offset_at(1000.0) == pytest.approx(0.02 + 40e-6 * 1000.0, abs=1e-12)
