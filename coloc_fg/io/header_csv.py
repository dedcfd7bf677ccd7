"""CSV files with a header naming ``t, x, y, z, qx, qy, qz, qw`` columns (by prefix/suffix).

``optitrack-csv``: an OptiTrack (Motive) rigid body, right-handed, metres, as in
``shared/data/quest_optitrack_example/opti.csv`` (``t_opti, x_opti, ...``). Motive's default
axes have +Y up; the selector names another up axis: ``optitrack-csv:-y`` or
``optitrack-csv:z``. The example file in ``shared/data`` has **-Y up**: calibrated against
its gravity-aligned Quest (``unity.csv``), reading it with +Y up gives a room alignment
tilted by 176.6 degrees, with -Y up by 3.4 degrees (``tests/io/test_header_csv.py``).
``unity-csv``: a Unity pose log, left-handed, Y up, metres (``unity.csv``:
``t_unity_shifted, x_unity, ...``). Columns are found by their names, whatever the suffix.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import geometry as geo
from ..errors import FormatError
from ..trajectory import Trajectory
from ._text import check_sorted, check_values, parse_floats, read_text

KEYS = ("t", "x", "y", "z", "qx", "qy", "qz", "qw")


def _columns(path: str | Path, header: list[str], line: int) -> list[int]:
    found = {}
    for i, name in enumerate(header):
        key = name.strip().lower().split("_", 1)[0]
        if key in KEYS and key not in found:
            found[key] = i
    missing = [k for k in KEYS if k not in found]
    if missing:
        raise FormatError(path, f"header has no column for {', '.join(missing)}; expected "
                          "columns named t_*, x_*, y_*, z_*, qx_*, qy_*, qz_*, qw_*", line=line)
    return [found[k] for k in KEYS]


def _read(path: str | Path, normalize: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    text = read_text(path)
    lines = text.splitlines()
    first = next((i for i, l_ in enumerate(lines) if l_.strip()), None)
    if first is None:
        raise FormatError(path, "empty file; expected a header line")
    header = lines[first].split(",")
    cols = _columns(path, header, first + 1)
    rows, numbers = [], []
    for i in range(first + 1, len(lines)):
        raw = lines[i].strip()
        if not raw:
            continue
        fields = raw.split(",")
        if len(fields) != len(header):
            raise FormatError(path, f"{len(fields)} fields; expected {len(header)} like the "
                              "header", line=i + 1)
        rows.append(parse_floats(path, i + 1, [fields[c] for c in cols], "t, x, y, z, qx..qw"))
        numbers.append(i + 1)
    if not rows:
        raise FormatError(path, "no rows after the header")
    data = np.array(rows)
    check_values(path, numbers, data[:, 0], data[:, 1:4], data[:, 4:8], normalize)
    check_sorted(path, numbers, [r[0] for r in rows])
    return data[:, 0], data[:, 1:4], data[:, 4:8]


def read_optitrack_csv(path: str | Path, selector: str | None = None,
                       parent: str = "optitrack", child: str = "body",
                       normalize: bool = False) -> Trajectory:
    """OptiTrack rigid body (right-handed, m; up axis +Y unless ``selector`` says) into
    internal Z-up axes."""
    up = (selector or "y").lower()
    if up not in geo.UP_AXES:
        raise FormatError(path, f"up axis {selector!r} unknown; expected one of "
                          f"{', '.join(geo.UP_AXES)}")
    t, pos, quat = _read(path, normalize)
    raw = geo.from_pos_quat_xyzw(pos, quat)
    return Trajectory(t, geo.up_axis_to_internal(raw, up), parent, child)


def read_unity_csv(path: str | Path, parent: str = "unity_world", child: str = "eye",
                   normalize: bool = False) -> Trajectory:
    """Unity poses (left-handed, Y up, m) into internal axes."""
    t, pos, quat = _read(path, normalize)
    return Trajectory(t, geo.unity_pos_quat_to_internal(pos, quat), parent, child)
