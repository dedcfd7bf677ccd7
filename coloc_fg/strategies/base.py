"""The strategy interface: what a strategy sees at each headset frame and what it returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

from ..alignment import align_origin
from ..clock import ClockModel
from ..geometry import FloatArray
from ..params import build_dataclass
from ..reference import ReferenceSamples


@dataclass(frozen=True)
class Frame:
    """What a strategy may know at headset time ``t``."""

    index: int
    t: float  #: headset clock [s]
    track_T_eye: FloatArray  #: the headset's own eye (camera) pose (4, 4)
    tracked: bool
    new_samples: ReferenceSamples  #: measurements that arrived since the previous frame
    latest_world_T_eye: FloatArray | None  #: of the newest measurement arrived so far
    latest_world_T_body: FloatArray | None
    latest_capture_t: float | None
    latest_arrival_t: float | None


@dataclass(frozen=True)
class OriginUpdate:
    """A strategy's answer for one frame: the XR origin to apply."""

    world_T_track: FloatArray
    corrected: bool = False  #: a discrete re-alignment happened at this frame
    reason: str = ""


@dataclass(frozen=True)
class SessionContext:
    """Fixed facts of a session a strategy may use."""

    body_T_eye: FloatArray
    rate_hz: float
    #: reference clock minus headset clock (offset and drift)
    clock: ClockModel = field(default_factory=ClockModel)

    @property
    def clock_offset_s(self) -> float:
        """The clock offset at the clock's epoch [s]."""
        return self.clock.offset_s


class Strategy:
    """Base class. Subclasses set ``name`` and ``Params`` and implement :meth:`step` (and,
    where they need to, :meth:`start` and :meth:`reset`)."""

    name: ClassVar[str] = "strategy"

    @dataclass(frozen=True)
    class Params:
        level: bool = True  #: keep the floor level (position + yaw alignment)

    def __init__(self, params: Any = None):
        self.params = params if params is not None else self.Params()
        self.context: SessionContext | None = None

    @classmethod
    def build_params(cls, data: dict[str, Any] | None, path: str = "params") -> Any:
        """The strategy's ``Params`` from plain data, every value checked (errors name
        ``path``). Override to check nested parameters too (as ``smoothed`` does for its
        backend's), so that a config fails on load, not when a session starts."""
        return build_dataclass(cls.Params, data or {}, path)

    def reset(self, context: SessionContext) -> None:
        """Called once before the session's first frame."""
        self.context = context

    def align(self, frame: Frame) -> FloatArray:
        """The paper's alignment on the newest reference eye pose (level unless the
        strategy's params say ``level: false``)."""
        assert frame.latest_world_T_eye is not None
        return align_origin(frame.latest_world_T_eye, frame.track_T_eye,
                            level=getattr(self.params, "level", True))

    def start(self, frame: Frame) -> FloatArray:
        """The origin when tracking starts (or resumes after ERROR): align at once."""
        return self.align(frame)

    def step(self, frame: Frame, world_T_track: FloatArray) -> OriginUpdate:
        """The origin for this frame, given the one applied at the previous frame."""
        raise NotImplementedError
