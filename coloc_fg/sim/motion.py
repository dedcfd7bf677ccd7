"""Ground-truth motions of the paper's protocol: walking paths, human head motion, controllers.

A path is a list of :class:`Segment` s on the floor plane (position, heading, speed as
functions of time); :func:`sample_path` evaluates it on the headset's time grid, and
:func:`head_and_hands` turns the planar path into eye and controller poses with
human-like motion on top: vertical bob and lateral sway at the step frequency, slow
look-around in yaw and pitch, the eye sitting in front of the neck so that head rotations move
it, and arm swing.

The room is 7 m x 7 m, centred on the world origin, floor at z = 0 (world frame: x east,
y north, z up). Walking speed defaults to 1.0 m/s cruising with smooth ramps (about 0.7 m/s^2
peak acceleration), turns on the spot at about 90 deg/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import geometry as geo

FloatArray = geo.FloatArray
ROOM_HALF_SIZE_M = 3.5


@dataclass(frozen=True)
class WalkParams:
    """How people walk [m, s, rad]. Defaults are typical of guided walking in VR studies."""

    speed_mps: float = 1.0  #: cruising speed of forward walking
    sidestep_speed_mps: float = 0.6  #: cruising speed walking sideways (the circle)
    ramp_s: float = 1.2  #: time to reach cruising speed (raised-cosine ramp)
    turn_rate_rad_s: float = 1.6  #: mean yaw rate of turns on the spot (~90 deg/s)
    step_length_m: float = 0.65  #: one step; step frequency = speed / step length
    bob_m: float = 0.02  #: vertical bob amplitude at cruising speed
    sway_m: float = 0.015  #: lateral sway amplitude at cruising speed
    look_yaw_rad: float = np.radians(6.0)  #: amplitude of slow look-around in yaw
    look_pitch_rad: float = np.radians(4.0)  #: amplitude of slow look-around in pitch
    pitch_down_rad: float = np.radians(8.0)  #: mean downward pitch (looking ahead at the floor)
    roll_rad: float = np.radians(1.5)  #: roll with each step
    look_roll_rad: float = 0.0  #: amplitude of slow head roll (used by the calibration motion)
    neck_to_eye_m: tuple[float, float, float] = (0.09, 0.0, 0.11)  #: eye in the neck frame


# --- planar path segments -----------------------------------------------------------------


def _ramp_distance(t: FloatArray, v: float, ramp: float) -> FloatArray:
    """Distance covered from rest with a raised-cosine speed ramp of length ``ramp``."""
    t = np.clip(t, 0.0, ramp)
    return 0.5 * v * (t - ramp / np.pi * np.sin(np.pi * t / ramp))


def _smooth_profile(t: FloatArray, length: float, v_max: float, ramp: float
                    ) -> tuple[FloatArray, FloatArray, float]:
    """Distance and speed along a rest-to-rest move of ``length``; returns its duration too."""
    v = min(v_max, length / ramp) if length > 0 else 0.0
    if v == 0.0:
        return np.zeros_like(t), np.zeros_like(t), 0.0
    cruise = max(length - v * ramp, 0.0) / v
    duration = 2 * ramp + cruise
    t = np.clip(t, 0.0, duration)
    s_ramp = v * ramp / 2
    s = np.where(
        t < ramp, _ramp_distance(t, v, ramp),
        np.where(t < ramp + cruise, s_ramp + v * (t - ramp),
                 length - _ramp_distance(duration - t, v, ramp)),
    )
    speed = np.where(
        t < ramp, 0.5 * v * (1 - np.cos(np.pi * t / ramp)),
        np.where(t < ramp + cruise, v, 0.5 * v * (1 - np.cos(np.pi * (duration - t) / ramp))),
    )
    return s, speed, duration


@dataclass(frozen=True)
class Segment:
    """One piece of a path: ``kind`` is walk, turn, arc or pause."""

    kind: str
    duration: float
    start: tuple[float, float]
    end: tuple[float, float] = (0.0, 0.0)
    yaw0: float = 0.0
    yaw1: float = 0.0
    centre: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.0
    angle0: float = 0.0
    angle1: float = 0.0
    v_max: float = 1.0
    ramp: float = 1.2
    reach: bool = False  #: a fist bump happens during this pause

    def sample(self, tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Floor position (n, 2), heading (n,) [rad] and speed (n,) [m/s] at local time tau."""
        n = len(tau)
        p0 = np.asarray(self.start, dtype=float)
        if self.kind == "walk":
            p1 = np.asarray(self.end, dtype=float)
            length = float(np.linalg.norm(p1 - p0))
            s, speed, _ = _smooth_profile(tau, length, self.v_max, self.ramp)
            direction = (p1 - p0) / length if length > 0 else np.zeros(2)
            return p0 + s[:, None] * direction, np.full(n, self.yaw0), speed
        if self.kind in ("arc", "walk_arc"):
            length = abs(self.angle1 - self.angle0) * self.radius
            s, speed, _ = _smooth_profile(tau, length, self.v_max, self.ramp)
            sign = np.sign(self.angle1 - self.angle0)
            ang = self.angle0 + sign * s / self.radius
            c = np.asarray(self.centre, dtype=float)
            xy = c + self.radius * np.column_stack([np.cos(ang), np.sin(ang)])
            if self.kind == "walk_arc":  # facing the direction of travel
                return xy, ang + sign * np.pi / 2, speed
            return xy, ang + np.pi, speed  # facing the centre
        if self.kind == "turn":
            u = np.clip(tau / self.duration, 0.0, 1.0) if self.duration > 0 else np.ones(n)
            yaw = self.yaw0 + (self.yaw1 - self.yaw0) * (u - np.sin(2 * np.pi * u) / (2 * np.pi))
            return np.tile(p0, (n, 1)), yaw, np.zeros(n)
        if self.kind == "pause":
            return np.tile(p0, (n, 1)), np.full(n, self.yaw0), np.zeros(n)
        raise ValueError(f"unknown segment kind {self.kind!r}")


