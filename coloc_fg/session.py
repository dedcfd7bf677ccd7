"""The online loop of one user, with the reference implementation's states.

States:

``START``      waiting: the reference counts as live once a measurement has arrived (for mocap:
               a sample other than the server's placeholder, and not an occlusion), and the
               headset must report itself tracked;
``CALIBRATE``  with a calibration given, passed through at once; without one, pairs are
               collected for ``calibrate_s`` seconds and ``calibration_method`` is run on them;
``TRACK``      aligns once on entry (the strategy's ``start``), then asks the strategy for the
               origin at every frame;
``CORRECT``    a frame at which the strategy re-aligned (a discrete correction); the session
               returns to TRACK at once;
``ERROR``      the headset untracked, or no new measurement, for longer than
               ``loss_timeout_s``; the last origin is held, and TRACK resumes (aligning again)
               when both inputs are back.

Every transition is an :class:`Event` with its time. At every frame the strategy is given
only the measurements that have arrived by then (``arrival <= t``).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .calibration import CalibrationMethod, CalibrationResult, calibrate
from .clock import ClockModel, as_clock
from .geometry import FloatArray
from .reference import ReferenceSamples, ReferenceStream
from .strategies import Frame, SessionContext, Strategy
from .trajectory import Trajectory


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
    source: State  #: the state before
    target: State  #: the state after
    reason: str


@dataclass(frozen=True)
class SessionResult:
    """What one user's session did, frame by frame."""

    strategy: str
    track_T_eye: Trajectory  #: the headset's own tracking
    world_T_track: Trajectory  #: the XR origin applied at each frame
    states: np.ndarray  #: (N,) State values
    events: list[Event]
    received_world_T_eye: FloatArray  #: (N, 4, 4) newest arrived reference eye pose, or NaN
    body_T_eye: FloatArray
    clock_offset_s: float
    calibration: CalibrationResult | None = None  #: the in-session calibration, if one ran

    @cached_property
    def displayed(self) -> Trajectory:
        """``world_T_eye`` as displayed: ``world_T_track @ track_T_eye`` (computed once)."""
        return self.world_T_track.compose(self.track_T_eye)

    @property
    def active(self) -> np.ndarray:
        """Frames from the first TRACK on (what a user sees once tracking has started)."""
        return np.maximum.accumulate(self.states >= State.TRACK)

    def corrections(self) -> list[Event]:
        return [e for e in self.events if e.target == State.CORRECT]


