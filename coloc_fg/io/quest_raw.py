"""The raw Quest log of ``shared/data/quest_pro_ur5e`` (``center_eye_data_*.txt``).

Comma-separated, no header, one row per headset frame (~72 Hz):
``ticks_a, ticks_b, year, month, day, hour, minute, second, millisecond, x, y, z, qx, qy, qz, qw``.
Ticks are .NET ticks (100 ns since 0001-01-01); ``ticks_b`` is UTC (the calendar fields agree),
the same clock as ROS bag epoch stamps, and is what the stamps come from (``clock="a"`` takes
``ticks_a``). The pose is Unity's CenterEyeAnchor: left-handed, Y up, metres. A last row cut
off mid-record (the app was stopped while writing: the file does not end with a line end) is
dropped with a warning, whatever its field count; any other malformed row is an error naming
its line.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from .. import geometry as geo
from ..errors import FormatError
from ..trajectory import Trajectory
from ._text import check_sorted, check_values, parse_floats, read_text

UNIX_EPOCH_TICKS = 621_355_968_000_000_000
EXPECTED = ("16 comma-separated values: ticks_a, ticks_b, Y, M, D, h, m, s, ms, "
            "x, y, z, qx, qy, qz, qw")


class TruncatedRowWarning(UserWarning):
    """The last row of a log was cut off and dropped."""


def ticks_to_unix(ticks: int) -> float:
    """.NET ticks (100 ns since 0001-01-01 UTC) to Unix seconds."""
    d = ticks - UNIX_EPOCH_TICKS
    return d // 10_000_000 + (d % 10_000_000) * 1e-7


def read_quest_raw(path: str | Path, clock: str = "b", parent: str = "quest_track",
                   child: str = "eye", normalize: bool = False) -> Trajectory:
    if clock not in ("a", "b"):
        raise FormatError(path, f"clock must be 'a' or 'b', got {clock!r}")
    text = read_text(path)
    lines = text.splitlines()
    if text and not text.endswith(("\n", "\r")) and lines:
        # the app was stopped while writing: the last row is cut, whatever it looks like
        # (cut inside its last field it would still parse, as a pose far off)
        cut = lines.pop()
        warnings.warn(f"{path}:{len(lines) + 1}: last row is cut off (no line end; "
                      f"{len(cut.split(','))} of 16 fields, the last maybe partial); dropped",
                      TruncatedRowWarning, stacklevel=2)
    stamps, rows, numbers = [], [], []
    for i, raw in enumerate(lines):
        if not raw.strip():
            continue
        fields = [f.strip() for f in raw.split(",")]
        if len(fields) != 16:
            raise FormatError(path, f"{len(fields)} fields; expected {EXPECTED}", line=i + 1)
        try:
            ticks = int(fields[1 if clock == "b" else 0])
            for f in (fields[0], fields[1], *fields[2:9]):
                int(f)
        except ValueError:
            raise FormatError(path, "ticks and calendar fields must be integers; expected "
                              + EXPECTED, line=i + 1) from None
        stamps.append(ticks_to_unix(ticks))
        rows.append(parse_floats(path, i + 1, fields[9:], "a position and a quaternion"))
        numbers.append(i + 1)
    if not rows:
        raise FormatError(path, f"no rows; expected {EXPECTED}")
    data = np.array(rows)
    check_values(path, numbers, np.array(stamps), data[:, :3], data[:, 3:], normalize)
    check_sorted(path, numbers, stamps)
    poses = geo.unity_pos_quat_to_internal(data[:, :3], data[:, 3:])
    return Trajectory(np.array(stamps), poses, parent, child)
