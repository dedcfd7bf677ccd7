"""When an external sensor (mocap, a camera) captures, and when its samples reach the client.

Both draw from the generator they are given, in the order the simulators call them: the
phase of the capture grid first, the latencies last.
"""

from __future__ import annotations

import numpy as np

from ..geometry import FloatArray


def capture_times(t0: float, t1: float, rate_hz: float, rng: np.random.Generator
                  ) -> FloatArray:
    """Captures at ``rate_hz`` within [t0, t1], with a random phase against the headset's
    frames [s, headset clock]."""
    phase = rng.uniform(0, 1.0 / rate_hz)
    return t0 + phase + np.arange(int(np.floor((t1 - t0 - phase) * rate_hz)) + 1) / rate_hz


def arrival_times(capture: FloatArray, latency_ms: float, jitter_ms: float,
                  rng: np.random.Generator) -> FloatArray:
    """Arrivals ``latency_ms`` (with Gaussian jitter) after each capture, in order (TCP)."""
    latency = rng.normal(latency_ms, jitter_ms, len(capture)) / 1000.0
    return np.maximum.accumulate(capture + np.maximum(latency, 0.0))
