"""Markers as a reference: the poses of a camera that sees printed markers, one per image.

The second kind of :class:`~coloc_fg.reference.ReferenceStream`. Its *body* is the camera on
the headset (``headset_camera`` setup): each image whose markers give a pose
(:func:`~coloc_fg.aruco.pose.camera_pose`) is a measurement of ``world_T_camera``, and the
calibrated offset is ``camera_T_eye`` (the inverse of the camera's offset from the eye,
``eye_T_camera``), so everything that consumes mocap consumes it unchanged. With fixed
cameras in the room (``room_cameras``) the body is the cube of markers on the headset, its
pose fused from the cameras' (:mod:`coloc_fg.aruco.fusion`), the offset ``cube_T_eye``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..corners import Corners
from ..geometry import FloatArray
from ..reference import ReferenceSamples, ReferenceStream


@dataclass(frozen=True)
class MarkerStream(ReferenceStream):
    """The body's poses as a client receives them; NaN where an image gave none."""

    body: str
    capture_stamps: FloatArray  #: exposure mid-points, on the camera's clock [s]
    arrival_stamps: FloatArray  #: on the headset clock [s], non-decreasing
    world_T_body: FloatArray  #: ``world_T_camera`` (``room_cameras``: the cube's)
    markers: np.ndarray  #: (N,) markers the pose of each image (set) rests on
    ambiguous: np.ndarray  #: (N,) one marker whose planar flip could not be resolved
    reprojection_px: FloatArray  #: (N,) RMS corner reprojection error of the pose
    #: (N,) the largest sigma of the pose's position from the PnP Jacobian [m] (inf: none)
    position_sigma_m: FloatArray
    #: the corners each pose rests on (the headset camera's; None: not kept, as for the
    #: room cameras, whose poses are fused from several cameras')
    corners: Corners | None = None

    kind = "aruco"

    def __post_init__(self) -> None:
        if self.corners is not None and len(self.corners) != len(self.capture_stamps):
            raise ValueError(f"MarkerStream.corners: {len(self.corners)} rows for "
                             f"{len(self.capture_stamps)} observations")

    @property
    def measured(self) -> np.ndarray:
        """Images whose markers gave a pose."""
        return np.isfinite(self.world_T_body[:, 0, 0])

    def samples(self, body_T_eye: FloatArray) -> ReferenceSamples:
        s = super().samples(body_T_eye)
        if self.corners is None:
            return s
        return dataclasses.replace(s, corners=self.corners.take(self.measured))
