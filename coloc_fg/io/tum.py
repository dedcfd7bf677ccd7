"""TUM RGB-D trajectory format: ``stamp tx ty tz qx qy qz qw`` per line, '#' comments.

Stamps in seconds, positions in metres, quaternions scalar last. The frames are whatever the
file's producer used; the reader names them ``parent`` and ``child``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import FormatError
from ..trajectory import Trajectory
from ._text import check_quaternion, check_sorted, numbered_rows, parse_floats, read_text

EXPECTED = "8 numbers per line: stamp tx ty tz qx qy qz qw"


def read_tum(path: str | Path, parent: str = "world", child: str = "body") -> Trajectory:
    """Read a TUM file. Repeated stamps are kept (see :mod:`coloc_fg.trajectory`)."""
    text = read_text(path)
    rows, lines = [], []
    for line, fields in numbered_rows(path, text, delimiter=None):
        if len(fields) != 8:
            raise FormatError(path, f"{len(fields)} fields; expected {EXPECTED}", line=line)
        values = parse_floats(path, line, fields, EXPECTED)
        check_quaternion(path, line, values[4:8])
        rows.append(values)
        lines.append(line)
    if not rows:
        raise FormatError(path, f"no poses; expected {EXPECTED}")
    check_sorted(path, lines, [r[0] for r in rows])
    data = np.array(rows)
    return Trajectory.from_pos_quat_xyzw(data[:, 0], data[:, 1:4], data[:, 4:8], parent, child)


def write_tum(path: str | Path, trajectory: Trajectory) -> None:
    """Write ``trajectory`` as TUM text (full float precision)."""
    pos = trajectory.positions
    quat = trajectory.quat_xyzw
    data = np.column_stack([trajectory.stamps, pos, quat])
    header = f"{trajectory.name}: stamp[s] tx ty tz[m] qx qy qz qw"
    np.savetxt(path, data, fmt="%.9f", header=header)
