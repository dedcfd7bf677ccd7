"""How a headset's tracking frame drifts against the room: the random walks of SLAM.

One home for the drift's variance *model*: the simulator draws its drift from one
(:mod:`coloc_fg.sim.headset`, ``HeadsetModel.drift``), and the estimators weigh their
measurements against their own (``drift`` in the backends' params, where the online backends
start from it and re-estimate it, :mod:`coloc_fg.backends.adaptive`, and in
:class:`~coloc_fg.calibration.graph.BatchParams`), whose defaults are this class's: what a
Meta Quest 2 typically does in a room-scale walking study (centimetre-level drift over a few
minutes, yaw well under a degree: Holzwarth et al. 2021, "Comparing the accuracy and precision
of SteamVR Tracking 2.0 and Oculus Quest 2 in a room scale setup"; Jost et al. 2021 on Quest
drift). The two are separate values: changing the simulated headset does not change what the
estimators assume (only the ``oracle`` of ``smoothed`` hands them the truth;
``tests/strategies/test_oracle.py``). Over a time ``dt`` [s] in which the eye walks ``ds``
[m]:

- position: a random walk per axis, variance ``pos_rw_per_sqrt_s^2 dt + pos_rw_per_sqrt_m^2 ds``
  horizontally, ``vertical_factor^2`` times that vertically;
- yaw: a random walk, variance ``yaw_rw_per_sqrt_s^2 dt + yaw_rw_per_sqrt_m^2 ds`` (degrees in
  the parameters, radians in the variances).

SLAM's yaw error turns the map about the user's eye, not about the tracking origin, so in the
alignment ``world_T_track`` a yaw change moves the translation too (:meth:`DriftModel.lever`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .geometry import FloatArray


@dataclass(frozen=True)
class DriftModel:
    """Random-walk drift of a level alignment [m, s, deg]; see the module docstring."""

    pos_rw_per_sqrt_s: float = 0.001  #: position random walk over time [m/sqrt(s)]
    pos_rw_per_sqrt_m: float = 0.004  #: position random walk over distance [m/sqrt(m)]
    yaw_rw_per_sqrt_s_deg: float = 0.01  #: yaw random walk over time [deg/sqrt(s)]
    yaw_rw_per_sqrt_m_deg: float = 0.05  #: yaw random walk over distance [deg/sqrt(m)]
    vertical_factor: float = 0.3  #: vertical position drift relative to horizontal

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be finite and >= 0, got {value}")

    def position_variance(self, dt: ArrayLike, ds: ArrayLike) -> FloatArray:
        """Horizontal position variance per axis [m^2] over ``dt`` [s] and ``ds`` [m]."""
        return self.pos_rw_per_sqrt_s**2 * dt + self.pos_rw_per_sqrt_m**2 * ds

    def yaw_variance(self, dt: ArrayLike, ds: ArrayLike) -> FloatArray:
        """Yaw variance [rad^2] over ``dt`` [s] and ``ds`` [m]."""
        return np.radians(self.yaw_rw_per_sqrt_s_deg) ** 2 * dt \
            + np.radians(self.yaw_rw_per_sqrt_m_deg) ** 2 * ds

    def variances(self, dt: float, ds: float) -> FloatArray:
        """Variances of (x, y, z, yaw) over ``dt`` [s] and ``ds`` [m], each alone."""
        p = self.position_variance(dt, ds)
        return np.array([p, p, p * self.vertical_factor**2, self.yaw_variance(dt, ds)])

    @staticmethod
    def lever(cam_xyz: FloatArray) -> FloatArray:
        """How the alignment's translation (in the track frame) moves per radian of yaw drift:
        the map turns about the eye, so a yaw change d moves the translation by
        d * (c_y, -c_x, 0), c = the eye in the track frame."""
        return np.array([cam_xyz[1], -cam_xyz[0], 0.0])

    def covariance_xyzyaw(self, dt: float, ds: float, yaw: float, cam_xyz: FloatArray
                          ) -> FloatArray:
        """Covariance (4, 4) of (x, y, z, yaw) of ``world_T_track`` (translation in the world)
        over ``dt`` and ``ds``, with the yaw-translation coupling of :meth:`lever`."""
        return about_the_eye(self.variances(dt, ds), yaw, cam_xyz)

    def covariance_tangent(self, dt: float, ds: float, cam_xyz: FloatArray,
                           level_sigma_rad: float) -> FloatArray:
        """The same as a Pose3 tangent covariance (6, 6), order (rx, ry, rz, tx, ty, tz), in
        the alignment's own (track) frame; roll and pitch held by ``level_sigma_rad``."""
        return about_the_eye_tangent(self.variances(dt, ds), cam_xyz, level_sigma_rad)

    def covariances_tangent(self, dt: FloatArray, ds: FloatArray, cam_xyz: FloatArray,
                            level_sigma_rad: float) -> FloatArray:
        """:meth:`covariance_tangent` of many (K, 6, 6) at once: ``dt``, ``ds`` (K,),
        ``cam_xyz`` (K, 3); each entry bit for bit what that call gives."""
        var = self.variances(np.asarray(dt, float), np.asarray(ds, float))  # (4, K)
        cam = np.asarray(cam_xyz, float)
        rows = _lever_rows(var, (cam[:, 1], -cam[:, 0], 0.0))  # DriftModel.lever's, per row
        q = np.zeros((len(cam), 6, 6))
        q[:, 0, 0] = q[:, 1, 1] = level_sigma_rad**2
        for a, i in enumerate(_YAW_FIRST):
            for b, k in enumerate(_YAW_FIRST):
                q[:, 2 + a, 2 + b] = rows[i][k]
        return q + _FLOOR


