"""A headset's inside-out SLAM: its own drifting tracking frame, noise and relocalisation jumps.

The headset reports ``track_T_eye(t)`` (Unity's ``origin_T_camera``) in a private, gravity-
aligned tracking frame whose origin and yaw relative to the room are unknown. The model, per
frame k with time step dt and distance walked ds:

- **yaw drift** psi: a random walk, ``d psi ~ N(0, yaw_rw_t^2 dt + yaw_rw_d^2 ds)``
  (:class:`coloc_fg.drift.DriftModel`; the estimators assume their own, of the same
  defaults); the reported motion increments are rotated by -psi, so a yaw error turns into a
  position error that grows with the distance walked, as with real SLAM;
- **position drift** b: a 3-D random walk, ``db ~ N(0, pos_rw_t^2 dt + pos_rw_d^2 ds)`` per
  horizontal axis (``vertical_factor`` times that vertically);
- **relocalisation**: tracking is lost at Poisson times (``reloc_per_min``) for
  ``loss_s`` seconds (the reported position freezes, orientation continues as from the IMU,
  ``tracked`` is False), then recovers with a jump: yaw ``N(0, jump_yaw_deg)``, horizontal
  position ``N(0, jump_pos_m)``;
- **white noise** on every reported pose (not accumulated), larger on the controllers,
  which are reported in the same drifting frame.

Default values are plausible for a Meta Quest 2 in a room-scale walking study: sub-millimetre
jitter and centimetre-level accuracy over a few minutes (Holzwarth et al. 2021, "Comparing
the accuracy and precision of SteamVR Tracking 2.0 and Oculus Quest 2 in a room scale setup";
Jost et al. 2021 on Quest drift), yaw drift well under a degree over a session, and rare
tracking losses with recoveries off by a few centimetres and degrees. With them a 4-minute
patrol drifts by roughly 5 cm: enough that the paper's 10 cm threshold re-alignment fires now
and then.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .. import geometry as geo
from ..drift import DriftModel
from ..errors import ConfigError
from ..trajectory import Trajectory

FloatArray = geo.FloatArray


#: The largest plausible value of each parameter (the defaults times 100 or more): beyond
#: it a value is an input error, not a headset (and would make the simulation crawl).
_PLAUSIBLE = {"pos_rw_per_sqrt_s": 0.1, "pos_rw_per_sqrt_m": 0.5, "vertical_factor": 10.0,
              "yaw_rw_per_sqrt_s_deg": 10.0, "yaw_rw_per_sqrt_m_deg": 10.0,
              "noise_pos_m": 0.1, "noise_rot_deg": 10.0, "controller_noise_pos_m": 0.5,
              "controller_noise_rot_deg": 45.0, "reloc_per_min": 6000.0,
              "loss_s": 3600.0, "jump_pos_m": 10.0, "jump_yaw_deg": 180.0,
              "origin_spread_m": 100.0, "floor_offset_m": 1.0}


@dataclass(frozen=True)
class HeadsetModel:
    """Parameters of the SLAM model [m, s, deg]; see the module docstring."""

    pos_rw_per_sqrt_s: float = 0.001  #: position random walk over time [m/sqrt(s)]
    pos_rw_per_sqrt_m: float = 0.004  #: position random walk over distance [m/sqrt(m)]
    vertical_factor: float = 0.3  #: vertical drift relative to horizontal
    yaw_rw_per_sqrt_s_deg: float = 0.01  #: yaw random walk over time [deg/sqrt(s)]
    yaw_rw_per_sqrt_m_deg: float = 0.05  #: yaw random walk over distance [deg/sqrt(m)]
    noise_pos_m: float = 0.0003  #: white noise of the eye position [m]
    noise_rot_deg: float = 0.02  #: white noise of the eye rotation [deg]
    controller_noise_pos_m: float = 0.001  #: white noise of controller positions [m]
    controller_noise_rot_deg: float = 0.1  #: white noise of controller rotations [deg]
    reloc_per_min: float = 0.2  #: relocalisations per minute (Poisson)
    loss_s: tuple[float, float] = (0.2, 1.0)  #: tracking-loss duration, uniform [s]
    jump_pos_m: float = 0.05  #: horizontal position jump at recovery, per axis sigma [m]
    jump_yaw_deg: float = 1.5  #: yaw jump at recovery, sigma [deg]
    origin_spread_m: float = 3.0  #: the tracking origin is uniform within +-this [m]
    floor_offset_m: float = 0.01  #: sigma of the floor-height error of the tracking frame [m]

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            values = value if isinstance(value, tuple) else (value,)
            most = _PLAUSIBLE[name]
            if any(not 0 <= v <= most for v in values):
                raise ConfigError(f"HeadsetModel.{name} must be in [0, {most:g}] (beyond, no "
                                  f"headset tracks), got {value}")
        if self.loss_s[0] > self.loss_s[1]:
            raise ConfigError(f"HeadsetModel.loss_s must be (min, max), got {self.loss_s}")

    @property
    def drift(self) -> DriftModel:
        """The random walks of the drift (:class:`coloc_fg.drift.DriftModel`)."""
        return DriftModel(self.pos_rw_per_sqrt_s, self.pos_rw_per_sqrt_m,
                          self.yaw_rw_per_sqrt_s_deg, self.yaw_rw_per_sqrt_m_deg,
                          self.vertical_factor)


@dataclass(frozen=True)
class HeadsetRecording:
    """What the headset reports, and the truth behind it."""

    track_T_eye: Trajectory
    track_T_lhand: Trajectory
    track_T_rhand: Trajectory
    tracked: np.ndarray  #: (N,) bool: the headset reports itself tracked
    world_T_track: Trajectory  #: truth: the drifting tracking frame (noise-free)
    yaw_drift_rad: FloatArray  #: truth: psi per frame (jumps included)
    pos_drift_m: FloatArray  #: truth: b per frame (N, 3)
    recovery_stamps: FloatArray  #: truth: when each relocalisation jump happened [s]
    loss_intervals: FloatArray  #: truth: (K, 2) start and end of each tracking loss [s]


def _noise_poses(rot: FloatArray, pos: FloatArray, rng: np.random.Generator, pos_m: float,
                 rot_deg: float) -> FloatArray:
    """Poses ``[rot, pos] @ [dR, dt]``: white noise dR, dt in the child frame. The position
    noise is isotropic, so ``rot @ dt`` has the distribution of dt and is drawn as such."""
    n = len(rot)
    d_rot = Rotation.from_rotvec(rng.normal(0, np.radians(rot_deg), (n, 3))).as_matrix()
    out = np.empty((n, 4, 4))
    np.matmul(rot, d_rot, out=out[:, :3, :3])
    out[:, :3, 3] = pos + rng.normal(0, pos_m, (n, 3))
    out[:, 3] = (0.0, 0.0, 0.0, 1.0)
    return out


def _rot_pos(poses: FloatArray) -> tuple[FloatArray, FloatArray]:
    return poses[:, :3, :3], poses[:, :3, 3]


def _relocalisations(stamps: FloatArray, model: HeadsetModel, rng: np.random.Generator,
                     d_psi: FloatArray, db: FloatArray
                     ) -> tuple[np.ndarray, list[float], list[tuple[float, float]]]:
    """Poisson tracking losses, each followed by a jump at recovery (added to the drift
    increments ``d_psi`` and ``db`` in place). Returns the tracked flags, the recovery
    instants and the loss intervals."""
    n = len(stamps)
    duration = stamps[-1] - stamps[0]
    n_events = rng.poisson(model.reloc_per_min / 60.0 * duration)
    starts = np.sort(rng.uniform(stamps[0] + 5.0, max(stamps[-1] - 2.0, stamps[0] + 5.0),
                                 n_events)) if duration > 7.0 else np.zeros(0)
    lengths = rng.uniform(*model.loss_s, len(starts))
    tracked = np.ones(n, dtype=bool)
    recoveries: list[float] = []
    intervals: list[tuple[float, float]] = []
    for t_start, length in zip(starts, lengths, strict=True):
        lost = (stamps >= t_start) & (stamps < t_start + length)
        if not np.any(lost) or (recoveries and t_start < recoveries[-1]):
            continue
        tracked &= ~lost
        k = int(np.flatnonzero(lost)[-1]) + 1
        if k >= n:
            continue
        d_psi[k] += rng.normal(0, np.radians(model.jump_yaw_deg))
        db[k, :2] += rng.normal(0, model.jump_pos_m, 2)
        recoveries.append(float(stamps[k]))
        intervals.append((float(t_start), float(stamps[k])))
    return tracked, recoveries, intervals


def simulate_headset(
    stamps: FloatArray,
    world_T_eye: FloatArray,
    world_T_lhand: FloatArray,
    world_T_rhand: FloatArray,
    model: HeadsetModel,
    rng: np.random.Generator,
) -> HeadsetRecording:
    """Simulate the headset's reports of one user's true motion (all arrays per frame)."""
    n = len(stamps)
    yaw0 = rng.uniform(-np.pi, np.pi)
    xy0 = rng.uniform(-model.origin_spread_m, model.origin_spread_m, 2)
    world_T_track0 = geo.pose_from_xyz_yaw([xy0[0], xy0[1], rng.normal(0, model.floor_offset_m)],
                                           yaw0)
    ideal = geo.inverse(world_T_track0) @ world_T_eye
    dt = np.diff(stamps, prepend=stamps[0])
    dp = np.diff(ideal[:, :3, 3], axis=0, prepend=ideal[:1, :3, 3])
    ds = np.linalg.norm(dp, axis=1)

    drift = model.drift
    d_psi = rng.normal(0, 1, n) * np.sqrt(drift.yaw_variance(dt, ds))
    pos_sd = np.sqrt(drift.position_variance(dt, ds))
    db = rng.normal(0, 1, (n, 3)) * pos_sd[:, None] * [1.0, 1.0, drift.vertical_factor]

    tracked, recoveries, intervals = _relocalisations(stamps, model, rng, d_psi, db)
    d_psi[0] = 0.0
    db[0] = 0.0
    psi = np.cumsum(d_psi)
    b = np.cumsum(db, axis=0)

    rz_inv = geo.rot_z(-psi)
    pos = ideal[0, :3, 3] + np.cumsum(np.einsum("nij,nj->ni", rz_inv, dp), axis=0) + b
    rot = rz_inv @ ideal[:, :3, :3]
    # the clean report is [rot, pos];
    # world_T_track = world_T_eye @ inverse(clean) = world_T_track0 @ [Rz(psi), d] with
    # d = ideal position - Rz(psi) @ clean position: a level pose, built without 4x4 products
    d = ideal[:, :3, 3] - np.einsum("nji,nj->ni", rz_inv, pos)  # rz_inv transposed: Rz(psi)
    world_T_track = geo.pose_from_xyz_yaw(geo.transform_points(world_T_track0, d), yaw0 + psi)

    reported = _noise_poses(rot, pos, rng, model.noise_pos_m, model.noise_rot_deg)
    if not np.all(tracked):
        # frozen position while lost: the last tracked one
        last = np.maximum.accumulate(np.where(tracked, np.arange(n), 0))
        reported[:, :3, 3] = reported[last, :3, 3]
    track_T_world = geo.inverse(world_T_track)
    hands = [
        _noise_poses(*_rot_pos(track_T_world @ h), rng, model.controller_noise_pos_m,
                     model.controller_noise_rot_deg)
        for h in (world_T_lhand, world_T_rhand)
    ]
    return HeadsetRecording(
        track_T_eye=Trajectory.adopt(stamps, reported, "track", "eye"),
        track_T_lhand=Trajectory.adopt(stamps, hands[0], "track", "lhand"),
        track_T_rhand=Trajectory.adopt(stamps, hands[1], "track", "rhand"),
        tracked=tracked,
        world_T_track=Trajectory.adopt(stamps, world_T_track, "world", "track"),
        yaw_drift_rad=psi,
        pos_drift_m=b,
        recovery_stamps=np.array(recoveries),
        loss_intervals=np.array(intervals).reshape(-1, 2),
    )
