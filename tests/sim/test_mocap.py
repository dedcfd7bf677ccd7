"""The mocap model's statistics match its parameters."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.latency import estimate_latency
from coloc_fg.mocap import PLACEHOLDER_POSITION_UNITY, is_placeholder
from coloc_fg.sim import PLACEHOLDER_POSE, MocapModel, SimConfig, simulate


def _user(seed=0, duration=600.0, scenario="patrol", **model):
    cfg = SimConfig(duration_s=duration, mocap=MocapModel(**model))
    return simulate(scenario, cfg, seed=seed).users[0]


def test_rate_latency_and_jitter():
    user = _user(rate_hz=120.0, latency_ms=70.0, latency_jitter_ms=4.0)
    m = user.reference
    assert 1.0 / np.median(np.diff(m.capture_stamps)) == pytest.approx(120.0)
    delay = m.arrival_stamps - m.capture_stamps
    assert np.mean(delay) == pytest.approx(0.070, abs=2e-4)
    assert np.std(delay) == pytest.approx(0.004, rel=0.1)
    assert np.all(np.diff(m.arrival_stamps) >= 0)  # in order, as over TCP
    assert np.all(delay >= 0)


def test_clock_offset_moves_capture_stamps_only():
    a = _user(duration=60.0, clock_offset_s=0.0)
    b = _user(duration=60.0, clock_offset_s=0.25)
    np.testing.assert_allclose(b.reference.capture_stamps - a.reference.capture_stamps, 0.25)
    np.testing.assert_allclose(b.reference.arrival_stamps, a.reference.arrival_stamps)


def test_noise_offset_and_outliers():
    user = _user(noise_pos_m=0.0005, noise_rot_deg=0.1, outlier_rate=0.01)
    m = user.reference
    meas = m.measured
    truth = user.truth.world_T_eye.interpolate(m.capture_stamps[meas]).poses \
        @ geo.inverse(user.truth.body_T_eye)
    err = np.linalg.norm(m.world_T_body[meas, :3, 3] - truth[:, :3, 3], axis=1)
    good = ~m.outlier[meas]
    # the norm of 3-D noise of sigma s has RMS s * sqrt(3)
    assert np.sqrt(np.mean(err[good] ** 2)) == pytest.approx(0.0005 * np.sqrt(3), rel=0.05)
    assert np.mean(m.outlier[meas]) == pytest.approx(0.01, rel=0.15)
    assert np.median(err[~good]) > 0.02
    # the body-to-eye offset is a few cm and a few degrees
    off = user.truth.body_T_eye
    assert 0.05 < np.linalg.norm(off[:3, 3]) < 0.2
    assert 0.5 < np.degrees(geo.rotation_angle(off)) < 15


def test_dropouts_come_in_bursts_of_the_configured_size():
    user = _user(duration=1800.0, dropout_fraction=0.05, dropout_mean_s=0.2)
    valid = user.reference.valid
    assert 1 - valid.mean() == pytest.approx(0.05, rel=0.2)
    edges = np.diff(valid.astype(int))
    starts, ends = np.flatnonzero(edges == -1), np.flatnonzero(edges == 1)
    if ends[0] < starts[0]:
        ends = ends[1:]
    lengths = (ends[: len(starts)] - starts[: len(ends)]) / 100.0
    assert np.mean(lengths) == pytest.approx(0.2, rel=0.2)
    assert np.all(np.isnan(user.reference.world_T_body[~valid]))


def test_placeholder_before_streaming():
    user = _user(duration=30.0, stream_start_s=1.5)
    m = user.reference
    early = m.capture_stamps < 1.5
    assert np.all(m.placeholder == early)
    assert np.all(is_placeholder(m.world_T_body[early]))
    assert not np.any(is_placeholder(m.world_T_body[~early & m.valid]))
    # the published value is in Unity coordinates: (0.12345, 0.54321, 0.12345)
    np.testing.assert_allclose(geo.internal_to_unity(PLACEHOLDER_POSE)[:3, 3],
                               PLACEHOLDER_POSITION_UNITY)
    assert len(m.trajectory()) == np.sum(m.valid & ~early)


def test_arrival_prefix():
    m = _user(duration=10.0).reference
    k = m.arrived_by(5.0)
    assert np.all(m.arrival_stamps[:k] <= 5.0) and m.arrival_stamps[k] > 5.0


@pytest.mark.parametrize(("scenario", "seed", "tol_ms"), [
    ("patrol", 0, 1.0), ("patrol", 1, 1.0), ("line", 0, 1.0), ("line", 1, 1.0),
    ("multi_user", 0, 1.0), ("circle", 0, 2.0), ("circle", 1, 2.0),
])
def test_latency_is_recovered_from_the_default_simulation(scenario, seed, tol_ms):
    """The paper's cross-correlation latency: 7 frames at 100 Hz, and sub-frame within 1 ms
    (2 ms on the circle, whose constant sideways walk and slow turning carry the least
    signal), with the default jitter, noise, dropouts, outliers and tracking losses."""
    sc = simulate(scenario, SimConfig(), seed=seed)
    user = sc.users[0]
    true_ms = 1000 * np.mean(user.reference.arrival_stamps - user.reference.capture_stamps)
    assert true_ms == pytest.approx(70.0, abs=0.3)
    res = estimate_latency(user.headset.track_T_eye, user.reference.trajectory("arrival"))
    assert res.lag_frames == 7
    assert res.latency_ms == pytest.approx(70.0, abs=tol_ms)


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="dropout_fraction"):
        MocapModel(dropout_fraction=1.0)
    with pytest.raises(ValueError, match="latency_ms"):
        MocapModel(latency_ms=-5.0)
