"""Pairing a calibration's two recordings: every ``step``-th pair is what slicing all pairs
gives, bit for bit, without interpolating the rest; ``pair_count`` counts the pairs."""

import numpy as np
import pytest

from coloc_fg.calibration.pairing import pair_count, pair_poses
from coloc_fg.clock import ClockModel
from coloc_fg.sim import SimConfig, simulate


@pytest.mark.parametrize("clock", [0.0, ClockModel(0.037, 40.0)])
def test_every_steps_pair_is_the_sliced_pairs(clock):
    user = simulate("calibration", SimConfig(duration_s=20.0), seed=4).users[0]
    headset, reference = user.headset.track_T_eye, user.reference.trajectory()
    every = pair_poses(headset, reference, clock)
    assert len(every[0]) > 1000
    assert pair_count(headset, reference, clock) == len(every[0])
    # the reference's clock 2 s behind: its last samples fall after the headset's span
    shifted = ClockModel(clock.offset_s - 2.0, clock.drift_ppm) if isinstance(clock, ClockModel) \
        else clock - 2.0
    count = pair_count(headset, reference, shifted)
    assert count == len(pair_poses(headset, reference, shifted)[0]) and count < len(every[0])
    for step in (2, 3, 7):
        some = pair_poses(headset, reference, clock, step=step)
        for got, want in zip(some, every, strict=True):
            assert np.array_equal(got, want[::step])
    for bad in (0, -1, 1.5):
        with pytest.raises(ValueError, match="step must be an integer >= 1"):
            pair_poses(headset, reference, clock, step=bad)
