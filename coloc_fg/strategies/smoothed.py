"""``smoothed``: move the applied origin toward a backend's estimate at a bounded rate.

The backend (``filterpy_kf`` or ``gtsam_fixed_lag``, or any registered one) fuses every
measurement of the reference, paired with the headset's pose at the measurement's *capture*
time, into an estimate of the drifting alignment ``world_T_track``; latency therefore does not
bias it. At every frame the
applied origin moves toward that estimate by at most ``max_translation_mps`` and
``max_rotation_dps`` (per second), so no correction shows as a jump. With ``while_moving``, the
budget scales with how the user moves or turns, as redirected walking does: up to
``translation_gain`` of the head's own speed and ``rotation_gain`` of its own turn rate
(thresholds below detection: Steinicke et al. 2010, translation gains -14 %/+26 %, rotation
gains -20 %/+49 %), plus the small ``*_rate`` floor when still (a reported motion faster than
a head moves is a relocalisation, and earns no budget). With ``follow_drift``, the budget
(floors and gains) grows with the drift the backend sees (its ``noise``, adaptive by default),
by the drift's sigma over a second and a metre walked against a Quest 2's
(:class:`~coloc_fg.drift.DriftModel`'s defaults, which the rates above are set for), up to the
gains' detection thresholds (``max_translation_gain``, ``max_rotation_gain``: the smaller
of Steinicke's bounds, 14 % and 20 %), never below the rates above. A correction larger than
``snap_m`` (a relocalisation far beyond any gain) is applied at once, as a blink would hide it
(Langbehn et al. 2018: 4-9 cm, 2-5 degrees).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import geometry as geo
from ..backends import make_backend
from ..backends import registry as backends
from ..drift import DriftModel
from ..errors import ColocError, ConfigError
from ..params import build_dataclass, to_plain
from .base import Frame, OriginUpdate, SessionContext, Strategy


class Smoothed(Strategy):
    name = "smoothed"

    @dataclass(frozen=True)
    class Params:
        backend: str = "gtsam_fixed_lag"
        backend_params: dict[str, Any] = field(default_factory=dict)
        max_translation_mps: float = 0.005  #: correction rate when still [m/s]
        max_rotation_dps: float = 0.2  #: correction rate when still [deg/s]
        while_moving: bool = True
        translation_gain: float = 0.1  #: extra correction, fraction of the head's speed
        rotation_gain: float = 0.1  #: extra correction, fraction of the head's turn rate
        #: scale the budget with the drift the backend estimates (see the module docstring),
        #: by at most ``max_translation_gain / translation_gain`` (the gain's detection
        #: threshold) and ``max_rotation_gain / rotation_gain``
        follow_drift: bool = True
        max_translation_gain: float = 0.14
        max_rotation_gain: float = 0.2
        snap_m: float = 0.5  #: apply a correction larger than this at once (always level)
        #: reported head motion faster than this is a tracking jump, not motion that could
        #: hide a correction (a relocalisation moves the reported pose by centimetres at once)
        max_head_speed_mps: float = 3.0
        max_head_turn_dps: float = 600.0
        #: an ORACLE, never a default: on simulated runs the backend is handed the drift the
        #: simulator draws and a measurement's true noise, fixed (``backend_params``'s
        #: ``drift``, ``meas_pos_m``, ``meas_yaw_deg``; ``adaptive: false``; see
        #: ``experiment.cell.with_oracle``), so that the cost of not knowing them can be
        #: measured; refused with recordings
        oracle: bool = False

        def __post_init__(self) -> None:
            for key in ("max_translation_mps", "max_rotation_dps", "translation_gain",
                        "rotation_gain", "snap_m", "max_head_speed_mps", "max_head_turn_dps",
                        "max_translation_gain", "max_rotation_gain"):
                if getattr(self, key) < 0:
                    raise ValueError(f"{key} must be >= 0, got {getattr(self, key)}")

    @classmethod
    def build_params(cls, data: dict[str, Any] | None, path: str = "params") -> Params:
        """The params, with ``backend`` looked up and ``backend_params`` checked against its
        ``Params`` (an error names ``path.backend`` or ``path.backend_params.KEY``)."""
        params = super().build_params(data, path)
        try:
            backend = backends.get(params.backend)
        except ColocError as exc:
            raise ConfigError(f"{path}.backend: {exc}") from None
        checked = build_dataclass(backend.Params, params.backend_params,
                                  f"{path}.backend_params")
        if params.oracle and not hasattr(checked, "drift"):
            raise ConfigError(f"{path}.oracle: backend {params.backend!r} takes no drift "
                              "model (backend_params.drift) to hand the truth to")
        return dataclasses.replace(params, backend_params=to_plain(checked))

    def reset(self, context: SessionContext) -> None:
        super().reset(context)
        self.backend = make_backend(self.params.backend, self.params.backend_params,
                                    key="params.backend_params")
        self.backend.reset(context.body_T_eye, context.clock)
        self.prev_cam: np.ndarray | None = None
        self.prev_t: float | None = None
        self.last_origin: np.ndarray | None = None
        self.budget = (1.0, 1.0)  #: the budget's factors (translation, rotation) now
        self.budget_checked: float | None = None

    def _feed(self, frame: Frame) -> None:
        self.backend.add_frame(frame.t, frame.track_T_eye)
        s = frame.new_samples
        corners = s.corners if s.corners is not None and self.backend.wants_corners() else None
        for k in range(len(s)):
            # a backend that wants no corners is called as one written before them
            extra = {} if corners is None else {"corners": corners.view(k)}
            self.backend.add_observation(float(s.capture_stamps[k]), s.world_T_body[k], **extra)

    def start(self, frame: Frame) -> np.ndarray:
        """First TRACK: the estimate (or the paper's alignment). Back from ERROR: keep the
        origin shown so far; the bounded correction catches up, with no jump."""
        self._feed(frame)
        self.prev_cam, self.prev_t = frame.track_T_eye, frame.t
        if self.last_origin is not None:
            return self.last_origin
        est = self.backend.estimate()
        self.last_origin = est if est is not None else self.align(frame)
        return self.last_origin

    def step(self, frame: Frame, world_T_track) -> OriginUpdate:
        self._feed(frame)
        self.last_origin = world_T_track
        target = self.backend.estimate()
        cam = frame.track_T_eye
        prev_cam, prev_t = self.prev_cam, self.prev_t
        self.prev_cam, self.prev_t = cam, frame.t
        if target is None or prev_t is None or frame.t <= prev_t:
            return OriginUpdate(world_T_track)
        dt = frame.t - prev_t
        p = self.params
        speed = math.dist(cam[:3, 3], prev_cam[:3, 3]) / dt
        turn = math.degrees(abs(geo.wrap_angle(geo.heading(cam) - geo.heading(prev_cam)))) \
            / dt
        if speed > p.max_head_speed_mps or turn > p.max_head_turn_dps:
            speed = turn = 0.0  # a jump of the tracking, not the head moving
        # level origins: (yaw, t); the eye is shown at Rz(yaw) p_cam + t
        yaw_o, yaw_t = geo.heading(world_T_track), geo.heading(target)
        p_cam = cam[:3, 3]
        eye_now = geo.rotate_z(yaw_o, p_cam) + world_T_track[:3, 3]
        eye_goal = geo.rotate_z(yaw_t, p_cam) + target[:3, 3]
        d_pos = eye_goal - eye_now
        dist = math.sqrt(float(d_pos @ d_pos))
        if dist > p.snap_m:
            self.last_origin = target
            return OriginUpdate(target, corrected=True, reason=f"snap {dist:.3f} m")
        f_t, f_r = self._budget(frame.t)
        v_max = f_t * (p.max_translation_mps
                       + (p.translation_gain * speed if p.while_moving else 0.0))
        w_max = f_r * math.radians(p.max_rotation_dps
                                   + (p.rotation_gain * turn if p.while_moving else 0.0))
        d_yaw = geo.wrap_angle(yaw_t - yaw_o)
        new_yaw = yaw_o + max(-w_max * dt, min(w_max * dt, d_yaw))
        step = d_pos if dist <= v_max * dt else d_pos * (v_max * dt / dist)
        # the eye moves by ``step`` exactly; the origin turns about it
        new_t = eye_now + step - geo.rotate_z(new_yaw, p_cam)
        self.last_origin = geo.pose_from_xyz_yaw(new_t, new_yaw)
        return OriginUpdate(self.last_origin)

    def _budget(self, t: float) -> tuple[float, float]:
        """The budget's factors (translation, rotation), from the backend's drift (checked
        once a second)."""
        p = self.params
        if not p.follow_drift or (self.budget_checked is not None
                                  and t < self.budget_checked + 1.0):
            return self.budget
        self.budget_checked = t
        noise = self.backend.status().noise
        if noise is None:
            return self.budget
        quest2, now = DriftModel(), noise.drift
        pos = math.sqrt(now.position_variance(1.0, 1.0)
                        / max(quest2.position_variance(1.0, 1.0), 1e-18))
        yaw = math.sqrt(now.yaw_variance(1.0, 1.0) / max(quest2.yaw_variance(1.0, 1.0), 1e-18))
        cap_t = max(1.0, p.max_translation_gain / p.translation_gain) \
            if p.translation_gain > 0 else 1.0
        cap_r = max(1.0, p.max_rotation_gain / p.rotation_gain) if p.rotation_gain > 0 else 1.0
        self.budget = (min(max(pos, 1.0), cap_t), min(max(yaw, 1.0), cap_r))
        return self.budget
