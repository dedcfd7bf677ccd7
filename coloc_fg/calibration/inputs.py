"""A calibration judges its own inputs, and refuses (:class:`CalibrationError`) or warns
(:class:`CalibrationWarning`) with numbers:

- **enough pairs**: at least :data:`MIN_PAIRS` reference samples paired with the headset;
- **the headset tracked**: its tracked flags, or, without them, the fraction of frames whose
  position is not frozen at the previous one's (a headset that has lost tracking holds its
  last position: real recordings repeat none); refused below 50 %, a warning below 90 %;
- **rotation excitation**: ``body_T_eye`` is observable only if the head turns about more than
  one axis; the spread of the headset's rotations about their second principal axis is
  refused below 0.3 degrees, a warning below 1 degree (walking the paper's paths gives 2-3,
  the calibration walk 18);
- **the residual** of the solved model against the reference: refused above 5 cm RMS, a
  warning above 2 cm (the mocap and headset noise are about a millimetre; a pair method's
  constant room alignment adds the drift, some millimetres a minute: 2-8 mm on the recordings
  here; another recording's reference along the same path misses by 6 cm).
"""

from __future__ import annotations

import warnings

import numpy as np

from .. import geometry as geo
from ..errors import CalibrationError
from ..trajectory import Trajectory

MIN_PAIRS = 100
MIN_TRACKED, WARN_TRACKED = 0.5, 0.9
MIN_SPREAD_DEG, WARN_SPREAD_DEG = 0.3, 1.0
WARN_RESIDUAL_M, MAX_RESIDUAL_M = 0.02, 0.05


class CalibrationWarning(UserWarning):
    """A calibration ran, but on inputs that make its result doubtful."""


def tracked_fraction(track_T_eye: Trajectory, tracked: np.ndarray | None = None) -> float:
    """The fraction of headset frames that were tracked (flags, else not frozen)."""
    if tracked is not None:
        return float(np.mean(tracked)) if len(tracked) else 0.0
    if len(track_T_eye) < 2:
        return 1.0
    frozen = np.all(np.diff(track_T_eye.positions, axis=0) == 0, axis=1)
    return 1.0 - float(np.mean(frozen))


def rotation_spread_deg(rotations: np.ndarray) -> float:
    """The spread [deg] (standard deviation) of rotations about their second principal axis:
    small when the head turns about one axis only."""
    if len(rotations) < 3:
        return 0.0
    rel = np.swapaxes(rotations[:1], 1, 2) @ rotations
    vectors = geo.log(geo.make_pose(rel, np.zeros((len(rel), 3))))[:, :3]
    eig = np.sort(np.linalg.eigvalsh(np.cov(vectors.T)))[::-1]
    return float(np.degrees(np.sqrt(max(eig[1], 0.0))))


def check_inputs(track_T_eye: Trajectory, world_T_body: Trajectory,
                 tracked: np.ndarray | None = None) -> None:
    """Before a calibration: enough reference samples, a headset that was tracked, and head
    rotation about more than one axis."""
    if len(world_T_body) < MIN_PAIRS:
        raise CalibrationError(f"{world_T_body.name} has {len(world_T_body)} measured samples; "
                               f"a calibration needs at least {MIN_PAIRS}")
    if len(track_T_eye) < MIN_PAIRS:
        raise CalibrationError(f"{track_T_eye.name} has {len(track_T_eye)} frames; a "
                               f"calibration needs at least {MIN_PAIRS}")
    fraction = tracked_fraction(track_T_eye, tracked)
    how = "tracked" if tracked is not None else "not frozen (tracked)"
    message = (f"{track_T_eye.name}: {100 * fraction:.1f} % of the headset's frames are {how}"
               f"; a calibration needs {100 * MIN_TRACKED:.0f} %")
    if fraction < MIN_TRACKED:
        raise CalibrationError(message)
    if fraction < WARN_TRACKED:
        warnings.warn(message.replace("needs", "is doubtful below").replace(
            f"{100 * MIN_TRACKED:.0f} %", f"{100 * WARN_TRACKED:.0f} %"), CalibrationWarning,
            stacklevel=3)
    step = max(1, len(track_T_eye) // 5000)
    spread = rotation_spread_deg(track_T_eye.rotations[::step])
    message = (f"the head turns about one axis only (a spread of {spread:.2f} degrees about "
               f"the second axis; body_T_eye needs {MIN_SPREAD_DEG} degrees)")
    if spread < MIN_SPREAD_DEG:
        raise CalibrationError(message)
    if spread < WARN_SPREAD_DEG:
        warnings.warn(message.replace("needs", f"is doubtful below {WARN_SPREAD_DEG} degrees, "
                                      "needs"), CalibrationWarning, stacklevel=3)


def check_pairs(pairs: int, references: int, name: str) -> None:
    """After pairing: enough pairs."""
    if pairs < MIN_PAIRS:
        raise CalibrationError(f"only {pairs} of {references} samples of {name} pair with the "
                               f"headset's frames; a calibration needs at least {MIN_PAIRS}")


def check_residual(residual_rmse_m: float, method: str) -> None:
    """After solving: a residual the noise and drift can explain."""
    message = (f"{method}: the calibrated model misses the reference by "
               f"{1000 * residual_rmse_m:.1f} mm RMS")
    if not residual_rmse_m <= MAX_RESIDUAL_M:
        raise CalibrationError(f"{message}; more than {1000 * MAX_RESIDUAL_M:.0f} mm: the "
                               "recordings do not fit one rigid offset (wrong files, stream, "
                               "axes or clock? a drift the graph method would follow?)")
    if residual_rmse_m > WARN_RESIDUAL_M:
        warnings.warn(f"{message} (more than {1000 * WARN_RESIDUAL_M:.0f} mm): doubtful",
                      CalibrationWarning, stacklevel=3)
