"""Human head and hand motion on a walking path: the ground-truth eye and controller poses.

:func:`head_and_hands` turns a planar path (:mod:`coloc_fg.sim.paths`) into eye and controller
poses with human-like motion on top: vertical bob and lateral sway at the step frequency, slow
look-around in yaw and pitch, the eye sitting in front of the neck so that head rotations move
it, and arm swing. :func:`recorded_head` takes a person's real head motion from a recording
instead (hands carried below it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import geometry as geo
from .paths import PlanarPath
from .walk import WalkParams

FloatArray = geo.FloatArray


def _smooth_noise(stamps: FloatArray, rng: np.random.Generator, amplitude: float,
                  f_lo: float = 0.05, f_hi: float = 0.4, n: int = 4) -> FloatArray:
    """A sum of ``n`` random sinusoids between f_lo and f_hi [Hz], RMS about amplitude/sqrt 2."""
    freqs = rng.uniform(f_lo, f_hi, n)
    phases = rng.uniform(0, 2 * np.pi, n)
    amps = rng.uniform(0.5, 1.0, n)
    amps *= amplitude / np.sqrt(np.sum(amps**2))
    return np.sum(amps * np.sin(2 * np.pi * freqs * stamps[:, None] + phases), axis=1)


def _eye_pose(neck: FloatArray, yaw: FloatArray, pitch: FloatArray, roll: FloatArray,
              neck_to_eye: FloatArray) -> FloatArray:
    """World poses of the eye, which sits at ``neck_to_eye`` in the rotated head."""
    rot = geo.euler_zyx(yaw, pitch, roll)
    return geo.make_pose(rot, neck + rot @ neck_to_eye)


@dataclass(frozen=True)
class BodyMotion:
    """Ground-truth poses on the time grid, in the world frame, and the smooth signals the
    eye pose is made of (neck position, head yaw/pitch/roll), to evaluate it between frames."""

    world_T_eye: FloatArray
    world_T_lhand: FloatArray
    world_T_rhand: FloatArray
    stamps: FloatArray
    neck: FloatArray  #: (N, 3) [m]
    yaw_pitch_roll: FloatArray  #: (N, 3) [rad], yaw unwrapped
    neck_to_eye: FloatArray  #: (3,) [m]

    def eye_at(self, stamps: FloatArray) -> FloatArray:
        """Eye poses (M, 4, 4) at ``stamps`` within the grid: the signals interpolated linearly,
        then composed (exact to second order in the frame interval, and far cheaper than
        interpolating the poses)."""
        stamps = np.asarray(stamps, dtype=float)
        if len(stamps) and (stamps.min() < self.stamps[0] or stamps.max() > self.stamps[-1]):
            raise ValueError(f"eye_at: stamps must lie within [{self.stamps[0]}, "
                             f"{self.stamps[-1]}] s")

        def interp(signal: FloatArray) -> list[FloatArray]:
            return [np.interp(stamps, self.stamps, signal[:, k]) for k in range(3)]

        yaw, pitch, roll = interp(self.yaw_pitch_roll)
        neck = np.column_stack(interp(self.neck))
        return _eye_pose(neck, yaw, pitch, roll, self.neck_to_eye)


def _hands(torso_xyz: FloatArray, heading: FloatArray, fwd: FloatArray, left: FloatArray,
           swing: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Left and right controllers relative to the torso (heading only), swinging opposite to
    each other (``world_T_torso @ torso_T_hand`` written out: the torso is level, the hands
    point a little down)."""
    hand_rot = geo.euler_zyx(heading, np.radians(30.0), 0.0)
    n = len(torso_xyz)

    def hand(forward: FloatArray, lateral: float) -> FloatArray:
        return geo.make_pose(hand_rot, torso_xyz + np.column_stack(
            [forward * fwd[:, 0] + lateral * left[:, 0], forward * fwd[:, 1]
             + lateral * left[:, 1], np.full(n, -0.5)]))

    return hand(0.22 - swing, 0.2), hand(0.22 + swing, -0.2)


