"""``gtsam_fixed_lag``: the alignment as a chain of gtsam states in a fixed-lag smoother.

Keyframes (every ``keyframe_s``, or sooner when the drift since the last may exceed a
measurement's noise ``keyframe_drift_sigmas`` times) hold the alignment ``world_T_track`` (a
Pose3 kept level: the measurements' roll and pitch are zero with tiny sigmas). Consecutive
keyframes are linked by ``BetweenFactorPose3`` (identity) whose noise is the drift model over
the time and distance between them, a full covariance that couples yaw with translation as a
map turning about the user's eye does (:meth:`coloc_fg.drift.DriftModel.covariance_tangent`);
each measurement is a ``PriorFactorPose3`` on its keyframe with a robust loss (Huber or Cauchy,
``robust``), its yaw error turning it about the eye it was made at.
``gtsam.IncrementalFixedLagSmoother`` keeps ``lag_s`` of history, so the cost of an update
stays flat however long the session runs. A relocalisation (``jump_after`` measurements in a
row beyond ``gate_sigma``) breaks the chain: the next keyframe starts a new segment without a
between factor. Drift and measurement noise are re-estimated from the measurements as they
come (``adaptive``, :mod:`.adaptive`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import geometry as geo
from ..drift import about_the_eye_tangent
from ..errors import ColocError
from ..factors import RobustLoss, robust_noise
from .level import LevelFilter, Measurement


class GtsamFixedLag(LevelFilter):
    name = "gtsam_fixed_lag"

    @dataclass(frozen=True)
    class Params(LevelFilter.Params):
        keyframe_s: float = 0.1  #: one state per this much time at most
        #: ... and a new one as soon as the drift since the last may exceed this many sigmas
        #: of a measurement (in position or yaw): a faster drift gets denser states
        keyframe_drift_sigmas: float = 2.0
        lag_s: float = 2.0  #: history the smoother keeps
        robust: RobustLoss = RobustLoss.HUBER
        level_sigma_deg: float = 0.01  #: how tightly roll and pitch are held at zero

        def __post_init__(self) -> None:
            super().__post_init__()
            if not 0 < self.level_sigma_deg <= 10.0:
                raise ValueError(f"level_sigma_deg must be in (0, 10] deg, got "
                                 f"{self.level_sigma_deg}")
            if not 0 < self.keyframe_s <= self.lag_s:
                raise ValueError("need 0 < keyframe_s <= lag_s")
            if not self.keyframe_drift_sigmas > 0:
                raise ValueError(f"keyframe_drift_sigmas must be > 0, got "
                                 f"{self.keyframe_drift_sigmas}")

    def __init__(self, params=None, drift=None):
        super().__init__(params, drift)
        import gtsam

        self.g = gtsam
        p = self.params
        self.smoother = gtsam.IncrementalFixedLagSmoother(p.lag_s, gtsam.ISAM2Params())
        self.key = -1
        self.key_t = 0.0
        self.walked = 0.0
        self.current = None  # (xyz, yaw) of the newest estimate
        self.pending = gtsam.NonlinearFactorGraph()
        self.pending_values = gtsam.Values()
        self.pending_stamps: dict[int, float] = {}
        self.suspects = 0
        self.new_segment = True

    def _measurement_noise(self, m: Measurement):
        """A measurement's noise: its yaw turns it about its eye
        (:func:`~coloc_fg.drift.about_the_eye_tangent`)."""
        n = self.noise
        var = np.array([n.meas_pos_m**2] * 3 + [np.radians(n.meas_yaw_deg) ** 2])
        return robust_noise(self.params.robust, about_the_eye_tangent(
            var, m.cam_xyz, np.radians(self.params.level_sigma_deg)))

    def _drifted(self, m: Measurement) -> bool:
        """Has the drift since the keyframe (by ``noise``) outgrown a measurement's sigma
        ``keyframe_drift_sigmas`` times?"""
        dt, n = m.t - self.key_t, self.noise
        k2 = self.params.keyframe_drift_sigmas ** 2
        return bool(self.drift.position_variance(dt, self.walked) > k2 * n.meas_pos_m**2
                    or self.drift.yaw_variance(dt, self.walked)
                    > k2 * np.radians(n.meas_yaw_deg) ** 2)

    def _pose3(self, xyz, yaw):
        g = self.g
        return g.Pose3(g.Rot3.Yaw(yaw), g.Point3(*xyz))

    def _new_key(self, m: Measurement, start: bool) -> None:
        g = self.g
        prev = self.key
        self.key += 1
        guess = (m.xyz, m.yaw) if start or self.current is None else self.current
        self.pending_values.insert(self.key, self._pose3(*guess))
        self.pending_stamps[self.key] = m.t
        if not start and prev >= 0:
            cov = self.drift.covariance_tangent(max(m.t - self.key_t, 1e-3), self.walked,
                                                m.cam_xyz,
                                                np.radians(self.params.level_sigma_deg))
            self.pending.add(g.BetweenFactorPose3(prev, self.key, g.Pose3(),
                                                  g.noiseModel.Gaussian.Covariance(cov)))
        self.key_t = m.t
        self.walked = 0.0

    def _flush(self) -> None:
        if self.pending.size() == 0:
            return
        try:
            self.smoother.update(self.pending, self.pending_values, self.pending_stamps)
        except RuntimeError as exc:  # gtsam: an ill-posed system (its message spans lines)
            raise ColocError(f"{self.name}: the smoother failed ({str(exc).split('.')[0]}); "
                             "check the backend's params") from None
        self.pending = self.g.NonlinearFactorGraph()
        self.pending_values = self.g.Values()
        self.pending_stamps = {}
        pose = self.smoother.calculateEstimatePose3(self.key)
        self.current = (np.asarray(pose.translation()), float(pose.rotation().yaw()))

    def restart(self) -> None:
        self.new_segment = True

    def update(self, m: Measurement) -> None:
        self.walked += m.distance_m
        if self.current is not None and not self.new_segment:
            xyz, yaw = self.current
            # the drift since the last estimate widens the gate
            q = self.drift.covariance_xyzyaw(max(m.t - self.key_t, 0.0), self.walked, yaw,
                                             m.cam_xyz)
            mv = np.diag(self.measurement_covariance(m))
            # the estimate's uncertainty (about a measurement's), the drift, the measurement
            sp = np.sqrt(mv[:3] + np.diag(q)[:3] + mv[:3])
            sy = np.sqrt(mv[3] + q[3, 3] + mv[3])
            far = np.any(np.abs(m.xyz - xyz) > self.params.gate_sigma * sp) or \
                abs(geo.wrap_angle(m.yaw - yaw)) > self.params.gate_sigma * sy
            if far:
                self.suspects += 1
                self.rejected += 1
                if self.suspects < self.params.jump_after:
                    return
                self.jumps.append(m.t)
                self.new_segment = True
            else:
                self.suspects = 0
        start = self.new_segment
        if start or m.t - self.key_t >= self.params.keyframe_s or self._drifted(m):
            self._flush()  # one smoother update per keyframe, with all its samples
            self._new_key(m, start)
            self.new_segment = False
            self.suspects = 0
        g = self.g
        self.pending.add(g.PriorFactorPose3(self.key, self._pose3(m.xyz, m.yaw),
                                            self._measurement_noise(m)))
        if self.current is None or start:
            self._flush()  # a first estimate at once

    def estimate(self):
        if self.current is None:
            return None
        return geo.pose_from_xyz_yaw(*self.current)
