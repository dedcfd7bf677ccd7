"""Extrinsic calibration: the fixed offset ``body_T_eye`` between the reference's body on the
headset (the mocap rigid body) and the headset's eye centre, the clock offset between the
reference and the headset, and the room alignment.

The data are pairs, at the same instant, of the body's world pose ``A_i = world_T_body`` and
the headset's own eye pose ``B_i = track_T_eye``. They satisfy

    world_T_body(t) @ body_T_eye = world_T_track @ track_T_eye(t)        (AX = ZB)

with two unknowns: ``X = body_T_eye`` and ``Z = world_T_track``. The methods
(:class:`CalibrationMethod`):

- ``paper``, ``shah``, ``li``, ``tsai``, ``park``, ``horaud``, ``andreff``, ``daniilidis``:
  from pose pairs at one clock offset, ``Z`` constant (:mod:`.hand_eye`); the clock offset is
  estimated first by cross-correlating the two motions (:mod:`.pairing`), unless given;
- ``graph``: the factor graph (:mod:`.graph`): ``X`` with a drifting chain for ``Z``, robust
  losses, relocalisations as new segments, the clock offset refined jointly, N users in one
  graph if wanted.
- ``graph_corners``: markers seen by a headset camera, the graph on the corners themselves
  (``eye_T_camera``, the alignment and the hand-placed markers; the clock searched on the
  corners, from the ``graph``'s):
  :mod:`coloc_fg.aruco.corner_calibration` (it takes detections, not poses, so
  :func:`calibrate` refuses it).

Modules: :mod:`.result` (names and results), :mod:`.pairing`, :mod:`.hand_eye`,
:mod:`.graph`, :mod:`.inputs` (a calibration judges its inputs: pairs, tracking, rotation,
residual), :mod:`.calibrate` (by method name), :mod:`.files` (YAML).
"""

from .calibrate import calibrate, calibrate_users, reestimate_clock
from .files import load_calibration, save_calibration
from .hand_eye import calibrate_pairs
from .inputs import CalibrationWarning
from .pairing import estimate_clock_offset, pair_poses
from .result import CalibrationMethod, CalibrationResult, offset_error

__all__ = ["CalibrationMethod", "CalibrationResult", "CalibrationWarning", "calibrate",
           "calibrate_pairs", "calibrate_users", "estimate_clock_offset", "load_calibration",
           "offset_error", "pair_poses", "reestimate_clock", "save_calibration"]