def recorded_head(world_T_head: FloatArray, stamps: FloatArray) -> BodyMotion:
    """Eye and controller poses from a recorded head (``world_T_head`` (N, 4, 4) at
    ``stamps``, taken as the eye): the controllers are carried level below it, turned with
    the head's heading smoothed over a second (a torso does not follow every glance)."""
    poses = np.asarray(world_T_head, dtype=float)
    yaw = np.unwrap(geo.yaw_of(poses))
    rate = (len(stamps) - 1) / max(float(stamps[-1] - stamps[0]), 1e-9)
    width = max(1, int(round(rate)))
    kernel = np.ones(width) / width
    heading = np.convolve(np.pad(yaw, (width // 2, width - 1 - width // 2), mode="edge"),
                          kernel, mode="valid")
    fwd = np.column_stack([np.cos(heading), np.sin(heading)])
    left = np.column_stack([-fwd[:, 1], fwd[:, 0]])
    torso = poses[:, :3, 3] - np.column_stack([0.1 * fwd, np.zeros(len(poses))])
    lhand, rhand = _hands(torso, heading, fwd, left, np.zeros(len(poses)))
    pitch = np.arcsin(np.clip(-poses[:, 2, 0], -1.0, 1.0))
    roll = np.arctan2(poses[:, 2, 1], poses[:, 2, 2])
    return BodyMotion(poses, lhand, rhand, np.asarray(stamps, dtype=float), poses[:, :3, 3],
                      np.column_stack([yaw, pitch, roll]), np.zeros(3))


def head_and_hands(path: PlanarPath, eye_height_m: float, w: WalkParams,
                   rng: np.random.Generator,
                   contact_points: FloatArray | None = None) -> BodyMotion:
    """Eye and controller poses of a person walking ``path``.

    ``contact_points`` (n, 3): where the right hand goes while ``path.reach`` > 0.
    """
    t = path.stamps
    dt = np.diff(t, prepend=t[0])
    gait = np.clip(path.speed / max(w.speed_mps, 1e-6), 0.0, 1.3)
    steps = np.cumsum(path.speed * dt) / w.step_length_m  # steps taken
    bob = w.bob_m * gait * np.cos(2 * np.pi * steps)
    sway = w.sway_m * gait * np.sin(np.pi * steps)
    heading = path.heading
    fwd = np.column_stack([np.cos(heading), np.sin(heading)])
    left = np.column_stack([-fwd[:, 1], fwd[:, 0]])
    neck_xy = path.xy + sway[:, None] * left
    neck_to_eye = np.asarray(w.neck_to_eye_m)
    neck_z = eye_height_m - neck_to_eye[2] + bob
    yaw = heading + _smooth_noise(t, rng, w.look_yaw_rad) \
        + np.radians(1.0) * gait * np.sin(np.pi * steps)
    pitch = w.pitch_down_rad + _smooth_noise(t, rng, w.look_pitch_rad, 0.05, 0.3, 3) \
        + np.radians(0.8) * gait * np.cos(2 * np.pi * steps)
    roll = w.roll_rad * gait * np.sin(np.pi * steps)
    if w.look_roll_rad > 0:
        roll = roll + _smooth_noise(t, rng, w.look_roll_rad, 0.1, 0.5, 3)
    neck = np.column_stack([neck_xy, neck_z])
    world_T_eye = _eye_pose(neck, yaw, pitch, roll, neck_to_eye)

    torso_xyz = np.column_stack([path.xy, np.full(len(t), eye_height_m)])
    swing = 0.06 * gait * np.sin(np.pi * steps)
    world_T_lhand, world_T_rhand = _hands(torso_xyz, heading, fwd, left, swing)
    if contact_points is not None and np.any(path.reach > 0):
        a = path.reach[:, None]
        rpos = world_T_rhand[:, :3, 3] * (1 - a) + contact_points * a
        world_T_rhand = world_T_rhand.copy()
        world_T_rhand[:, :3, 3] = rpos
    return BodyMotion(world_T_eye, world_T_lhand, world_T_rhand, t, neck,
                      np.column_stack([np.unwrap(yaw), pitch, roll]), neck_to_eye)
