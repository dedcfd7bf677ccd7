"""Scenarios of the paper's protocol: users, their truth, what their headsets and mocap report.

``simulate("line", SimConfig(), seed=0)`` gives one continuous run of the line motion (10
repetitions by default); ``simulate("multi_user", ..., run=k)`` one of the multi-user runs
(2 users, 4 fist-bump cycles); ``simulate("recorded", SimConfig(head_motion=...))`` one user
whose head moves as a recorded person's did (:attr:`SimConfig.head_motion`), with the
simulated SLAM and mocap on top. Every random draw comes from one
:class:`numpy.random.SeedSequence` of (seed, scenario, run), spawned per user, so a result
depends on nothing but its arguments.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .. import geometry as geo
from ..aruco.markers import MarkerLayout
from ..errors import ConfigError
from ..reference import ReferenceStream
from ..trajectory import Trajectory
from . import paths as pa
from .camera import ArucoModel, simulate_aruco
from .headset import HeadsetModel, HeadsetRecording, simulate_headset
from .mocap import MocapModel, simulate_mocap
from .motion import head_and_hands, recorded_head
from .room_cameras import CameraRig
from .walk import CALIBRATION_LOOK, WalkParams

SCENARIOS = ("line", "patrol", "circle", "multi_user")
#: A calibration recording: slow walking with wide head rotations (not part of the protocol).
CALIBRATION = "calibration"
#: One user whose head moves as recorded (:attr:`SimConfig.head_motion`).
RECORDED = "recorded"
MAX_FRAMES = 5_000_000  #: users x frames of one run (about 1.2 kB of arrays each)
MAX_COUNT = 1000  #: repetitions, cycles of one run; users at most 100
_SEED_INDEX = {name: i for i, name in enumerate((*SCENARIOS, CALIBRATION, RECORDED))}
#: the room cameras' calibration errors depend on the seed only: the lab's cameras are the
#: same in every run and calibration recording of a seed
_ROOM_SEED_INDEX = len(_SEED_INDEX)
#: so do the hand-placed markers' poses
_LAYOUT_SEED_INDEX = _ROOM_SEED_INDEX + 1
FloatArray = geo.FloatArray


@dataclass(frozen=True)
class SimConfig:
    """What to simulate. Units: Hz, s, m."""

    rate_hz: float = 100.0  #: headset frame rate, 60-120 Hz
    repetitions: int = 10  #: repetitions of a single-user motion in one run
    n_users: int = 2  #: users in multi_user
    cycles: int = 4  #: fist-bump cycles per multi-user run
    duration_s: float | None = None  #: if set, repeat the motion to exactly this long
    eye_height_m: tuple[float, float] = (1.6, 1.8)  #: uniform range of users' eye heights
    walk: WalkParams = field(default_factory=WalkParams)
    headset: HeadsetModel = field(default_factory=HeadsetModel)
    mocap: MocapModel = field(default_factory=MocapModel)
    #: what measures the users: ``mocap`` (a rigid body on the headset) or ``aruco`` (printed
    #: markers and cameras, :attr:`aruco`: a camera on each headset, or cameras in the room)
    reference: Literal["mocap", "aruco"] = "mocap"
    aruco: ArucoModel = field(default_factory=ArucoModel)
    #: ``recorded``: the head's motion (``world_T_head``, internal axes, taken as the eye),
    #: played from its start, centred in the room at the user's eye height
    head_motion: Trajectory | None = None

    def __post_init__(self) -> None:
        if not 60.0 <= self.rate_hz <= 120.0:
            raise ConfigError(f"SimConfig.rate_hz must be in [60, 120] Hz, got {self.rate_hz}")
        if not (1 <= self.repetitions <= MAX_COUNT and 1 <= self.cycles <= MAX_COUNT
                and 1 <= self.n_users <= 100):
            raise ConfigError(f"SimConfig.repetitions and cycles must be in 1-{MAX_COUNT}, "
                              "n_users in 1-100")
        if self.duration_s is not None and not self.duration_s > 0:
            raise ConfigError(f"SimConfig.duration_s must be > 0, got {self.duration_s}")
        if self.reference not in ("mocap", "aruco"):
            raise ConfigError(f"SimConfig.reference must be 'mocap' or 'aruco', got "
                              f"{self.reference!r}")


@dataclass(frozen=True)
class UserTruth:
    """Ground truth of one user, in the world (room) frame."""

    world_T_eye: Trajectory
    world_T_lhand: Trajectory
    world_T_rhand: Trajectory
    #: the reference body's fixed offset to the eye centre (the mocap rigid body's, the
    #: headset camera's ``camera_T_eye`` or the marker cube's ``cube_T_eye``)
    body_T_eye: FloatArray
    eye_height_m: float


@dataclass(frozen=True)
class SimUser:
    name: str
    truth: UserTruth
    headset: HeadsetRecording
    reference: ReferenceStream  #: the mocap's or the markers' (SimConfig.reference)


@dataclass(frozen=True)
class Scenario:
    name: str
    run: int
    seed: int
    rate_hz: float
    users: list[SimUser]
    fistbump_stamps: FloatArray  #: instants of right-hand contact [s] (multi-user only)

    @property
    def stamps(self) -> FloatArray:
        return self.users[0].truth.world_T_eye.stamps


def _recorded_duration(cfg: SimConfig) -> float:
    """How long a ``recorded`` run lasts: the recording's length, or ``duration_s`` if that
    is shorter (a recording is not looped: its end would jump back to its start)."""
    rec = cfg.head_motion
    if rec is None:
        raise ConfigError(f"scenario {RECORDED!r} needs SimConfig.head_motion, a recorded "
                          "head trajectory")
    if len(rec) < 2 or rec.duration < 1.0:
        raise ConfigError(f"scenario {RECORDED!r}: the head motion {rec.name} lasts "
                          f"{rec.duration:.3f} s; at least 1 s is needed")
    if cfg.duration_s is not None and cfg.duration_s > rec.duration:
        raise ConfigError(f"scenario {RECORDED!r}: duration_s {cfg.duration_s:g} s is longer "
                          f"than the head motion {rec.name} ({rec.duration:.1f} s)")
    length = rec.duration if cfg.duration_s is None else cfg.duration_s
    return math.floor(length * cfg.rate_hz) / cfg.rate_hz  # the last frame inside it


def _placed_head(rec: Trajectory | None, stamps: FloatArray, height: float) -> FloatArray:
    """The recorded head on the run's frame grid (from the recording's start), its mean
    position moved to the room's centre and its median height to the user's eye height."""
    assert rec is not None
    at = np.minimum(rec.stamps[0] + stamps, rec.stamps[-1])
    poses = rec.deduplicated().interpolate(at).poses.copy()
    pos = poses[:, :3, 3]
    pos[:, :2] -= pos[:, :2].mean(axis=0)
    pos[:, 2] += height - float(np.median(pos[:, 2]))
    return poses


def _single_user_segments(name: str, cfg: SimConfig) -> list[pa.Segment]:
    make = pa.SINGLE_USER_PATHS[name]  # line, patrol, circle or calibration
    reps = cfg.repetitions
    if cfg.duration_s is not None:
        one = pa.path_duration(make(1, cfg.walk))
        two = pa.path_duration(make(2, cfg.walk))
        reps = max(1, math.ceil((cfg.duration_s - one) / max(two - one, 1e-6)) + 1)
    return make(reps, cfg.walk)


def room_rig(markers: ArucoModel, seed: int) -> CameraRig:
    """The room cameras of the runs of ``seed`` (``room_cameras``): their true poses and as
    calibrated (the errors depend on the seed only)."""
    rng = np.random.default_rng([seed, _ROOM_SEED_INDEX])
    return markers.room.build(markers.layout.side_m, rng)


def placed_layout(model: ArucoModel, seed: int) -> MarkerLayout:
    """The room's markers as placed in the runs of ``seed`` (``headset_camera``; the lab's
    markers are the same in every run and calibration recording of a seed)."""
    return model.layout.placed(np.random.default_rng([seed, _LAYOUT_SEED_INDEX]))


def simulate(name: str, cfg: SimConfig | None = None, seed: int = 0, run: int = 0,
             body_T_eye: list[FloatArray] | None = None, user_seeds: list[int] | None = None,
             workers: int | None = None, users: Sequence[int] | None = None) -> Scenario:
    """Simulate one run of scenario ``name`` (one of :data:`SCENARIOS`, or ``calibration``).

    ``body_T_eye`` fixes the users' mocap offsets (else drawn per user), and ``user_seeds``
    the seeds of the users' eye heights and offsets (else from the run's seed): a calibration
    recording and a session of the same user share them. Users are simulated on ``workers``
    threads (default: one per core); the result does not depend on it. ``users`` (indices)
    simulates only those users of the run: each draws from a generator of its own, so they
    are what the whole run gives them (a scenario's users are independent of one another).
    """
    cfg = cfg or SimConfig()
    if name not in _SEED_INDEX:
        raise ConfigError(f"unknown scenario {name!r}; known: {', '.join(SCENARIOS)}, "
                          f"{CALIBRATION}, {RECORDED}")
    ss = np.random.SeedSequence([seed, _SEED_INDEX[name], run])
    path_rng = np.random.default_rng(ss.spawn(1)[0])
    if name == RECORDED:
        paths, bumps, n_users = [], [], 1
        duration = _recorded_duration(cfg)
    elif name == "multi_user":
        cycles = cfg.cycles
        if cfg.duration_s is not None:
            _, bumps = pa.multi_user_paths(cfg.n_users, 1, cfg.walk,
                                           np.random.default_rng(0))
            cycles = max(1, math.ceil(cfg.duration_s / (bumps[0] + 8.0)) + 1)
        paths, bumps = pa.multi_user_paths(cfg.n_users, cycles, cfg.walk, path_rng)
        n_users = cfg.n_users
    else:
        paths, bumps, n_users = [_single_user_segments(name, cfg)], [], 1
    if paths:
        duration = max(pa.path_duration(p) for p in paths) + 1.0
        if cfg.duration_s is not None:
            duration = cfg.duration_s
    frames = n_users * duration * cfg.rate_hz
    if not frames <= MAX_FRAMES:
        raise ConfigError(f"scenario {name!r} would simulate {frames:.3g} frames ({n_users} "
                          f"users x {duration:.0f} s x {cfg.rate_hz:g} Hz); at most "
                          f"{MAX_FRAMES:,} fit in memory")
    stamps = np.arange(int(round(duration * cfg.rate_hz)) + 1) / cfg.rate_hz
    fist = np.array([b for b in bumps if b <= stamps[-1]])

    markers = cfg.aruco if cfg.reference == "aruco" else None
    room = markers is not None and markers.setup == "room_cameras"
    layout = known = None
    if markers is not None and not room:
        layout, known = placed_layout(markers, seed), markers.layout.build()
    rig = None
    if room:
        for i in range(n_users):  # every user's cube has its ids, before any is simulated
            markers.cube.layout(i)
        rig = room_rig(markers, seed)
    walk = cfg.walk
    if name == CALIBRATION:
        walk = WalkParams(**{**walk.__dict__, **CALIBRATION_LOOK})

    def make_user(i: int, user_ss: np.random.SeedSequence) -> SimUser:
        rng = np.random.default_rng(user_ss)
        person = rng if user_seeds is None else np.random.default_rng([user_seeds[i], i])
        height = person.uniform(*cfg.eye_height_m)
        if name == RECORDED:
            body = recorded_head(_placed_head(cfg.head_motion, stamps, height), stamps)
        else:
            planar = pa.sample_path(paths[i], stamps)
            contact = None
            if name == "multi_user":
                direction = np.array([np.cos(np.pi + 2 * np.pi * i / n_users),
                                      np.sin(np.pi + 2 * np.pi * i / n_users)])
                contact = np.tile(np.r_[0.04 * direction, 1.25], (len(stamps), 1))
            body = head_and_hands(planar, height, walk, rng, contact)
        world_T_eye = Trajectory.adopt(stamps, body.world_T_eye, "world", "eye")
        model = cfg.aruco if cfg.reference == "aruco" else cfg.mocap
        drawn = model.draw_offset(person)
        offset = drawn if body_T_eye is None else np.asarray(body_T_eye[i], dtype=float)
        truth = UserTruth(
            world_T_eye=world_T_eye,
            world_T_lhand=Trajectory.adopt(stamps, body.world_T_lhand, "world", "lhand"),
            world_T_rhand=Trajectory.adopt(stamps, body.world_T_rhand, "world", "rhand"),
            body_T_eye=offset,
            eye_height_m=float(height),
        )
        headset = simulate_headset(stamps, body.world_T_eye, body.world_T_lhand,
                                   body.world_T_rhand, cfg.headset, rng)
        if markers is not None:
            reference = simulate_aruco(stamps, body.eye_at, offset, markers, rng,
                                       body=f"user{i + 1}_{markers.body}", layout=layout,
                                       rig=rig, user=i, known=known)
        else:
            reference = simulate_mocap(stamps, body.eye_at, offset, cfg.mocap, rng,
                                       body=f"user{i + 1}")
        return SimUser(f"user{i + 1}", truth, headset, reference)

    # every user draws from a generator of its own, so they can be made in parallel: numpy
    # releases the GIL on large arrays, and the result does not depend on the order
    user_seqs = ss.spawn(n_users + 1)[1:]
    chosen = range(n_users) if users is None else list(users)
    if not chosen or not all(0 <= i < n_users for i in chosen):
        raise ConfigError(f"users {list(chosen)}: scenario {name!r} has users 0 to "
                          f"{n_users - 1}")
    workers = min(len(chosen), workers or os.cpu_count() or 1)
    if workers > 1:
        with ThreadPoolExecutor(workers) as pool:
            made = list(pool.map(make_user, chosen, [user_seqs[i] for i in chosen]))
    else:
        made = [make_user(i, user_seqs[i]) for i in chosen]
    return Scenario(name, run, seed, cfg.rate_hz, made, fist)
