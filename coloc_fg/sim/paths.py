"""The paper's walking paths on the floor plane: segments (walk, turn, pause, arc), the
motions (line, circle, patrol, the calibration walk, the multi-user loops with fist bumps), and
their evaluation on the headset's time grid (:func:`sample_path`).

The room is 7 m x 7 m, centred on the world origin, floor at z = 0 (world frame: x east,
y north, z up). Walking speed defaults to 1.0 m/s cruising with smooth ramps (about 0.7 m/s^2
peak acceleration), turns on the spot at about 90 deg/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import geometry as geo
from .walk import WalkParams

FloatArray = geo.FloatArray
ROOM_HALF_SIZE_M = 3.5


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
    delta = geo.wrap_angle(yaw1 - yaw0)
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
