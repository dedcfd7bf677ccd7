"""Which keyframe a sample falls in does not move with rounding: the clock search moves every
stamp by an offset, and the graph's error must not jump as samples change keyframes."""

import numpy as np
import pytest

from coloc_fg.calibration.graph_model import BatchParams, prepare_users, solve_users
from coloc_fg.calibration.keyframes import keyframe_index
from coloc_fg.clock import ClockModel
from coloc_fg.sim import SimConfig, simulate
from coloc_fg.sim.camera import ArucoModel


def test_a_sample_on_a_boundary_stays_in_its_keyframe_whatever_the_offset():
    """A 30 Hz camera's stamps (9 to a 0.3 s keyframe, every ninth on a boundary) moved by
    offsets 1 ms apart, as the clock search moves them: the same keyframes at every offset.
    (Without the tolerance, ``floor`` puts some boundary samples in the earlier keyframe at
    some offsets: the case is there.)"""
    stamps = 100.0 + np.arange(1800) / 30.0
    want = np.arange(1800) // 9
    plain_flips = 0
    for d in np.arange(-0.05, 0.05, 0.001):
        moved = stamps - d
        assert np.array_equal(keyframe_index(moved, 0.3), want), d
        plain_flips += int(np.any(np.floor((moved - moved[0]) / 0.3).astype(int) != want))
    assert plain_flips > 10


def test_the_graphs_error_is_continuous_in_the_clock_offset():
    """A headset camera's 60 s calibration recording (30 Hz): the solved graph's error at an
    offset and 1e-12 s beside it agrees to 1e-9 (before the keyframes were made rounding-proof
    it jumped, here by 0.03 %, and the clock search on such recordings went astray)."""
    cfg = SimConfig(duration_s=60.0, reference="aruco", aruco=ArucoModel(clock_offset_s=0.3))
    user = simulate("calibration", cfg, seed=3).users[0]
    params = BatchParams()
    clocks = [ClockModel(0.3, 0.0, 30.0)]
    users = prepare_users([(user.headset.track_T_eye, user.reference.trajectory())], clocks,
                          params, None)
    errors = [solve_users(users, [c.moved(d, 0.0) for c in clocks], params, params.drift,
                          stride=4, iterations=4, keyframe_s=params.offset_keyframe_s
                          ).per_user_error[0] for d in (0.0, 1e-12, 0.002, 0.002 + 1e-12)]
    assert errors[1] == pytest.approx(errors[0], rel=1e-9)
    assert errors[3] == pytest.approx(errors[2], rel=1e-9)
    assert abs(errors[2] - errors[0]) > 1e-4 * errors[0]  # the offset itself does move it
