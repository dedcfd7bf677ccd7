"""Latency by cross-correlation recovers known shifts."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.calibration.pairing import estimate_clock_offset
from coloc_fg.errors import TrajectoryError
from coloc_fg.latency import delay_by_regression, estimate_latency
from coloc_fg.sim import MocapModel, SimConfig, simulate
from coloc_fg.trajectory import Trajectory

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


def test_delay_by_regression_recovers_a_known_delay():
    t = np.arange(3000) / 100.0
    w = 2 * np.pi * 0.5

    def traj(shift: float) -> Trajectory:
        pos = np.stack([np.sin(w * (t - shift)), np.cos(0.7 * w * (t - shift)),
                        np.zeros_like(t)], axis=1)
        return Trajectory(t, geo.make_pose(np.eye(3), pos))

    for d in (0.0, 0.04, -0.02, 0.1):
        # first order: sin(w d) / w, within (w d)^2 / 6 of d
        assert delay_by_regression(traj(0.0), traj(d)) == pytest.approx(d, abs=2e-3)
    assert delay_by_regression(traj(0.0), traj(0.0)) == 0.0
    with pytest.raises(TrajectoryError, match="share their stamps"):
        delay_by_regression(traj(0.0), traj(0.0)[:100])
    still = Trajectory(t, np.tile(np.eye(4), (len(t), 1, 1)))
    with pytest.raises(TrajectoryError, match="does not move"):
        delay_by_regression(still, still)


@pytest.mark.parametrize("rate_hz", [10.0, 15.0])
def test_a_slow_reference_is_not_one_long_gap(rate_hz):
    """At 10-15 Hz (a camera seeing markers) every interval is longer than the 50 ms gap
    threshold; a gap is then a missing sample, and the offset is found as at 100 Hz."""
    cfg = SimConfig(duration_s=40.0, mocap=MocapModel(rate_hz=rate_hz, clock_offset_s=0.02))
    user = simulate("calibration", cfg, seed=0).users[0]
    offset = estimate_clock_offset(user.headset.track_T_eye, user.reference.trajectory())
    assert offset == pytest.approx(0.02, abs=0.005)
