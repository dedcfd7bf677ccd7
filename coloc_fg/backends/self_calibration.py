"""Self-calibration for an online backend: ``body_T_eye`` and the clock offset re-estimated
every ``every_s`` by the batch graph over up to ``window_s`` of recent history (an alternating
scheme: the filter tracks the drift with the current values in between)."""

from __future__ import annotations

from collections import deque

import numpy as np

from ..calibration.graph import calibrate_graph
from ..drift import DriftModel
from ..errors import ColocError
from ..geometry import FloatArray
from ..trajectory import Trajectory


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

    def add_frame(self, t: float, track_T_eye: FloatArray) -> None:
        self._frames.append((t, np.array(track_T_eye, dtype=float)))
        while self._frames[0][0] < t - self.window_s - 1.0:
            self._frames.popleft()

    def add_observation(self, capture_t: float, world_T_body: FloatArray
                        ) -> tuple[FloatArray, float] | None:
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
        return res.body_T_eye, res.clock_offset_s