def walk(p0: FloatArray, p1: FloatArray, w: WalkParams, yaw: float | None = None) -> Segment:
    """Walk from p0 to p1 facing the direction of travel (or a fixed ``yaw``)."""
    d = np.asarray(p1, float) - np.asarray(p0, float)
    heading = float(np.arctan2(d[1], d[0])) if yaw is None else yaw
    _, _, duration = _smooth_profile(np.zeros(1), float(np.linalg.norm(d)), w.speed_mps,
                                     w.ramp_s)
    return Segment("walk", duration, tuple(p0), tuple(p1), yaw0=heading, yaw1=heading,
                   v_max=w.speed_mps, ramp=w.ramp_s)


def turn(p: FloatArray, yaw0: float, yaw1: float, w: WalkParams) -> Segment:
    """Turn on the spot from yaw0 to yaw1 [rad] (no wrapping: the sign is the direction)."""
    duration = 0.3 + abs(yaw1 - yaw0) / w.turn_rate_rad_s
    return Segment("turn", duration, tuple(p), yaw0=yaw0, yaw1=yaw1)


def turn_to(p: FloatArray, yaw0: float, yaw1: float, w: WalkParams) -> Segment:
    """Turn the short way round from yaw0 to yaw1."""
    delta = (yaw1 - yaw0 + np.pi) % (2 * np.pi) - np.pi
    return turn(p, yaw0, yaw0 + delta, w)


def pause(p: FloatArray, yaw: float, duration: float, reach: bool = False) -> Segment:
    return Segment("pause", duration, tuple(p), yaw0=yaw, yaw1=yaw, reach=reach)


