"""``filterpy_kf``: a Kalman filter on the level alignment (x, y, z, yaw), with filterpy.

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

``factors: corners``: a marker measurement updates the filter with its corners instead of its
pose, an extended Kalman filter's update: each corner's reprojection miss
(:func:`~.corner_factors.misses`, pixel sigma ``corner_sigma_px`` or, with ``corner_noise:
learned``, as learned) linearised at the
estimate, each corner's variance divided by the weight its robust loss (``robust``) gives its
miss there. The session's corrections (:class:`~.level.LevelFilter`: the offset's tilt in
roll and pitch, ``refine_tilt``; the capture instants', ``refine_clock``; each fixed room
camera's pose, ``refine_cameras``) are states of the filter too, constant (no process noise),
each starting at the calibration's with the sigmas the params give (as gtsam_fixed_lag's
priors); the tilt and the cameras' corrections are kept as poses and the filter's states
for them are their errors, folded into them after each update (an error-state filter, so that
the Jacobians are exact). Relocalisations are found as without corners (the pose, or with
fixed cameras the level alignment the corners put on the refined cameras, gated); a restart
forgets the alignment, not the session's corrections.
"""

from __future__ import annotations

import numpy as np

from .. import geometry as geo
from ..factors import robust_weights
from .corner_factors import misses
from .level import LevelFilter, Measurement

#: the sigma of a restarted alignment's position [m] and yaw [rad] when its corners, not its
#: pose, are the measurement: the corners alone place it
_RESTART_SIGMA = 1.0


