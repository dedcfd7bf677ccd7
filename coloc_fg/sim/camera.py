"""Cameras and printed markers as the reference, as a client receives their poses: a camera
on the headset that sees markers in the room (the ``headset_camera`` setup, below), or fixed
cameras in the room that see a cube of markers on each headset (``room_cameras``,
:mod:`coloc_fg.sim.room_cameras`; the same camera model and modes).

The camera sits at a fixed, unknown offset from the eye, ``eye_T_camera`` (OpenCV's axes: x
right, y down, z forward; by default 6 cm ahead of the eye centre and 2 cm up, looking 10
degrees down). Images are captured at ``rate_hz`` (random phase against the headset's
frames), each exposed ``exposure_ms`` around its capture stamp (the camera's clock: the
headset's plus ``clock_offset_s``, drifting by ``clock_drift_ppm``), and each pose arrives
``latency_ms`` later (with jitter) on the headset clock.

Two modes give the markers each image shows:

- ``rendered``: the image itself (:class:`~coloc_fg.sim.render.MarkerRenderer`), detected by
  OpenCV's ``ArucoDetector``: misses, wrong corners and the planar flip happen as they do.
- ``fast``: a :class:`~coloc_fg.sim.detection_model.DetectionModel` of what that detector
  does (detection probability and corner noise from a marker's size in the image, its
  viewing angle and its motion blur), fitted to the rendered mode by
  ``experiments/fit_detection_model.py``.

Either way the pose comes from the corners by the same PnP
(:class:`~coloc_fg.aruco.pose.PoseTracker`), so the flips of single markers arise from the
corners in both.

The camera sees the room's markers where they were placed (``layout.placement_error_m``,
``placement_error_deg``, ``wall_error_m``: by hand, off the plan; the anchors exact), and
the poses are solved on the layout the pipeline knows (the plan, or the map of
:mod:`coloc_fg.aruco.mapping`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np
from scipy.spatial.transform import Rotation

from .. import geometry as geo
from ..aruco.camera import Camera
from ..aruco.detect import DetectionLog, Detections
from ..aruco.markers import MarkerLayout, placed, room_layout
from ..aruco.pose import PoseLimits
from ..aruco.stream import MarkerStream, marker_stream, stream_of_poses
from ..clock import ClockModel
from ..corners import Corners
from ..errors import ConfigError
from .capture import arrival_times, capture_times
from .detection_model import DetectionModel, image_motion
from .detector import MODES, Mode, SimDetector
from .room_cameras import CameraRig, MarkerCube, RoomCameras, RoomObserver

FloatArray = geo.FloatArray
Setup = Literal["headset_camera", "room_cameras"]
SETUPS: tuple[str, ...] = get_args(Setup)

#: OpenCV's camera axes in the eye's (x forward, y left, z up): x right, y down, z forward
EYE_R_OPENCV = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True)
class LayoutSpec:
    """The default room's markers (:func:`~coloc_fg.aruco.markers.room_layout`)."""

    dictionary: str = "DICT_4X4_100"
    size_m: float = 0.2
    side_m: float = 7.0  #: the square room's side
    spacing_m: float = 1.0  #: between markers along a wall
    heights_m: tuple[float, ...] = (1.2, 2.0)
    #: how far the markers but the anchors were placed from the layout's poses by hand:
    #: sigma of a shift in the wall's plane, per axis [m], and of a turn about the marker's
    #: normal [deg] (:func:`~coloc_fg.aruco.markers.placed`); drawn once per seed. The
    #: pipeline knows the layout as planned unless it maps them (``calibration.map_markers``)
    placement_error_m: float = 0.0
    placement_error_deg: float = 0.0
    wall_error_m: float = 0.0  #: sigma of their offset off the planned plane [m]

    def __post_init__(self) -> None:
        if not (0.0 <= self.placement_error_m <= 1.0 and 0.0 <= self.placement_error_deg
                <= 45.0 and 0.0 <= self.wall_error_m <= 1.0):
            raise ConfigError(f"LayoutSpec.placement_error_m and wall_error_m must be in "
                              f"[0, 1] m and placement_error_deg in [0, 45], got "
                              f"{self.placement_error_m}, {self.wall_error_m}, "
                              f"{self.placement_error_deg}")

    def build(self) -> MarkerLayout:
        """The layout as planned (what the pipeline knows)."""
        return room_layout(self.side_m, self.spacing_m, tuple(self.heights_m), self.size_m,
                           self.dictionary)

    def placed(self, rng: np.random.Generator) -> MarkerLayout:
        """The layout as the markers were placed (the truth; the planned one without an
        error)."""
        return placed(self.build(), self.placement_error_m, self.placement_error_deg, rng,
                      self.wall_error_m)


