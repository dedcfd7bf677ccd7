"""Markers as a reference: the poses of a camera that sees printed markers, one per image.

The second kind of :class:`~coloc_fg.reference.ReferenceStream`. Its *body* is the camera on
the headset (``headset_camera`` setup): each image whose markers give a pose
(:func:`~coloc_fg.aruco.pose.camera_pose`) is a measurement of ``world_T_camera``, and the
calibrated offset is ``camera_T_eye`` (the inverse of the camera's offset from the eye,
``eye_T_camera``), so everything that consumes mocap consumes it unchanged. With fixed
cameras in the room (``room_cameras``) the body is the cube of markers on the headset, its
pose fused from the cameras' (:mod:`coloc_fg.aruco.fusion`), the offset ``cube_T_eye``.

A headset camera's stream keeps what the detector found in each image, so that its poses can
be solved again on another layout (:func:`relocated`: the markers as mapped,
:mod:`coloc_fg.aruco.mapping`); :func:`marker_stream` solves them, image after image, for
the simulator and for a recording's frames alike.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..corners import Corners
from ..geometry import FloatArray
from ..reference import ReferenceSamples, ReferenceStream
from .camera import Camera
from .detect import DetectionLog
from .markers import MarkerLayout
from .pose import PoseLimits, PoseTracker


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
    #: the corners each pose rests on (the room cameras' with the camera that saw each
    #: corner; None: not kept)
    corners: Corners | None = None
    #: what the detector found in each image (the headset camera's; None: not kept), from
    #: which :func:`relocated` solves the poses again on another layout
    detections: DetectionLog | None = None

    kind = "aruco"

    def __post_init__(self) -> None:
        for name in ("corners", "detections"):
            rows = getattr(self, name)
            if rows is not None and len(rows) != len(self.capture_stamps):
                raise ValueError(f"MarkerStream.{name}: {len(rows)} rows for "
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


def stream_of_poses(body: str, capture_stamps: FloatArray, arrival_stamps: FloatArray,
                    poses: list[tuple[FloatArray | None, int, bool, float, float]],
                    corners: Corners, detections: DetectionLog | None = None) -> MarkerStream:
    """A stream from each image's ``(world_T_body or None, markers, ambiguous,
    reprojection_px, position_sigma_m)``, in order."""
    n = len(poses)
    world_T_body = np.full((n, 4, 4), np.nan)
    markers = np.zeros(n, int)
    ambiguous = np.zeros(n, bool)
    rms = np.full(n, np.nan)
    sigma = np.full(n, np.inf)
    for k, (pose, used, flip, px, sigma_m) in enumerate(poses):
        if pose is not None:
            world_T_body[k] = pose
        markers[k], ambiguous[k], rms[k], sigma[k] = used, flip, px, sigma_m
    return MarkerStream(body, np.asarray(capture_stamps, float),
                        np.asarray(arrival_stamps, float), world_T_body, markers, ambiguous,
                        rms, sigma, corners, detections)


def marker_stream(body: str, capture_stamps: FloatArray, arrival_stamps: FloatArray,
                  detections: DetectionLog, layout: MarkerLayout, camera: Camera,
                  limits: PoseLimits | None = None) -> MarkerStream:
    """The camera's poses on ``layout`` from what it detected in each image (captured at
    ``capture_stamps``, on its clock), image after image (:class:`PoseTracker`)."""
    tracker = PoseTracker(layout, camera, limits)
    poses, views = [], []
    for k in range(len(detections)):
        pose = tracker.update(float(capture_stamps[k]), detections.image(k))
        poses.append((pose.world_T_camera, pose.markers, pose.ambiguous, pose.reprojection_px,
                      pose.position_sigma_m))
        views.append(pose.corners(camera))
    return stream_of_poses(body, capture_stamps, arrival_stamps, poses,
                           Corners.from_images(views, camera.focal_px), detections)


def relocated(stream: MarkerStream, layout: MarkerLayout, camera: Camera,
              limits: PoseLimits | None = None) -> MarkerStream:
    """``stream`` with its poses solved again on ``layout`` (a mapped one) from its
    detections."""
    if stream.detections is None:
        raise ValueError(f"the marker stream of {stream.body!r} keeps no detections to solve "
                         "its poses again from (the room cameras' streams do not)")
    return marker_stream(stream.body, stream.capture_stamps, stream.arrival_stamps,
                         stream.detections, layout, camera, limits)
