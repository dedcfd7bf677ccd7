"""Running an experiment config: scenarios x seeds x runs x strategies, on the simulator, and
recorded sessions.

For every user of every simulated run, a calibration recording (the same rigid body, a
separate session) is simulated and calibrated with every method in ``calibration.compare``;
the method in ``calibration.method`` (or the simulator's truth) feeds the session. Then every
strategy runs the online session on the same data, and the metrics are computed over the
frames from the first TRACK on (:mod:`.evaluate` lists them).

Modules, in the order of the work: :mod:`.plan` (the cells of a config), :mod:`.cell` (running
one), :mod:`.calibrations` (its calibration step), :mod:`.evaluate` (its metrics),
:mod:`.rows` (the tidy rows and their CSV), :mod:`.store` (finished cells kept for
``--resume``), :mod:`.report` (tables and output files), :mod:`.traces` (a run over time),
:mod:`.figures` (drawn from the traces and rows), :mod:`.rerun_recording` (a run for rerun).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ..config import ExperimentConfig
from ..engine import Engine
from .cell import CellResult, CellWarning, recording_name, reissue, run_cell
from .plan import Cell, CellKind, plan
from .report import format_tables, write_outputs
from .rows import CALIBRATION_COLUMNS, COLUMNS, CalibrationRow, Row
from .store import CellStore
from .traces import RunTrace


@dataclass
class ExperimentResult:
    """Every cell's results, in plan order."""

    rows: list[Row] = field(default_factory=list)
    calibration_rows: list[CalibrationRow] = field(default_factory=list)
    traces: list[RunTrace] = field(default_factory=list)  #: per cell (``figures: true``)
    recordings: dict[str, bytes] = field(default_factory=dict)  #: file name -> ``.rrd``
    reused: int = 0  #: cells taken from a store (finished by an interrupted run)

    def add(self, cell: Cell, result: CellResult) -> None:
        self.rows.extend(result.rows)
        self.calibration_rows.extend(result.calibration_rows)
        if result.trace is not None:
            self.traces.append(RunTrace.from_bytes(result.trace))
        if result.recording is not None:
            self.recordings[recording_name(cell)] = result.recording


def run_experiment(cfg: ExperimentConfig,
                   on_cell: Callable[[Cell, CellResult], None] | None = None,
                   store: CellStore | None = None, engine: Engine | None = None
                   ) -> ExperimentResult:
    """Every cell of ``cfg`` on ``engine`` (default: this process, one after another);
    ``on_cell`` sees each as it finishes. With a ``store``, a cell it holds is taken from it,
    and every cell run is kept in it. The results are in plan order whatever order the cells
    finish in; the first cell that fails stops the run (the finished ones stay stored)."""
    cells = plan(cfg)
    results: list[CellResult | None] = [None] * len(cells)
    reused = 0
    for i, cell in enumerate(cells):
        results[i] = store.load(cell) if store is not None else None
        if results[i] is not None:
            reused += 1
            if on_cell is not None:
                on_cell(cell, results[i])
    # the longest cells first, so that no worker waits for the last one at the end
    todo = sorted((i for i, r in enumerate(results) if r is None), key=lambda i: -cells[i].cost)
    with engine or Engine() as runner:
        for j, outcome in runner.run(run_cell, [cells[i] for i in todo]):
            if isinstance(outcome, BaseException):
                raise outcome
            cell = cells[todo[j]]
            reissue(outcome)
            if store is not None:
                store.save(cell, outcome)
            results[todo[j]] = outcome
            if on_cell is not None:
                on_cell(cell, outcome)
    out = ExperimentResult(reused=reused)
    for cell, result in zip(cells, results, strict=True):
        out.add(cell, result)
    return out


__all__ = ["CALIBRATION_COLUMNS", "COLUMNS", "CalibrationRow", "Cell", "CellKind",
           "CellResult", "CellStore", "CellWarning", "ExperimentResult", "Row", "RunTrace",
           "format_tables", "plan", "recording_name", "reissue", "run_cell", "run_experiment",
           "write_outputs"]
