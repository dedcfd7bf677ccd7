import numpy as np
import pytest

from coloc_fg.config import build_dataclass
from coloc_fg.errors import ConfigError
from coloc_fg.sharing import Network, receive_indices, render_remote


def test_ideal_network_renders_the_newest_packet_after_the_latency():
    t = np.arange(1000) / 100.0
    idx = receive_indices(t, t, Network(latency_ms=25, jitter_ms=0, loss=0, rate_hz=100),
                          np.random.default_rng(0))
    # at t the newest packet is the one sent at t - 30 ms (three frames back)
    np.testing.assert_array_equal(idx[3:], np.arange(997))
    assert np.all(idx[:3] == -1)


def test_lost_packets_are_never_rendered():
    t = np.arange(20000) / 100.0
    net = Network(latency_ms=25, jitter_ms=0, loss=0.2, rate_hz=50)
    idx = receive_indices(t, t, net, np.random.default_rng(2))
    rendered = np.unique(idx[idx >= 0])
    assert len(rendered) / 10000 == pytest.approx(0.8, abs=0.02)
    assert np.all(rendered % 2 == 0)  # only frames on which a packet was sent (50 of 100 Hz)


def test_loss_and_reordering_keep_the_newest_by_send_time():
    t = np.arange(20000) / 100.0
    net = Network(latency_ms=30, jitter_ms=15, loss=0.2, rate_hz=50)
    idx = receive_indices(t, t, net, np.random.default_rng(1))
    ok = idx >= 0
    assert np.all(np.diff(idx[ok]) >= 0)  # never goes back to an older packet
    assert np.all(t[idx[ok]] <= t[ok])  # never from the future
    age = t[ok] - t[idx[ok]]
    assert 0.03 < np.mean(age) < 0.08


def test_render_remote_and_validation():
    poses = np.tile(np.eye(4), (3, 1, 1))
    out = render_remote(poses, np.array([-1, 0, 2]))
    assert np.isnan(out[0]).all() and np.allclose(out[1:], np.eye(4))
    with pytest.raises(ConfigError, match="network: loss must be in"):
        build_dataclass(Network, {"loss": 1.5}, "network")
