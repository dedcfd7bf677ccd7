"""The online loop of one user, with the reference implementation's states.

States:

``START``      waiting: mocap counts as live once a sample other than the server's placeholder
               (and not an occlusion) has arrived, and the headset must report itself tracked;
``CALIBRATE``  with a calibration given, passed through at once; without one, pairs are
               collected for ``calibrate_s`` seconds and the paper's calibration is run;
``TRACK``      aligns once on entry (the strategy's ``start``), then asks the strategy for the
               origin at every frame;
``CORRECT``    a frame at which the strategy re-aligned (a discrete correction); the session
               returns to TRACK at once;
``ERROR``      the headset untracked, or no new mocap measurement, for longer than
               ``loss_timeout_s``; the last origin is held, and TRACK resumes (aligning again)
               when both inputs are back.

Every transition is an :class:`Event` with its time. At every frame the strategy is given
only the mocap samples that have arrived by then (``arrival <= t``).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import geometry as geo
from .calibration import CalibrationResult, calibrate
from .mocap import MocapStream
from .strategies import Frame, MocapSamples, SessionContext, Strategy
from .trajectory import Trajectory

FloatArray = geo.FloatArray


class State(enum.IntEnum):
    START = 0
    CALIBRATE = 1
    TRACK = 2
    CORRECT = 3
    ERROR = 4


@dataclass(frozen=True)
class Event:
    t: float  #: headset clock [s]
    frame: int
    source: str  #: state name before
    target: str  #: state name after
    reason: str


@dataclass(frozen=True)
class SessionResult:
    """What one user's session did, frame by frame."""

    strategy: str
    origin_T_camera: Trajectory
    world_T_origin: Trajectory
    states: np.ndarray  #: (N,) State values
    events: list[Event]
    received_world_T_eye: FloatArray  #: (N, 4, 4) newest arrived mocap eye pose, NaN if none
    body_T_eye: FloatArray
    clock_offset_s: float
    calibration: CalibrationResult | None = None  #: the in-session calibration, if one ran

    @cached_property
    def displayed(self) -> Trajectory:
        """``world_T_eye`` as displayed: ``world_T_origin @ origin_T_camera`` (computed once)."""
        return self.world_T_origin.compose(self.origin_T_camera.replace(parent="origin"))

    @property
    def active(self) -> np.ndarray:
        """Frames from the first TRACK on (what a user sees once tracking has started)."""
        started = np.maximum.accumulate(self.states >= State.TRACK)
        return started

    def corrections(self) -> list[Event]:
        return [e for e in self.events if e.target == State.CORRECT.name]


