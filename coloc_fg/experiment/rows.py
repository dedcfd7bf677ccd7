"""The tidy rows an experiment produces, and their CSV files.

``results.csv``: one row per (scenario, run, user, strategy, metric):
``experiment,scenario,run,user,strategy,metric,value,unit``.
``calibration.csv``: one row per (scenario, run, user, calibration method, metric):
``experiment,scenario,run,user,method,metric,value,unit``. The marker mapping's rows
(``calibration.map_markers``) name the marker in the user column (``marker12``; ``room``
for the whole map) and ``planned``, ``mapped`` or ``graph_corners`` as the method: the layout
as planned, as mapped, or as the ``graph_corners`` calibration mapped it along with
``eye_T_camera``, against the markers as placed.
Values are written with full float precision (``repr``), so reading them back gives the very
same numbers.
"""

from __future__ import annotations

import csv
import io
from dataclasses import astuple, dataclass
from pathlib import Path

from ..errors import FormatError

COLUMNS = ("experiment", "scenario", "run", "user", "strategy", "metric", "value", "unit")
CALIBRATION_COLUMNS = ("experiment", "scenario", "run", "user", "method", "metric", "value",
                       "unit")


@dataclass(frozen=True)
class Row:
    """One metric of one user's session under one strategy."""

    experiment: str
    scenario: str
    run: int
    user: str
    strategy: str  #: the strategy's column label
    metric: str
    value: float
    unit: str


@dataclass(frozen=True)
class CalibrationRow:
    """One figure of one user's calibration by one method (or of one marker's mapping)."""

    experiment: str
    scenario: str
    run: int
    user: str
    method: str
    metric: str
    value: float
    unit: str


def fields(row: Row | CalibrationRow) -> list[str | int]:
    """A row's CSV fields (the value with full precision)."""
    values = astuple(row)
    return [*values[:6], repr(float(values[6])), values[7]]


def rows_csv(rows: list[Row] | list[CalibrationRow], columns: tuple[str, ...],
             extra: list[list[str]] | None = None) -> str:
    """The rows as CSV text with a header (``columns``, then a field per ``extra`` value:
    ``extra[i]`` goes with ``rows[i]``)."""
    out = io.StringIO(newline="")
    w = csv.writer(out, lineterminator="\r\n")
    w.writerow(columns)
    for i, r in enumerate(rows):
        w.writerow([*fields(r), *(extra[i] if extra else [])])
    return out.getvalue()


def parse_rows(text: str, kind: type[Row] | type[CalibrationRow], where: str | Path) -> list:
    """Rows written by :func:`rows_csv` (``kind`` is :class:`Row` or :class:`CalibrationRow`);
    errors name ``where``."""
    columns = COLUMNS if kind is Row else CALIBRATION_COLUMNS
    reader = csv.reader(io.StringIO(text, newline=""))
    if tuple(next(reader, ())) != columns:
        raise FormatError(where, f"expected the header {','.join(columns)}", line=1)
    rows = []
    for line, r in enumerate(reader, start=2):
        try:
            rows.append(kind(r[0], r[1], int(r[2]), r[3], r[4], r[5], float(r[6]), r[7]))
        except (IndexError, ValueError):
            raise FormatError(where, f"expected {len(columns)} fields: {','.join(columns)}",
                              line=line) from None
    return rows


def read_rows(path: Path, kind: type[Row] | type[CalibrationRow]) -> list:
    """:func:`parse_rows` of a file."""
    return parse_rows(path.read_text(encoding="utf-8"), kind, path)
