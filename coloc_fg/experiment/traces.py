"""What happened in one run, over time: the inputs of its figures and its rerun recording.

A cell gathers a :class:`UserRun` per user (the truth, the reference as received, each
strategy's session) and reduces them to a :class:`RunTrace`, small enough to send back from a
worker and keep for ``--resume``: per user and strategy the co-location error at every frame
from the first TRACK on, the times of the corrections, the headset's relocalisations, and for
the run drawn top-down the displayed and true paths (x, y).
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field

import numpy as np

from ..clock import ClockModel
from ..geometry import FloatArray
from ..reference import ReferenceStream
from ..session import SessionResult
from ..trajectory import Trajectory


@dataclass(frozen=True)
class UserRun:
    """One user of a run: what was true, what the reference delivered, what each strategy
    displayed (sessions by strategy column)."""

    name: str
    world_T_eye: Trajectory  #: the truth (simulation) or the reference eye (recordings)
    hands: dict[str, Trajectory]  #: ``left_hand``/``right_hand`` truth, if known
    reference: ReferenceStream
    clock: ClockModel  #: reference clock minus headset clock (true, or calibrated)
    relocalisations: FloatArray  #: when the headset's tracking jumped [s] (if known)
    sessions: dict[str, SessionResult] = field(default_factory=dict)

    def error_m(self, strategy: str) -> tuple[FloatArray, FloatArray]:
        """Stamps and co-location error [m] (displayed vs true eye) of the active frames."""
        res = self.sessions[strategy]
        act = res.active
        return res.displayed.stamps[act], np.linalg.norm(
            res.displayed.positions[act] - self.world_T_eye.positions[act], axis=1)


@dataclass(frozen=True)
class Series:
    """One strategy for one user."""

    user: str
    strategy: str
    stamps: FloatArray  #: the active frames [s]
    error_m: FloatArray  #: co-location error at those frames
    corrections: FloatArray  #: stamps of the discrete corrections
    xy: FloatArray | None = None  #: (N, 2) displayed path, for the run drawn top-down
    truth_xy: FloatArray | None = None  #: (N, 2) the true path at the same frames


@dataclass(frozen=True)
class RunTrace:
    scenario: str
    label: str  #: which run, e.g. ``seed 0 run 1``
    series: list[Series]
    relocalisations: dict[str, FloatArray]  #: user -> stamps

    @property
    def drawn(self) -> bool:
        return any(s.xy is not None for s in self.series)

    @property
    def strategies(self) -> list[str]:
        return list(dict.fromkeys(s.strategy for s in self.series))

    @property
    def users(self) -> list[str]:
        return list(dict.fromkeys(s.user for s in self.series))

    def to_bytes(self) -> bytes:
        arrays: dict[str, np.ndarray] = {}
        meta = {"scenario": self.scenario, "label": self.label, "series": [],
                "relocalisations": list(self.relocalisations)}
        for i, s in enumerate(self.series):
            meta["series"].append([s.user, s.strategy, s.xy is not None])
            arrays[f"s{i}_stamps"] = s.stamps
            arrays[f"s{i}_error"] = s.error_m.astype(np.float32)
            arrays[f"s{i}_corrections"] = s.corrections
            if s.xy is not None:
                arrays[f"s{i}_xy"] = s.xy.astype(np.float32)
                arrays[f"s{i}_truth_xy"] = s.truth_xy.astype(np.float32)
        for user, stamps in self.relocalisations.items():
            arrays[f"reloc_{user}"] = stamps
        buf = io.BytesIO()
        np.savez_compressed(buf, meta=np.array(json.dumps(meta)), **arrays)
        return buf.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes) -> RunTrace:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            series = [Series(user, strategy, z[f"s{i}_stamps"],
                             z[f"s{i}_error"].astype(float), z[f"s{i}_corrections"],
                             z[f"s{i}_xy"].astype(float) if has_xy else None,
                             z[f"s{i}_truth_xy"].astype(float) if has_xy else None)
                      for i, (user, strategy, has_xy) in enumerate(meta["series"])]
            return cls(meta["scenario"], meta["label"], series,
                       {u: z[f"reloc_{u}"] for u in meta["relocalisations"]})


def trace_of(scenario: str, label: str, users: list[UserRun], drawn: bool) -> RunTrace:
    """The trace of a run (``drawn``: keep the paths, for the top-down figure)."""
    series = []
    for user in users:
        for name, res in user.sessions.items():
            stamps, err = user.error_m(name)
            act = res.active
            series.append(Series(
                user.name, name, stamps, err, np.array([e.t for e in res.corrections()]),
                res.displayed.positions[act, :2] if drawn else None,
                user.world_T_eye.positions[act, :2] if drawn else None))
    return RunTrace(scenario, label, series,
                    {u.name: np.asarray(u.relocalisations, float) for u in users})
