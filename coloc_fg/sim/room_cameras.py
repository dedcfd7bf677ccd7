"""Fixed cameras in the room that see a cube of markers on each headset (the ``room_cameras``
setup, outside-in, as mocap is).

By default four cameras hang in the room's corners, ``inset_m`` from both walls at
``height_m``, each looking at ``aim_m`` (the room's middle); their room poses are known from
a calibration that is off by ``pose_error_m`` and ``pose_error_deg`` (sigma per axis, drawn
once per seed: every run, user and calibration recording of a seed sees the same error). The
cameras are synchronised: one capture instant for all, the camera model (resolution, focal
length, exposure, latency, clock) is :class:`~coloc_fg.sim.camera.ArucoModel`'s.

Each headset carries a :class:`MarkerCube`: a marker on its top and on each of its four
sides, the cube's centre ``offset_pos_m`` from the eye centre (the unknown offset, drawn per
user as the mocap body's is); user ``k`` (from 0) wears ids ``first_id + 5 k`` to ``first_id
+ 5 k + 4``. Every camera that sees two of its markers (``PoseLimits.min_markers``) solves
the cube's pose (:func:`~coloc_fg.aruco.pose.camera_pose` with the cube as the layout), and
the cameras' poses are fused (:func:`~coloc_fg.aruco.fusion.fuse_poses`); the fused pose is
gated on its own position sigma, and keeps the corners of the cameras it kept, each with its
camera (for the corner factors, :mod:`coloc_fg.backends.corner_factors`). Each user is imaged
on their own: other users do not hide a cube.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.spatial.transform import Rotation

from .. import geometry as geo
from ..aruco.camera import Camera
from ..aruco.detect import Detections
from ..aruco.fusion import body_pose, fuse_poses
from ..aruco.markers import MarkerLayout, dictionary, dictionary_size, facing
from ..aruco.pose import PoseLimits, PoseTracker
from ..errors import ConfigError
from .detection_model import DetectionModel, image_motion
from .detector import Mode, SimDetector

FloatArray = geo.FloatArray
FACES = 5  #: markers on a cube: top, front, back, left, right


class Sighting(NamedTuple):
    """What one synchronised set of the room cameras' images tells of a cube."""

    world_T_body: FloatArray | None
    markers: int  #: markers the pose rests on
    ambiguous: bool  #: a lone marker's flip could not be told (no pose)
    reprojection_px: float  #: RMS corner reprojection error of the pose
    position_sigma_m: float  #: the largest sigma of its position (inf: no pose)
    #: the corners the pose rests on: their points in the cube's frame (K, 3) [m], where
    #: the cameras saw them on their normalised planes (K, 2) and which camera saw each
    #: (K,); None without a pose
    corners: tuple[FloatArray, FloatArray, np.ndarray] | None = None