def arc(centre: FloatArray, radius: float, angle0: float, angle1: float, w: WalkParams
        ) -> Segment:
    """Walk sideways along a circle from angle0 to angle1 [rad], facing its centre."""
    length = abs(angle1 - angle0) * radius
    _, _, duration = _smooth_profile(np.zeros(1), length, w.sidestep_speed_mps, w.ramp_s)
    return Segment("arc", duration, (0.0, 0.0), centre=tuple(centre), radius=radius,
                   angle0=angle0, angle1=angle1, v_max=w.sidestep_speed_mps, ramp=w.ramp_s)


def end_pose(seg: Segment) -> tuple[FloatArray, float]:
    """Floor position and heading at the end of a segment."""
    xy, yaw, _ = seg.sample(np.array([seg.duration]))
    return xy[0], float(yaw[0])


# --- the paper's single-user motions --------------------------------------------------------


def line_path(repetitions: int, w: WalkParams, half_length_m: float = 2.5) -> list[Segment]:
    """Walk a straight line back and forth, turning 180 degrees at each end."""
    a, b = np.array([-half_length_m, 0.0]), np.array([half_length_m, 0.0])
    segs = [pause(a, 0.0, 2.0)]
    yaw = 0.0
    for _ in range(repetitions):
        segs += [walk(a, b, w), turn(b, yaw, yaw + np.pi, w)]
        yaw += np.pi
        segs += [walk(b, a, w, yaw=yaw), turn(a, yaw, yaw + np.pi, w)]
        yaw += np.pi
    return segs


def circle_path(repetitions: int, w: WalkParams, radius_m: float = 2.0) -> list[Segment]:
    """Walk a circle around the room centre while facing it (the paper's scanning motion)."""
    centre = np.zeros(2)
    start = np.array([radius_m, 0.0])
    return [pause(start, np.pi, 2.0),
            arc(centre, radius_m, 0.0, 2 * np.pi * repetitions, w),
            pause(start, np.pi + 2 * np.pi * repetitions, 1.0)]


def patrol_path(repetitions: int, w: WalkParams, half_x_m: float = 2.5, half_y_m: float = 2.0
                ) -> list[Segment]:
    """Walk a quadrangle facing the direction of travel, turning 90 degrees at each corner."""
    corners = np.array([[-half_x_m, -half_y_m], [half_x_m, -half_y_m], [half_x_m, half_y_m],
                        [-half_x_m, half_y_m]])
    segs = [pause(corners[0], 0.0, 2.0)]
    yaw = 0.0
    for _ in range(repetitions):
        for k in range(4):
            p0, p1 = corners[k], corners[(k + 1) % 4]
            segs.append(walk(p0, p1, w, yaw=yaw))
            segs.append(turn(p1, yaw, yaw + np.pi / 2, w))
            yaw += np.pi / 2
    return segs


def calibration_path(repetitions: int, w: WalkParams, radius_m: float = 0.5) -> list[Segment]:
    """A slow small circle, one lap per repetition: the walk of a calibration recording, during
    which the user also looks around widely (see :data:`CALIBRATION_LOOK`)."""
    slow = WalkParams(**{**w.__dict__, "speed_mps": 0.3, "sidestep_speed_mps": 0.3, "ramp_s": 1.0})
    segs = [pause(np.array([radius_m, 0.0]), np.pi / 2, 2.0)]
    for k in range(repetitions):
        a0 = 2 * np.pi * k
        seg = arc(np.zeros(2), radius_m, a0, a0 + 2 * np.pi, slow)
        segs.append(Segment("walk_arc", seg.duration, seg.start, centre=seg.centre,
                            radius=seg.radius, angle0=seg.angle0, angle1=seg.angle1,
                            v_max=slow.speed_mps, ramp=slow.ramp_s))
    return segs


#: Head motion of a calibration recording: wide, slow rotations about every axis.
CALIBRATION_LOOK = {"look_yaw_rad": np.radians(45.0), "look_pitch_rad": np.radians(25.0),
                    "look_roll_rad": np.radians(15.0)}

