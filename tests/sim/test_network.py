import dataclasses

import numpy as np
import pytest

from coloc_fg.config import load_config
from coloc_fg.errors import ConfigError
from coloc_fg.sim.network import (
    PRESETS,
    DeviceClock,
    Network,
    deliver,
    draw_clocks,
    send_slots,
    simulate_links,
    simulate_pings,
)


def test_presets_by_name_and_values_given_beside_them():
    assert Network().link == PRESETS["lan"]
    wifi = Network(preset="congested_wifi").link
    assert (wifi.latency_ms, wifi.jitter_ms, wifi.loss, wifi.stall_ms) == (40, 20, 0.05, 200)
    mixed = Network(preset="congested_wifi", latency_ms=60.0).link
    assert mixed == dataclasses.replace(wifi, latency_ms=60.0)
    # the resolved config keeps what was given, so a preset set later still applies
    cfg = load_config(None, ["network.latency_ms=30", "network.preset=ideal"])
    assert cfg.network.link == dataclasses.replace(PRESETS["ideal"], latency_ms=30.0)


def test_bad_network_values_name_the_key():
    with pytest.raises(ConfigError, match=r"network: loss must be in \[0, 1\)"):
        load_config(None, ["network.loss=1.5"])
    with pytest.raises(ConfigError, match="network.preset: expected one of 'lan'"):
        load_config(None, ["network.preset=dialup"])


def test_a_perfect_link_delivers_every_packet_after_the_latency():
    link = dataclasses.replace(PRESETS["ideal"], latency_ms=25.0)
    send = np.arange(100) * 0.01
    np.testing.assert_allclose(deliver(send, link, np.random.default_rng(0)), send + 0.025,
                               atol=1e-15)


def test_losses_come_in_bursts_of_the_mean_length():
    link = dataclasses.replace(PRESETS["lan"], loss=0.1, loss_burst=4.0, jitter_ms=0.0)
    arrival = deliver(np.arange(200_000) * 0.02, link, np.random.default_rng(1))
    lost = np.isnan(arrival)
    assert lost.mean() == pytest.approx(0.1, abs=0.01)
    starts = np.flatnonzero(np.diff(lost.astype(int)) == 1)
    assert lost.sum() / len(starts) == pytest.approx(4.0, rel=0.1)
    with pytest.raises(ValueError, match=r"loss_burst must be above loss / \(1 - loss\) = 9"):
        dataclasses.replace(link, loss=0.9, loss_burst=1.0)
    with pytest.raises(ConfigError, match="network: loss_burst must be above"):
        load_config(None, ["network.loss=0.9"])


def test_a_stall_holds_back_what_would_arrive_during_it():
    link = dataclasses.replace(PRESETS["lan"], jitter_ms=0.0, loss=0.0, stall_per_min=6.0,
                               stall_ms=200.0, reorder=False)
    send = np.arange(30_000) * 0.02  # 10 minutes
    arrival = deliver(send, link, np.random.default_rng(2))
    gaps = np.diff(arrival)
    # about 60 stalls: arrivals pause ~0.2 s, then the backlog comes at once
    assert 40 < np.sum(gaps > 0.15) < 80
    assert np.sum(gaps == 0.0) > 40 * 8
    assert np.all(arrival >= send + 0.015 - 1e-12) and np.all(gaps >= 0)


def test_clocks_and_pings_on_an_ideal_link_give_the_exact_offset():
    a, b = DeviceClock(12.5, 30.0), DeviceClock(-400.0, -15.0)
    np.testing.assert_allclose(b.read([0.0, 100.0]), [-400.0, 100.0 * (1 - 15e-6) - 400.0])
    pings = simulate_pings((0.0, 10.0), 2.0, PRESETS["ideal"], a, b, np.random.default_rng(0))
    assert len(pings) == 20
    true_t = (pings.t1_s - a.offset_s) / (1 + 30e-6)
    np.testing.assert_allclose(pings.offset_s, b.read(true_t) - a.read(true_t), atol=1e-9)
    clocks = draw_clocks(50, Network(clock_offset_s=5.0, clock_drift_ppm=40.0),
                         np.random.default_rng(3))
    assert max(abs(c.offset_s) for c in clocks) <= 5.0
    assert max(abs(c.drift_ppm) for c in clocks) <= 40.0


def test_links_depend_only_on_the_seed_and_the_pair():
    stamps = np.arange(3000) / 100.0
    one = simulate_links(stamps, 3, Network(), 1.0, [4, 0, 7])
    two = simulate_links(stamps, 3, Network(), 1.0, [4, 0, 7])
    assert set(one) == {(i, j) for i in range(3) for j in range(3) if i != j}
    for key in one:
        np.testing.assert_array_equal(one[key].arrival_s, two[key].arrival_s)
    link = one[(0, 1)]
    assert set(link.frames) <= set(send_slots(stamps, 50.0))
    assert link.receiver == one[(0, 2)].receiver == one[(1, 0)].sender != link.sender
    np.testing.assert_allclose(link.capture_s, link.sender.read(stamps[link.frames]))
