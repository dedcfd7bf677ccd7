"""How far a sender's clock is from the receiver's: NTP-style pings, and the packets.

Headsets' clocks are not synchronised (an XR runtime counts from boot, and oscillators drift
by tens of ppm), so a receiver that wants to know *when* a pose was captured must map the
sender's stamps onto its own clock. Each ping gives, as in NTP (RFC 5905, section 8),

    offset = ((t2 - t1) + (t3 - t4)) / 2        (sender clock minus receiver clock)
    delay  = (t4 - t1) - (t3 - t2)              (round trip)

with t1, t4 on the receiver's clock (ping sent, reply received) and t2, t3 on the sender's
(ping received, reply sent). An offset is off by half the difference of the two legs' delays,
so, as NTP's clock filter does, only the pings with the shortest round trips of a window are
trusted: after every reply the estimate is a least-squares line (offset and drift) through the
best half of the last ``window_s`` of pings, the drift clipped to ``MAX_DRIFT_PPM``. Until the
first reply, the packets bound the offset from below (a packet cannot arrive before it was
sent): the largest ``capture - arrival`` seen so far is used. (The simulator's jitter is
Gaussian, so there the two legs' sum and difference are independent and the filter gains
nothing; on real networks, where queueing delays are one-sided, it does.)

Every estimate is made from what had arrived by then (causal), so the same code serves a live
receiver and a replayed or simulated one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ColocError

FloatArray = np.ndarray
MAX_DRIFT_PPM = 500.0  #: a drift estimate beyond this is taken as noise and clipped


@dataclass(frozen=True)
class PingLog:
    """The ping exchanges of one receiver with one sender [s]: ``t1_s`` (sent) and ``t4_s``
    (reply received) on the receiver's clock, ``t2_s`` (received), ``t3_s`` (replied) on the
    sender's."""

    t1_s: FloatArray
    t2_s: FloatArray
    t3_s: FloatArray
    t4_s: FloatArray

    def __post_init__(self) -> None:
        arrays = [np.asarray(getattr(self, k), dtype=float) for k in
                  ("t1_s", "t2_s", "t3_s", "t4_s")]
        if len({a.shape for a in arrays}) != 1 or arrays[0].ndim != 1:
            raise ColocError("a ping log needs four arrays of one length")
        if not all(np.all(np.isfinite(a)) for a in arrays):
            raise ColocError("a ping log's stamps must be finite")
        if np.any(arrays[3] < arrays[0]) or np.any(arrays[2] < arrays[1]):
            raise ColocError("a ping's reply cannot arrive before it was sent (t4 < t1 or "
                             "t3 < t2)")
        order = np.argsort(arrays[3], kind="stable")
        for k, a in zip(("t1_s", "t2_s", "t3_s", "t4_s"), arrays, strict=True):
            object.__setattr__(self, k, a[order])

    def __len__(self) -> int:
        return len(self.t1_s)

    def __getitem__(self, index: slice) -> PingLog:
        return PingLog(self.t1_s[index], self.t2_s[index], self.t3_s[index], self.t4_s[index])

    @property
    def offset_s(self) -> FloatArray:
        return ((self.t2_s - self.t1_s) + (self.t3_s - self.t4_s)) / 2.0

    @property
    def round_trip_s(self) -> FloatArray:
        return (self.t4_s - self.t1_s) - (self.t3_s - self.t2_s)


@dataclass(frozen=True)
class ClockMap:
    """A receiver's running estimate of a sender's clock: from ``since_s[k]`` (receiver
    clock) on, ``sender = receiver + offset_s[k] + drift[k] * (receiver - since_s[k])``
    (``since_s`` -inf: valid always, the drift counted from 0). Before the first estimate,
    nothing is known (NaN)."""

    since_s: FloatArray
    offset_s: FloatArray
    drift: FloatArray  #: dimensionless (1e-6 = 1 ppm)

    def to_sender(self, local_s: FloatArray) -> FloatArray:
        """Receiver-clock times on the sender's clock, as estimated at those times."""
        local_s = np.asarray(local_s, dtype=float)
        k = np.searchsorted(self.since_s, local_s, side="right") - 1
        ok = k >= 0
        kk = np.maximum(k, 0)
        if not len(self.since_s):
            return np.full(local_s.shape, np.nan)
        ref = np.where(np.isfinite(self.since_s[kk]), self.since_s[kk], 0.0)
        out = local_s + self.offset_s[kk] + self.drift[kk] * (local_s - ref)
        return np.where(ok, out, np.nan)

    @classmethod
    def exact(cls, offset_s: float = 0.0, drift: float = 0.0) -> ClockMap:
        """A known clock relation (e.g. both on one clock), valid from any time on."""
        return cls(np.array([-np.inf]), np.array([offset_s]), np.array([drift]))


def fit_latest(pings: PingLog, window_s: float) -> tuple[float, float]:
    """Offset at the newest reply and drift, from the best half of the pings in the window
    before it."""
    t4 = pings.t4_s
    recent = np.flatnonzero(t4 >= t4[-1] - window_s)
    rtt = pings.round_trip_s[recent]
    best = recent[rtt <= np.median(rtt)]
    x = t4[best] - t4[-1]
    y = pings.offset_s[best]
    if len(best) < 4 or x.max() - x.min() < 0.25 * window_s:
        return float(np.median(y)), 0.0
    drift = np.polyfit(x, y, 1)[0]
    drift = float(np.clip(drift, -MAX_DRIFT_PPM * 1e-6, MAX_DRIFT_PPM * 1e-6))
    return float(np.mean(y - drift * x)), drift


def estimate_clock(pings: PingLog, capture_s: FloatArray | None = None,
                   arrival_s: FloatArray | None = None, window_s: float = 240.0) -> ClockMap:
    """The receiver's estimate of the sender's clock over time, from its pings and (until the
    first reply) the packets it received (sender-clock ``capture_s``, receiver-clock
    ``arrival_s``)."""
    if not window_s > 0:
        raise ColocError(f"window_s must be > 0, got {window_s}")
    since, offset, drift = [], [], []
    if capture_s is not None and arrival_s is not None and len(arrival_s):
        order = np.argsort(arrival_s, kind="stable")
        bound = np.maximum.accumulate(np.asarray(capture_s)[order] - arrival_s[order])
        first_reply = pings.t4_s[0] if len(pings) else np.inf
        early = np.asarray(arrival_s)[order] < first_reply
        since += list(np.asarray(arrival_s)[order][early])
        offset += list(bound[early])
        drift += [0.0] * int(early.sum())
    for k in range(len(pings)):
        off, dr = fit_latest(pings[: k + 1], window_s)
        since.append(pings.t4_s[k])
        offset.append(off)
        drift.append(dr)
    return ClockMap(np.asarray(since, dtype=float), np.asarray(offset, dtype=float),
                    np.asarray(drift, dtype=float))
