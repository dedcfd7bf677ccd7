"""Latency by cross-correlation recovers known shifts."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.latency import estimate_latency

from .conftest import random_trajectory


def test_latency_integer_and_subframe_on_a_known_shift():
    truth = random_trajectory(5, n=6000)
    res = estimate_latency(truth, truth.shifted(0.07))
    assert res.lag_frames == 7
    assert res.latency_s == pytest.approx(0.07, abs=1e-4)
    res = estimate_latency(truth, truth.shifted(0.0734))
    assert res.lag_frames == 7
    assert res.latency_s == pytest.approx(0.0734, abs=2e-4)
    res = estimate_latency(truth, truth.shifted(-0.02), subframe=False)
    assert res.lag_frames == -2 and res.latency_s == pytest.approx(-0.02)
    res = estimate_latency(truth, truth.shifted(0.05), signal="speed")
    assert res.latency_s == pytest.approx(0.05, abs=5e-4)


def test_latency_works_across_frames_and_rigid_offsets():
    truth = random_trajectory(6, n=6000)
    other = truth.compose(geo.exp(np.array([0.1, -0.2, 0.05, 0.05, 0.0, -0.1])))
    other = other.premultiply(geo.pose_from_xyz_yaw([3, -1, 0], 2.0), "elsewhere")
    assert estimate_latency(truth, other.shifted(0.03)).latency_s == pytest.approx(0.03,
                                                                                    abs=2e-4)


def test_latency_from_velocities_of_the_same_point():
    truth = random_trajectory(10, n=6000)
    offset = truth.premultiply(geo.pose_from_xyz_yaw([0.3, -0.2, 0.05], 0.01), "world")
    res = estimate_latency(truth, offset.shifted(0.062), signal="velocity")
    assert res.lag_frames == 6 and res.latency_s == pytest.approx(0.062, abs=2e-4)


def test_latency_grid_never_steps_past_the_common_span():
    """Spans whose length is not a multiple of the frame (regression: 1.08..319.36 s)."""
    t = np.round(np.arange(108, 31937) * 0.01, 2)
    truth = random_trajectory(11, n=len(t)).replace(stamps=t)
    res = estimate_latency(truth, truth.shifted(0.05), signal="velocity")
    assert res.latency_s == pytest.approx(0.05, abs=5e-4)
