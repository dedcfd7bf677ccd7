"""Adaptive noise: the drift and measurement noise recovered from the measurements alone, and
the backends that use them."""

import math

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.backends import make_backend
from coloc_fg.backends.adaptive import (
    CORNER_SIGMA_RANGE_PX,
    CornerSigmaEstimator,
    NoiseEstimate,
    NoiseEstimator,
    _levels,
    _reweighted,
    _robust_start,
    fit_noise,
)
from coloc_fg.backends.measurements import LevelMeasurements
from coloc_fg.drift import DriftModel, about_the_eye

from .test_contract import _errors, _replay, _sim

PRIOR = NoiseEstimate(DriftModel(), 0.001, 0.15)


def _rot(yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def _measurements(scale, meas_pos_m, meas_yaw_deg, seed, n=12000, hz=100.0, speed=0.6,
                  swaps=0.0):
    """Rows as NoiseEstimator keeps them: an eye walking a 2 m circle, the alignment a random
    walk ``scale`` times the default drift (its yaw turning about the eye), measured with
    white noise; ``swaps``: that fraction of 5 cm / 3 degree outliers."""
    rng = np.random.default_rng(seed)
    d = DriftModel()
    t = np.arange(n) / hz
    cam = 2.0 * np.c_[np.cos(speed * t / 2), np.sin(speed * t / 2)]
    step = np.r_[0.0, np.linalg.norm(np.diff(cam, axis=0), axis=1)]
    dt = np.r_[0.0, np.full(n - 1, 1 / hz)]
    yaw = np.cumsum(rng.normal(0, 1, n) * np.sqrt(d.yaw_variance(dt, step)) * scale)
    turn = np.einsum("nij,nj->ni", _rot(np.r_[yaw[0], yaw[:-1]]) - _rot(yaw), cam)
    xy = np.cumsum(turn + rng.normal(0, 1, (n, 2))
                   * np.sqrt(d.position_variance(dt, step))[:, None] * scale, axis=0)
    eye = np.einsum("nij,nj->ni", _rot(yaw), cam) + xy + rng.normal(0, meas_pos_m, (n, 2))
    yaw_m = yaw + rng.normal(0, math.radians(meas_yaw_deg), n)
    bad = rng.random(n) < swaps
    eye[bad] += rng.normal(0, 0.05, (bad.sum(), 2))
    yaw_m[bad] += rng.normal(0, math.radians(3.0), bad.sum())
    xy_m = eye - np.einsum("nij,nj->ni", _rot(yaw_m), cam)
    return np.c_[t, np.cumsum(step), xy_m, yaw_m, cam]


def test_components_are_exact_on_their_own_expectations():
    """Without noise in the squared differences (each equal to its expectation) the robust
    start and the reweighted fit return the components exactly."""
    rng = np.random.default_rng(0)
    design = np.c_[np.full(400, 2.0), rng.uniform(0, 1e-4, 400), rng.uniform(0, 1e-6, 400)]
    theta = np.array([3e-7, 5.0, 2.0])
    groups = np.repeat(np.arange(8), 50)
    y = design @ theta
    assert np.allclose(_reweighted(y, design, np.ones(3), _levels(y, groups, 1.0)), theta,
                       rtol=1e-9, atol=0)
    # the robust start: exact where each lag group's pairs share their design row
    lag = np.c_[np.full(8, 2.0), np.geomspace(1e-7, 1e-4, 8)][groups]
    level = _levels(lag @ theta[:2], groups, 1.0)
    assert np.allclose(_robust_start(level, lag, groups), theta[:2], rtol=1e-9, atol=0)


@pytest.mark.parametrize("scale", [0.25, 1.0, 4.0, 16.0])
def test_drift_and_noise_recovered_from_two_minutes(scale):
    """120 s at 100 Hz, noise as a mocap's (1 mm, 0.1 degrees), three seeds: the position
    drift's sigma within 25 % of the truth; the yaw drift's within 25 % from 4x on (at 1x
    within 40 %, at 0.25x below twice the truth: it is then below the noise over most lags);
    the measurement sigmas within 10 % (at 16x the position's within 50 %: the drift then
    outgrows it between two measurements)."""
    for seed in range(3):
        est = fit_noise(_measurements(scale, 0.001, 0.1, seed), PRIOR)
        assert est.scale_pos == pytest.approx(scale, rel=0.25), seed
        if scale >= 1.0:
            assert est.scale_yaw == pytest.approx(scale, rel=0.4 if scale == 1 else 0.25), seed
        else:
            assert est.scale_yaw < 2 * scale, seed
        assert est.meas_pos_m == pytest.approx(0.001, rel=0.1 if scale < 16 else 0.5), seed
        assert est.meas_yaw_deg == pytest.approx(0.1, rel=0.1), seed
        assert est.drift.pos_rw_per_sqrt_m == pytest.approx(0.004 * est.scale_pos)
        assert est.drift.yaw_rw_per_sqrt_s_deg == pytest.approx(0.01 * est.scale_yaw)


def test_marker_swaps_do_not_inflate_the_estimate():
    clean = fit_noise(_measurements(4.0, 0.001, 0.1, 0), PRIOR)
    swapped = fit_noise(_measurements(4.0, 0.001, 0.1, 0, swaps=0.01), PRIOR)
    assert swapped.scale_pos == pytest.approx(clean.scale_pos, rel=0.15)
    assert swapped.scale_yaw == pytest.approx(clean.scale_yaw, rel=0.15)
    assert swapped.meas_pos_m == pytest.approx(clean.meas_pos_m, rel=0.15)


def test_estimator_fits_on_schedule_and_forgets_at_restart():
    rows = _measurements(4.0, 0.001, 0.1, 1, n=6000)
    est = NoiseEstimator(PRIOR, window_s=40.0, every_s=5.0, min_span_s=20.0)
    got = [est.add(r[0], np.r_[r[2:4], 0.0], r[4], 0.0 if k == 0 else r[1] - rows[k - 1, 1],
                   np.r_[r[5:7], 0.0]) for k, r in enumerate(rows)]
    fitted = [rows[k, 0] for k, g in enumerate(got) if g is not None]
    assert fitted[0] == pytest.approx(20.0) and np.allclose(np.diff(fitted), 5.0, atol=0.02)
    assert est.fits == len(fitted) and est.current.scale_pos == pytest.approx(4.0, rel=0.35)
    est.restart()  # a jump: the history goes, the estimate stays until a new one is fitted
    assert est.add(61.0, np.zeros(3), 0.0, 0.0, np.zeros(3)) is None
    assert est.current.scale_pos == pytest.approx(4.0, rel=0.35)


def test_each_fit_sees_exactly_the_windows_rows(monkeypatch):
    """The window is kept in one array (moved to its front, and grown, as it fills): each
    fit gets the rows, bit for bit, that a list of them cut to the window would hold, through
    a restart and a stretch at ten times the rate (the array grows)."""
    seen = []
    monkeypatch.setattr("coloc_fg.backends.adaptive.fit_noise",
                        lambda rows, prior: seen.append(rows.copy()) or prior)
    est = NoiseEstimator(PRIOR, window_s=12.0, every_s=3.0, min_span_s=6.0)
    rng = np.random.default_rng(3)
    stamps = np.r_[np.arange(0, 30, 0.01), np.arange(30, 40, 0.001), np.arange(40, 60, 0.01)]
    kept, walked, want = [], 0.0, []
    for i, t in enumerate(stamps):
        if i == 14000:  # at 50 s
            est.restart()
            kept = []
        xyz, yaw, step, cam = rng.normal(size=3), rng.normal(), rng.uniform(), rng.normal(size=3)
        walked += step
        if kept:  # unwrapped, as the estimator keeps it
            yaw_kept = kept[-1][4] + math.remainder(yaw - kept[-1][4], math.tau)
        else:
            yaw_kept = yaw
        kept.append((t, walked, xyz[0], xyz[1], yaw_kept, cam[0], cam[1]))
        if est.add(t, xyz, yaw, step, cam) is not None:
            kept = [r for r in kept if r[0] >= t - 12.0]
            want.append(np.array(kept))
    assert len(seen) == len(want) > 10 and max(len(w) for w in want) > 4096
    for got, rows in zip(seen, want, strict=True):
        assert got.shape == rows.shape and np.array_equal(got, rows)


def test_a_measurements_yaw_error_turns_it_about_its_eye():
    """The measurement covariance's coupling is the derivative of the measured alignment's
    translation by the measured yaw."""
    lm = LevelMeasurements()
    lm.calibrate(np.eye(4), 0.0)
    cam = geo.pose_from_xyz_yaw(np.array([2.0, -1.0, 1.6]), 0.3)
    lm.add_frame(0.0, cam)
    lm.add_frame(0.01, cam)
    world_T_track = geo.pose_from_xyz_yaw(np.array([0.5, 0.2, 0.0]), 0.7)
    eps = 1e-6
    a = lm.measure(0.005, world_T_track @ cam)
    b = lm.measure(0.005, world_T_track @ cam @ geo.pose_from_xyz_yaw(np.zeros(3), eps))
    q = about_the_eye(np.array([0.0, 0.0, 0.0, 1.0]), a.yaw, a.cam_xyz)
    assert b.yaw - a.yaw == pytest.approx(eps)
    assert np.allclose((b.xyz - a.xyz) / eps, q[:3, 3], atol=1e-5)
    assert np.allclose(q[:3, :3], np.outer(q[:3, 3], q[:3, 3]))


@pytest.mark.parametrize("name", ["filterpy_kf", "gtsam_fixed_lag"])
def test_backends_learn_a_drift_four_times_the_assumed(name):
    """A patrol whose drift is 4x the backends' assumption (seed 1, 200 s): the adaptive
    backend finds 3-5x and tracks the alignment no worse than with the model fixed; with
    ``adaptive: false`` the model stays as given."""
    four = dict(reloc_per_min=0.0, pos_rw_per_sqrt_s=0.004, pos_rw_per_sqrt_m=0.016,
                yaw_rw_per_sqrt_s_deg=0.04, yaw_rw_per_sqrt_m_deg=0.2)
    user = _sim(seed=1, duration=200.0, headset=four)
    adaptive, fixed = make_backend(name), make_backend(name, {"adaptive": False})
    err_a, _ = _errors(_replay(adaptive, user), user)
    err_f, _ = _errors(_replay(fixed, user), user)
    noise = adaptive.status().noise
    assert 3.0 < noise.scale_pos < 5.0 and 3.0 < noise.scale_yaw < 5.0
    assert adaptive.adaptive.fits >= 30
    assert np.sqrt(np.mean(err_a**2)) < np.sqrt(np.mean(err_f**2))
    assert fixed.status().noise == NoiseEstimate(DriftModel(), 0.001, 0.15)


def test_a_faster_drift_gets_denser_keyframes():
    """gtsam_fixed_lag: one state per 0.1 s while the drift in that time stays within two
    measurement sigmas; with 16x the drift, a state per few measurements."""
    user = _sim(seed=0, duration=30.0)
    quest2 = DriftModel()
    fast = DriftModel(*(16 * v for v in (quest2.pos_rw_per_sqrt_s, quest2.pos_rw_per_sqrt_m,
                                         quest2.yaw_rw_per_sqrt_s_deg,
                                         quest2.yaw_rw_per_sqrt_m_deg)))
    keys = {}
    for name, drift in (("quest2", quest2), ("fast", fast)):
        backend = make_backend("gtsam_fixed_lag", {"adaptive": False}, drift)
        _replay(backend, user)
        keys[name] = backend.key + 1
    assert 9 * 29 < keys["quest2"] <= 10 * 30 + 5
    assert keys["fast"] > 5 * keys["quest2"]


def _corner_misses(sigma_px, images, seed, run_off=0.0):
    """Misses (images, 40, 2) [px]: ``images`` images of 40 corners, Gaussian of ``sigma_px``
    per axis; a fraction ``run_off`` of the corners 10 px off."""
    rng = np.random.default_rng(seed)
    misses = rng.normal(0.0, sigma_px, (images, 40, 2))
    wrong = rng.random((images, 40)) < run_off
    misses[wrong] += 10.0
    return misses


@pytest.mark.parametrize("sigma_px", [0.2, 0.7, 3.0])
def test_the_corners_sigma_is_the_misses_scatter(sigma_px):
    """Gaussian misses (a minute of 30 images of 40 corners a second): their sigma within 2 %
    (1 % of them run 10 px off: within 4 %); exact misses: the floor."""
    for run_off, within in ((0.0, 0.02), (0.01, 0.04)):
        est = CornerSigmaEstimator(1.0)
        for k, misses in enumerate(_corner_misses(sigma_px, 1800, seed=3, run_off=run_off)):
            est.add(k / 30.0, misses)
        assert abs(est.sigma_px / sigma_px - 1.0) < within
    est = CornerSigmaEstimator(1.0)
    for k in range(600):
        est.add(k / 30.0, np.zeros((40, 2)))
    assert est.sigma_px == CORNER_SIGMA_RANGE_PX[0]


def test_the_corners_sigma_is_learned_on_schedule_over_its_window():
    """The start until ``min_span_s`` of misses (and enough corners) is there; then one fit
    every ``every_s``; a sigma that triples is followed once the window holds only it."""
    est = CornerSigmaEstimator(1.0, window_s=20.0, every_s=5.0, min_span_s=10.0)
    fits = [est.add(k / 30.0, m) for k, m in enumerate(_corner_misses(0.5, 1800, seed=4))]
    firsts = [k for k, f in enumerate(fits) if f is not None]
    assert firsts[0] == 300 and np.all(np.diff(firsts) == 150) and est.fits == len(firsts)
    assert abs(est.sigma_px - 0.5) < 0.02
    for k, m in enumerate(_corner_misses(1.5, 900, seed=5)):
        est.add(60.0 + k / 30.0, m)
    assert abs(est.sigma_px - 1.5) < 0.06
    few = CornerSigmaEstimator(1.0, min_corners=200)
    assert all(few.add(k, np.zeros((1, 2))) is None for k in range(100))
    assert few.sigma_px == 1.0 and few.fits == 0
