import numpy as np
import pytest

from coloc_fg.clock_sync import ClockMap, PingLog, estimate_clock
from coloc_fg.errors import ColocError
from coloc_fg.sim.network import PRESETS, DeviceClock, simulate_pings


def _true_offset(receiver: DeviceClock, sender: DeviceClock, local: np.ndarray) -> np.ndarray:
    t = (local - receiver.offset_s) / (1 + 1e-6 * receiver.drift_ppm)
    return sender.read(t) - local


def test_offset_and_drift_recovered_exactly_without_jitter():
    me, other = DeviceClock(3.0, 25.0), DeviceClock(-250.0, -20.0)
    link = PRESETS["ideal"]
    pings = simulate_pings((0.0, 120.0), 1.0, link, me, other, np.random.default_rng(0))
    clock = estimate_clock(pings, window_s=60.0)  # a drift needs a window of 15 s or more
    local = me.read(np.linspace(30.0, 120.0, 50))
    np.testing.assert_allclose(clock.to_sender(local) - local, _true_offset(me, other, local),
                               atol=1e-9)
    np.testing.assert_allclose(clock.drift[-1], (-20.0 - 25.0) * 1e-6 / (1 + 25e-6),
                               rtol=1e-6)


@pytest.mark.parametrize("preset, bound_ms", [("lan", 3.0), ("congested_wifi", 10.0)])
def test_offset_within_a_few_milliseconds_over_a_jittery_network(preset, bound_ms):
    """Looser with noise: the worst error after the first 30 s, over 10 links."""
    worst = 0.0
    for seed in range(10):
        rng = np.random.default_rng(seed)
        me = DeviceClock(rng.uniform(-600, 600), rng.uniform(-20, 20))
        other = DeviceClock(rng.uniform(-600, 600), rng.uniform(-20, 20))
        pings = simulate_pings((0.0, 300.0), 1.0, PRESETS[preset], me, other, rng)
        clock = estimate_clock(pings)
        local = me.read(np.linspace(30.0, 300.0, 500))
        err = clock.to_sender(local) - local - _true_offset(me, other, local)
        worst = max(worst, float(np.max(np.abs(err))))
    assert worst * 1000 < bound_ms


def test_packets_bound_the_offset_until_the_first_reply():
    pings = PingLog(np.array([1.0]), np.array([101.01]), np.array([101.01]), np.array([1.02]))
    capture = np.array([100.0, 100.5, 100.9])  # sender clock; true offset 100 s
    arrival = np.array([0.03, 0.52, 0.95])  # transit 30, 20, 50 ms
    clock = estimate_clock(pings, capture, arrival)
    assert np.isnan(clock.to_sender(np.array([0.02]))[0])  # nothing arrived yet
    np.testing.assert_allclose(clock.to_sender(np.array([0.04, 0.6, 0.99])) -
                               np.array([0.04, 0.6, 0.99]), [99.97, 99.98, 99.98])
    np.testing.assert_allclose(clock.to_sender(np.array([1.5]))[0] - 1.5, 100.0)
    assert ClockMap.exact(2.0).to_sender(np.array([-1e9]))[0] == -1e9 + 2.0


def test_bad_ping_logs_are_refused():
    with pytest.raises(ColocError, match="before it was sent"):
        PingLog(np.array([2.0]), np.array([0.0]), np.array([0.0]), np.array([1.0]))
    with pytest.raises(ColocError, match="one length"):
        PingLog(np.zeros(2), np.zeros(1), np.zeros(1), np.zeros(1))
    with pytest.raises(ColocError, match="window_s"):
        estimate_clock(PingLog(np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1)),
                       window_s=0.0)