@dataclass(frozen=True)
class MarkerCube:
    """Markers on a cube on the headset (the module docstring) [m]."""

    dictionary: str = "DICT_4X4_100"
    size_m: float = 0.12  #: side of each marker's black square
    #: the cube's edge: each face leaves at least one marker cell of white around its marker
    cube_m: float = 0.16
    first_id: int = 0
    offset_pos_m: tuple[float, float, float] = (-0.03, 0.0, 0.16)  #: cube centre, eye frame

    def __post_init__(self) -> None:
        if self.first_id < 0:
            raise ConfigError(f"MarkerCube.first_id must be >= 0, got {self.first_id}")
        self.layout(0)  # the dictionary and the first user's ids are checked here
        cells = dictionary(self.dictionary).markerSize + 2  # code and black border
        least = self.size_m * (cells + 2) / cells
        if not (0.01 <= self.size_m and least - 1e-9 <= self.cube_m <= 1.0):
            raise ConfigError(f"MarkerCube: expected size_m >= 0.01 m and cube_m from "
                              f"{least:.4g} m (a white cell around each marker of "
                              f"{self.dictionary}) to 1 m, got size_m {self.size_m}, cube_m "
                              f"{self.cube_m}")

    def layout(self, user: int) -> MarkerLayout:
        """User ``user``'s cube (from 0) in the cube's frame (axes: the eye's)."""
        first = self.first_id + FACES * user
        size = dictionary_size(self.dictionary)  # an unknown dictionary is named here
        if first + FACES > size:
            raise ConfigError(f"aruco.cube: user {user + 1}'s cube needs ids {first}-"
                              f"{first + FACES - 1}, but {self.dictionary} has ids 0-"
                              f"{size - 1}; take a larger dictionary, a lower first_id or "
                              "fewer users")
        h = self.cube_m / 2
        normals = ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0],
                   [0.0, -1.0, 0.0])
        poses = np.array([facing(h * np.asarray(n), n) for n in normals])
        return MarkerLayout(self.dictionary, self.size_m, tuple(range(first, first + FACES)),
                            poses, (True,) * FACES)

    def draw_offset(self, rng: np.random.Generator, pos_sigma_m: float, rot_sigma_deg: float
                    ) -> FloatArray:
        """A user's ``cube_T_eye`` (4, 4), the cube mounted off by these sigmas per axis."""
        spread = Rotation.from_rotvec(rng.normal(0, np.radians(rot_sigma_deg), 3))
        pos = np.asarray(self.offset_pos_m) + rng.normal(0, pos_sigma_m, 3)
        return geo.inverse(geo.make_pose(spread.as_matrix(), pos))


@dataclass(frozen=True)
class RoomCameras:
    """Where the fixed cameras are and how well their poses are known [m, deg]."""

    #: camera positions in the room; none: one in each corner of the room (``inset_m``)
    positions_m: tuple[tuple[float, float, float], ...] = ()
    height_m: float = 2.8  #: of the corner cameras
    inset_m: float = 0.2  #: the corner cameras' distance from both walls
    aim_m: tuple[float, float, float] = (0.0, 0.0, 1.2)  #: every camera looks at this
    pose_error_m: float = 0.001  #: the calibrated poses' error, sigma per axis
    pose_error_deg: float = 0.05

    def __post_init__(self) -> None:
        if not (0.0 <= self.pose_error_m <= 1.0 and 0.0 <= self.pose_error_deg <= 45.0):
            raise ConfigError(f"RoomCameras.pose_error_m must be in [0, 1] m and "
                              f"pose_error_deg in [0, 45], got {self.pose_error_m}, "
                              f"{self.pose_error_deg}")
        aim = np.asarray(self.aim_m)
        for k, p in enumerate(self.positions_m):
            if np.linalg.norm(np.asarray(p) - aim) < 0.1:
                raise ConfigError(f"RoomCameras.positions_m[{k}]: a camera at {list(p)} "
                                  f"cannot look at aim_m {list(self.aim_m)}, 0.1 m or less "
                                  "away")

    def positions(self, side_m: float) -> FloatArray:
        """(C, 3) the cameras' positions in a square room of side ``side_m``."""
        if self.positions_m:
            return np.asarray(self.positions_m, float)
        c = side_m / 2 - self.inset_m
        return np.array([[x, y, self.height_m] for x, y in
                         ((c, c), (-c, c), (-c, -c), (c, -c))])

    def build(self, side_m: float, rng: np.random.Generator | None = None) -> CameraRig:
        """The cameras' true room poses, and as calibrated (with ``rng``'s errors; without
        one, exactly)."""
        poses = np.array([_looking_at(p, np.asarray(self.aim_m)) for p in
                          self.positions(side_m)])
        if rng is None:
            return CameraRig(poses, poses)
        n = len(poses)
        rot = Rotation.from_rotvec(rng.normal(0, np.radians(self.pose_error_deg), (n, 3)))
        error = geo.make_pose(rot.as_matrix(), rng.normal(0, self.pose_error_m, (n, 3)))
        return CameraRig(poses, poses @ error)


def _looking_at(position: FloatArray, target: FloatArray) -> FloatArray:
    """``world_T_camera`` of an upright camera (OpenCV's axes) at ``position`` aimed at
    ``target``."""
    z = (target - position) / np.linalg.norm(target - position)
    up = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.99 else np.array([1.0, 0.0, 0.0])
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    return geo.make_pose(np.column_stack([x, np.cross(z, x), z]), position)


