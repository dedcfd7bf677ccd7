"""Pose sharing among users: each broadcasts its displayed head and controller poses.

As in the paper, every client is also a server: user j sends its displayed poses (world
frame) at ``rate_hz``; each packet is delayed by ``latency_ms`` plus jitter, may be lost, and
with ``reorder`` may overtake others (a receiver then keeps the newest by send time and drops
stale ones). User i renders user j from the newest packet it has received. Mocap is never
used to render users.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import geometry as geo

FloatArray = geo.FloatArray


@dataclass(frozen=True)
class Network:
    """The network over which users share their displayed head and controller poses."""

    latency_ms: float = 15.0
    jitter_ms: float = 5.0
    loss: float = 0.01  #: fraction of packets lost
    reorder: bool = True  #: packets may overtake each other (UDP); stale ones are dropped
    rate_hz: float = 50.0  #: how often each user sends its poses

    def __post_init__(self) -> None:  # raise ValueError: config names the key
        if not 0.0 <= self.loss < 1.0:
            raise ValueError(f"loss must be in [0, 1), got {self.loss}")
        if self.latency_ms < 0 or self.jitter_ms < 0:
            raise ValueError("latency_ms and jitter_ms must be >= 0")
        if not 1.0 <= self.rate_hz <= 1000.0:
            raise ValueError(f"rate_hz must be in [1, 1000], got {self.rate_hz}")


def receive_indices(send_stamps: FloatArray, receive_stamps: FloatArray, net: Network,
                    rng: np.random.Generator) -> np.ndarray:
    """For each receiver frame, the index of the sender frame rendered (-1: none yet).

    The sender sends at most every ``1 / rate_hz`` [s] (on its own frames).
    """
    n = len(send_stamps)
    period = 1.0 / net.rate_hz
    slots = np.floor((send_stamps - send_stamps[0]) / period + 1e-9)
    sent = np.flatnonzero(np.r_[True, np.diff(slots) > 0])
    delay = (net.latency_ms + rng.normal(0.0, net.jitter_ms, len(sent))) / 1000.0
    arrival = send_stamps[sent] + np.maximum(delay, 0.0)
    kept = rng.uniform(size=len(sent)) >= net.loss
    sent, arrival = sent[kept], arrival[kept]
    if not net.reorder:
        arrival = np.maximum.accumulate(arrival)
    order = np.argsort(arrival, kind="stable")
    arrival_sorted = arrival[order]
    newest = np.maximum.accumulate(sent[order]) if len(sent) else np.zeros(0, int)
    count = np.searchsorted(arrival_sorted, receive_stamps, side="right")
    out = np.full(len(receive_stamps), -1)
    has = count > 0
    out[has] = newest[count[has] - 1]
    assert np.all(out < n)
    return out


def render_remote(sender_poses: FloatArray, indices: np.ndarray) -> FloatArray:
    """The sender's poses as rendered at each receiver frame (NaN before the first packet)."""
    out = np.full((len(indices), 4, 4), np.nan)
    ok = indices >= 0
    out[ok] = sender_poses[indices[ok]]
    return out