@dataclass(frozen=True)
class ArucoModel:
    """Parameters of the cameras and the markers [m, s, ms, deg, px].

    ``setup``: ``headset_camera`` (a camera on each headset, ``offset_*``; the room's markers,
    ``layout``) or ``room_cameras`` (fixed cameras, ``room``, that see a cube of markers on
    each headset, ``cube``; :mod:`coloc_fg.sim.room_cameras`). The camera model (``rate_hz``
    to ``clock_drift_ppm``) is either setup's cameras'.
    """

    setup: Setup = "headset_camera"
    mode: Mode = "fast"
    rate_hz: float = 30.0
    width: int = 1280
    height: int = 960
    focal_px: float = 800.0  #: 77 degrees across at 1280 px
    distortion: tuple[float, ...] = ()  #: OpenCV's k1, k2, p1, p2[, k3]; none by default
    exposure_ms: float = 4.0
    pixel_noise: float = 3.0  #: rendered: sigma of the grey levels
    latency_ms: float = 60.0  #: capture (mid-exposure) to arrival
    latency_jitter_ms: float = 5.0
    clock_offset_s: float = 0.0  #: camera clock minus headset clock (at headset time 0)
    clock_drift_ppm: float = 0.0
    offset_pos_m: tuple[float, float, float] = (0.06, 0.0, 0.02)  #: camera in the eye frame
    offset_pitch_deg: float = 10.0  #: looking down by this
    offset_pos_spread_m: float = 0.005  #: per-user sigma, per axis
    offset_rot_deg: float = 1.0  #: per-user sigma, per axis
    #: which poses are used (:mod:`coloc_fg.aruco.pose`)
    pose_limits: PoseLimits = field(default_factory=PoseLimits)
    layout: LayoutSpec = field(default_factory=LayoutSpec)
    detection: DetectionModel = field(default_factory=DetectionModel)
    room: RoomCameras = field(default_factory=RoomCameras)  #: room_cameras: where they are
    cube: MarkerCube = field(default_factory=MarkerCube)  #: room_cameras: on each headset

    def __post_init__(self) -> None:
        if self.setup not in SETUPS or self.mode not in MODES:
            raise ConfigError(f"ArucoModel: setup must be one of {', '.join(SETUPS)} and mode "
                              f"one of {', '.join(MODES)}, got {self.setup!r}, {self.mode!r}")
        if not 1.0 <= self.rate_hz <= 240.0:
            raise ConfigError(f"ArucoModel.rate_hz must be in [1, 240], got {self.rate_hz}")
        if not (64 <= self.width <= 8192 and 64 <= self.height <= 8192):
            raise ConfigError(f"ArucoModel.width, height must be in 64-8192 px, got "
                              f"{self.width}x{self.height}")
        for name, most in (("focal_px", 20_000.0), ("exposure_ms", 100.0),
                           ("pixel_noise", 100.0), ("latency_ms", 10_000.0),
                           ("latency_jitter_ms", 1000.0), ("offset_pos_spread_m", 0.5),
                           ("offset_rot_deg", 90.0)):
            v = getattr(self, name)
            if not 0 <= v <= most:
                raise ConfigError(f"ArucoModel.{name} must be in [0, {most:g}], got {v}")
        if not abs(self.clock_drift_ppm) <= 1000.0 or not abs(self.clock_offset_s) <= 3600:
            raise ConfigError("ArucoModel.clock_drift_ppm must be within 1000 ppm and "
                              "clock_offset_s within an hour")
        self.camera()  # the distortion is checked here

    def camera(self) -> Camera:
        try:
            return Camera.pinhole(self.width, self.height, self.focal_px, self.distortion)
        except ValueError as exc:
            raise ConfigError(f"ArucoModel: {exc}") from None

    @property
    def clock(self) -> ClockModel:
        """Camera clock minus headset clock over the headset's time (epoch 0)."""
        return ClockModel(self.clock_offset_s, self.clock_drift_ppm, 0.0)

    @property
    def body(self) -> str:
        """What the reference measures on a headset: its ``camera`` or its ``cube``."""
        return "camera" if self.setup == "headset_camera" else "cube"

    def draw_offset(self, rng: np.random.Generator) -> FloatArray:
        """A user's ``camera_T_eye`` (4, 4): the inverse of the camera's ``eye_T_camera``
        (``room_cameras``: the cube's ``cube_T_eye``)."""
        if self.setup == "room_cameras":
            return self.cube.draw_offset(rng, self.offset_pos_spread_m, self.offset_rot_deg)
        tilt = Rotation.from_euler("y", self.offset_pitch_deg, degrees=True).as_matrix()
        spread = Rotation.from_rotvec(rng.normal(0, np.radians(self.offset_rot_deg), 3))
        pos = np.asarray(self.offset_pos_m) + rng.normal(0, self.offset_pos_spread_m, 3)
        eye_T_camera = geo.make_pose(spread.as_matrix() @ tilt @ EYE_R_OPENCV, pos)
        return geo.inverse(eye_T_camera)