@dataclass(frozen=True)
class CameraRig:
    """The room cameras of one seed."""

    world_T_camera: FloatArray  #: (C, 4, 4) true
    calibrated_world_T_camera: FloatArray  #: (C, 4, 4) as the pipeline knows them


class RoomObserver:
    """The room cameras on one user's cube, image set after image set."""

    def __init__(self, rig: CameraRig, cube: MarkerLayout, camera: Camera, mode: Mode,
                 limits: PoseLimits, detection: DetectionModel, pixel_noise: float,
                 world_T_cube: FloatArray, start: FloatArray, end: FloatArray):
        """``world_T_cube`` (N, 4, 4): the cube at each capture, ``start`` and ``end`` at the
        edges of its exposure."""
        self.rig, self.cube, self.camera = rig, cube, camera
        self.world_T_cube, self.start, self.end = world_T_cube, start, end
        self.limits = limits
        # each camera's pose of the cube is not gated: its position in the cube's frame is
        # levered by distance, the cube's in the room is not; the fused pose is gated
        per_camera = dataclasses.replace(limits, max_position_sigma_m=100.0)
        self.trackers = [PoseTracker(cube, camera, per_camera) for _ in rig.world_T_camera]
        self.camera_T_world = geo.inverse(rig.world_T_camera)
        self.detector = SimDetector(mode, camera, cube, detection, pixel_noise)

    def observe(self, capture: FloatArray, rng: np.random.Generator,
                frame_rngs: list[np.random.Generator] | None) -> Iterator[Sighting]:
        """The fused pose of the cube in each image set, captured at ``capture`` (N,): each
        set's images camera after camera (:meth:`SimDetector.detect_frames`, set ``i``'s all
        on ``frame_rngs[i]`` when rendered)."""
        camera_T_cube = self.camera_T_world[None] @ self.world_T_cube[:, None]  # (N, C, 4, 4)
        motion = image_motion(self.camera, self.cube, self.camera_T_world[None]
                              @ self.start[:, None], self.camera_T_world[None] @ self.end[:, None])
        n, c = camera_T_cube.shape[:2]
        found = self.detector.detect_frames(
            camera_T_cube.reshape(n * c, 4, 4), motion.reshape(n * c, *motion.shape[2:]), rng,
            None if frame_rngs is None else [r for r in frame_rngs for _ in range(c)])
        for i, stamp in enumerate(capture):
            yield self._sighting(float(stamp), found[i * c:(i + 1) * c])

    def _sighting(self, stamp: float, found: list[Detections]) -> Sighting:
        poses, covs, markers, sq, views, ambiguous = [], [], [], [], [], False
        for c, (tracker, det) in enumerate(zip(self.trackers, found, strict=True)):
            pose = tracker.update(stamp, det)
            ambiguous |= pose.ambiguous
            if pose.world_T_camera is None:
                continue
            world_T, cov = body_pose(pose, self.rig.calibrated_world_T_camera[c])
            poses.append(world_T)
            covs.append(cov)
            markers.append(pose.markers)
            sq.append(pose.reprojection_px ** 2)
            views.append((c, *pose.corners(self.camera)))
        if not poses:
            return Sighting(None, 0, ambiguous, float("nan"), float("inf"))
        fused, cov, kept = fuse_poses(np.array(poses), np.array(covs))
        sigma = float(np.sqrt(np.linalg.eigvalsh(cov[3:, 3:])[-1]))
        n = np.asarray(markers)[kept]
        rms = float(np.sqrt(np.sum(np.asarray(sq)[kept] * n) / n.sum()))
        if sigma > self.limits.max_position_sigma_m:
            return Sighting(None, int(n.sum()), False, rms, sigma)
        used = [v for v, k in zip(views, kept, strict=True) if k]
        corners = (np.concatenate([v[1] for v in used]), np.concatenate([v[2] for v in used]),
                   np.concatenate([np.full(len(v[1]), v[0]) for v in used]))
        return Sighting(fused, int(n.sum()), False, rms, sigma, corners)
