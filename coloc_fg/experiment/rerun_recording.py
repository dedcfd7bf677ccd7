"""A run as a rerun recording (``OUT/recordings/<scenario>_seed<S>_run<R>.rrd``, or
``<recording>.rrd``): scrub through a session and see where and why a strategy jumps or lags.

Entity paths (scripts rely on them), on the one timeline ``time`` [s, the headset's clock]:

``world/room``                          floor grid and room bounds (static)
``world/{user}/truth/eye``              the true eye (simulation) or the reference's (recordings);
``world/{user}/truth/left_hand``, ``.../right_hand``   the true hands (simulation)
``world/{user}/reference``              each reference sample (the mocap body) at capture time
``world/{user}/reference_arrived``      the same sample when it arrived
``world/{user}/{strategy}/eye``         what the strategy displays
``world/{user}/{strategy}/origin``      its XR origin (``world_T_track``)
``errors/{user}/{strategy}/ate``        co-location error [m] per frame (from the first TRACK)
``errors/{user}/{strategy}/correction_step``  how far the origin's change moved the eye [m]
``events/{user}/{strategy}``            state transitions and corrections (text log)
``events/{user}/headset``               relocalisations of the headset's tracking

plus static paths (``world/{user}/truth/path``, ``world/{user}/{strategy}/path``) and a default
blueprint: the room in 3D beside the errors over time and the events.
"""

from __future__ import annotations

import numpy as np

from ..metrics import correction_steps
from ..rrd import RecordingWriter, Views
from ..session import State
from .traces import UserRun

COLORS = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
          (140, 86, 75), (227, 119, 194), (127, 127, 127)]
LEVELS = {State.CORRECT: "WARN", State.ERROR: "ERROR"}


def views(users: list[UserRun]) -> Views:
    """The room in 3D beside the errors over time and the events."""
    strategies = list(dict.fromkeys(s for u in users for s in u.sessions))
    ate = [f"errors/{u.name}/{s}/ate" for u in users for s in strategies]
    steps = [f"errors/{u.name}/{s}/correction_step" for u in users for s in strategies]
    return Views("world", "room", [("co-location error [m]", ate),
                                   ("correction step [m]", steps)], log_origin="events")


def _room(writer: RecordingWriter, users: list[UserRun], room_half_size_m: float | None
          ) -> None:
    if room_half_size_m is not None:
        half, center = room_half_size_m, (0.0, 0.0)
    else:  # a recording: the floor under what was recorded
        xy = np.concatenate([u.world_T_eye.positions[:, :2] for u in users])
        center = tuple((xy.min(axis=0) + xy.max(axis=0)) / 2)
        half = float(np.ceil(np.max(xy.max(axis=0) - xy.min(axis=0)) / 2 + 0.5))
    writer.floor("world/room", half, 1.0 if half > 1.5 else 0.25, center)
    height = max(2.5, float(max(u.world_T_eye.positions[:, 2].max() for u in users)) + 0.3)
    writer.box("world/room/bounds", [center[0], center[1], height / 2],
               [half, half, height / 2])


def record_run(key: str, users: list[UserRun], room_half_size_m: float | None) -> bytes:
    """The recording of one run (``room_half_size_m``: the simulated room; None: recorded)."""
    w = RecordingWriter(key)
    _room(w, users, room_half_size_m)
    for user in users:
        u = user.name
        truth = user.world_T_eye
        w.poses(f"world/{u}/truth/eye", truth.stamps, truth.poses)
        w.path(f"world/{u}/truth/path", truth.positions, (150, 150, 150))
        for hand, traj in user.hands.items():
            w.poses(f"world/{u}/truth/{hand}", traj.stamps, traj.poses)
        ref = user.reference
        m = ref.measured
        w.poses(f"world/{u}/reference", user.clock.to_headset(ref.capture_stamps[m]),
                ref.world_T_body[m])
        w.poses(f"world/{u}/reference_arrived", ref.arrival_stamps[m], ref.world_T_body[m])
        if len(user.relocalisations):
            w.events(f"events/{u}/headset", user.relocalisations,
                     ["relocalised: the tracking frame jumped"] * len(user.relocalisations),
                     ["WARN"] * len(user.relocalisations))
        for k, (name, res) in enumerate(user.sessions.items()):
            color = COLORS[k % len(COLORS)]
            shown = res.displayed
            w.poses(f"world/{u}/{name}/eye", shown.stamps, shown.poses)
            w.poses(f"world/{u}/{name}/origin", res.world_T_track.stamps,
                    res.world_T_track.poses)
            act = res.active
            w.path(f"world/{u}/{name}/path", shown.positions[act], color)
            stamps, err = user.error_m(name)
            w.scalars(f"errors/{u}/{name}/ate", stamps, err)
            first = int(np.argmax(act))
            steps = correction_steps(res.world_T_track[first:], res.track_T_eye[first:])
            w.scalars(f"errors/{u}/{name}/correction_step", shown.stamps[first + 1:],
                      steps.translation_m)
            w.events(f"events/{u}/{name}", [e.t for e in res.events],
                     [f"{e.source.name} -> {e.target.name}: {e.reason}" for e in res.events],
                     [LEVELS.get(e.target, "INFO") for e in res.events])
    return w.finish(views(users))
