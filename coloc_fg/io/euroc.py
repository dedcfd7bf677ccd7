"""EuRoC MAV ground-truth CSV: ``stamp_ns, px, py, pz, qw, qx, qy, qz, ...``.

Stamps are integer nanoseconds; the quaternion is scalar *first*. Columns after the eighth
(velocities, biases) are ignored. Lines starting with '#' are comments (the header).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import FormatError
from ..trajectory import Trajectory
from ._text import check_sorted, check_values, numbered_rows, parse_floats, read_text

EXPECTED = "at least 8 comma-separated values: stamp_ns, px, py, pz, qw, qx, qy, qz"


def read_euroc(path: str | Path, parent: str = "world", child: str = "imu",
               normalize: bool = False) -> Trajectory:
    """Read a EuRoC ground-truth CSV into ``parent_T_child`` (stamps in seconds);
    ``normalize`` accepts quaternions of any non-zero norm (see :mod:`coloc_fg.io._text`)."""
    text = read_text(path)
    stamps, rows, lines = [], [], []
    for line, fields in numbered_rows(path, text, delimiter=","):
        if len(fields) < 8:
            raise FormatError(path, f"{len(fields)} fields; expected {EXPECTED}", line=line)
        try:
            ns = int(fields[0])
        except ValueError:
            raise FormatError(path, f"stamp {fields[0]!r} is not an integer; expected "
                              "nanoseconds", line=line) from None
        values = parse_floats(path, line, fields[1:8], EXPECTED)
        stamps.append(ns // 1_000_000_000 + (ns % 1_000_000_000) * 1e-9)
        rows.append(values)
        lines.append(line)
    if not rows:
        raise FormatError(path, f"no poses; expected {EXPECTED}")
    data = np.array(rows)
    quat_xyzw = data[:, [4, 5, 6, 3]]
    check_values(path, lines, np.array(stamps), data[:, 0:3], quat_xyzw, normalize)
    check_sorted(path, lines, stamps)
    return Trajectory.from_pos_quat_xyzw(np.array(stamps), data[:, 0:3], quat_xyzw, parent,
                                         child)
