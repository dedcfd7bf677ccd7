"""Estimator backends: the drifting alignment ``world_T_track`` of one headset, online.

Every mocap sample ``j``, captured at headset time ``c_j`` (its capture stamp minus the clock
offset, or its arrival minus the latency), paired with the headset's own eye pose at that
instant, ``track_T_eye(c_j)`` (interpolated from the frames already seen), measures the
alignment directly:

    world_T_track(c_j) = world_T_body_j @ body_T_eye @ inv(track_T_eye(c_j))

Both the headset's tracking frame and the room are gravity-aligned, so the alignment is level:
x, y, z and yaw. Between samples it drifts as the SLAM model says (random walks growing with
time and with the distance walked), and a relocalisation makes it jump. A backend fuses the
measurements with that motion model, rejects outliers (marker swaps) and detects jumps:

- :meth:`Backend.add_frame` every headset frame (its own pose; nothing is estimated),
- :meth:`Backend.add_sample` for each mocap sample as it arrives,
- :meth:`Backend.estimate` the current ``world_T_track`` (or None before the first sample).

``body_T_eye`` and the clock offset come from the calibration (:meth:`Backend.reset`), or,
with ``self_calibrate``, the backend estimates them itself by an alternating scheme: the filter
tracks the drift with the current values, and every ``calibrate_every_s`` both are estimated
again by the batch graph over up to ``calibrate_window_s`` of recent history, after which the
filter starts a new segment. The update that runs such a re-calibration costs a batch solve
(about a second for 60 s of history); the others cost what they always do.

Backends register under the entry-point group ``coloc_fg.backends``; ``backend: NAME`` in a
strategy's params selects one, and an unknown name lists the installed ones.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .. import geometry as geo
from ..errors import ColocError
from ..registry import Registry
from ..trajectory import Trajectory

FloatArray = np.ndarray


@dataclass(frozen=True)
class Measurement:
    t: float  #: headset clock [s]
    xyz: FloatArray  #: (3,) [m]
    yaw: float  #: [rad]
    distance_m: float  #: distance the eye walked since the previous sample
    cam_xyz: FloatArray  #: the eye in the track frame at the sample's instant [m]


@dataclass(frozen=True)
class DriftModel:
    """How fast the alignment may drift: the SLAM model's random walks (defaults: those of
    :class:`coloc_fg.sim.HeadsetModel`; :meth:`from_headset` takes them from one)."""

    pos_per_sqrt_s: float = 0.001
    pos_per_sqrt_m: float = 0.004
    yaw_per_sqrt_s_deg: float = 0.01
    yaw_per_sqrt_m_deg: float = 0.05
    vertical_factor: float = 0.3

    @classmethod
    def from_headset(cls, model) -> DriftModel:
        """The drift of a :class:`coloc_fg.sim.HeadsetModel`."""
        return cls(model.pos_rw_per_sqrt_s, model.pos_rw_per_sqrt_m,
                   model.yaw_rw_per_sqrt_s_deg, model.yaw_rw_per_sqrt_m_deg,
                   model.vertical_factor)

    def variances(self, dt: float, ds: float) -> FloatArray:
        """Process variances of (x, y, z, yaw) over ``dt`` [s] and ``ds`` [m], each alone."""
        p = self.pos_per_sqrt_s**2 * dt + self.pos_per_sqrt_m**2 * ds
        y = np.radians(self.yaw_per_sqrt_s_deg) ** 2 * dt \
            + np.radians(self.yaw_per_sqrt_m_deg) ** 2 * ds
        return np.array([p, p, p * self.vertical_factor**2, y])

    def lever(self, cam_xyz: FloatArray) -> FloatArray:
        """How the alignment's translation (in the track frame) moves per radian of yaw drift:
        SLAM's yaw error turns the map about the user's eye, not about the tracking origin,
        so a yaw change d moves the translation by d * (c_y, -c_x, 0), c = the eye in track."""
        return np.array([cam_xyz[1], -cam_xyz[0], 0.0])

    def covariance_xyzyaw(self, dt: float, ds: float, yaw: float, cam_xyz: FloatArray
                          ) -> FloatArray:
        """Process covariance (4, 4) of (x, y, z, yaw) of ``world_T_track`` (translation in
        the world), with the yaw-translation coupling of :meth:`lever`."""
        var = self.variances(dt, ds)
        c, s = math.cos(yaw), math.sin(yaw)
        u = self.lever(cam_xyz)
        j = np.array([c * u[0] - s * u[1], s * u[0] + c * u[1], 0.0])
        q = np.diag(var)
        q[:3, :3] += var[3] * np.outer(j, j)
        q[:3, 3] = q[3, :3] = var[3] * j
        return q

    def covariance_tangent(self, dt: float, ds: float, cam_xyz: FloatArray,
                           level_sigma_rad: float) -> FloatArray:
        """The same as a Pose3 tangent covariance (6, 6), order (rx, ry, rz, tx, ty, tz), in
        the alignment's own (track) frame; roll and pitch held by ``level_sigma_rad``."""
        var = self.variances(dt, ds)
        u = self.lever(cam_xyz)
        q = np.zeros((6, 6))
        q[0, 0] = q[1, 1] = level_sigma_rad**2
        q[2, 2] = var[3]
        q[3:, 3:] = np.diag(var[:3]) + var[3] * np.outer(u, u)
        q[2, 3:] = q[3:, 2] = var[3] * u
        return q + 1e-14 * np.eye(6)


