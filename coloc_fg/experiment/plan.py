"""Planning an experiment: the cells of a config, each runnable on its own.

A :class:`Cell` is one scenario x seed x run (or one recording) of a config: a plain,
picklable description (the resolved config as plain data, and the cell's coordinates) that
:func:`coloc_fg.experiment.cell.run_cell` runs anywhere, in this process or in a worker. Its
:attr:`Cell.key` is a hash of that description: the same key, the same result.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

from ..config import ExperimentConfig, ScenarioSpec
from ..params import build_dataclass, to_plain
from ..recordings import RecordingSpec
from ..sim import paths as pa


class CellKind(enum.StrEnum):
    SIMULATED = "simulated"  #: a run of a simulated scenario
    RECORDING = "recording"  #: a recorded session


@dataclass(frozen=True)
class Cell:
    """One unit of an experiment (see the module docstring)."""

    config: dict[str, Any]  #: the resolved experiment config, as plain data
    kind: CellKind
    name: str  #: the scenario's or recording's name
    seed: int
    run: int
    run_id: int  #: the run's number in the results (runs numbered across seeds)
    figure: bool  #: draw this cell top-down (the first run of each scenario, a recording)

    @cached_property
    def experiment(self) -> ExperimentConfig:
        return build_dataclass(ExperimentConfig, self.config)

    @cached_property
    def key(self) -> str:
        """A hash of the whole description (16 hex digits)."""
        plain = {f.name: to_plain(getattr(self, f.name)) for f in dataclasses.fields(self)}
        text = json.dumps(plain, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def cost(self) -> float:
        """A rough estimate of the cell's work (user-seconds simulated times what runs on
        them), so that the longest cells start first and no worker waits at the end."""
        cfg = self.experiment
        if self.kind == CellKind.RECORDING:
            return math.inf  # unknown until read: start them first
        spec = self.scenario
        users = spec.users if spec.motion == "multi_user" else 1
        if spec.duration_s is not None:
            duration = spec.duration_s
        elif spec.motion == "multi_user":
            duration = 30.0 * spec.cycles
        elif spec.motion == "recorded":
            duration = 120.0  # unknown until read: about a recording's length
        else:
            one = pa.path_duration(pa.SINGLE_USER_PATHS[spec.motion](1, cfg.walk))
            duration = one * spec.repetitions
        methods = {*cfg.calibration.compare, cfg.calibration.method}
        graphs = {"graph", "graph_corners"} & set(methods)
        calibration = cfg.calibration.duration_s * (5.0 * len(graphs) if graphs else 0.5)
        return users * (duration * len(cfg.strategies) + calibration)

    @property
    def label(self) -> str:
        return f"{self.name} seed {self.seed} run {self.run}" \
            if self.kind == CellKind.SIMULATED else f"recording {self.name}"

    @property
    def scenario(self) -> ScenarioSpec:
        return next(s for s in self.experiment.scenarios if s.name == self.name)

    @property
    def recording(self) -> RecordingSpec:
        return next(r for r in self.experiment.recordings if r.name == self.name)


def plan(cfg: ExperimentConfig) -> list[Cell]:
    """Every cell of ``cfg``, in the order of its results: per seed, per scenario, per run;
    then the recordings."""
    plain = to_plain(cfg)
    cells = []
    drawn: set[str] = set()
    for i, seed in enumerate(cfg.seeds):
        for spec in cfg.scenarios:
            for run in range(spec.runs):
                figure = cfg.figures and spec.name not in drawn
                drawn.add(spec.name)
                cells.append(Cell(plain, CellKind.SIMULATED, spec.name, seed, run,
                                  run + spec.runs * i, figure))
    cells += [Cell(plain, CellKind.RECORDING, rec.name, 0, 0, 0, cfg.figures)
              for rec in cfg.recordings]
    return cells
