"""Self-calibration for an online backend: ``body_T_eye`` and the clock offset re-estimated
every ``every_s`` by the batch graph over up to ``window_s`` of recent history (an alternating
scheme: the filter tracks the drift with the current values in between). The clock's drift
is the slope of a line through the offsets of the re-calibrations of the last
``DRIFT_SPAN_S`` (once they span at least half of it), so a clock that drifts during a
session is followed between re-calibrations too."""

from __future__ import annotations

from collections import deque

import numpy as np

from ..calibration.graph import calibrate_graph
from ..clock import ClockModel
from ..drift import DriftModel
from ..errors import ColocError
from ..geometry import FloatArray
from ..trajectory import Trajectory

DRIFT_SPAN_S = 300.0  #: the re-calibrations' offsets over this long give the clock's drift [s]


class SelfCalibration:
    """Collects recent frames and observations; :meth:`add_observation` returns a new
    ``(body_T_eye, clock_offset_s)`` when a re-calibration has run (else None). The update
    that runs one costs a batch solve (about a second for 60 s of history)."""

    def __init__(self, window_s: float, every_s: float, drift: DriftModel):
        self.window_s = window_s
        self.every_s = every_s
        self.drift = drift
        self.calibrations = 0
        self.failures: list[str] = []  #: why a re-calibration could not be done
        self._frames: deque[tuple[float, FloatArray]] = deque()
        self._samples: deque[tuple[float, FloatArray]] = deque()
        self._next: float | None = None
        self._offsets: deque[tuple[float, float]] = deque()  #: (epoch, offset) found

    def add_frame(self, t: float, track_T_eye: FloatArray) -> None:
        self._frames.append((t, np.array(track_T_eye, dtype=float)))
        while self._frames[0][0] < t - self.window_s - 1.0:
            self._frames.popleft()

    def add_observation(self, capture_t: float, world_T_body: FloatArray
                        ) -> tuple[FloatArray, ClockModel] | None:
        self._samples.append((capture_t, np.array(world_T_body, dtype=float)))
        while self._samples[0][0] < capture_t - self.window_s:
            self._samples.popleft()
        if self._next is None:
            self._next = capture_t + self.every_s
        if capture_t < self._next or len(self._frames) < 2:
            return None
        self._next = capture_t + self.every_s
        try:
            headset = Trajectory(np.array([f[0] for f in self._frames]),
                                 np.array([f[1] for f in self._frames]), "track", "eye")
            reference = Trajectory(np.array([s[0] for s in self._samples]),
                                   np.array([s[1] for s in self._samples]), "world", "body")
            res = calibrate_graph(headset, reference, drift=self.drift)
        except (ColocError, RuntimeError, ValueError) as err:  # too short, ill-posed: later
            self.failures.append(f"t = {capture_t:.3f} s: {err}")
            return None
        self.calibrations += 1
        return res.body_T_eye, self._clock(res.clock)

    def _clock(self, found: ClockModel) -> ClockModel:
        """The newest offset, with the drift of the line through the recent ones."""
        self._offsets.append((found.epoch_s, found.offset_s))
        while self._offsets[0][0] < found.epoch_s - DRIFT_SPAN_S:
            self._offsets.popleft()
        t, off = np.array(self._offsets).T
        if len(t) < 3 or t[-1] - t[0] < 0.5 * DRIFT_SPAN_S:
            return found
        slope = float(np.polyfit(t - t[-1], off, 1)[0])
        return ClockModel(found.offset_s, 1e6 * slope, found.epoch_s)
