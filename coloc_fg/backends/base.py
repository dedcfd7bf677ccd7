"""The estimator backend interface: four methods, and an optional status for diagnostics."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

from ..clock import ClockModel
from ..corners import CornerView
from ..drift import DriftModel
from ..geometry import FloatArray
from .adaptive import NoiseEstimate


@dataclass(frozen=True)
class BackendStatus:
    """What a backend says about itself (for tests and diagnostics; never needed to use it)."""

    last_t: float | None = None  #: headset time [s] of the newest measurement used
    jumps: tuple[float, ...] = ()  #: headset times [s] of the relocalisations it detected
    rejected: int = 0  #: measurements rejected as outliers
    body_T_eye: FloatArray | None = None  #: the calibration it uses now
    clock_offset_s: float | None = None
    calibrations: int = 0  #: online re-calibrations done (``self_calibrate``)
    calibration_failures: tuple[str, ...] = field(default=())  #: why one could not be done
    #: the noise it weighs measurements by now (:class:`~.adaptive.NoiseEstimate`: drift
    #: model, measurement sigmas, drift relative to the assumed), if it has one
    noise: NoiseEstimate | None = None
    #: the pixel sigma it weighs a marker's corners by now (``corner_noise: learned``: as
    #: learned), if it uses corners
    corner_sigma_px: float | None = None


class Backend(ABC):
    """An online estimator of one headset's drifting alignment ``world_T_track``.

    A backend is made as ``Backend(params, drift)`` (its ``Params`` dataclass, checked, and a
    :class:`~coloc_fg.drift.DriftModel`, or None for its params' ``drift``, if they have
    one, else the default) and then fed, in time order:
    """

    name: ClassVar[str] = "backend"

    @dataclass(frozen=True)
    class Params:
        pass

    def __init__(self, params: Any = None, drift: DriftModel | None = None):
        self.params = params if params is not None else self.Params()
        self.drift = drift or getattr(self.params, "drift", None) or DriftModel()

    @abstractmethod
    def reset(self, body_T_eye: FloatArray, clock: ClockModel | float = 0.0) -> None:
        """Before the first frame: the calibration (``body_T_eye``, and reference clock minus
        headset clock: a :class:`~coloc_fg.clock.ClockModel`, offset and drift, or a constant
        offset [s]; ``coloc_fg.clock.as_clock`` makes either a model)."""

    @abstractmethod
    def add_frame(self, t: float, track_T_eye: FloatArray) -> None:
        """Every headset frame: its time [s] and the headset's own eye pose."""

    @abstractmethod
    def add_observation(self, capture_t: float, world_T_body: FloatArray,
                        corners: CornerView | None = None) -> None:
        """Every reference measurement as it arrives: its capture time (reference clock) and
        the body pose it measured; and, to a backend whose :meth:`wants_corners` is true,
        the corners a marker measurement rests on (:mod:`coloc_fg.corners`), where it has
        them. A backend that never wants them may leave ``corners`` out of its signature."""

    def wants_corners(self) -> bool:
        """Does :meth:`add_observation` take a marker measurement's corners (default no)?"""
        return False

    @abstractmethod
    def estimate(self) -> FloatArray | None:
        """The current ``world_T_track`` (4, 4), level; None before any measurement."""

    def status(self) -> BackendStatus:
        """Diagnostics (override to report them)."""
        return BackendStatus()
