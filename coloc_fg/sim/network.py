"""The network users share their poses over, and their headsets' clocks, as simulated.

A link delays each packet by ``latency_ms`` plus Gaussian jitter (never below zero), loses
packets in bursts (a two-state Gilbert-Elliott chain: ``loss`` of the packets, ``loss_burst``
consecutive ones on average), and stalls now and then (a Poisson process of ``stall_per_min``
stalls of ``stall_ms``: what would arrive during a stall arrives when it ends, as a Wi-Fi link
delivers its backlog). Without ``reorder`` packets arrive in the order they were sent.

Presets (``network.preset``; any value given beside a preset overrides it):

==================  ========  =======  ====  =====  ===========  =====  =====
preset              latency   jitter   loss  burst  stalls       rate   order
==================  ========  =======  ====  =====  ===========  =====  =====
``lan``             15 ms     5 ms     1 %   1      none         50 Hz  UDP
``congested_wifi``  40 ms     20 ms    5 %   4      1/min 200ms  50 Hz  UDP
``ideal``           0         0        0     -      none         1 kHz  kept
==================  ========  =======  ====  =====  ===========  =====  =====

Every headset runs on its own clock: ``reading = t + offset + drift * t`` with the offset drawn
uniformly within ``clock_offset_s`` (an XR runtime's clock counts from the device's boot) and
the drift within ``clock_drift_ppm`` (a quartz oscillator's tolerance, typically 10-50 ppm).
Packets carry the sender's clock; a receiver measures arrivals and pings on its own. The
metrics use true time.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..clock_sync import PingLog

FloatArray = np.ndarray
Preset = Literal["lan", "congested_wifi", "ideal"]


@dataclass(frozen=True)
class LinkModel:
    """One direction of the network between two users [ms, Hz]; see the module docstring."""

    latency_ms: float
    jitter_ms: float
    loss: float  #: fraction of packets lost
    loss_burst: float  #: mean length of a run of lost packets (>= 1)
    stall_per_min: float  #: stalls per minute
    stall_ms: float  #: length of a stall
    reorder: bool  #: packets may overtake each other (UDP); receivers drop stale ones
    rate_hz: float  #: how often each user sends its poses

    def __post_init__(self) -> None:  # ValueError: the config names the key
        if not 0.0 <= self.loss < 1.0:
            raise ValueError(f"loss must be in [0, 1), got {self.loss}")
        if not 1.0 <= self.loss_burst <= 1000.0:
            raise ValueError(f"loss_burst must be in [1, 1000] packets, got {self.loss_burst}")
        if self.loss > 0 and not self.loss_burst > self.loss / (1.0 - self.loss):
            raise ValueError(f"loss_burst must be above loss / (1 - loss) = "
                             f"{self.loss / (1.0 - self.loss):.3g} packets for a loss of "
                             f"{self.loss}, got {self.loss_burst}")
        for name in ("latency_ms", "jitter_ms", "stall_ms"):
            if not 0.0 <= getattr(self, name) <= 10_000.0:
                raise ValueError(f"{name} must be in [0, 10000] ms, got {getattr(self, name)}")
        if not 0.0 <= self.stall_per_min <= 600.0:
            raise ValueError(f"stall_per_min must be in [0, 600], got {self.stall_per_min}")
        if not 1.0 <= self.rate_hz <= 1000.0:
            raise ValueError(f"rate_hz must be in [1, 1000], got {self.rate_hz}")


PRESETS: dict[str, LinkModel] = {
    "lan": LinkModel(15.0, 5.0, 0.01, 1.0, 0.0, 0.0, True, 50.0),
    "congested_wifi": LinkModel(40.0, 20.0, 0.05, 4.0, 1.0, 200.0, True, 50.0),
    "ideal": LinkModel(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, False, 1000.0),
}


@dataclass(frozen=True)
class Network:
    """The ``network`` of a config: a preset, values overriding it (None: the preset's), and
    the spread of the headsets' clocks."""

    preset: Preset = "lan"
    latency_ms: float | None = None
    jitter_ms: float | None = None
    loss: float | None = None
    loss_burst: float | None = None
    stall_per_min: float | None = None
    stall_ms: float | None = None
    reorder: bool | None = None
    rate_hz: float | None = None
    clock_offset_s: float = 600.0  #: each headset's clock is off true time by up to this
    clock_drift_ppm: float = 20.0  #: ... and runs fast or slow by up to this

    def __post_init__(self) -> None:
        self.link  # noqa: B018 -- the overrides are checked when the config is made
        if not 0.0 <= self.clock_offset_s <= 86_400.0:
            raise ValueError(f"clock_offset_s must be in [0, 86400] s, got "
                             f"{self.clock_offset_s}")
        if not 0.0 <= self.clock_drift_ppm <= 1000.0:
            raise ValueError(f"clock_drift_ppm must be in [0, 1000], got "
                             f"{self.clock_drift_ppm}")

    @property
    def link(self) -> LinkModel:
        """The preset with the values given."""
        given = {f.name: getattr(self, f.name) for f in dataclasses.fields(LinkModel)
                 if getattr(self, f.name) is not None}
        return dataclasses.replace(PRESETS[self.preset], **given)


@dataclass(frozen=True)
class DeviceClock:
    """A headset's clock: ``reading = t + offset_s + drift_ppm * 1e-6 * t`` at true time t."""

    offset_s: float = 0.0
    drift_ppm: float = 0.0

    def read(self, t: FloatArray) -> FloatArray:
        return np.asarray(t, dtype=float) * (1.0 + 1e-6 * self.drift_ppm) + self.offset_s


def draw_clocks(n: int, network: Network, rng: np.random.Generator) -> list[DeviceClock]:
    """``n`` headsets' clocks, offsets and drifts uniform within the network's spreads."""
    off = rng.uniform(-network.clock_offset_s, network.clock_offset_s, n)
    drift = rng.uniform(-network.clock_drift_ppm, network.clock_drift_ppm, n)
    return [DeviceClock(float(o), float(d)) for o, d in zip(off, drift, strict=True)]


def _lost(n: int, link: LinkModel, rng: np.random.Generator) -> np.ndarray:
    """Which of ``n`` packets in a row are lost: a Gilbert-Elliott chain (lost = bad state)."""
    if link.loss == 0.0 or n == 0:
        return np.zeros(n, dtype=bool)
    leave_bad = 1.0 / link.loss_burst
    enter_bad = link.loss * leave_bad / (1.0 - link.loss)  # < 1: LinkModel checks it
    u = rng.uniform(size=n)
    lost = np.empty(n, dtype=bool)
    bad = rng.uniform() < link.loss
    for k in range(n):  # a few thousand packets a run
        lost[k] = bad
        bad = u[k] >= leave_bad if bad else u[k] < enter_bad
    return lost


def deliver(send_s: FloatArray, link: LinkModel, rng: np.random.Generator) -> FloatArray:
    """True arrival times of packets sent at true times ``send_s`` (sorted); NaN = lost."""
    send_s = np.asarray(send_s, dtype=float)
    n = len(send_s)
    delay = np.maximum(link.latency_ms + rng.normal(0.0, link.jitter_ms, n), 0.0) / 1000.0
    arrival = send_s + delay
    if link.stall_per_min > 0 and n:
        span = send_s[-1] - send_s[0] + 1.0
        count = rng.poisson(link.stall_per_min * span / 60.0)
        starts = np.sort(rng.uniform(send_s[0], send_s[0] + span, count))
        k = np.searchsorted(starts, arrival, side="right") - 1
        ends = np.r_[starts + link.stall_ms / 1000.0, -np.inf]  # k = -1: before any stall
        stalled = arrival < ends[k]
        arrival[stalled] = ends[k[stalled]]
    if not link.reorder:
        arrival = np.maximum.accumulate(arrival)
    arrival[_lost(n, link, rng)] = np.nan
    return arrival


def send_slots(stamps: FloatArray, rate_hz: float) -> np.ndarray:
    """Indices of the frames on which a sender sends (at most every ``1 / rate_hz`` s)."""
    slots = np.floor((stamps - stamps[0]) * rate_hz + 1e-9)
    return np.flatnonzero(np.r_[True, np.diff(slots) > 0])


def simulate_pings(duration: tuple[float, float], ping_hz: float, link: LinkModel,
                   receiver: DeviceClock, sender: DeviceClock, rng: np.random.Generator
                   ) -> PingLog:
    """An NTP-style exchange over ``duration`` (true times): the receiver pings at
    ``ping_hz``, the sender replies at once; what the receiver's log holds (lost ones not)."""
    sent = np.arange(duration[0], duration[1], 1.0 / ping_hz)
    there = deliver(sent, link, rng)
    back = deliver(np.where(np.isfinite(there), there, sent), link, rng)
    ok = np.isfinite(there) & np.isfinite(back)
    return PingLog(receiver.read(sent[ok]), sender.read(there[ok]), sender.read(there[ok]),
                   receiver.read(back[ok]))


@dataclass(frozen=True)
class Link:
    """What one receiver gets from one sender over a run: the frames the sender sent on
    (indices into the run's stamps) that arrived, their arrival on the receiver's clock and
    capture on the sender's, the receiver's pings to the sender; and, as simulated (the
    truth, for the metrics and the receiver's own frame times), both users' clocks."""

    frames: np.ndarray
    arrival_s: FloatArray
    capture_s: FloatArray
    pings: PingLog
    receiver: DeviceClock
    sender: DeviceClock


def simulate_links(stamps: FloatArray, n_users: int, network: Network, ping_hz: float,
                   seed: list[int]) -> dict[tuple[int, int], Link]:
    """Every (receiver, sender) pair's link over a run at ``stamps`` (true times), each user
    on its own clock; the draws depend on ``seed`` and the pair only."""
    link = network.link
    clocks = draw_clocks(n_users, network, np.random.default_rng([*seed, 0]))
    sent = send_slots(stamps, link.rate_hz)
    out = {}
    for i in range(n_users):
        for j in range(n_users):
            if i == j:
                continue
            rng = np.random.default_rng([*seed, 1 + i, 1 + j])
            arrival = deliver(stamps[sent], link, rng)
            ok = np.isfinite(arrival)
            pings = simulate_pings((stamps[0], stamps[-1]), ping_hz, link, clocks[i],
                                   clocks[j], rng)
            out[(i, j)] = Link(sent[ok], clocks[i].read(arrival[ok]),
                               clocks[j].read(stamps[sent[ok]]), pings, clocks[i], clocks[j])
    return out
