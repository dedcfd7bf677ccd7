"""The external reference as a client receives it: the seam between reference kinds (mocap
today; markers seen by cameras next) and everything that consumes them.

A :class:`ReferenceStream` is the stream of one head-mounted *body* (the mocap rigid body, or a
camera on the headset): observations with a capture stamp (the reference's clock) and an
arrival stamp (the headset's clock, non-decreasing), a mask of those that carry a measurement,
and the body's world pose each measurement implies. It knows its measurement model: the eye
pose a body pose implies, given the calibrated ``body_T_eye`` (:meth:`ReferenceStream.eye_poses`).

The session, the strategies, the backends, the calibration and the metrics consume references
only through this interface (and :class:`ReferenceSamples`, a batch of measurements as
received), so a new kind of reference is a new subclass and nothing else.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .corners import Corners
from .geometry import FloatArray
from .trajectory import Trajectory


@dataclass(frozen=True)
class ReferenceSamples:
    """Measurements as received, in arrival order: capture stamp (reference clock), arrival
    stamp (headset clock), the body's world pose and the eye pose it implies; for a marker
    reference, the corners each pose rests on (:mod:`coloc_fg.corners`; None for others)."""

    capture_stamps: FloatArray
    arrival_stamps: FloatArray
    world_T_body: FloatArray
    world_T_eye: FloatArray
    corners: Corners | None = None

    def __len__(self) -> int:
        return len(self.arrival_stamps)

    def __getitem__(self, index: slice) -> ReferenceSamples:
        return ReferenceSamples(self.capture_stamps[index], self.arrival_stamps[index],
                                self.world_T_body[index], self.world_T_eye[index],
                                None if self.corners is None else self.corners.take(index))

    @classmethod
    def empty(cls) -> ReferenceSamples:
        return cls(np.zeros(0), np.zeros(0), np.zeros((0, 4, 4)), np.zeros((0, 4, 4)))


class ReferenceStream(ABC):
    """The observations of one body as a client receives them (see the module docstring).

    A subclass provides the four attributes below (as fields or properties) and
    :attr:`measured`; the rest follows from them.
    """

    kind: ClassVar[str] = "reference"  #: what delivers it (``mocap``, ...)
    body: str  #: the body's name (a frame name: the child of ``world_T_body``)
    capture_stamps: FloatArray  #: (N,) [s] on the reference's clock
    arrival_stamps: FloatArray  #: (N,) [s] on the headset's clock, non-decreasing
    world_T_body: FloatArray  #: (N, 4, 4) the body pose each observation implies

    @property
    @abstractmethod
    def measured(self) -> np.ndarray:
        """(N,) bool: the observation carries a measurement of the body."""

    def __len__(self) -> int:
        return len(self.capture_stamps)

    def eye_poses(self, world_T_body: FloatArray, body_T_eye: FloatArray) -> FloatArray:
        """The measurement model: the eye poses that body poses imply."""
        return world_T_body @ body_T_eye

    def samples(self, body_T_eye: FloatArray) -> ReferenceSamples:
        """Every measurement, in arrival order, with the eye pose it implies."""
        m = self.measured
        body = self.world_T_body[m]
        return ReferenceSamples(self.capture_stamps[m], self.arrival_stamps[m], body,
                                self.eye_poses(body, body_T_eye))

    def trajectory(self, stamp: str = "capture") -> Trajectory:
        """The measurements as ``world_T_body``, stamped by ``capture`` or ``arrival``."""
        if stamp not in ("capture", "arrival"):
            raise ValueError(f"stamp must be 'capture' or 'arrival', got {stamp!r}")
        m = self.measured
        stamps = self.capture_stamps if stamp == "capture" else self.arrival_stamps
        return Trajectory(stamps[m], self.world_T_body[m], "world", self.body)

    def with_arrival_stamps(self, arrival_stamps: FloatArray) -> ReferenceStream:
        """The same observations arriving at other instants (a recording's arrival stamps
        moved onto the headset's clock). A dataclass stream gets this as it is; override it
        otherwise."""
        return dataclasses.replace(self, arrival_stamps=np.asarray(arrival_stamps, float))

    def arrived_by(self, t: float) -> int:
        """How many observations have arrived by headset time ``t`` [s] (a prefix)."""
        return int(np.searchsorted(self.arrival_stamps, t, side="right"))