SINGLE_USER_PATHS = {"line": line_path, "circle": circle_path, "patrol": patrol_path,
                     "calibration": calibration_path}


# --- multi-user: distinct paths, then a fist bump at the centre ------------------------------


def _loop_legs(home: FloatArray, outward_yaw: float, rng: np.random.Generator, clockwise: bool
               ) -> list[FloatArray]:
    """Corners of a user's own small loop near home: legs of 1.2-2.0 m, 90-degree turns."""
    sign = -1.0 if clockwise else 1.0
    side_a = rng.uniform(1.2, 2.0)
    side_b = rng.uniform(1.2, 2.0)
    forward = np.array([np.cos(outward_yaw), np.sin(outward_yaw)])
    left = sign * np.array([-forward[1], forward[0]])
    # go sideways first (along the wall), then back towards the wall, then return
    pts = [home + side_a * left, home + side_a * left + side_b * forward,
           home + side_b * forward, home]
    lim = ROOM_HALF_SIZE_M - 0.4
    return [np.clip(p, -lim, lim) for p in pts]


def multi_user_paths(n_users: int, cycles: int, w: WalkParams, rng: np.random.Generator,
                     home_radius_m: float = 2.2, meet_radius_m: float = 0.55,
                     reach_s: float = 0.7, hold_s: float = 0.6
                     ) -> tuple[list[list[Segment]], list[float]]:
    """Paths of ``n_users`` who each walk a loop of their own (translations and turns of up to
    90 degrees), then meet at the room centre for a right-hand fist bump, ``cycles`` times.

    Users are synchronised at every meeting (who arrives first waits). Returns the segments
    per user and the fist-bump instants [s] (the middle of each contact hold).
    """
    angles = [np.pi + 2 * np.pi * i / n_users for i in range(n_users)]
    homes = [home_radius_m * np.array([np.cos(a), np.sin(a)]) for a in angles]
    face_centre = [a + np.pi for a in angles]
    paths: list[list[Segment]] = [[pause(homes[i], face_centre[i], 2.0)] for i in range(n_users)]
    yaws = list(face_centre)
    bumps = []
    t_now = 2.0
    for _ in range(cycles):
        # own loop, then to the meeting spot
        ends = []
        for i in range(n_users):
            segs: list[Segment] = []
            pos, yaw = homes[i], yaws[i]
            outward = angles[i]
            for corner in _loop_legs(homes[i], outward, rng, clockwise=i % 2 == 1):
                heading = float(np.arctan2(*(corner - pos)[::-1]))
                segs.append(turn_to(pos, yaw, heading, w))
                yaw = segs[-1].yaw1
                segs.append(walk(pos, corner, w, yaw=yaw))
                pos = corner
            meet = meet_radius_m * np.array([np.cos(angles[i]), np.sin(angles[i])])
            heading = float(np.arctan2(*(meet - pos)[::-1]))
            segs.append(turn_to(pos, yaw, heading, w))
            yaw = segs[-1].yaw1
            segs.append(walk(pos, meet, w, yaw=yaw))
            segs.append(turn_to(meet, yaw, face_centre[i], w))
            yaw = segs[-1].yaw1
            paths[i] += segs
            yaws[i] = yaw
            ends.append(t_now + sum(s.duration for s in segs))
        t_meet = max(ends) + 0.3
        for i in range(n_users):
            meet = meet_radius_m * np.array([np.cos(angles[i]), np.sin(angles[i])])
            paths[i].append(pause(meet, yaws[i], t_meet - ends[i]))
            paths[i].append(pause(meet, yaws[i], 2 * reach_s + hold_s, reach=True))
        bumps.append(t_meet + reach_s + hold_s / 2)
        t_now = t_meet + 2 * reach_s + hold_s
        # back home, facing the centre again
        ends = []
        for i in range(n_users):
            meet = meet_radius_m * np.array([np.cos(angles[i]), np.sin(angles[i])])
            segs = [turn_to(meet, yaws[i], angles[i], w)]
            segs.append(walk(meet, homes[i], w, yaw=segs[-1].yaw1))
            segs.append(turn_to(homes[i], segs[-1].yaw1, face_centre[i], w))
            yaws[i] = segs[-1].yaw1
            paths[i] += segs
            ends.append(t_now + sum(s.duration for s in segs))
        t_next = max(ends)
        for i in range(n_users):
            paths[i].append(pause(homes[i], yaws[i], t_next - ends[i] + 0.5))
        t_now = t_next + 0.5
    return paths, bumps