class _HeadsetObserver:
    """The headset camera on the room's markers (as placed), image after image."""

    def __init__(self, model: ArucoModel, camera: Camera, layout: MarkerLayout,
                 world_T_camera: FloatArray, start: FloatArray, end: FloatArray):
        self.camera, self.layout = camera, layout
        self.camera_T_world = geo.inverse(world_T_camera)
        self.start, self.end = geo.inverse(start), geo.inverse(end)
        self.detector = SimDetector(model.mode, camera, layout, model.detection,
                                    model.pixel_noise)

    def observe(self, rng: np.random.Generator,
                frame_rngs: list[np.random.Generator] | None) -> list[Detections]:
        """What the detector finds in each image (:meth:`SimDetector.detect_frames`)."""
        motion = image_motion(self.camera, self.layout, self.start, self.end)
        return self.detector.detect_frames(self.camera_T_world, motion, rng, frame_rngs)


def simulate_aruco(
    stamps: FloatArray,
    world_T_eye: Callable[[FloatArray], FloatArray],
    body_T_eye: FloatArray,
    model: ArucoModel,
    rng: np.random.Generator,
    body: str = "camera",
    layout: MarkerLayout | None = None,
    rig: CameraRig | None = None,
    user: int = 0,
    known: MarkerLayout | None = None,
) -> MarkerStream:
    """The reference body's poses from the markers the cameras see over the span of
    ``stamps``: the headset camera's (``camera_T_eye`` as ``body_T_eye``; ``layout``: the
    room's markers as placed, by default ``model.layout``'s; ``known``: the layout the poses
    are solved on, by default ``layout``) or the cube's on user ``user``'s headset
    (``room_cameras``: ``cube_T_eye``; ``rig``: the room cameras, by default
    ``model.room``'s exactly calibrated).

    ``world_T_eye`` maps capture times [s, headset clock] to the eye's true poses.
    """
    camera = model.camera()
    capture = capture_times(stamps[0], stamps[-1], model.rate_hz, rng)
    half = model.exposure_ms / 2000.0
    eye_T_body = geo.inverse(body_T_eye)
    t_lo = np.maximum(capture - half, stamps[0])
    t_hi = np.minimum(capture + half, stamps[-1])
    poses_at = [world_T_eye(t) @ eye_T_body for t in (capture, t_lo, t_hi)]
    n = len(capture)
    frame_rngs = rng.spawn(n) if model.mode == "rendered" else None
    camera_clock = capture + model.clock.offset_at(capture)
    if model.setup == "headset_camera":
        layout = layout if layout is not None else model.layout.build()
        observer = _HeadsetObserver(model, camera, layout, *poses_at)
        found = observer.observe(rng, frame_rngs)
        arrival = arrival_times(capture, model.latency_ms, model.latency_jitter_ms, rng)
        return marker_stream(body, camera_clock, arrival, DetectionLog.from_images(found),
                             known if known is not None else layout, camera,
                             model.pose_limits)
    rig = rig if rig is not None else model.room.build(model.layout.side_m)
    room = RoomObserver(rig, model.cube.layout(user), camera, model.mode, model.pose_limits,
                        model.detection, model.pixel_noise, *poses_at)
    seen = list(room.observe(capture, rng, frame_rngs))  # its draws before the arrivals
    arrival = arrival_times(capture, model.latency_ms, model.latency_jitter_ms, rng)
    corners = Corners.from_images([s.corners for s in seen], camera.focal_px,
                                  geo.inverse(rig.calibrated_world_T_camera))
    return stream_of_poses(body, camera_clock, arrival,
                           [(s.world_T_body, s.markers, s.ambiguous, s.reprojection_px,
                             s.position_sigma_m) for s in seen], corners)
