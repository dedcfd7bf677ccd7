"""TUM RGB-D trajectory format: ``stamp tx ty tz qx qy qz qw`` per line, '#' comments.

Stamps in seconds, positions in metres, quaternions scalar last. The frames are whatever the
file's producer used; the reader names them ``parent`` and ``child``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import FormatError
from ..trajectory import Trajectory
from ._text import check_sorted, check_values, numbered_rows, parse_floats, read_text

EXPECTED = "8 numbers per line: stamp tx ty tz qx qy qz qw"


def read_tum(path: str | Path, parent: str = "world", child: str = "body",
             normalize: bool = False) -> Trajectory:
    """Read a TUM file. Repeated stamps are kept (see :mod:`coloc_fg.trajectory`);
    ``normalize`` accepts quaternions of any non-zero norm (see :mod:`coloc_fg.io._text`)."""
    text = read_text(path)
    rows, lines = [], []
    for line, fields in numbered_rows(path, text, delimiter=None):
        if len(fields) != 8:
            raise FormatError(path, f"{len(fields)} fields; expected {EXPECTED}", line=line)
        rows.append(parse_floats(path, line, fields, EXPECTED))
        lines.append(line)
    if not rows:
        raise FormatError(path, f"no poses; expected {EXPECTED}")
    data = np.array(rows)
    check_values(path, lines, data[:, 0], data[:, 1:4], data[:, 4:8], normalize)
    check_sorted(path, lines, [r[0] for r in rows])
    return Trajectory.from_pos_quat_xyzw(data[:, 0], data[:, 1:4], data[:, 4:8], parent, child)


def write_tum(path: str | Path, trajectory: Trajectory) -> None:
    """Write ``trajectory`` as TUM text (full float precision)."""
    pos = trajectory.positions
    quat = trajectory.quat_xyzw
    data = np.column_stack([trajectory.stamps, pos, quat])
    header = f"{trajectory.name}: stamp[s] tx ty tz[m] qx qy qz qw"
    np.savetxt(path, data, fmt="%.9f", header=header)