# --- evaluation on the time grid ------------------------------------------------------------


@dataclass(frozen=True)
class PlanarPath:
    """A path sampled on a time grid."""

    stamps: FloatArray
    xy: FloatArray
    heading: FloatArray
    speed: FloatArray
    reach: FloatArray  #: 0..1 how far the right hand is extended for a fist bump


def path_duration(segments: list[Segment]) -> float:
    return float(sum(s.duration for s in segments))


def sample_path(segments: list[Segment], stamps: FloatArray, reach_s: float = 0.7
                ) -> PlanarPath:
    """Evaluate the segments on sorted ``stamps`` [s] (from 0); past the end the last pose
    holds."""
    if np.any(np.diff(stamps) < 0):
        raise ValueError("sample_path needs sorted stamps")
    starts = np.cumsum([0.0] + [s.duration for s in segments])
    idx = np.clip(np.searchsorted(starts, stamps, side="right") - 1, 0, len(segments) - 1)
    xy = np.zeros((len(stamps), 2))
    heading = np.zeros(len(stamps))
    speed = np.zeros(len(stamps))
    reach = np.zeros(len(stamps))
    # stamps are sorted, so each segment covers one contiguous run of them
    bounds = np.searchsorted(idx, np.arange(len(segments) + 1), side="left")
    for k in np.flatnonzero(np.diff(bounds)):
        sel = slice(bounds[k], bounds[k + 1])
        seg = segments[k]
        tau = stamps[sel] - starts[k]
        xy[sel], heading[sel], speed[sel] = seg.sample(tau)
        if seg.reach:
            up = np.clip(tau / reach_s, 0, 1)
            down = np.clip((seg.duration - tau) / reach_s, 0, 1)
            ramp = np.minimum(up, down)
            reach[sel] = ramp * ramp * (3 - 2 * ramp)  # smoothstep
    return PlanarPath(stamps, xy, heading, speed, reach)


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

    # controllers: relative to the torso (heading only), swinging opposite to each other
    # (world_T_torso @ torso_T_hand, written out: the torso is level, the hands point down)
    torso_xyz = np.column_stack([path.xy, np.full(len(t), eye_height_m)])
    swing = 0.06 * gait * np.sin(np.pi * steps)
    hand_rot = geo.euler_zyx(heading, np.radians(30.0), 0.0)  # pointing a little down

    def hand(forward: FloatArray, lateral: float) -> FloatArray:
        return geo.make_pose(hand_rot, torso_xyz + np.column_stack(
            [forward * fwd[:, 0] + lateral * left[:, 0], forward * fwd[:, 1]
             + lateral * left[:, 1], np.full(len(t), -0.5)]))

    world_T_rhand = hand(0.22 + swing, -0.2)
    world_T_lhand = hand(0.22 - swing, 0.2)
    if contact_points is not None and np.any(path.reach > 0):
        a = path.reach[:, None]
        rpos = world_T_rhand[:, :3, 3] * (1 - a) + contact_points * a
        world_T_rhand = world_T_rhand.copy()
        world_T_rhand[:, :3, 3] = rpos
    return BodyMotion(world_T_eye, world_T_lhand, world_T_rhand, t, neck,
                      np.column_stack([np.unwrap(yaw), pitch, roll]), neck_to_eye)