class HeadsetBuffer:
    """The recent headset poses as (time, position, yaw): enough to interpolate, at a past
    capture time, what the level alignment uses of ``track_T_eye``."""

    def __init__(self, seconds: float = 2.0):
        self.seconds = seconds
        self.stamps: deque[float] = deque()
        self.xyz: deque[FloatArray] = deque()
        self.yaws: deque[float] = deque()

    def add(self, t: float, pose: FloatArray) -> None:
        yaw = math.atan2(pose[1, 0], pose[0, 0])
        if self.yaws:  # keep yaw continuous, so that it interpolates linearly
            yaw = self.yaws[-1] + wrap(yaw - self.yaws[-1])
        self.stamps.append(t)
        self.xyz.append(pose[:3, 3].copy())
        self.yaws.append(yaw)
        while self.stamps[0] < t - self.seconds:
            self.stamps.popleft()
            self.xyz.popleft()
            self.yaws.popleft()

    def at(self, t: float) -> tuple[FloatArray, float] | None:
        """Position and yaw at ``t`` (None outside the buffered span or across a gap)."""
        stamps = self.stamps
        if not stamps or t < stamps[0] or t > stamps[-1]:
            return None
        k = len(stamps) - 1
        while k > 0 and stamps[k - 1] > t:  # captures are recent: search from the newest
            k -= 1
        if k == 0:
            return self.xyz[0], self.yaws[0]
        t0, t1 = stamps[k - 1], stamps[k]
        if t1 - t0 > 0.1:  # never interpolate across a headset gap
            return None
        a = (t - t0) / (t1 - t0) if t1 > t0 else 1.0
        return (self.xyz[k - 1] + a * (self.xyz[k] - self.xyz[k - 1]),
                self.yaws[k - 1] + a * (self.yaws[k] - self.yaws[k - 1]))


