"""Finished cells kept in a results folder, so that an interrupted run resumes: each cell's
rows, calibration rows, trace and rerun recording, written when the cell ends (see
:class:`coloc_fg.output_folder.OutputFolder`)."""

from __future__ import annotations

from ..output_folder import OutputFolder
from .cell import CellResult
from .plan import Cell
from .rows import CALIBRATION_COLUMNS, COLUMNS, CalibrationRow, Row, parse_rows, rows_csv

ROWS, CALIBRATION, TRACE, RECORDING = "rows.csv", "calibration.csv", "trace.npz", "run.rrd"


class CellStore:
    """The cells of one run in ``folder`` (``.partial/cells/<key>/``)."""

    def __init__(self, folder: OutputFolder):
        self.folder = folder

    def load(self, cell: Cell) -> CellResult | None:
        """The cell's result if it finished before (None otherwise)."""
        files = self.folder.read_cell(cell.key)
        if files is None or ROWS not in files or CALIBRATION not in files:
            return None
        where = self.folder.cells / cell.key
        return CellResult(cell.key, parse_rows(files[ROWS].decode(), Row, where / ROWS),
                          parse_rows(files[CALIBRATION].decode(), CalibrationRow,
                                     where / CALIBRATION),
                          files.get(TRACE), files.get(RECORDING))

    def save(self, cell: Cell, result: CellResult) -> None:
        files = {ROWS: rows_csv(result.rows, COLUMNS).encode(),
                 CALIBRATION: rows_csv(result.calibration_rows, CALIBRATION_COLUMNS).encode()}
        if result.trace is not None:
            files[TRACE] = result.trace
        if result.recording is not None:
            files[RECORDING] = result.recording
        self.folder.write_cell(cell.key, files)
