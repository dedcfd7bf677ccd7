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

``pose_noise: pnp`` (:class:`~.level.LevelFilter`): a marker pose's prior has the pose's own
covariance from its corners instead of the learned noise, roll and pitch held level.
``factors: corners``: a marker measurement enters as its corners instead of its pose, one
reprojection residual per corner (:mod:`.corner_factors`, pixel sigma ``corner_sigma_px``,
or with ``corner_noise: learned`` the sigma learned from the corners' misses when the image
arrives; the same robust loss, per corner), and each keyframe gets a prior that holds only
its roll and pitch at zero.
A level alignment cannot absorb an error in the camera's tilt as a pose's discarded roll and
pitch do (0.05 degrees off moves a marker 3 m away by 2.6 mm), so the tilt of the calibrated
``eye_T_camera`` is an unknown of the graph too (``refine_tilt``): a correction in the eye's
frame, one state for the whole session kept in the smoother's window, free in roll and
pitch within ``tilt_sigma_deg`` and held in yaw and position (which the drifting alignment
would take up). So, for the same reason, is a correction of the calibrated clock offset
(``refine_clock``, within ``clock_sigma_ms``): a capture instant a few milliseconds off
tilts the camera by the head's turn in that time. Corners that fixed cameras in the room
saw (``room_cameras``, the cube on the headset) go through each camera's calibrated room
pose, whose error (a millimetre and 0.05 degrees shift a cube 4 m away by 4 mm, a different
way in each camera) no alignment can absorb: each camera's correction of its pose is a
session state too (``refine_cameras``, within ``camera_sigma_m`` and ``camera_sigma_deg``
per axis), seen across as the cameras see the same cube. The pose still gates and detects
relocalisations (fixed cameras' corners: the level alignment they put on the cameras as
refined, :func:`~.corner_factors.level_alignment`, since the fused pose rests on them as
calibrated), and measurements without corners (mocap) still enter as poses.

gtsam's smoother fails in its own bookkeeping on some graphs of many segments that share the
session's states (``BOOKKEEPING``); the backend then starts a new one from its estimates and
their marginals (:meth:`GtsamFixedLag._restart`) and warns.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .. import geometry as geo
from ..drift import about_the_eye_tangent
from ..errors import ColocError
from ..factors import robust_noise
from .corner_factors import Unknown, corner_factor
from .level import LevelFilter, Measurement

#: the sigma of a keyframe's x, y, z [m] and yaw [rad] in the prior that holds it level (none)
_FREE = 1e3
#: the sigma of the tilt's yaw [rad] and position [m] (``refine_tilt``): held
_HELD = 1e-5
#: what gtsam's fixed-lag smoother says when its marginalisation's own bookkeeping fails on
#: a graph that is well posed (on some graphs of many segments that share the session's
#: states; borglab/gtsam#1890, #2478): the backend starts a new smoother (:meth:`_restart`)
BOOKKEEPING = ("from the variable index that are not unused", "is not in this VectorValues")


def _first_sentence(exc: Exception) -> str:
    """gtsam's message's first sentence, on one line (its messages span lines)."""
    return " ".join(str(exc).split(".")[0].split())