class Session:
    """One user's session over a recording, frame by frame at the headset's stamps.

    ``track_T_eye`` is the headset's own tracking, ``tracked`` its flag per frame,
    ``reference`` the reference as received. ``body_T_eye`` None: calibrate in-session with
    ``calibration_method`` after ``calibrate_s`` seconds of pairs.
    """

    def __init__(self, track_T_eye: Trajectory, tracked: np.ndarray,
                 reference: ReferenceStream, strategy: Strategy,
                 body_T_eye: FloatArray | None, clock_offset_s: ClockModel | float = 0.0,
                 loss_timeout_s: float = 0.5, calibrate_s: float = 30.0,
                 calibration_method: CalibrationMethod = CalibrationMethod.PAPER):
        self.track_T_eye = track_T_eye
        n = len(track_T_eye)
        self.tracked = np.asarray(tracked, dtype=bool)
        if self.tracked.shape != (n,):
            raise ValueError(f"tracked must have shape ({n},), got {self.tracked.shape}")
        self.reference = reference
        self.strategy = strategy
        self.body_T_eye = body_T_eye
        self.clock = as_clock(clock_offset_s)
        self.clock_offset_s = self.clock.offset_s
        self.loss_timeout_s = loss_timeout_s
        self.calibrate_s = calibrate_s
        self.calibration_method = calibration_method
        m = reference.measured
        self._arrival = reference.arrival_stamps[m]
        self._capture = reference.capture_stamps[m]
        self._body = reference.world_T_body[m]
        # how many measurements have arrived by each frame
        self._count = np.searchsorted(self._arrival, track_T_eye.stamps, side="right")
        self._samples = reference.samples(body_T_eye) if body_T_eye is not None else None
        self.events: list[Event] = []
        self.state = State.START
        self.origin = np.eye(4)
        self.calibration: CalibrationResult | None = None
        self._untracked_since: float | None = None
        self._calib_start: float | None = None

    def run(self) -> SessionResult:
        stamps = self.track_T_eye.stamps
        n = len(stamps)
        origins = np.empty((n, 4, 4))
        states = np.empty(n, dtype=np.int8)
        received = np.full((n, 4, 4), np.nan)
        prev = 0
        for k in range(n):
            t = float(stamps[k])
            count = int(self._count[k])
            if self.tracked[k]:
                self._untracked_since = None
            elif self._untracked_since is None:
                self._untracked_since = t
            frame = self._frame(k, prev, count)
            prev = count
            if frame.latest_world_T_eye is not None:
                received[k] = frame.latest_world_T_eye
            state_before = self.state
            if self.state == State.START:
                self._start(frame)
            if self.state == State.CALIBRATE:
                frame = self._calibrate(frame, count)
                if frame.latest_world_T_eye is not None:
                    received[k] = frame.latest_world_T_eye
            elif self.state == State.TRACK and state_before == State.TRACK:
                self._track(frame)
            elif self.state == State.ERROR:
                self._error(frame)
            origins[k] = self.origin
            states[k] = self.state
            if self.state == State.CORRECT:
                self._go(State.TRACK, frame, "correction applied")
        assert self.body_T_eye is not None or not np.any(states >= State.TRACK)
        return SessionResult(
            strategy=self.strategy.name,
            track_T_eye=self.track_T_eye,
            world_T_track=Trajectory(stamps, origins, "world", self.track_T_eye.parent),
            states=states,
            events=self.events,
            received_world_T_eye=received,
            body_T_eye=np.asarray(self.body_T_eye if self.body_T_eye is not None
                                  else np.eye(4)),
            clock_offset_s=self.clock_offset_s,
            calibration=self.calibration,
        )

    # --- frames and transitions ------------------------------------------------------------

    def _frame(self, k: int, prev: int, count: int, new: bool = True) -> Frame:
        """What the strategy may know at frame ``k``: the measurements arrived by then
        (``count``), those since ``prev`` as new ones (none while uncalibrated)."""
        have = count > 0
        samples = self._samples
        fresh = samples[prev:count] if samples is not None and new and count > prev \
            else ReferenceSamples.empty()
        return Frame(k, float(self.track_T_eye.stamps[k]), self.track_T_eye.poses[k],
                     bool(self.tracked[k]), fresh,
                     samples.world_T_eye[count - 1] if samples is not None and have else None,
                     self._body[count - 1] if have else None,
                     float(self._capture[count - 1]) if have else None,
                     float(self._arrival[count - 1]) if have else None)

    def _go(self, target: State, frame: Frame, reason: str) -> None:
        self.events.append(Event(frame.t, frame.index, self.state, target, reason))
        self.state = target

    def _reference_age(self, frame: Frame) -> float:
        return frame.t - frame.latest_arrival_t if frame.latest_arrival_t is not None \
            else np.inf

    # --- the states --------------------------------------------------------------------------

    def _start(self, frame: Frame) -> None:
        if frame.latest_arrival_t is not None and frame.tracked:
            self._go(State.CALIBRATE, frame, "reference live and headset tracked")
            self._calib_start = frame.t

    def _calibrate(self, frame: Frame, count: int) -> Frame:
        """Calibrate in session once ``calibrate_s`` of pairs are in; enter TRACK when a
        calibration and an eye pose are there. Returns the frame the strategy starts on."""
        t = frame.t
        if self.body_T_eye is None and self._calib_start is not None \
                and t - self._calib_start >= self.calibrate_s:
            window = (self._arrival <= t) & (self._arrival >= self._calib_start)
            self.calibration = calibrate(
                self.track_T_eye.between(self._calib_start, t),
                Trajectory(self._capture[window], self._body[window], "world",
                           self.reference.body),
                self.calibration_method, clock_offset_s=self.clock,
                tracked=self.tracked[(self.track_T_eye.stamps >= self._calib_start)
                                     & (self.track_T_eye.stamps <= t)])
            self.body_T_eye = self.calibration.body_T_eye
            self._samples = self.reference.samples(self.body_T_eye)
            frame = self._frame(frame.index, count, count, new=False)
        if self.body_T_eye is not None and frame.latest_world_T_eye is not None:
            if self.strategy.context is None:
                rate_hz = 1.0 / float(np.median(np.diff(self.track_T_eye.stamps)))
                self.strategy.reset(SessionContext(np.asarray(self.body_T_eye), rate_hz,
                                                   self.clock))
            self._go(State.TRACK, frame, "calibration ready" if self.calibration is None
                     else f"calibrated in session ({self.calibration.pairs} pairs)")
            self.origin = self.strategy.start(frame)
        return frame

    def _track(self, frame: Frame) -> None:
        timeout = self.loss_timeout_s
        if self._untracked_since is not None and frame.t - self._untracked_since > timeout:
            self._go(State.ERROR, frame, f"headset untracked for more than {timeout} s")
        elif self._reference_age(frame) > timeout:
            self._go(State.ERROR, frame, f"no reference measurement for more than {timeout} s")
        else:
            update = self.strategy.step(frame, self.origin)
            self.origin = update.world_T_track
            if update.corrected:
                self._go(State.CORRECT, frame, update.reason or "re-aligned")

    def _error(self, frame: Frame) -> None:
        if frame.tracked and self._reference_age(frame) <= self.loss_timeout_s:
            self._go(State.TRACK, frame, "inputs back")
            self.origin = self.strategy.start(frame)


def run_session(track_T_eye: Trajectory, tracked: np.ndarray, reference: ReferenceStream,
                strategy: Strategy, body_T_eye: FloatArray | None,
                clock_offset_s: ClockModel | float = 0.0, loss_timeout_s: float = 0.5,
                calibrate_s: float = 30.0,
                calibration_method: CalibrationMethod = CalibrationMethod.PAPER
                ) -> SessionResult:
    """:class:`Session` ``(...).run()``: ``strategy`` over one user's recording."""
    return Session(track_T_eye, tracked, reference, strategy, body_T_eye, clock_offset_s,
                   loss_timeout_s, calibrate_s, calibration_method).run()
