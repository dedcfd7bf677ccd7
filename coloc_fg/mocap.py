"""Motion capture as a reference: one rigid body's samples as a client receives them.

Both the simulator (:mod:`coloc_fg.sim.mocap`) and the readers of recorded or live data
(:mod:`coloc_fg.io.qtm_rt`, recordings in experiments) produce a :class:`MocapStream`, the first
kind of :class:`~coloc_fg.reference.ReferenceStream`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import geometry as geo
from .reference import ReferenceStream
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
class MocapStream(ReferenceStream):
    """Samples of one rigid body as received by a client.

    ``world_T_body`` is NaN where the body was not seen (``valid`` False).
    """

    body: str
    capture_stamps: FloatArray  #: on the mocap clock [s]
    arrival_stamps: FloatArray  #: on the headset clock [s], non-decreasing
    world_T_body: FloatArray
    valid: np.ndarray  #: the body was seen
    placeholder: np.ndarray  #: the server's placeholder value, not a measurement
    outlier: np.ndarray  #: truth: a marker swap (for tests and diagnostics)

    kind = "mocap"

    @property
    def measured(self) -> np.ndarray:
        """Samples that carry a measurement: valid and not the placeholder."""
        return self.valid & ~self.placeholder

    @classmethod
    def of_trajectory(cls, world_T_body: Trajectory, arrival_stamps: FloatArray
                      ) -> MocapStream:
        """A stream of every sample of a recorded ``world_T_body`` trajectory, arriving at
        ``arrival_stamps`` (headset clock)."""
        n = len(world_T_body)
        return cls(world_T_body.child, world_T_body.stamps, np.asarray(arrival_stamps),
                   world_T_body.poses, np.ones(n, bool), np.zeros(n, bool), np.zeros(n, bool))