class GtsamFixedLag(LevelFilter):
    name = "gtsam_fixed_lag"

    @dataclass(frozen=True)
    class Params(LevelFilter.Params):
        keyframe_s: float = 0.1  #: one state per this much time at most
        #: ... and a new one as soon as the drift since the last may exceed this many sigmas
        #: of a measurement (in position or yaw): a faster drift gets denser states
        keyframe_drift_sigmas: float = 2.0
        lag_s: float = 2.0  #: history the smoother keeps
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
        #: the keys of the session's corrections (``refine_tilt``, ``refine_clock``)
        self.tilt_key = gtsam.symbol("c", 0)
        self.dt_key = gtsam.symbol("d", 0)
        #: headset times [s] at which gtsam's smoother failed and a new one took over
        self.restarts: list[float] = []
        #: the marginal covariances for a restart, by key: the session's states' and the
        #: newest keyframe's, whose key is ``_solved`` (:meth:`_remember`)
        self._marginals: dict[int, np.ndarray] = {}
        self._solved: int | None = None

    def _measurement_noise(self, m: Measurement):
        """A measurement's noise: its yaw turns it about its eye
        (:func:`~coloc_fg.drift.about_the_eye_tangent`); or its PnP's (``pose_noise: pnp``),
        roll and pitch held level."""
        level = np.radians(self.params.level_sigma_deg)
        pnp = self.pnp_covariance(m)
        if pnp is not None:
            cov = np.zeros((6, 6))
            cov[0, 0] = cov[1, 1] = level**2
            cov[2:, 2:] = pnp
            return robust_noise(self.params.robust, cov)
        n = self.noise
        var = np.array([n.meas_pos_m**2] * 3 + [np.radians(n.meas_yaw_deg) ** 2])
        return robust_noise(self.params.robust, about_the_eye_tangent(var, m.cam_xyz, level))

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
        if self.corner_factors:  # held level: corners constrain all six degrees
            level = np.radians(self.params.level_sigma_deg)
            self.pending.add(g.PriorFactorPose3(self.key, self._pose3(*guess),
                                                g.noiseModel.Diagonal.Sigmas(
                                                    np.array([level, level] + [_FREE] * 4))))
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
        # the session's states stay in the window: stamped with every update, so that no
        # gap in the measurements (longer than the lag) marginalises them
        newest = max(self.pending_stamps.values(), default=self.key_t)
        for key in self._session_keys():
            self.pending_stamps[key] = newest
        try:
            self.smoother.update(self.pending, self.pending_values, self.pending_stamps)
        except (RuntimeError, ValueError) as exc:  # gtsam: an ill-posed system, or its
            # marginalisation's bookkeeping failing
            first = _first_sentence(exc)
            if not (any(text in first for text in BOOKKEEPING) and self._can_restart()):
                raise ColocError(f"{self.name}: the smoother failed ({first}); check the "
                                 "backend's params") from None
            self._restart(newest, first)
        self.pending = self.g.NonlinearFactorGraph()
        self.pending_values = self.g.Values()
        self.pending_stamps = {}
        pose = self.smoother.calculateEstimatePose3(self.key)
        self.current = (np.asarray(pose.translation()), float(pose.rotation().yaw()))
        if self.tilt is not None:
            self.tilt = self.smoother.calculateEstimatePose3(self.tilt_key).matrix()
        if self.dt is not None:
            self.dt = float(self.smoother.calculateEstimateVector(self.dt_key)[0])
        for c in self.camera_corrections:
            self.camera_corrections[c] = self.smoother.calculateEstimatePose3(
                self._camera_key(c)).matrix()
        self._remember()

    def _session_keys(self) -> list[int]:
        """The keys of the session's states: the tilt, the clock's correction, the cameras'."""
        keys = [key for key, state in ((self.tilt_key, self.tilt), (self.dt_key, self.dt))
                if state is not None]
        return keys + [self._camera_key(c) for c in self.camera_corrections]

    def _session_values(self) -> dict:
        """The session's states by key, at their estimates, as gtsam values."""
        g = self.g
        values = {}
        if self.tilt is not None:
            values[self.tilt_key] = g.Pose3(self.tilt)
        if self.dt is not None:
            values[self.dt_key] = np.array([self.dt])
        for c, correction in self.camera_corrections.items():
            values[self._camera_key(c)] = g.Pose3(correction)
        return values

    def _remember(self) -> None:
        """With the session's states (corners), their and the newest keyframe's marginal
        covariances after every update, for :meth:`_restart`."""
        session = self._session_keys()
        if not session:
            return  # poses alone: no state spans segments, and no such failure was seen
        marginal = self.smoother.marginalCovariance
        self._marginals = {key: marginal(key) for key in (*session, self.key)}
        self._solved = self.key

    def _can_restart(self) -> bool:
        """Does :meth:`_restart` have every state the pending factors rest on?"""
        keys = self.pending.keys()  # held: iterating gtsam's temporary KeySet crashes
        return all(self.pending_values.exists(k) or k in self._marginals for k in list(keys))

    def _restart(self, newest: float, why: str) -> None:
        """A new smoother in place of one whose own bookkeeping failed (``BOOKKEEPING``) as
        it took the pending factors: they go into the new one, and the states they rest on
        that it does not have (the keyframe before them, the session's states) at their last
        estimates, each with a prior of its marginal covariance after the last update (what
        was learned of them is kept; how they were correlated is not). Warns once per backend;
        the headset times of the restarts are in :attr:`restarts`."""
        g, p = self.g, self.params
        self.restarts.append(newest)
        if len(self.restarts) == 1:
            warnings.warn(f"{self.name}: gtsam's fixed-lag smoother failed ({why}) at t = "
                          f"{newest:.3f} s; started a new one from the estimate", stacklevel=2)
        self.smoother = g.IncrementalFixedLagSmoother(p.lag_s, g.ISAM2Params())
        session = self._session_values()
        keys = self.pending.keys()  # held: iterating gtsam's temporary KeySet crashes
        for key in list(keys):
            if self.pending_values.exists(key):
                continue
            value = self._pose3(*self.current) if key == self._solved else session[key]
            cov = self._marginals[key]
            self.pending_values.insert(key, value)
            prior = g.PriorFactorPose3 if isinstance(value, g.Pose3) else g.PriorFactorVector
            self.pending.add(prior(key, value, g.noiseModel.Gaussian.Covariance(cov)))
            self.pending_stamps[key] = newest
        try:
            self.smoother.update(self.pending, self.pending_values, self.pending_stamps)
        except (RuntimeError, ValueError) as exc:
            first = _first_sentence(exc)
            raise ColocError(f"{self.name}: the smoother failed ({why}), and again when "
                             f"started anew ({first})") from None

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
            m_xyz, m_yaw = self.gated(m, geo.pose_from_xyz_yaw(xyz, yaw))
            far = np.any(np.abs(m_xyz - xyz) > self.params.gate_sigma * sp) or \
                abs(geo.wrap_angle(m_yaw - yaw)) > self.params.gate_sigma * sy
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
        if m.corners is not None and self.corner_factors:
            self.pending.add(corner_factor(self.key, m.corners, self.capture(m),
                                           *self._session_states(),
                                           self.corner_sigma_px, self.params.robust,
                                           self._cameras(m.corners.camera)))
            self.corners_added += len(m.corners.points_xyz)
        else:
            self.pending.add(g.PriorFactorPose3(self.key, self._pose3(m.xyz, m.yaw),
                                                self._measurement_noise(m)))
        if self.current is None or start:
            self._flush()  # a first estimate at once

    def _session_states(self) -> tuple[np.ndarray | Unknown, float | Unknown]:
        """The offset's tilt and the capture instants' correction for a corner factor:
        the identity and zero, or (``refine_tilt``, ``refine_clock``) their keys, put in the
        graph with their priors the first time (and kept in the window by :meth:`_flush`)."""
        g, p = self.g, self.params
        tilt: np.ndarray | Unknown = np.eye(4)
        dt: float | Unknown = 0.0
        if p.refine_tilt:
            if self.tilt is None:
                self.tilt = np.eye(4)
                free = np.radians(p.tilt_sigma_deg)
                self.pending_values.insert(self.tilt_key, g.Pose3())
                self.pending.add(g.PriorFactorPose3(self.tilt_key, g.Pose3(),
                                                    g.noiseModel.Diagonal.Sigmas(np.array(
                                                        [free, free] + [_HELD] * 4))))
            tilt = Unknown(self.tilt_key)
        if p.refine_clock:
            if self.dt is None:
                self.dt = 0.0
                self.pending_values.insert(self.dt_key, np.zeros(1))
                self.pending.add(g.PriorFactorVector(self.dt_key, np.zeros(1),
                                                     g.noiseModel.Isotropic.Sigma(
                                                         1, p.clock_sigma_ms / 1000.0)))
            dt = Unknown(self.dt_key)
        return tilt, dt

    def _camera_key(self, c: int) -> int:
        return self.g.symbol("k", int(c))

    def _cameras(self, seen: np.ndarray | None) -> dict[int, Unknown] | None:
        """The corrections of the fixed cameras (by index) that saw an image set's corners,
        put in the graph with their priors the first time (``refine_cameras``; None without
        fixed cameras or refinement)."""
        p = self.params
        if seen is None or not p.refine_cameras:
            return None
        out = {}
        for c in map(int, np.unique(seen)):
            if c not in self.camera_corrections:
                self.camera_corrections[c] = np.eye(4)
                self.pending_values.insert(self._camera_key(c), self.g.Pose3())
                self.pending.add(self.g.PriorFactorPose3(
                    self._camera_key(c), self.g.Pose3(),
                    self.g.noiseModel.Diagonal.Sigmas(p.camera_sigmas)))
            out[c] = Unknown(self._camera_key(c))
        return out

    def estimate(self):
        if self.current is None:
            return None
        return geo.pose_from_xyz_yaw(*self.current)
