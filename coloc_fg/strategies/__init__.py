"""Alignment strategies: how the XR origin is chosen, frame by frame.

A strategy sees, at each headset frame, only what a client would have at that instant
(:class:`Frame`): the headset's local camera pose and whether it is tracked, and the mocap
samples that have *arrived* by then (never a later one). It returns the XR origin
``world_T_origin`` to apply; the eye is displayed at ``world_T_origin @ origin_T_camera``.

Write one by subclassing :class:`Strategy` (a ``Params`` dataclass for its settings,
:meth:`Strategy.start` when tracking starts, :meth:`Strategy.step` every frame) and register
it, in a package of your own, under the entry-point group ``coloc_fg.strategies``::

    [project.entry-points."coloc_fg.strategies"]
    my_strategy = "my_package.module:MyStrategy"

Then ``strategies: [{name: my_strategy, params: {...}}]`` in an experiment config selects it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..alignment import align_origin
from ..registry import Registry

FloatArray = np.ndarray


@dataclass(frozen=True)
class MocapSamples:
    """Mocap samples as received: capture stamp (mocap clock), arrival stamp (headset clock),
    the body's world pose and the eye pose it implies (``world_T_body @ body_T_eye``)."""

    capture_stamps: FloatArray
    arrival_stamps: FloatArray
    world_T_body: FloatArray
    world_T_eye: FloatArray

    def __len__(self) -> int:
        return len(self.arrival_stamps)


@dataclass(frozen=True)
class Frame:
    """What a strategy may know at headset time ``t``."""

    index: int
    t: float  #: headset clock [s]
    origin_T_camera: FloatArray  #: the headset's own camera pose (4, 4)
    tracked: bool
    new_samples: MocapSamples  #: measured samples that arrived since the previous frame
    latest_world_T_eye: FloatArray | None  #: of the newest measured sample arrived so far
    latest_world_T_body: FloatArray | None
    latest_capture_t: float | None
    latest_arrival_t: float | None


@dataclass(frozen=True)
class StepResult:
    world_T_origin: FloatArray
    corrected: bool = False  #: a discrete re-alignment happened at this frame
    reason: str = ""


@dataclass(frozen=True)
class SessionContext:
    """Fixed facts of a session a strategy may use."""

    body_T_eye: FloatArray
    rate_hz: float
    clock_offset_s: float = 0.0


class Strategy:
    """Base class. Subclasses set ``name`` and ``Params`` and implement start and step."""

    name: ClassVar[str] = "strategy"

    @dataclass(frozen=True)
    class Params:
        level: bool = True  #: keep the floor level (position + yaw alignment)

    def __init__(self, params: Any = None):
        self.params = params if params is not None else self.Params()
        self.context: SessionContext | None = None

    def reset(self, context: SessionContext) -> None:
        """Called once before the session's first frame."""
        self.context = context

    def align(self, frame: Frame) -> FloatArray:
        """The paper's alignment on the newest mocap-derived eye pose (level unless the
        strategy's params say ``level: false``)."""
        assert frame.latest_world_T_eye is not None
        return align_origin(frame.latest_world_T_eye, frame.origin_T_camera,
                            level=getattr(self.params, "level", True))

    def start(self, frame: Frame) -> FloatArray:
        """The origin when tracking starts (or resumes after ERROR): align at once."""
        return self.align(frame)

    def step(self, frame: Frame, world_T_origin: FloatArray) -> StepResult:
        """The origin for this frame, given the one applied at the previous frame."""
        raise NotImplementedError


registry: Registry[type[Strategy]] = Registry("strategy", "coloc_fg.strategies")
registry.add_path("one_time", "coloc_fg.strategies.one_time:OneTime")
registry.add_path("continuous", "coloc_fg.strategies.continuous:Continuous")
registry.add_path("threshold", "coloc_fg.strategies.threshold:Threshold")
registry.add_path("smoothed", "coloc_fg.strategies.smoothed:Smoothed")


def make_strategy(name: str, params: dict[str, Any] | None = None, key: str = "params"
                  ) -> Strategy:
    """The strategy registered as ``name`` with its params validated (errors name ``key``)."""
    from ..config import build_dataclass

    cls = registry.get(name)
    return cls(build_dataclass(cls.Params, params or {}, key))