def about_the_eye(var: FloatArray, yaw: float, cam_xyz: FloatArray) -> FloatArray:
    """Covariance (4, 4) of (x, y, z, yaw) of a level ``world_T_track`` (translation in the
    world) whose translation varies by ``var[:3]`` at the eye and whose yaw varies by
    ``var[3]`` about the eye (``cam_xyz``, in the track frame; see :meth:`DriftModel.lever`):
    the drift's, and a measurement's (its yaw error turns it about the eye it was made at).
    ``diag(var[:3], 0) + var[3] [j; 1] [j; 1]'`` with ``j`` the lever turned into the world,
    entry by entry (every backend calls it per measurement)."""
    c, s = math.cos(yaw), math.sin(yaw)
    u = DriftModel.lever(cam_xyz)
    return np.array(_lever_rows(var, (c * u[0] - s * u[1], s * u[0] + c * u[1], 0.0)),
                    dtype=float)


def _lever_rows(var, j) -> list[list]:
    """The rows (4 of 4) of ``diag(var[:3]) + var[3] j j'`` bordered by ``var[3] j`` and
    ``var[3]``, each entry with the products and sums numpy's ``diag``, ``outer`` and ``+``
    would give it (without their cost: the backends call this per measurement). ``var`` and
    ``j`` may hold arrays of many (each entry then one array)."""
    v = var[3]
    rows = [[(var[i] if i == k else 0.0) + v * (j[i] * j[k]) for k in range(3)] + [v * j[i]]
            for i in range(3)]
    rows.append([v * j[0], v * j[1], v * j[2], v])
    return rows


#: (x, y, z, yaw) as a tangent's (yaw, x, y, z); the tangent covariance's floor
_YAW_FIRST = (3, 0, 1, 2)
_FLOOR = 1e-14 * np.eye(6)


def about_the_eye_tangent(var: FloatArray, cam_xyz: FloatArray, level_sigma_rad: float
                          ) -> FloatArray:
    """:func:`about_the_eye` as a Pose3 tangent covariance (6, 6), order (rx, ry, rz, tx, ty,
    tz), in the alignment's own (track) frame; roll and pitch held by ``level_sigma_rad``."""
    rows = _lever_rows(var, DriftModel.lever(cam_xyz))  # the lever in the track frame
    q = np.zeros((6, 6))
    q[0, 0] = q[1, 1] = level_sigma_rad**2
    q[2:, 2:] = [[rows[i][k] for k in _YAW_FIRST] for i in _YAW_FIRST]
    return q + _FLOOR