class Backend:
    """Base class of the online alignment estimators. Subclasses set ``name`` and ``Params``
    and implement :meth:`update` and :meth:`estimate`."""

    name: ClassVar[str] = "backend"

    @dataclass(frozen=True)
    class Params:
        meas_pos_m: float = 0.002  #: sigma of one measurement's position [m]
        meas_yaw_deg: float = 0.3  #: sigma of one measurement's yaw [deg]
        gate_sigma: float = 5.0  #: a measurement further than this many sigmas is suspect
        jump_after: int = 15  #: this many suspect measurements in a row: a relocalisation
        #: estimate body_T_eye and the clock offset online too (see :class:`Backend`)
        self_calibrate: bool = False
        calibrate_window_s: float = 60.0  #: ... from at most this much recent history [s]
        calibrate_every_s: float = 10.0  #: ... this often [s]

    def __init__(self, params: Any = None, drift: DriftModel | None = None):
        self.params = params if params is not None else self.Params()
        self.drift = drift or DriftModel()
        self.body_T_eye = np.eye(4)
        self.clock_offset_s = 0.0
        self.buffer = HeadsetBuffer()
        self.calibrations = 0  #: online re-calibrations done (``self_calibrate``)
        self.calibration_failures: list[str] = []  #: why a re-calibration could not be done
        self._frames: deque[tuple[float, FloatArray]] = deque()
        self._samples: deque[tuple[float, FloatArray]] = deque()
        self._next_calibration: float | None = None
        self.last_eye_xyz: FloatArray | None = None
        self.walked_m = 0.0
        self.jumps: list[float] = []  #: headset times at which a relocalisation was detected
        self.rejected = 0
        self.last_t: float | None = None  #: headset time of the newest measurement used

    def reset(self, body_T_eye: FloatArray, clock_offset_s: float = 0.0) -> None:
        self.body_T_eye = np.asarray(body_T_eye, dtype=float)
        self.clock_offset_s = clock_offset_s

    def add_frame(self, t: float, track_T_eye: FloatArray) -> None:
        self.buffer.add(t, track_T_eye)
        if self.params.self_calibrate:
            self._frames.append((t, np.array(track_T_eye, dtype=float)))
            while self._frames[0][0] < t - self.params.calibrate_window_s - 1.0:
                self._frames.popleft()
        p = track_T_eye[:3, 3]
        if self.last_eye_xyz is not None:
            self.walked_m += float(np.linalg.norm(p - self.last_eye_xyz))
        self.last_eye_xyz = p.copy()

    def measurement(self, capture_t: float, world_T_body: FloatArray) -> Measurement | None:
        """The level alignment a sample implies, as :func:`coloc_fg.alignment.align_origin`
        computes it (None if the headset pose at the sample's instant is unknown)."""
        t = capture_t - self.clock_offset_s
        cam = self.buffer.at(t)
        if cam is None:
            return None
        cam_xyz, cam_yaw = cam
        eye = world_T_body @ self.body_T_eye
        yaw = math.atan2(eye[1, 0], eye[0, 0]) - cam_yaw
        c, s = math.cos(yaw), math.sin(yaw)
        xyz = eye[:3, 3] - np.array([c * cam_xyz[0] - s * cam_xyz[1],
                                     s * cam_xyz[0] + c * cam_xyz[1], cam_xyz[2]])
        walked, self.walked_m = self.walked_m, 0.0
        return Measurement(t, xyz, wrap(yaw), walked, np.asarray(cam_xyz))

    def add_sample(self, capture_t: float, world_T_body: FloatArray) -> None:
        if self.params.self_calibrate:
            self._self_calibrate(capture_t, world_T_body)
        m = self.measurement(capture_t, world_T_body)
        if m is not None:
            self.update(m)
            self.last_t = m.t

    def _self_calibrate(self, capture_t: float, world_T_body: FloatArray) -> None:
        """The alternating scheme of ``self_calibrate``: the filter tracks the drift with the
        current ``body_T_eye`` and clock offset, and every ``calibrate_every_s`` both are
        estimated again by the batch graph (:func:`~coloc_fg.backends.gtsam_batch.
        calibrate_graph`) over the recent history; the filter then starts a new segment."""
        p = self.params
        self._samples.append((capture_t, np.array(world_T_body, dtype=float)))
        while self._samples[0][0] < capture_t - p.calibrate_window_s:
            self._samples.popleft()
        if self._next_calibration is None:
            self._next_calibration = capture_t + p.calibrate_every_s
        if capture_t < self._next_calibration or len(self._frames) < 2:
            return
        self._next_calibration = capture_t + p.calibrate_every_s
        from .gtsam_batch import calibrate_graph  # imports gtsam; calibration imports us

        try:
            headset = Trajectory(np.array([f[0] for f in self._frames]),
                                 np.array([f[1] for f in self._frames]), "track", "eye")
            mocap = Trajectory(np.array([s[0] for s in self._samples]),
                               np.array([s[1] for s in self._samples]), "world", "body")
            res = calibrate_graph(headset, mocap, drift=self.drift)
        except (ColocError, RuntimeError, ValueError) as err:  # too short, ill-posed: later
            self.calibration_failures.append(f"t = {capture_t:.3f} s: {err}")
            return
        self.body_T_eye, self.clock_offset_s = res.body_T_eye, res.clock_offset_s
        self.calibrations += 1
        self.restart()

    def restart(self) -> None:
        """Forget the alignment estimate: the next measurement starts a new segment (after an
        online re-calibration, whose new ``body_T_eye`` moves every measurement)."""
        raise NotImplementedError

    def update(self, m: Measurement) -> None:
        raise NotImplementedError

    def estimate(self) -> FloatArray | None:
        """The current ``world_T_track`` (4, 4), level; None before any measurement."""
        raise NotImplementedError

    @staticmethod
    def pose(xyz: FloatArray, yaw: float) -> FloatArray:
        return geo.pose_from_xyz_yaw(xyz, yaw)


def wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


registry: Registry[type[Backend]] = Registry("estimator backend", "coloc_fg.backends")
registry.add_path("filterpy_ekf", "coloc_fg.backends.filterpy_ekf:FilterpyEkf")
registry.add_path("gtsam_fixed_lag", "coloc_fg.backends.gtsam_fixed_lag:GtsamFixedLag")


def make_backend(name: str, params: dict[str, Any] | None = None,
                 drift: DriftModel | None = None, key: str = "backend_params") -> Backend:
    from ..config import build_dataclass

    cls = registry.get(name)
    return cls(build_dataclass(cls.Params, params or {}, key), drift)
