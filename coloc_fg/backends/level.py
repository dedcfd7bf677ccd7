"""The helpers the built-in backends are made of: the level alignment each reference
measurement implies, and a base class that turns measurements into a backend.

Every measurement ``j``, captured at headset time ``c_j`` (its capture stamp minus the clock
offset), paired with the headset's own eye pose at that instant, ``track_T_eye(c_j)``
(interpolated from the frames already seen, :class:`HeadsetBuffer`), measures the alignment
directly (:class:`LevelMeasurements`):

    world_T_track(c_j) = world_T_body_j @ body_T_eye @ inv(track_T_eye(c_j))

Both the headset's tracking frame and the room are gravity-aligned, so the alignment is level:
x, y, z and yaw. :class:`LevelFilter` is a :class:`~coloc_fg.backends.base.Backend` that feeds
such measurements to :meth:`LevelFilter.update` (what a subclass implements: fuse them with
the drift model, reject outliers, detect relocalisations), with the noise it weighs them by
(``noise``: drift model and measurement sigmas) estimated online from the measurements by
default (``adaptive``, :mod:`.adaptive`), or, for a marker measurement with ``pose_noise:
pnp``, its own covariance from its corners (:meth:`LevelFilter.pnp_covariance`), and
optionally with self-calibration
(:class:`~coloc_fg.backends.self_calibration.SelfCalibration`).
"""

from __future__ import annotations

from abc import abstractmethod
from collections import deque
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .. import geometry as geo
from ..clock import ClockModel, as_clock
from ..corners import CornerView
from ..drift import DriftModel, about_the_eye
from ..geometry import FloatArray
from .adaptive import NoiseEstimate, NoiseEstimator
from .base import Backend, BackendStatus
from .corner_factors import Capture, alignment_covariance
from .self_calibration import SelfCalibration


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


