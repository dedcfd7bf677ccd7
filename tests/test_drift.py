"""The drift model the simulator draws from and the estimators weigh with."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.drift import DriftModel
from coloc_fg.sim import HeadsetModel


def test_variances_are_the_random_walks():
    d = DriftModel(0.001, 0.004, 0.01, 0.05, 0.3)
    var = d.variances(10.0, 5.0)
    assert var[0] == pytest.approx(1e-6 * 10 + 1.6e-5 * 5)
    assert var[2] == pytest.approx(var[0] * 0.09)
    assert var[3] == pytest.approx(np.radians(0.01) ** 2 * 10 + np.radians(0.05) ** 2 * 5)
    assert HeadsetModel(pos_rw_per_sqrt_s=0.002).drift == DriftModel(pos_rw_per_sqrt_s=0.002)
    with pytest.raises(ValueError, match="must be finite and >= 0"):
        DriftModel(pos_rw_per_sqrt_s=-1.0)


def test_the_lever_turns_the_map_about_the_eye():
    """A yaw change d with the translation moved by d times the lever keeps the eye where it
    was, to first order: the map turns about the user, not about the tracking origin."""
    d = DriftModel()
    eye = np.array([2.0, -1.5, 1.7])  # in the track frame
    yaw, t = 0.7, np.array([1.0, 2.0, 0.0])
    for step in (1e-3, 1e-4):
        moved = t + step * geo.rotate_z(yaw, d.lever(eye))
        before = geo.rotate_z(yaw, eye) + t
        after = geo.rotate_z(yaw + step, eye) + moved
        assert np.linalg.norm(after - before) < 3 * step**2 * np.linalg.norm(eye)


def test_world_and_track_covariances_agree_at_zero_yaw():
    d = DriftModel()
    eye = np.array([1.0, 2.0, 1.6])
    q4 = d.covariance_xyzyaw(0.1, 0.05, 0.0, eye)
    q6 = d.covariance_tangent(0.1, 0.05, eye, 0.0)
    order = [3, 4, 5, 2]  # tx, ty, tz, rz of the tangent
    np.testing.assert_allclose(q4, q6[np.ix_(order, order)], atol=1e-13)


def test_many_tangent_covariances_at_once_are_each_ones_bit_for_bit():
    """``covariances_tangent`` (the calibration graphs' chains, all keyframes at once) gives
    exactly what ``covariance_tangent`` gives for each (the backends', one at a time)."""
    rng = np.random.default_rng(3)
    d = DriftModel(0.002, 0.003, 0.02, 0.04, 0.5)
    dt, ds = rng.uniform(0.0, 2.0, 50), rng.uniform(0.0, 1.5, 50)
    dt[0] = ds[0] = 0.0
    eye = rng.normal(0.0, 3.0, (50, 3))
    many = d.covariances_tangent(dt, ds, eye, 0.01)
    assert many.shape == (50, 6, 6)
    for k in range(50):
        one = d.covariance_tangent(float(dt[k]), float(ds[k]), eye[k], 0.01)
        assert np.array_equal(many[k], one), k
