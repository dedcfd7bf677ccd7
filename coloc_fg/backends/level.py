"""The base class of the built-in backends: it turns reference measurements into the level
alignment each implies (:mod:`.measurements`) and feeds them to :meth:`LevelFilter.update`
(what a subclass implements: fuse them with the drift model, reject outliers, detect
relocalisations), with the noise it weighs them by (``noise``: drift model and measurement
sigmas) estimated online from the measurements by default (``adaptive``, :mod:`.adaptive`),
or, for a marker measurement with ``pose_noise: pnp``, its own covariance from its corners
(:meth:`LevelFilter.pnp_covariance`; each corner's pixel sigma fixed, or learned from the
corners' misses with ``corner_noise: learned``, :class:`~.adaptive.CornerSigmaEstimator`),
and optionally with self-calibration
(:class:`~coloc_fg.backends.self_calibration.SelfCalibration`).

With ``factors: corners`` a marker measurement's corners enter instead of its pose
(:mod:`.corner_factors`); the calibration's errors that the corners see and a level alignment
cannot absorb are then states of the whole session, kept here whatever the backend does
with them (:class:`LevelFilter`'s ``tilt``, ``dt`` and ``camera_corrections``): a correction
of the camera's tilt (``refine_tilt``), of the capture instants (``refine_clock``) and of each
fixed room camera's calibrated pose (``refine_cameras``).
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .. import geometry as geo
from ..clock import ClockModel
from ..corners import CornerView
from ..drift import DriftModel, about_the_eye
from ..factors import RobustLoss
from ..geometry import FloatArray
from .adaptive import CornerSigmaEstimator, NoiseEstimate, NoiseEstimator
from .base import Backend, BackendStatus
from .corner_factors import Capture, alignment_covariance, level_alignment, misses
from .measurements import HeadsetBuffer, LevelMeasurements, Measurement
from .self_calibration import SelfCalibration

# the measurements are the backends' public interface (plugins import them from here)
__all__ = ["HeadsetBuffer", "LevelFilter", "LevelMeasurements", "Measurement"]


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
        #: a corner's sigma is ``corner_sigma_px`` throughout (``fixed``), or (``learned``)
        #: starts there and is re-estimated from the misses of the corners fused, at the
        #: estimate, over ``adapt_window_s``, every ``adapt_every_s``
        #: (:class:`~.adaptive.CornerSigmaEstimator`): what they scatter by (the detector's
        #: noise, the headset's jitter; a calibration's error moves an image's corners
        #: together, and little of it shows there)
        corner_noise: Literal["fixed", "learned"] = "fixed"
        #: the robust loss of each corner (``corners``; gtsam_fixed_lag: and of each pose)
        robust: RobustLoss = RobustLoss.HUBER
        #: how a marker measurement enters: its ``pose``, or its ``corners`` (a reprojection
        #: residual each, :mod:`.corner_factors`; with the session's corrections below)
        factors: Literal["pose", "corners"] = "pose"
        #: ``corners``: estimate the tilt of ``eye_T_camera`` too, within this of the
        #: calibration's
        refine_tilt: bool = True
        tilt_sigma_deg: float = 0.5
        #: ``corners``: correct the calibrated clock offset too, within this of it [ms]
        refine_clock: bool = True
        clock_sigma_ms: float = 20.0
        #: ``corners`` of fixed cameras (``room_cameras``): correct each camera's calibrated
        #: room pose too, within these of it (sigma per axis)
        refine_cameras: bool = True
        camera_sigma_m: float = 0.002
        camera_sigma_deg: float = 0.1

        @property
        def camera_sigmas(self) -> FloatArray:
            """The sigmas (6,) of a camera's correction: rotation [rad], position [m]."""
            return np.r_[[np.radians(self.camera_sigma_deg)] * 3, [self.camera_sigma_m] * 3]

        def __post_init__(self) -> None:
            if self.factors not in ("pose", "corners"):
                raise ValueError(f"factors must be 'pose' or 'corners', got {self.factors!r}")
            for name, most in (("tilt_sigma_deg", 10.0), ("clock_sigma_ms", 1000.0),
                               ("camera_sigma_m", 1.0), ("camera_sigma_deg", 10.0)):
                if not 0 < getattr(self, name) <= most:
                    raise ValueError(f"{name} must be in (0, {most:g}], got "
                                     f"{getattr(self, name)}")
            if self.factors == "corners" and self.self_calibrate:
                raise ValueError("factors 'corners' and self_calibrate do not go together: "
                                 "with corners, refine_tilt corrects the camera's offset")
            if self.pose_noise not in ("learned", "pnp"):
                raise ValueError(f"pose_noise must be 'learned' or 'pnp', got "
                                 f"{self.pose_noise!r}")
            if self.corner_noise not in ("fixed", "learned"):
                raise ValueError(f"corner_noise must be 'fixed' or 'learned', got "
                                 f"{self.corner_noise!r}")
            if self.corner_noise == "learned" and self.factors != "corners" \
                    and self.pose_noise != "pnp":
                raise ValueError("corner_noise 'learned' needs the corners: factors "
                                 "'corners' or pose_noise 'pnp'")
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
        #: ``corner_noise: learned``: the corners' sigma as learned
        self.corner_sigma = (CornerSigmaEstimator(p.corner_sigma_px, p.adapt_window_s,
                                                  p.adapt_every_s)
                             if p.corner_noise == "learned" else None)
        self.self_calibration = (SelfCalibration(p.calibrate_window_s, p.calibrate_every_s,
                                                 self.drift) if p.self_calibrate else None)
        self.jumps: list[float] = []  #: headset times at which a relocalisation was detected
        self.rejected = 0
        self.last_t: float | None = None  #: headset time of the newest measurement used
        #: the session's corrections of the calibration (``factors: corners``), once the
        #: backend estimates them: the offset's tilt (``refine_tilt``; (4, 4), in the eye's
        #: frame), the capture instants' correction [s] (``refine_clock``), and each fixed
        #: camera's correction of its calibrated pose (``refine_cameras``; by its index:
        #: ``camera_T_world = correction @ calibrated``)
        self.tilt: FloatArray | None = None
        self.dt: float | None = None
        self.camera_corrections: dict[int, FloatArray] = {}
        self.corners_added = 0  #: corners the backend used (``factors: corners``)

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
        jumps, rejected = len(self.jumps), self.rejected
        corner_misses = self._corner_misses(m)
        self.update(m)
        self.last_t = m.t
        if corner_misses is not None and self.rejected == rejected and len(self.jumps) == jumps:
            self.corner_sigma.add(m.t, corner_misses)  # of a measurement fused
        if self.adaptive is not None and len(self.jumps) > jumps:
            self.adaptive.restart()  # differences across a relocalisation are no drift

    @property
    def corner_sigma_px(self) -> float:
        """A corner's pixel sigma now: ``corner_sigma_px``, or as learned."""
        if self.corner_sigma is not None:
            return self.corner_sigma.sigma_px
        return self.params.corner_sigma_px

    def _corner_misses(self, m: Measurement) -> FloatArray | None:
        """``corner_noise: learned``: the misses [px] (K, 2) of a measurement's corners at
        the estimate before it is fused, on the session's corrections; None without corners
        or an estimate."""
        if self.corner_sigma is None or m.corners is None or m.track_T_eye is None:
            return None
        world_T_track = self.estimate()
        if world_T_track is None:
            return None
        tilt, dt, correction = self.corrections(m.corners)
        return misses(world_T_track, tilt, dt, self.capture(m), m.corners, correction)[0]

    def status(self) -> BackendStatus:
        """With ``refine_tilt`` and ``refine_clock``, the calibration as corrected (the room
        cameras' corrections: :attr:`camera_corrections`)."""
        sc = self.self_calibration
        body_T_eye = self.measurements.body_T_eye
        if self.tilt is not None:
            body_T_eye = body_T_eye @ geo.inverse(self.tilt)
        clock_offset_s = self.measurements.clock_offset_s
        if self.dt is not None:  # captured dt later on the headset's clock: offset - dt
            clock_offset_s -= self.dt
        return BackendStatus(
            self.last_t, tuple(self.jumps), self.rejected, body_T_eye, clock_offset_s,
            sc.calibrations if sc else 0, tuple(sc.failures) if sc else (), self.noise,
            self.corner_sigma_px if self.wants_corners() else None)

    @abstractmethod
    def update(self, m: Measurement) -> None:
        """Fuse one measurement (reject it, or start a new segment at a relocalisation)."""

    @property
    def corner_factors(self) -> bool:
        """Do marker measurements enter as their corners (``factors: corners``)?"""
        return self.params.factors == "corners"

    def wants_corners(self) -> bool:
        """``factors: corners`` uses them, ``pose_noise: pnp`` weighs a marker pose by them."""
        return self.corner_factors or self.params.pose_noise == "pnp"

    def gated(self, m: Measurement, world_T_track: FloatArray) -> tuple[FloatArray, float]:
        """What the gate compares with the estimate ``world_T_track``: the measurement's level
        alignment, or for fixed cameras' corners the one they put on the cameras as refined
        (the fused pose rests on them as calibrated, and the difference is no
        relocalisation; :func:`~.corner_factors.level_alignment` from the estimate)."""
        if m.corners is None or m.corners.camera_T_world is None or not self.corner_factors:
            return m.xyz, m.yaw
        tilt, dt, correction = self.corrections(m.corners)
        return level_alignment(world_T_track, tilt, dt, self.capture(m), m.corners, correction)

    def corrections(self, corners: CornerView
                    ) -> tuple[FloatArray, float, FloatArray | None]:
        """The session's corrections as a corner model takes them for these corners: the
        tilt (the identity before it is estimated), the capture instants' correction (zero),
        and each corner's camera's correction (K, 4, 4; None without refined cameras)."""
        correction = None
        if self.camera_corrections and corners.camera is not None:
            correction = np.array([self.camera_corrections.get(int(c), np.eye(4))
                                   for c in corners.camera])
        return (self.tilt if self.tilt is not None else np.eye(4), self.dt or 0.0,
                correction)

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
                                   self.corner_sigma_px)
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