class FilterpyKf(LevelFilter):
    name = "filterpy_kf"

    def __init__(self, params=None, drift=None):
        super().__init__(params, drift)
        self.t: float | None = None
        self.suspects = 0
        #: where the session's corrections sit in the state (after x, y, z, yaw): the tilt's
        #: roll and pitch, the capture instants' correction, each refined camera's six
        self.tilt_at: int | None = None
        self.dt_at: int | None = None
        self.camera_at: dict[int, int] = {}
        self.kf = self._filter(4)

    @staticmethod
    def _filter(n: int):
        from filterpy.kalman import KalmanFilter

        kf = KalmanFilter(dim_x=n, dim_z=4)
        kf.F = np.eye(n)
        kf.H = np.eye(4, n)
        return kf

    def _grow(self, sigmas: np.ndarray) -> int:
        """Append states (errors of zero) with these sigmas to the filter; their index."""
        old = self.kf
        n = old.dim_x
        self.kf = self._filter(n + len(sigmas))
        self.kf.x[:n] = old.x
        self.kf.P[:n, :n] = old.P
        self.kf.P[n:, n:] = np.diag(np.square(sigmas))
        return n

    def _restart(self, m: Measurement) -> None:
        kf = self.kf
        kf.x[:4, 0] = np.r_[m.xyz, m.yaw]
        kf.P[:4, :] = 0.0
        kf.P[:, :4] = 0.0
        if self._with_corners(m):
            kf.P[:4, :4] = _RESTART_SIGMA**2 * np.eye(4)
            self._update_corners(m)
        else:
            kf.P[:4, :4] = self.measurement_covariance(m)
        self.t = m.t
        self.suspects = 0

    def restart(self) -> None:
        self.t = None

    def _with_corners(self, m: Measurement) -> bool:
        return m.corners is not None and self.corner_factors

    def update(self, m: Measurement) -> None:
        if self.t is None:
            self._restart(m)
            return
        dt = max(m.t - self.t, 0.0)
        kf = self.kf
        kf.Q = np.zeros((kf.dim_x, kf.dim_x))
        kf.Q[:4, :4] = self.drift.covariance_xyzyaw(dt, m.distance_m, float(kf.x[3, 0]),
                                                    m.cam_xyz) + 1e-14 * np.eye(4)
        kf.predict()
        xyz, yaw = self.gated(m, self.estimate())
        z = np.r_[xyz, kf.x[3, 0] + geo.wrap_angle(yaw - kf.x[3, 0])]
        R = self.measurement_covariance(m)
        s = kf.P[:4, :4] + R
        y = z - kf.x[:4, 0]
        if np.any(np.abs(y) > self.params.gate_sigma * np.sqrt(np.diag(s))):
            self.suspects += 1
            self.rejected += 1
            if self.suspects >= self.params.jump_after:
                self.jumps.append(m.t)
                self._restart(m)
            self.t = m.t
            return
        self.suspects = 0
        if self._with_corners(m):
            self._update_corners(m)
        else:
            kf.update(z.reshape(4, 1), R, np.eye(4, kf.dim_x))
        self.t = m.t

    def _session_states(self, m: Measurement) -> None:
        """Put the session's corrections the measurement's corners see in the state, the
        first time (with the sigmas of gtsam_fixed_lag's priors)."""
        p = self.params
        if p.refine_tilt and self.tilt_at is None:
            self.tilt = np.eye(4)
            self.tilt_at = self._grow(np.full(2, np.radians(p.tilt_sigma_deg)))
        if p.refine_clock and self.dt_at is None:
            self.dt = 0.0
            self.dt_at = self._grow(np.array([p.clock_sigma_ms / 1000.0]))
        if p.refine_cameras and m.corners.camera is not None:
            for c in map(int, np.unique(m.corners.camera)):
                if c not in self.camera_at:
                    self.camera_corrections[c] = np.eye(4)
                    self.camera_at[c] = self._grow(p.camera_sigmas)

    def _update_corners(self, m: Measurement) -> None:
        """The extended Kalman filter's update with the measurement's corners (module
        docstring)."""
        self._session_states(m)
        kf, p, corners = self.kf, self.params, m.corners
        x = kf.x[:, 0]
        world_T_track = geo.pose_from_xyz_yaw(x[:3], x[3])
        tilt, dt, correction = self.corrections(corners)
        r, d_x, d_tilt, d_dt, d_cam = misses(world_T_track, tilt, dt, self.capture(m), corners,
                                             correction)
        H = np.zeros((*r.shape, kf.dim_x))
        # x, y, z move the alignment in the world (gtsam's tangent: in its own frame); the
        # yaw turns it about its own z, the world's
        H[:, :, :3] = d_x[:, :, 3:] @ world_T_track[:3, :3].T
        H[:, :, 3] = d_x[:, :, 2]
        if self.tilt_at is not None:
            H[:, :, self.tilt_at:self.tilt_at + 2] = d_tilt[:, :, :2]
        if self.dt_at is not None:
            H[:, :, self.dt_at] = d_dt[:, :, 0]
        if corners.camera is not None:
            for c, at in self.camera_at.items():
                rows = corners.camera == c
                H[rows, :, at:at + 6] = d_cam[rows]
        sigma_px = self.corner_sigma_px
        weights = robust_weights(p.robust, np.linalg.norm(r, axis=1) / sigma_px)
        variance = np.repeat(sigma_px**2 / np.maximum(weights, 1e-6), 2)
        H = H.reshape(-1, kf.dim_x)
        # the misses, linear about the estimate x: r + H (x' - x); the update drives them to 0
        kf.update((H @ x - r.ravel()).reshape(-1, 1), np.diag(variance), H)
        self.corners_added += len(r)
        self._fold()

    def _fold(self) -> None:
        """The tilt's and the cameras' errors into their poses (the error states back to
        zero); the capture instants' correction is the state itself."""
        x = self.kf.x[:, 0]
        if self.tilt_at is not None:
            i = self.tilt_at
            self.tilt = self.tilt @ geo.exp(np.r_[x[i:i + 2], 0.0, 0.0, 0.0, 0.0])
            x[i:i + 2] = 0.0
        if self.dt_at is not None:
            self.dt = float(x[self.dt_at])
        for c, i in self.camera_at.items():
            self.camera_corrections[c] = self.camera_corrections[c] @ geo.exp(x[i:i + 6])
            x[i:i + 6] = 0.0

    def estimate(self):
        if self.t is None:
            return None
        x = self.kf.x[:, 0]
        return geo.pose_from_xyz_yaw(x[:3], float(x[3]))
