"""rerun recordings (``.rrd``): writing them in bulk, headless, and reading back what they hold.

A :class:`RecordingWriter` collects a recording in memory (no viewer, no file until asked):
poses as ``Transform3D`` columns, scalars, text-log events, all on one timeline ``time``
(seconds, the headset's clock), each written with one ``send_columns`` call per entity, and
static geometry (the room, paths). :meth:`RecordingWriter.finish` returns the ``.rrd`` bytes,
with a default blueprint (views) if one was given.

Reading back uses the ``rerun`` command-line tool that rerun-sdk installs (reading an ``.rrd``
from Python needs rerun's ``catalog`` extra): :func:`verify` and :func:`entity_rows` (rows per
entity path and archetype), with a timeout, since the tool once hung on first start here.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import geometry as geo
from .errors import ColocError
from .geometry import FloatArray

TIMELINE = "time"  #: the one timeline of every recording [s]
AXIS_LENGTH_M = 0.1  #: drawn axes of a pose
APPLICATION = "coloc-fg"


def _rerun():
    """rerun-sdk, imported when a recording is written: ``import coloc_fg`` stays light."""
    import rerun

    return rerun


class RecordingWriter:
    """One recording, collected in memory (see the module docstring)."""

    def __init__(self, recording_id: str):
        self.rr = rr = _rerun()
        self.stream = rr.RecordingStream(APPLICATION, recording_id=recording_id,
                                         send_properties=False)
        self._sink = self.stream.binary_stream()

    def _index(self, stamps: FloatArray) -> list:
        return [self.rr.TimeColumn(TIMELINE, duration=np.asarray(stamps, dtype=np.float64))]

    def poses(self, path: str, stamps: FloatArray, poses: FloatArray,
              axes: bool = True) -> None:
        """A pose per stamp (``(N, 4, 4)``, parent: the world) at ``path``."""
        if not len(stamps):
            return
        translation, quat_xyzw = geo.to_pos_quat_xyzw(poses)
        columns = self.rr.Transform3D.columns(translation=translation, quaternion=quat_xyzw)
        self.stream.send_columns(path, indexes=self._index(stamps), columns=columns)
        if axes:
            self.stream.log(path, self.rr.TransformAxes3D(AXIS_LENGTH_M), static=True)

    def scalars(self, path: str, stamps: FloatArray, values: FloatArray) -> None:
        if len(stamps):
            columns = self.rr.Scalars.columns(scalars=np.asarray(values))
            self.stream.send_columns(path, indexes=self._index(stamps), columns=columns)

    def events(self, path: str, stamps: Sequence[float], texts: Sequence[str],
               levels: Sequence[str]) -> None:
        """Text-log entries (``levels``: rerun's ``INFO``, ``WARN``, ``ERROR``...)."""
        if len(stamps):
            columns = self.rr.TextLog.columns(text=list(texts), level=list(levels))
            self.stream.send_columns(path, indexes=self._index(np.asarray(stamps, float)),
                                     columns=columns)

    def path(self, path: str, positions: FloatArray, color: Sequence[int] | None = None
             ) -> None:
        """A static polyline (a trajectory's path)."""
        finite = positions[np.all(np.isfinite(positions), axis=1)]
        if len(finite) > 1:
            self.stream.log(path, self.rr.LineStrips3D([finite], colors=color, radii=0.004),
                            static=True)

    def floor(self, path: str, half_size_m: float, step_m: float,
              center: Sequence[float] = (0.0, 0.0)) -> None:
        """Static lines on the floor (z = 0) every ``step_m`` over a square of side
        ``2 half_size_m``."""
        cx, cy = center
        ticks = np.arange(-half_size_m, half_size_m + 1e-9, step_m)
        strips = [[[cx + x, cy - half_size_m, 0.0], [cx + x, cy + half_size_m, 0.0]]
                  for x in ticks]
        strips += [[[cx - half_size_m, cy + y, 0.0], [cx + half_size_m, cy + y, 0.0]]
                   for y in ticks]
        self.stream.log(path, self.rr.LineStrips3D(strips, colors=[110, 110, 110],
                                                   radii=0.003), static=True)

    def box(self, path: str, center: Sequence[float], half_size: Sequence[float]) -> None:
        """A static wire box (e.g. the room's bounds)."""
        self.stream.log(path, self.rr.Boxes3D(centers=[center], half_sizes=[half_size],
                                              colors=[[160, 160, 160]], radii=0.004),
                        static=True)

    def finish(self, views: Views | None = None) -> bytes:
        """The recording as ``.rrd`` bytes (with ``views`` as its default blueprint)."""
        if views is not None:
            self.stream.send_blueprint(views.blueprint(), make_active=True,
                                       make_default=True)
        self.stream.flush()
        data = self._sink.read(flush=True)
        return bytes(data) if data is not None else b""


class Views:
    """A default blueprint: a 3D view of ``spatial_origin`` beside a column of time series
    (``series``: (title, entity paths)) and, optionally, a text log of ``log_origin``."""

    def __init__(self, spatial_origin: str, spatial_name: str,
                 series: list[tuple[str, list[str]]], log_origin: str | None = None):
        self.spatial = (spatial_origin, spatial_name)
        self.series = series
        self.log_origin = log_origin

    def blueprint(self):
        rrb = _rerun().blueprint
        column = [rrb.TimeSeriesView(name=name, contents=contents)
                  for name, contents in self.series]
        if self.log_origin is not None:
            column.append(rrb.TextLogView(origin=self.log_origin, name="events"))
        return rrb.Blueprint(rrb.Horizontal(
            rrb.Spatial3DView(origin=self.spatial[0], name=self.spatial[1]),
            rrb.Vertical(*column), column_shares=[3, 2]))


# --- reading back --------------------------------------------------------------------------


def rerun_cli() -> str:
    """The ``rerun`` command beside this Python (or on the PATH)."""
    beside = Path(sys.executable).with_name("rerun")
    found = str(beside) if beside.is_file() else shutil.which("rerun")
    if found is None:
        raise ColocError("the rerun command-line tool is not installed (it comes with "
                         "rerun-sdk: pip install rerun-sdk)")
    return found


def _run(args: list[str], timeout_s: float) -> subprocess.CompletedProcess:
    try:
        return subprocess.run([rerun_cli(), *args], capture_output=True, text=True,
                              timeout=timeout_s, check=False)
    except subprocess.TimeoutExpired:
        raise ColocError(f"rerun {' '.join(args)}: no answer within {timeout_s:.0f} s"
                         ) from None


def verify(path: str | Path, timeout_s: float = 120.0) -> None:
    """Raise unless ``rerun rrd verify`` loads and interprets the file."""
    done = _run(["rrd", "verify", str(path)], timeout_s)
    if done.returncode != 0:
        raise ColocError(f"{path}: not a valid rerun recording: "
                         + " ".join((done.stderr or done.stdout).split())[-400:])


_CHUNK = re.compile(r"^Chunk\(\S+\) with (\d+) rows .* - (/\S*) - data columns: \[(.*)\]$")


def entity_rows(path: str | Path, timeout_s: float = 120.0) -> dict[str, dict[str, int]]:
    """Rows per entity path and archetype of a recording's data (not its blueprint), from
    ``rerun rrd print``: ``{"world/user1/truth/eye": {"Transform3D": 30000,
    "TransformAxes3D": 1}, ...}`` (paths without the leading ``/``)."""
    done = _run(["rrd", "print", str(path)], timeout_s)
    if done.returncode != 0:
        raise ColocError(f"{path}: rerun rrd print failed: "
                         + " ".join(done.stderr.split())[-400:])
    rows: dict[str, dict[str, int]] = {}
    for line in done.stdout.splitlines():
        m = _CHUNK.match(line.strip())
        if m is None:
            continue
        archetype = m.group(3).split(":")[0]
        if "Blueprint" in archetype or archetype == "ViewContents" \
                or m.group(2).startswith("/__"):
            continue
        per = rows.setdefault(m.group(2).lstrip("/"), {})
        per[archetype] = per.get(archetype, 0) + int(m.group(1))
    return rows
