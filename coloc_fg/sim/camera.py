"""A camera on the headset that sees printed markers in the room (the ``headset_camera``
setup), as a client receives its poses.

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
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from .. import geometry as geo
from ..aruco.camera import Camera
from ..aruco.detect import detect_markers, make_detector
from ..aruco.markers import MarkerLayout, room_layout
from ..aruco.pose import PoseLimits, PoseTracker
from ..aruco.stream import MarkerStream
from ..clock import ClockModel
from ..errors import ConfigError
from .capture import arrival_times, capture_times
from .detection_model import DetectionModel, FastDetector
from .render import Lighting, MarkerRenderer

FloatArray = geo.FloatArray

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

    def build(self) -> MarkerLayout:
        return room_layout(self.side_m, self.spacing_m, tuple(self.heights_m), self.size_m,
                           self.dictionary)


@dataclass(frozen=True)
class ArucoModel:
    """Parameters of the headset camera and the markers [m, s, ms, deg, px]."""

    setup: Literal["headset_camera"] = "headset_camera"
    mode: Literal["fast", "rendered"] = "fast"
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

    def __post_init__(self) -> None:
        if self.setup != "headset_camera" or self.mode not in ("fast", "rendered"):
            raise ConfigError(f"ArucoModel: setup must be 'headset_camera' (room_cameras is "
                              f"not built yet) and mode 'fast' or 'rendered', got "
                              f"{self.setup!r}, {self.mode!r}")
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

    def draw_offset(self, rng: np.random.Generator) -> FloatArray:
        """A user's ``camera_T_eye`` (4, 4): the inverse of the camera's ``eye_T_camera``."""
        tilt = Rotation.from_euler("y", self.offset_pitch_deg, degrees=True).as_matrix()
        spread = Rotation.from_rotvec(rng.normal(0, np.radians(self.offset_rot_deg), 3))
        pos = np.asarray(self.offset_pos_m) + rng.normal(0, self.offset_pos_spread_m, 3)
        eye_T_camera = geo.make_pose(spread.as_matrix() @ tilt @ EYE_R_OPENCV, pos)
        return geo.inverse(eye_T_camera)


def _image_motion(camera: Camera, layout: MarkerLayout, start: FloatArray, end: FloatArray
                  ) -> FloatArray:
    """(M, 2) each marker centre's image motion between two ``camera_T_world`` [px]
    (zero for a marker behind the camera at either instant)."""
    centres = layout.world_T_marker[:, :3, 3]
    a, b = geo.transform_points(start, centres), geo.transform_points(end, centres)
    ok = (a[:, 2] > 0.05) & (b[:, 2] > 0.05)
    motion = np.zeros((len(centres), 2))
    if ok.any():
        motion[ok] = camera.project(b[ok]) - camera.project(a[ok])
    return motion


def simulate_aruco(
    stamps: FloatArray,
    world_T_eye: Callable[[FloatArray], FloatArray],
    camera_T_eye: FloatArray,
    model: ArucoModel,
    rng: np.random.Generator,
    body: str = "camera",
    layout: MarkerLayout | None = None,
) -> MarkerStream:
    """The camera's poses from the markers it sees over the span of ``stamps``.

    ``world_T_eye`` maps capture times [s, headset clock] to the eye's true poses.
    """
    layout = layout if layout is not None else model.layout.build()
    camera = model.camera()
    capture = capture_times(stamps[0], stamps[-1], model.rate_hz, rng)
    half = model.exposure_ms / 2000.0
    eye_T_camera = geo.inverse(camera_T_eye)
    t_lo = np.maximum(capture - half, stamps[0])
    t_hi = np.minimum(capture + half, stamps[-1])
    camera_T_world = geo.inverse(world_T_eye(capture) @ eye_T_camera)
    start = geo.inverse(world_T_eye(t_lo) @ eye_T_camera)
    end = geo.inverse(world_T_eye(t_hi) @ eye_T_camera)
    n = len(capture)
    poses = np.full((n, 4, 4), np.nan)
    markers = np.zeros(n, int)
    ambiguous = np.zeros(n, bool)
    rms = np.full(n, np.nan)
    sigma = np.full(n, np.inf)
    if model.mode == "rendered":
        renderer = MarkerRenderer(camera, layout, Lighting(pixel_noise=model.pixel_noise))
        detector = make_detector(layout.dictionary)
    else:
        fast = FastDetector(camera, layout, model.detection)
    tracker = PoseTracker(layout, camera, model.pose_limits)
    frame_rngs = rng.spawn(n) if model.mode == "rendered" else None
    for i in range(n):
        motion = _image_motion(camera, layout, start[i], end[i])
        if frame_rngs is not None:
            image = renderer.render(camera_T_world[i], motion, frame_rngs[i])
            det = detect_markers(image, detector)
        else:
            det = fast.detect(camera_T_world[i], motion, rng)
        pose = tracker.update(capture[i], det)
        markers[i], ambiguous[i], rms[i] = pose.markers, pose.ambiguous, pose.reprojection_px
        sigma[i] = pose.position_sigma_m
        if pose.world_T_camera is not None:
            poses[i] = pose.world_T_camera
    arrival = arrival_times(capture, model.latency_ms, model.latency_jitter_ms, rng)
    return MarkerStream(body, capture + model.clock.offset_at(capture), arrival, poses,
                        markers, ambiguous, rms, sigma)