def run_session(
    origin_T_camera: Trajectory,
    tracked: np.ndarray,
    mocap: MocapStream,
    strategy: Strategy,
    body_T_eye: FloatArray | None,
    clock_offset_s: float = 0.0,
    loss_timeout_s: float = 0.5,
    calibrate_s: float = 30.0,
) -> SessionResult:
    """Run ``strategy`` over one user's recording, frame by frame at the headset's stamps.

    ``origin_T_camera`` is the headset's own tracking (``track_T_eye``), ``tracked`` its flag
    per frame, ``mocap`` the stream as received. ``body_T_eye`` None: calibrate in-session.
    """
    stamps = origin_T_camera.stamps
    cams = origin_T_camera.poses
    n = len(stamps)
    tracked = np.asarray(tracked, dtype=bool)
    if tracked.shape != (n,):
        raise ValueError(f"tracked must have shape ({n},), got {tracked.shape}")
    m_idx = np.flatnonzero(mocap.measured)
    m_arrival = mocap.arrival_stamps[m_idx]
    m_capture = mocap.capture_stamps[m_idx]
    m_body = mocap.poses[m_idx]
    # how many measured samples have arrived by each frame (placeholders never count)
    n_meas = np.searchsorted(m_arrival, stamps, side="right")

    def eye_poses(x: FloatArray) -> FloatArray:
        return m_body @ x

    m_eye = eye_poses(body_T_eye) if body_T_eye is not None else None

    origins = np.empty((n, 4, 4))
    states = np.empty(n, dtype=np.int8)
    received = np.full((n, 4, 4), np.nan)
    events: list[Event] = []
    state = State.START
    origin = np.eye(4)
    untracked_since: float | None = None
    calib_start: float | None = None
    calibration = None
    prev = 0

    def go(target: State, k: int, reason: str) -> None:
        nonlocal state
        events.append(Event(float(stamps[k]), k, state.name, target.name, reason))
        state = target

    empty = MocapSamples(np.zeros(0), np.zeros(0), np.zeros((0, 4, 4)), np.zeros((0, 4, 4)))
    for k in range(n):
        t = float(stamps[k])
        cnt = int(n_meas[k])
        if tracked[k]:
            untracked_since = None
        elif untracked_since is None:
            untracked_since = t
        have = cnt > 0
        if m_eye is not None and have:
            latest_eye = m_eye[cnt - 1]
            received[k] = latest_eye
            new = MocapSamples(m_capture[prev:cnt], m_arrival[prev:cnt], m_body[prev:cnt],
                               m_eye[prev:cnt]) if cnt > prev else empty
        else:
            latest_eye = None
            new = empty
        frame = Frame(k, t, cams[k], bool(tracked[k]), new, latest_eye,
                      m_body[cnt - 1] if have else None,
                      float(m_capture[cnt - 1]) if have else None,
                      float(m_arrival[cnt - 1]) if have else None)
        prev = cnt
        mark = state

        if state == State.START:
            if have and tracked[k]:
                go(State.CALIBRATE, k, "mocap live and headset tracked")
                calib_start = t
        if state == State.CALIBRATE:
            if body_T_eye is None and calib_start is not None and t - calib_start >= calibrate_s:

                cal_mask = (m_arrival <= t) & (m_arrival >= calib_start)
                calibration = calibrate(
                    origin_T_camera.between(calib_start, t),
                    Trajectory(m_capture[cal_mask], m_body[cal_mask], "world", mocap.body),
                    "paper", clock_offset_s=clock_offset_s)
                body_T_eye = calibration.body_T_eye
                m_eye = eye_poses(body_T_eye)
                frame = Frame(k, t, cams[k], bool(tracked[k]), empty, m_eye[cnt - 1],
                              m_body[cnt - 1], float(m_capture[cnt - 1]),
                              float(m_arrival[cnt - 1]))
                received[k] = m_eye[cnt - 1]
            if body_T_eye is not None and frame.latest_world_T_eye is not None:
                if strategy.context is None:
                    strategy.reset(SessionContext(np.asarray(body_T_eye), 1.0 / float(
                        np.median(np.diff(stamps))), clock_offset_s))
                go(State.TRACK, k, "calibration ready" if calibration is None
                   else f"calibrated in session ({calibration.pairs} pairs)")
                origin = strategy.start(frame)
        elif state == State.TRACK and mark == State.TRACK:
            mocap_age = t - frame.latest_arrival_t if frame.latest_arrival_t is not None \
                else np.inf
            if untracked_since is not None and t - untracked_since > loss_timeout_s:
                go(State.ERROR, k, f"headset untracked for more than {loss_timeout_s} s")
            elif mocap_age > loss_timeout_s:
                go(State.ERROR, k, f"no mocap measurement for more than {loss_timeout_s} s")
            else:
                res = strategy.step(frame, origin)
                origin = res.world_T_origin
                if res.corrected:
                    go(State.CORRECT, k, res.reason or "re-aligned")
        elif state == State.ERROR:
            mocap_age = t - frame.latest_arrival_t if frame.latest_arrival_t is not None \
                else np.inf
            if tracked[k] and mocap_age <= loss_timeout_s:
                go(State.TRACK, k, "inputs back")
                origin = strategy.start(frame)
        origins[k] = origin
        states[k] = state
        if state == State.CORRECT:
            go(State.TRACK, k, "correction applied")
    assert body_T_eye is not None or not np.any(states >= State.TRACK)
    return SessionResult(
        strategy=strategy.name,
        origin_T_camera=origin_T_camera,
        world_T_origin=Trajectory(stamps, origins, "world", "origin"),
        states=states,
        events=events,
        received_world_T_eye=received,
        body_T_eye=np.asarray(body_T_eye if body_T_eye is not None else np.eye(4)),
        clock_offset_s=clock_offset_s,
        calibration=calibration,
    )
