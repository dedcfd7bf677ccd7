"""The clock offset between a reference (mocap, a robot) and a headset, as a line in time.

Two machines' clocks are never quite one: besides their offset, their oscillators run at
slightly different rates (tens of ppm for quartz), so the offset drifts: on the Quest Pro /
UR5e recordings it falls by about 20 ppm, 7 ms between two runs minutes apart. A
:class:`ClockModel` is

    tau(t) = offset_s + 1e-6 * drift_ppm * (t - epoch_s)      (reference clock minus headset)

with ``t`` on the headset clock; ``epoch_s`` is where ``offset_s`` is meant (a calibration
puts it in the middle of its recording, where the offset is best known and independent of
the rate). A plain number is a constant offset (:func:`as_clock`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class ClockModel:
    """Reference clock minus headset clock [s] as a function of the headset's time."""

    offset_s: float = 0.0  #: the offset at ``epoch_s``
    drift_ppm: float = 0.0  #: its rate of change, in 1e-6 s per s
    epoch_s: float = 0.0  #: headset time [s] at which ``offset_s`` holds

    def __post_init__(self) -> None:
        for key in ("offset_s", "drift_ppm", "epoch_s"):
            if not np.isfinite(getattr(self, key)):
                raise ValueError(f"ClockModel.{key} must be finite, got {getattr(self, key)}")

    @property
    def rate(self) -> float:
        """The drift as a fraction (s per s)."""
        return 1e-6 * self.drift_ppm

    def offset_at(self, t: ArrayLike) -> np.ndarray | float:
        """The offset at headset time(s) ``t`` [s]."""
        out = self.offset_s + self.rate * (np.asarray(t, dtype=float) - self.epoch_s)
        return float(out) if np.ndim(out) == 0 else out

    def to_headset(self, reference_t: ArrayLike) -> np.ndarray | float:
        """Reference stamps mapped onto the headset clock: the ``t`` with
        ``t + tau(t) = reference_t`` (exact for the line)."""
        if isinstance(reference_t, float | int):  # one stamp, every measurement: no numpy
            return (reference_t - self.offset_s + self.rate * self.epoch_s) / (1.0 + self.rate)
        r = np.asarray(reference_t, dtype=float)
        out = (r - self.offset_s + self.rate * self.epoch_s) / (1.0 + self.rate)
        return float(out) if np.ndim(out) == 0 else out

    def moved(self, d_offset_s: float = 0.0, d_drift_ppm: float = 0.0) -> ClockModel:
        """This clock with its offset and drift changed by the given amounts."""
        return ClockModel(self.offset_s + d_offset_s, self.drift_ppm + d_drift_ppm,
                          self.epoch_s)

    def at_epoch(self, epoch_s: float) -> ClockModel:
        """The same line, its offset given at another instant."""
        return ClockModel(float(self.offset_at(epoch_s)), self.drift_ppm, float(epoch_s))


def as_clock(clock: ClockModel | float) -> ClockModel:
    """A :class:`ClockModel` from one, or from a constant offset [s]."""
    return clock if isinstance(clock, ClockModel) else ClockModel(float(clock))
