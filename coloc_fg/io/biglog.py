"""The paper's client log ("BigLog"): one ``;``-separated row per 100 Hz Unity step.

Header (REFERENCE.md): ``Time`` (Unity ``Time.time`` [s]), then mocap, camera, right and left
controller as position x, y, z and quaternion x, y, z, w each, in Unity's left-handed Y-up
metres. Mocap and camera are world poses; the controllers are device poses in the headset's
tracking space (relative to the XR origin). A calibration log has only the first 15 columns.
A sample written as zero position and identity rotation is *invalid*, not a pose: readers drop
it (and :func:`read_biglog` reports it in the stream's ``valid`` mask).

Selectors: ``biglog:camera`` (default), ``biglog:mocap``, ``biglog:rcontroller``,
``biglog:lcontroller``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import geometry as geo
from ..errors import FormatError
from ..trajectory import Trajectory
from ._text import check_sorted, check_values, parse_floats, read_text

STREAMS = ("Mocap", "Cam", "RController", "LController")
FIELDS = ("X", "Y", "Z", "Qx", "Qy", "Qz", "Qw")
HEADER = ["Time"] + [f"{s}{f}" for s in STREAMS for f in FIELDS]
SELECTORS = {"mocap": ("Mocap", "world", "mocap"), "camera": ("Cam", "world", "eye"),
             "rcontroller": ("RController", "origin", "rhand"),
             "lcontroller": ("LController", "origin", "lhand")}


@dataclass(frozen=True)
class BigLog:
    """All streams of a BigLog, internal frames. ``valid[name]`` marks real samples."""

    stamps: np.ndarray
    poses: dict[str, np.ndarray]  #: stream name -> (N, 4, 4), identity where invalid
    valid: dict[str, np.ndarray]

    def trajectory(self, selector: str = "camera") -> Trajectory:
        if selector not in SELECTORS:
            raise FormatError("biglog", f"unknown stream {selector!r}; known: "
                              f"{', '.join(SELECTORS)}")
        stream, parent, child = SELECTORS[selector]
        if stream not in self.poses:
            raise FormatError("biglog", f"this log has no {stream} columns (a calibration "
                              "log has mocap and camera only)")
        ok = self.valid[stream]
        return Trajectory(self.stamps[ok], self.poses[stream][ok], parent, child)


def read_biglog(path: str | Path, normalize: bool = False) -> BigLog:
    """Read every stream of a BigLog (full or calibration log)."""
    text = read_text(path)
    lines = text.splitlines()
    first = next((i for i, l_ in enumerate(lines) if l_.strip()), None)
    if first is None:
        raise FormatError(path, "empty file; expected the BigLog header")
    header = [h.strip() for h in lines[first].rstrip(";").split(";")]
    if header not in (HEADER, HEADER[:15]):
        bad = next((i for i, (a, b) in enumerate(zip(header, HEADER, strict=False)) if a != b),
                   min(len(header), len(HEADER)))
        got = header[bad] if bad < len(header) else "end of line"
        want = HEADER[bad] if bad < len(HEADER) else "end of line"
        raise FormatError(path, f"header column {bad + 1} is {got!r}; expected {want!r} "
                          "(BigLog: Time;MocapX;...;LControllerQw, or its first 15 columns)",
                          line=first + 1)
    ncol = len(header)
    rows, numbers = [], []
    for i in range(first + 1, len(lines)):
        raw = lines[i].strip()
        if not raw:
            continue
        fields = [f.strip() for f in raw.rstrip(";").split(";")]
        if len(fields) != ncol:
            raise FormatError(path, f"{len(fields)} fields; expected {ncol} like the header",
                              line=i + 1)
        rows.append(parse_floats(path, i + 1, fields, f"{ncol} numbers"))
        numbers.append(i + 1)
    if not rows:
        raise FormatError(path, "no samples after the header")
    check_sorted(path, numbers, [r[0] for r in rows])
    data = np.array(rows)
    poses, valid = {}, {}
    for k, stream in enumerate(STREAMS[: (ncol - 1) // 7]):
        block = data[:, 1 + 7 * k: 8 + 7 * k]
        pos, quat = block[:, :3], block[:, 3:]
        invalid = np.all(pos == 0, axis=1) & np.all(quat == [0, 0, 0, 1], axis=1)
        real = np.flatnonzero(~invalid)
        check_values(path, [numbers[j] for j in real], data[real, 0], pos[real], quat[real],
                     normalize, what=stream)
        quat = np.where(invalid[:, None], [0, 0, 0, 1], quat)
        poses[stream] = geo.unity_pos_quat_to_internal(pos, quat)
        valid[stream] = ~invalid
    return BigLog(data[:, 0], poses, valid)


def read_biglog_trajectory(path: str | Path, selector: str = "camera",
                           normalize: bool = False) -> Trajectory:
    """One stream of a BigLog as a trajectory (invalid samples dropped)."""
    try:
        return read_biglog(path, normalize).trajectory(selector)
    except FormatError as exc:
        if exc.path == "biglog":
            raise FormatError(path, str(exc).split(": ", 1)[1]) from None
        raise


def write_biglog(path: str | Path, log: BigLog) -> None:
    """Write a BigLog (invalid samples as zero position and identity rotation)."""
    streams = [s for s in STREAMS if s in log.poses]
    header = HEADER[: 1 + 7 * len(streams)]
    cols = [log.stamps[:, None]]
    for s in streams:
        pos, quat = geo.internal_to_unity_pos_quat(log.poses[s])
        ok = log.valid[s][:, None]
        cols.append(np.where(ok, np.column_stack([pos, quat]), [0, 0, 0, 0, 0, 0, 1]))
    data = np.column_stack(cols)
    with Path(path).open("w", encoding="utf-8", newline="\n") as f:
        f.write(";".join(header) + "\n")
        for row in data:
            f.write(";".join(repr(float(v)) for v in row) + "\n")


def write_biglog_trajectory(path: str | Path, trajectory: Trajectory) -> None:
    """Write one trajectory as the camera stream of a calibration-style log (mocap invalid)."""
    n = len(trajectory)
    log = BigLog(trajectory.stamps, {"Mocap": np.tile(np.eye(4), (n, 1, 1)),
                                     "Cam": trajectory.poses},
                 {"Mocap": np.zeros(n, bool), "Cam": np.ones(n, bool)})
    write_biglog(path, log)
