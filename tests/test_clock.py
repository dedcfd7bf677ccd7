"""The clock offset as a line in time."""

import numpy as np
import pytest

from coloc_fg.clock import ClockModel, as_clock


def test_to_headset_inverts_the_offset_line():
    clock = ClockModel(0.137, -25.0, 1000.0)
    t = np.linspace(0.0, 5000.0, 11)
    reference = t + clock.offset_at(t)
    np.testing.assert_allclose(clock.to_headset(reference), t, atol=1e-9)
    assert clock.offset_at(1000.0) == pytest.approx(0.137)
    assert clock.offset_at(1100.0) == pytest.approx(0.137 - 25e-6 * 100.0)


def test_a_constant_offset_is_exact():
    """Without drift, the mapping is the plain subtraction, to the last bit (so results
    with constant offsets do not move)."""
    r = np.array([1.7e9 + 0.123456789, 3.25])
    assert np.array_equal(as_clock(0.0239).to_headset(r), r - 0.0239)
    assert as_clock(ClockModel(1.0)) == ClockModel(1.0)


def test_the_same_line_at_another_epoch():
    clock = ClockModel(0.02, 30.0, 50.0)
    other = clock.at_epoch(250.0)
    for t in (0.0, 123.0, 900.0):
        assert other.offset_at(t) == pytest.approx(clock.offset_at(t), abs=1e-15)
    assert clock.moved(0.001, -5.0) == ClockModel(0.021, 25.0, 50.0)


def test_not_finite_is_refused():
    with pytest.raises(ValueError, match="drift_ppm must be finite"):
        ClockModel(0.0, float("nan"))