class LevelFilter(Backend):
    """A backend on level measurements. Subclasses set ``name`` and ``Params`` (extending
    these) and implement :meth:`update`, :meth:`restart` and :meth:`estimate`."""

    @dataclass(frozen=True)
    class Params:
        #: sigma of one measurement's eye position [m] and yaw [deg] (its yaw error turns
        #: the alignment about the eye): an optical mocap body's ~0.5 mm / 0.1 degrees with
        #: a headset's pose jitter on top, with a margin (the start, if ``adaptive``)
        meas_pos_m: float = 0.001
        meas_yaw_deg: float = 0.15
        gate_sigma: float = 5.0  #: a measurement further than this many sigmas is suspect
        jump_after: int = 15  #: this many suspect measurements in a row: a relocalisation
        #: estimate body_T_eye and the clock offset online too (:mod:`.self_calibration`)
        self_calibrate: bool = False
        calibrate_window_s: float = 60.0  #: ... from at most this much recent history [s]
        calibrate_every_s: float = 10.0  #: ... this often [s]
        #: the SLAM drift this backend assumes (its own defaults, not the simulator's:
        #: :class:`~coloc_fg.drift.DriftModel`); ``backend_params: {drift: {...}}``
        drift: DriftModel = field(default_factory=DriftModel)
        #: re-estimate the drift's and the measurements' noise from the measurements
        #: (:mod:`.adaptive`; starting from ``drift``, ``meas_pos_m``, ``meas_yaw_deg``);
        #: false: keep those fixed
        adaptive: bool = True
        adapt_window_s: float = 120.0  #: ... from at most this much recent history [s]
        adapt_every_s: float = 5.0  #: ... this often [s]
        #: what a marker measurement's pose is weighed by: ``noise`` (``learned``, the sigmas
        #: above, adapted online, alike for every pose), or the pose's own covariance from
        #: its corners (``pnp``: the PnP Jacobian at ``corner_sigma_px``, so a pose from a
        #: few far markers weighs less than one from many near ones; the uncertainty of its
        #: roll and pitch, which the level measurement discards, carried into the eye's
        #: position by its lever); measurements without corners (mocap) are weighed by
        #: ``noise`` either way
        pose_noise: Literal["learned", "pnp"] = "learned"
        #: a corner's noise per pixel axis [px] (``pnp``, and the corner factors): OpenCV's
        #: corners are off by 0.1-0.4 px (more when blurred), but the four of a marker
        #: mostly together, and the headset's own pose adds its jitter; 1 px weighs them as
        #: they scatter
        corner_sigma_px: float = 1.0

        def __post_init__(self) -> None:
            if self.pose_noise not in ("learned", "pnp"):
                raise ValueError(f"pose_noise must be 'learned' or 'pnp', got "
                                 f"{self.pose_noise!r}")
            if not 0 < self.corner_sigma_px <= 100.0:
                raise ValueError(f"corner_sigma_px must be in (0, 100], got "
                                 f"{self.corner_sigma_px}")
            for name in ("meas_pos_m", "meas_yaw_deg", "gate_sigma", "calibrate_window_s",
                         "calibrate_every_s", "adapt_window_s", "adapt_every_s"):
                if not getattr(self, name) > 0:
                    raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
            # a reference that uncertain is none (and gtsam's system becomes singular)
            if not self.meas_pos_m <= 1.0:
                raise ValueError(f"meas_pos_m must be at most 1 m, got {self.meas_pos_m}")
            if not self.meas_yaw_deg <= 90.0:
                raise ValueError(f"meas_yaw_deg must be at most 90 deg, got "
                                 f"{self.meas_yaw_deg}")
            if self.jump_after < 1:
                raise ValueError(f"jump_after must be >= 1, got {self.jump_after}")

    def __init__(self, params=None, drift: DriftModel | None = None):
        super().__init__(params, drift)
        p = self.params
        self.measurements = LevelMeasurements()
        #: the noise the measurements are weighed by now (changed by ``adaptive``)
        self.noise = NoiseEstimate(self.drift, p.meas_pos_m, p.meas_yaw_deg)
        self.adaptive = (NoiseEstimator(self.noise, p.adapt_window_s, p.adapt_every_s)
                         if p.adaptive else None)
        self.self_calibration = (SelfCalibration(p.calibrate_window_s, p.calibrate_every_s,
                                                 self.drift) if p.self_calibrate else None)
        self.jumps: list[float] = []  #: headset times at which a relocalisation was detected
        self.rejected = 0
        self.last_t: float | None = None  #: headset time of the newest measurement used

    def reset(self, body_T_eye: FloatArray, clock: ClockModel | float = 0.0) -> None:
        self.measurements.calibrate(body_T_eye, clock)

    def add_frame(self, t: float, track_T_eye: FloatArray) -> None:
        self.measurements.add_frame(t, track_T_eye)
        if self.self_calibration is not None:
            self.self_calibration.add_frame(t, track_T_eye)

    def add_observation(self, capture_t: float, world_T_body: FloatArray,
                        corners: CornerView | None = None) -> None:
        if self.self_calibration is not None:
            new = self.self_calibration.add_observation(capture_t, world_T_body)
            if new is not None:
                self.measurements.calibrate(*new)
                self.restart()  # the new body_T_eye moves every measurement
                if self.adaptive is not None:
                    self.adaptive.restart()
        m = self.measurements.measure(capture_t, world_T_body, corners)
        if m is None:
            return
        if self.adaptive is not None:
            noise = self.adaptive.add(m.t, m.xyz, m.yaw, m.distance_m, m.cam_xyz)
            if noise is not None:
                self.noise = noise
                self.drift = noise.drift
        jumps = len(self.jumps)
        self.update(m)
        self.last_t = m.t
        if self.adaptive is not None and len(self.jumps) > jumps:
            self.adaptive.restart()  # differences across a relocalisation are no drift

    def status(self) -> BackendStatus:
        sc = self.self_calibration
        return BackendStatus(
            self.last_t, tuple(self.jumps), self.rejected, self.measurements.body_T_eye,
            self.measurements.clock_offset_s, sc.calibrations if sc else 0,
            tuple(sc.failures) if sc else (), self.noise)

    @abstractmethod
    def update(self, m: Measurement) -> None:
        """Fuse one measurement (reject it, or start a new segment at a relocalisation)."""

    def wants_corners(self) -> bool:
        """``pose_noise: pnp`` weighs a marker pose by its corners."""
        return self.params.pose_noise == "pnp"

    def pnp_covariance(self, m: Measurement) -> FloatArray | None:
        """With ``pose_noise: pnp``, covariance (4, 4) of a marker measurement's level
        alignment in the alignment's own tangent, ordered (yaw, x, y, z) as gtsam's Pose3
        tangent's last four, from its PnP's
        (:func:`~coloc_fg.backends.corner_factors.alignment_covariance`); None otherwise (or
        for a measurement without corners).

        The level measurement keeps the eye's position and heading: a PnP's error
        ``world_T_track @ exp(omega, rho)`` moves the eye (at ``cam_xyz`` in the track frame)
        by ``omega x cam_xyz + rho`` (in the alignment's frame) and its heading by ``l .
        omega`` (``l``: the heading's gradient; the z axis for a level eye); the heading's
        part of the move is then taken back out with the lever, as the measurement takes it
        (:meth:`LevelMeasurements.measure`)."""
        if self.params.pose_noise != "pnp" or m.corners is None or m.track_T_eye is None:
            return None
        world_T_track = geo.pose_from_xyz_yaw(m.xyz, m.yaw)
        cov = alignment_covariance(world_T_track, self.capture(m, moving=False), m.corners,
                                   self.params.corner_sigma_px)
        x_axis = (world_T_track @ m.track_T_eye)[:3, 0]  # the eye's, in the world
        grad = np.array([-x_axis[1], x_axis[0], 0.0]) / max(x_axis[0]**2 + x_axis[1]**2, 1e-12)
        heading = world_T_track[:3, :3].T @ (geo.skew(x_axis) @ grad)  # d heading / d omega
        L = np.zeros((4, 6))
        L[0, :3] = heading
        L[1:, :3] = -geo.skew(m.cam_xyz) @ (np.eye(3) - np.outer([0.0, 0.0, 1.0], heading))
        L[1:, 3:] = np.eye(3)
        return L @ cov @ L.T

    def capture(self, m: Measurement, moving: bool = True) -> Capture:
        """What a corner factor knows of a measurement with corners: the headset's pose at
        its capture instant, the eye's velocity then (zero unless ``moving``), the calibrated
        offset and the camera's focal lengths."""
        velocity = m.eye_velocity if moving else np.zeros(6)
        return Capture(geo.inverse(m.track_T_eye), velocity, self.measurements.body_T_eye,
                       m.corners.focal_px)

    def measurement_covariance(self, m: Measurement) -> FloatArray:
        """Covariance (4, 4) of a measurement's (x, y, z, yaw): ``noise``'s sigmas, the
        position's at the eye, its yaw's turning the alignment about the eye
        (:func:`~coloc_fg.drift.about_the_eye`); or its PnP's (:meth:`pnp_covariance`, its
        translation turned into the world)."""
        pnp = self.pnp_covariance(m)
        if pnp is not None:
            T = np.zeros((4, 4))
            T[:3, 1:] = geo.rot_z(m.yaw)
            T[3, 0] = 1.0
            return T @ pnp @ T.T
        n = self.noise
        return about_the_eye(np.array([n.meas_pos_m**2] * 3 + [np.radians(n.meas_yaw_deg) ** 2]),
                             m.yaw, m.cam_xyz)

    @abstractmethod
    def restart(self) -> None:
        """Forget the alignment estimate: the next measurement starts a new segment."""

