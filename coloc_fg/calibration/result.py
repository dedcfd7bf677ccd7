"""What a calibration is called and what it finds."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from .. import geometry as geo
from ..clock import ClockModel

FloatArray = geo.FloatArray


class CalibrationMethod(enum.StrEnum):
    """The calibration methods (see :mod:`coloc_fg.calibration`)."""

    PAPER = "paper"
    SHAH = "shah"
    LI = "li"
    TSAI = "tsai"
    PARK = "park"
    HORAUD = "horaud"
    ANDREFF = "andreff"
    DANIILIDIS = "daniilidis"
    GRAPH = "graph"
    #: markers seen by a headset camera: the graph on the corners themselves, the markers
    #: mapped along (:mod:`coloc_fg.aruco.corner_calibration`)
    GRAPH_CORNERS = "graph_corners"

    @property
    def uses_pairs(self) -> bool:
        """Solved from pose pairs at one clock offset (all but the graphs, which take the
        trajectories and estimate their own clock offset)."""
        return self not in (CalibrationMethod.GRAPH, CalibrationMethod.GRAPH_CORNERS)

    @property
    def needs_corners(self) -> bool:
        """Solved from a headset camera's detected corners, not from poses."""
        return self is CalibrationMethod.GRAPH_CORNERS


@dataclass(frozen=True)
class CalibrationResult:
    """What a calibration found. Transforms (4, 4); offset [s] = reference clock - headset."""

    method: CalibrationMethod | str  #: a method, or what a calibration file names
    body_T_eye: FloatArray
    world_T_track: FloatArray
    clock_offset_s: float
    pairs: int
    residual_rmse_m: float  #: position RMS of ``A_i X - Z B_i`` over all pairs [m]
    clock_drift_ppm: float = 0.0  #: the offset's rate of change (the graph, long recordings)
    clock_epoch_s: float = 0.0  #: headset time [s] at which ``clock_offset_s`` holds
    #: (6, 6) covariance of ``body_T_eye`` (rx, ry, rz, tx, ty, tz; gtsam's tangent, the
    #: error ``Log(estimate^-1 truth)``), if the method gives one (the graph)
    body_T_eye_cov: FloatArray | None = None
    clock_offset_sigma_s: float | None = None  #: the offset's standard deviation [s]
    #: the noise the graph weighed its factors by (:meth:`.noise.NoiseFit.summary`), and
    #: whether it came from the data (``noise_source``: ``data`` or ``model``)
    noise: dict[str, float] | None = None
    noise_source: str | None = None
    #: the drift's standard deviation [ppm]; None where it was not estimated or the
    #: recording did not resolve it (too short, or too little motion)
    clock_drift_sigma_ppm: float | None = None

    @property
    def clock(self) -> ClockModel:
        """Reference clock minus headset clock as a line in the headset's time."""
        return ClockModel(self.clock_offset_s, self.clock_drift_ppm, self.clock_epoch_s)

    def errors(self, body_T_eye_true: FloatArray) -> tuple[float, float]:
        """Translation [m] and rotation [deg] error of ``body_T_eye`` against a truth."""
        return offset_error(self.body_T_eye, body_T_eye_true)


def offset_error(estimate: FloatArray, truth: FloatArray) -> tuple[float, float]:
    """Translation [m] and rotation [deg] of ``inv(truth) @ estimate``."""
    d = geo.inverse(truth) @ estimate
    return float(np.linalg.norm(d[:3, 3])), float(np.degrees(geo.rotation_angle(d)))
