"""The mocap stream as a client receives it: samples with capture and arrival stamps.

Both the simulator and the readers of recorded data produce a :class:`MocapStream`; the
session and the strategies consume it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import geometry as geo
from .trajectory import Trajectory

FloatArray = geo.FloatArray

#: The value the paper's server sends before mocap streams, in Unity coordinates [m].
PLACEHOLDER_POSITION_UNITY = (0.12345, 0.54321, 0.12345)
#: The same, as an internal pose (identity rotation).
PLACEHOLDER_POSE = geo.unity_to_internal(geo.make_pose(np.eye(3), PLACEHOLDER_POSITION_UNITY))


def is_placeholder(poses: FloatArray, atol: float = 1e-6) -> np.ndarray:
    """Whether each internal pose (N, 4, 4) is the server's placeholder value."""
    return np.all(np.abs(np.asarray(poses) - PLACEHOLDER_POSE) <= atol, axis=(-1, -2))


@dataclass(frozen=True)
class MocapStream:
    """Samples of one rigid body as received by a client.

    ``poses`` are ``world_T_body``; NaN where the body was not seen (``valid`` False).
    """

    body: str
    capture_stamps: FloatArray  #: on the mocap clock [s]
    arrival_stamps: FloatArray  #: on the headset clock [s], non-decreasing
    poses: FloatArray
    valid: np.ndarray  #: the body was seen
    placeholder: np.ndarray  #: the server's placeholder value, not a measurement
    outlier: np.ndarray  #: truth: a marker swap (for tests and diagnostics)

    def __len__(self) -> int:
        return len(self.capture_stamps)

    @property
    def measured(self) -> np.ndarray:
        """Samples that carry a measurement: valid and not the placeholder."""
        return self.valid & ~self.placeholder

    def trajectory(self, stamp: str = "capture") -> Trajectory:
        """The measured samples as ``world_T_body``, stamped by ``capture`` or ``arrival``."""
        m = self.measured
        stamps = self.capture_stamps if stamp == "capture" else self.arrival_stamps
        if stamp not in ("capture", "arrival"):
            raise ValueError(f"stamp must be 'capture' or 'arrival', got {stamp!r}")
        return Trajectory(stamps[m], self.poses[m], "world", self.body)

    def arrived_by(self, t: float) -> int:
        """How many samples have arrived by headset time ``t`` [s] (a prefix)."""
        return int(np.searchsorted(self.arrival_stamps, t, side="right"))


