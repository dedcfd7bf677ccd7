"""Qualisys Track Manager's 6DOF TSV export: a header block, then one row per frame.

Header lines are ``KEY<TAB>value...`` (``NO_OF_FRAMES``, ``FREQUENCY``, ``BODY_NAMES``, ...),
then a column line starting ``Frame<TAB>Time``, then frames. Each body has 16 columns in
``BODY_NAMES`` order: ``X Y Z`` [mm], ``Roll Pitch Yaw`` [deg], ``Residual``, ``Rot[0]..Rot[8]``
(the rotation matrix, column by column). The body is chosen by name (``qtm-tsv:NAME``; the
only body if there is one). Frames where the body was not tracked (NaN, or an all-zero
rotation) are dropped. Axes: QTM's Z-up default (``up="y"`` for a Y-up axis setup).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import geometry as geo
from ..errors import FormatError
from ..trajectory import Trajectory
from ._text import check_sorted, check_values, read_text

PER_BODY = ("X", "Y", "Z", "Roll", "Pitch", "Yaw", "Residual",
            *(f"Rot[{i}]" for i in range(9)))


def read_qtm_tsv(path: str | Path, selector: str | None = None, up: str = "z",
                 parent: str = "qtm") -> Trajectory:
    if up not in ("z", "y"):
        raise FormatError(path, f"up must be 'z' or 'y', got {up!r}")
    lines = read_text(path).splitlines()
    meta: dict[str, list[str]] = {}
    start = None
    for i, raw in enumerate(lines):
        fields = raw.rstrip("\r\n").split("\t")
        if fields[:2] == ["Frame", "Time"]:
            start = i
            break
        if raw.strip():
            if not fields[0].replace("_", "").isalnum() or not fields[0].isupper():
                raise FormatError(path, f"header line starts with {fields[0][:30]!r}; expected "
                                  "KEY<TAB>value lines, then 'Frame<TAB>Time...'", line=i + 1)
            meta[fields[0]] = fields[1:]
    if start is None:
        raise FormatError(path, "no 'Frame<TAB>Time' column line; expected a QTM 6D TSV export")
    names = [n for n in meta.get("BODY_NAMES", []) if n]
    if not names:
        raise FormatError(path, "no BODY_NAMES line in the header")
    if selector is None:
        if len(names) != 1:
            raise FormatError(path, f"{len(names)} bodies ({', '.join(names)}); choose one "
                              "as qtm-tsv:NAME")
        selector = names[0]
    if selector not in names:
        raise FormatError(path, f"no body {selector!r}; bodies: {', '.join(names)}")
    columns = lines[start].rstrip("\r\n").split("\t")
    expected = 2 + 16 * len(names)
    if len(columns) < expected:
        raise FormatError(path, f"{len(columns)} columns for {len(names)} bodies; expected "
                          f"Frame, Time and 16 per body", line=start + 1)
    b = names.index(selector)
    base = 2 + 16 * b
    got = [c.split(" ")[-1] for c in columns[base: base + 16]]
    if got != list(PER_BODY):
        raise FormatError(path, f"columns of body {selector!r} are {got}; expected "
                          f"{list(PER_BODY)}", line=start + 1)
    stamps, rows, numbers = [], [], []
    for i in range(start + 1, len(lines)):
        raw = lines[i].rstrip("\r\n")
        if not raw.strip():
            continue
        fields = raw.split("\t")
        if len(fields) < expected:
            raise FormatError(path, f"{len(fields)} fields; expected {expected}", line=i + 1)
        try:
            t = float(fields[1])
            vals = [float(v) for v in fields[base: base + 16]]
        except ValueError:
            raise FormatError(path, "a field is not a number; expected Time and 16 numbers "
                              f"for body {selector!r}", line=i + 1) from None
        if not np.isfinite(t):
            raise FormatError(path, f"time {fields[1]!r} is not finite", line=i + 1)
        v = np.array(vals)
        rot = v[7:].reshape(3, 3, order="F")
        if not np.all(np.isfinite(v)) or np.all(rot == 0):
            continue  # not tracked in this frame
        if not geo.is_rotation(rot, atol=1e-3):
            raise FormatError(path, f"Rot[0..8] of body {selector!r} is not a rotation matrix",
                              line=i + 1)
        stamps.append(t)
        rows.append(np.r_[v[:3], rot.ravel()])
        numbers.append(i + 1)
    if not rows:
        raise FormatError(path, f"body {selector!r} has no tracked frame")
    data = np.array(rows)
    check_values(path, numbers, np.array(stamps), data[:, :3] / 1000.0)
    check_sorted(path, numbers, stamps)
    rot = geo.orthonormalize(data[:, 3:].reshape(-1, 3, 3))
    poses = geo.make_pose(rot, data[:, :3] / 1000.0)
    if up == "y":
        poses = geo.yup_to_internal(poses)
    return Trajectory(np.array(stamps), poses, parent, selector)


def write_qtm_tsv(path: str | Path, trajectories: dict[str, Trajectory], rate_hz: float
                  ) -> None:
    """Write bodies (same stamps) as a QTM 6D TSV export (Z-up, mm): for tests and replay."""
    names = list(trajectories)
    first = trajectories[names[0]]
    from scipy.spatial.transform import Rotation

    head = [["NO_OF_FRAMES", str(len(first))], ["NO_OF_CAMERAS", "0"],
            ["NO_OF_BODIES", str(len(names))], ["FREQUENCY", f"{rate_hz:g}"],
            ["NO_OF_ANALOG", "0"], ["ANALOG_FREQUENCY", "0"], ["DESCRIPTION", "--"],
            ["TIME_STAMP", "2026-01-01, 00:00:00.000", "0.000"], ["DATA_INCLUDED", "6D"],
            ["BODY_NAMES", *names], ["TRANSLATION_ORIGIN", *["Global"] * len(names)],
            ["ROTATION_ORIGIN", *["Global"] * len(names)]]
    cols = ["Frame", "Time"] + [c for _ in names for c in PER_BODY]
    with Path(path).open("w", encoding="utf-8", newline="\n") as f:
        for h in head:
            f.write("\t".join(h) + "\n")
        f.write("\t".join(cols) + "\n")
        for k, t in enumerate(first.stamps):
            row = [str(k + 1), f"{t:.5f}"]
            for n in names:
                pose = trajectories[n].poses[k]
                euler = Rotation.from_matrix(pose[:3, :3]).as_euler("XYZ", degrees=True)
                row += [f"{v:.6f}" for v in pose[:3, 3] * 1000.0]
                row += [f"{v:.6f}" for v in euler] + ["0.0"]
                row += [f"{v:.9f}" for v in pose[:3, :3].ravel(order="F")]
            f.write("\t".join(row) + "\n")
