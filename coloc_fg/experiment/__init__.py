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
``--resume``), :mod:`.report` (tables and output files), :mod:`.figures`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from ..config import ExperimentConfig
from .cell import CellResult, run_cell
from .plan import Cell, CellKind, plan
from .report import format_tables, write_outputs
from .rows import CALIBRATION_COLUMNS, COLUMNS, CalibrationRow, Row
from .store import CellStore


@dataclass
class ExperimentResult:
    """Every cell's results, in plan order."""

    rows: list[Row] = field(default_factory=list)
    calibration_rows: list[CalibrationRow] = field(default_factory=list)
    figures: dict[str, bytes] = field(default_factory=dict)  #: scenario -> PNG
    reused: int = 0  #: cells taken from a store (finished by an interrupted run)

    def add(self, cell: Cell, result: CellResult) -> None:
        self.rows.extend(result.rows)
        self.calibration_rows.extend(result.calibration_rows)
        if result.figure_png is not None:
            self.figures[cell.name] = result.figure_png


def run_experiment(cfg: ExperimentConfig,
                   on_cell: Callable[[Cell, CellResult], None] | None = None,
                   store: CellStore | None = None) -> ExperimentResult:
    """Every cell of ``cfg``, one after another; ``on_cell`` sees each as it finishes. With a
    ``store``, a cell it holds is taken from it, and every cell run is kept in it."""
    out = ExperimentResult()
    for cell in plan(cfg):
        result = store.load(cell) if store is not None else None
        if result is not None:
            out.reused += 1
        else:
            result = run_cell(cell)
            if store is not None:
                store.save(cell, result)
        out.add(cell, result)
        if on_cell is not None:
            on_cell(cell, result)
    return out


__all__ = ["CALIBRATION_COLUMNS", "COLUMNS", "CalibrationRow", "Cell", "CellKind",
           "CellResult", "CellStore", "ExperimentResult", "Row", "format_tables", "plan",
           "run_cell", "run_experiment", "write_outputs"]
