"""``filterpy_kf``: a linear Kalman filter on the level alignment (x, y, z, yaw), with filterpy.

The classic baseline: a random-walk state whose process noise is the drift model over the time
and distance since the previous measurement (with the yaw-translation coupling of a map that
turns about the user's eye, :meth:`coloc_fg.drift.DriftModel.covariance_xyzyaw`); each
measurement observes the state directly (the yaw innovation wrapped to [-pi, pi)), its yaw
error turning it about the eye it was made at (as the drift does), so the filter is linear:
filterpy's ``KalmanFilter``. Drift and measurement noise are re-estimated from the measurements
as they come (``adaptive``, :mod:`.adaptive`). (Until version 0.1 it was called
``filterpy_ekf``.) A measurement more than ``gate_sigma`` standard deviations off in any
component is rejected (a marker swap); ``jump_after`` rejections in a row mean the headset
relocalised: the filter restarts from the measurement.
"""

from __future__ import annotations

import numpy as np

from .. import geometry as geo
from .level import LevelFilter, Measurement


class FilterpyKf(LevelFilter):
    name = "filterpy_kf"

    def __init__(self, params=None, drift=None):
        super().__init__(params, drift)
        from filterpy.kalman import KalmanFilter

        self.kf = KalmanFilter(dim_x=4, dim_z=4)
        self.kf.F = np.eye(4)
        self.kf.H = np.eye(4)
        self.t: float | None = None
        self.suspects = 0

    def _restart(self, m: Measurement) -> None:
        self.kf.x = np.r_[m.xyz, m.yaw].reshape(4, 1)
        self.kf.P = self.measurement_covariance(m)
        self.t = m.t
        self.suspects = 0

    def restart(self) -> None:
        self.t = None

    def update(self, m: Measurement) -> None:
        if self.t is None:
            self._restart(m)
            return
        dt = max(m.t - self.t, 0.0)
        self.kf.Q = self.drift.covariance_xyzyaw(dt, m.distance_m, float(self.kf.x[3, 0]),
                                                 m.cam_xyz) + 1e-14 * np.eye(4)
        self.kf.predict()
        z = np.r_[m.xyz, self.kf.x[3, 0] + geo.wrap_angle(m.yaw - self.kf.x[3, 0])]
        self.kf.R = self.measurement_covariance(m)
        s = self.kf.P + self.kf.R
        y = z - self.kf.x[:, 0]
        if np.any(np.abs(y) > self.params.gate_sigma * np.sqrt(np.diag(s))):
            self.suspects += 1
            self.rejected += 1
            if self.suspects >= self.params.jump_after:
                self.jumps.append(m.t)
                self._restart(m)
            self.t = m.t
            return
        self.suspects = 0
        self.kf.update(z.reshape(4, 1))
        self.t = m.t

    def estimate(self):
        if self.t is None:
            return None
        x = self.kf.x[:, 0]
        return geo.pose_from_xyz_yaw(x[:3], float(x[3]))
