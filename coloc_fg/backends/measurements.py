"""The measurements the built-in backends are fed: the level alignment each reference
measurement implies.

Every measurement ``j``, captured at headset time ``c_j`` (its capture stamp minus the clock
offset), paired with the headset's own eye pose at that instant, ``track_T_eye(c_j)``
(interpolated from the frames already seen, :class:`HeadsetBuffer`), measures the alignment
directly (:class:`LevelMeasurements`):

    world_T_track(c_j) = world_T_body_j @ body_T_eye @ inv(track_T_eye(c_j))

Both the headset's tracking frame and the room are gravity-aligned, so the alignment is level:
x, y, z and yaw. :class:`~coloc_fg.backends.level.LevelFilter` fuses such measurements.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from .. import geometry as geo
from ..clock import ClockModel, as_clock
from ..corners import CornerView
from ..geometry import FloatArray


@dataclass(frozen=True)
class Measurement:
    """The level alignment one reference measurement implies."""

    t: float  #: headset clock [s]
    xyz: FloatArray  #: (3,) [m]
    yaw: float  #: [rad]
    distance_m: float  #: distance the eye walked since the previous measurement
    cam_xyz: FloatArray  #: the eye in the track frame at the measurement's instant [m]
    #: a marker measurement's corners (:mod:`coloc_fg.corners`), the headset's own pose
    #: ``track_T_eye`` at its instant (4, 4) and the eye's velocity then (6,: angular, linear,
    #: in the eye's frame; :meth:`HeadsetBuffer.motion_at`); None for others
    corners: CornerView | None = None
    track_T_eye: FloatArray | None = None
    eye_velocity: FloatArray | None = None


class HeadsetBuffer:
    """The recent headset poses as (time, position, yaw): enough to interpolate, at a past
    capture time, what the level alignment uses of ``track_T_eye`` (and the whole pose with
    the eye's velocity, :meth:`motion_at`)."""

    def __init__(self, seconds: float = 2.0):
        self.seconds = seconds
        self.stamps: deque[float] = deque()
        self.yaws: deque[float] = deque()  #: continuous (unwrapped), to interpolate
        self.poses: deque[FloatArray] = deque()

    def add(self, t: float, pose: FloatArray) -> None:
        yaw = geo.heading(pose)
        if self.yaws:  # keep yaw continuous, so that it interpolates linearly
            yaw = self.yaws[-1] + geo.wrap_angle(yaw - self.yaws[-1])
        self.stamps.append(t)
        self.yaws.append(yaw)
        self.poses.append(np.array(pose, dtype=float))  # a copy: the caller's may change
        while self.stamps[0] < t - self.seconds:
            self.stamps.popleft()
            self.yaws.popleft()
            self.poses.popleft()

    def _bracket(self, t: float) -> tuple[int, float] | None:
        """``(k, a)``: ``t`` lies a fraction ``a`` of the way from frame ``k - 1`` to ``k``
        (``k == 0``: at the first frame); None outside the span or across a gap."""
        stamps = self.stamps
        if not stamps or t < stamps[0] or t > stamps[-1]:
            return None
        k = len(stamps) - 1
        while k > 0 and stamps[k - 1] > t:  # captures are recent: search from the newest
            k -= 1
        if k == 0:
            return 0, 1.0
        t0, t1 = stamps[k - 1], stamps[k]
        if t1 - t0 > 0.1:  # never interpolate across a headset gap
            return None
        return k, (t - t0) / (t1 - t0) if t1 > t0 else 1.0

    def at(self, t: float) -> tuple[FloatArray, float] | None:
        """Position and yaw at ``t`` (None outside the buffered span or across a gap)."""
        b = self._bracket(t)
        if b is None:
            return None
        k, a = b
        if k == 0:
            return self.poses[0][:3, 3], self.yaws[0]
        p0, p1 = self.poses[k - 1][:3, 3], self.poses[k][:3, 3]
        return p0 + a * (p1 - p0), self.yaws[k - 1] + a * (self.yaws[k] - self.yaws[k - 1])

    def motion_at(self, t: float) -> tuple[FloatArray, FloatArray] | None:
        """``track_T_eye`` (4, 4) at ``t`` (position linear, rotation SLERP) and the eye's
        velocity in its own frame then (6,): angular [rad/s], linear [m/s], from the two
        frames around ``t`` (zero while there is one frame only); None as :meth:`at`."""
        b = self._bracket(t)
        if b is None:
            return None
        k, a = b
        if k == 0:
            return self.poses[0], np.zeros(6)
        p0, p1 = self.poses[k - 1], self.poses[k]
        dt = self.stamps[k] - self.stamps[k - 1]
        pose = geo.interpolate_pairs(p0, p1, a)
        rel = geo.log(geo.inverse(p0) @ p1)[:3]
        linear = pose[:3, :3].T @ (p1[:3, 3] - p0[:3, 3])
        return pose, np.concatenate([rel, linear]) / max(dt, 1e-9)


class LevelMeasurements:
    """Turns reference measurements into :class:`Measurement`: the recent headset frames, the
    distance walked between measurements, and the calibration (``body_T_eye``, clock offset)."""

    def __init__(self) -> None:
        self.buffer = HeadsetBuffer()
        self.body_T_eye = np.eye(4)
        self.clock = ClockModel()
        self.last_eye_xyz: FloatArray | None = None
        self.walked_m = 0.0

    def calibrate(self, body_T_eye: FloatArray, clock: ClockModel | float) -> None:
        """The calibration: ``body_T_eye`` and the reference's clock against the headset's
        (a :class:`~coloc_fg.clock.ClockModel`, offset and drift, or a constant offset)."""
        self.body_T_eye = np.asarray(body_T_eye, dtype=float)
        self.clock = as_clock(clock)

    @property
    def clock_offset_s(self) -> float:
        """The clock offset at the clock's epoch [s]."""
        return self.clock.offset_s

    def add_frame(self, t: float, track_T_eye: FloatArray) -> None:
        self.buffer.add(t, track_T_eye)
        p = track_T_eye[:3, 3]
        if self.last_eye_xyz is not None:
            self.walked_m += float(np.linalg.norm(p - self.last_eye_xyz))
        self.last_eye_xyz = p.copy()

    def measure(self, capture_t: float, world_T_body: FloatArray,
                corners: CornerView | None = None) -> Measurement | None:
        """The level alignment a measurement implies, as
        :func:`coloc_fg.alignment.align_origin` computes it (None if the headset pose at the
        measurement's instant is unknown), with its ``corners`` if it has them."""
        t = self.clock.to_headset(capture_t)
        cam = self.buffer.at(t)
        if cam is None:
            return None
        cam_xyz, cam_yaw = cam
        eye = world_T_body @ self.body_T_eye
        yaw = geo.heading(eye) - cam_yaw
        xyz = eye[:3, 3] - geo.rotate_z(yaw, cam_xyz)
        walked, self.walked_m = self.walked_m, 0.0
        motion = (None, None) if corners is None else self.buffer.motion_at(t)
        return Measurement(t, xyz, float(geo.wrap_angle(yaw)), walked, np.asarray(cam_xyz),
                           corners, *motion)
