"""Reading and writing trajectories: one module per format family, selected by name.

``read_trajectory(path, "tum")`` returns a :class:`~coloc_fg.trajectory.Trajectory` in the
internal frame convention (right-handed, Z up, metres, seconds); conversion of units,
handedness and axes happens inside each reader. Readers raise
:class:`~coloc_fg.errors.FormatError` naming the file and line on malformed input.

Third-party formats register under the entry-point group ``coloc_fg.readers`` (and
``coloc_fg.writers``) as functions ``read(path, **options) -> Trajectory`` and
``write(path, trajectory, **options)``.

Recorded references are read by *reference kinds* (:data:`references`, entry-point group
``coloc_fg.references``): functions ``read(path, **options) ->``
:class:`~coloc_fg.reference.ReferenceStream`, stamps as recorded on the reference's clock.
``mocap`` (:func:`coloc_fg.io.references.read_mocap`) and ``aruco_frames`` (a camera's
frames of printed markers, :func:`coloc_fg.aruco.frames.read_aruco_frames`) are built in.
"""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any, Protocol

from ..errors import FormatError
from ..reference import ReferenceStream
from ..registry import Registry
from ..trajectory import Trajectory


class Reader(Protocol):
    def __call__(self, path: str | Path, **options: Any) -> Trajectory: ...


class Writer(Protocol):
    def __call__(self, path: str | Path, trajectory: Trajectory, **options: Any) -> None: ...


class ReferenceReader(Protocol):
    def __call__(self, path: str | Path, **options: Any) -> ReferenceStream: ...


readers: Registry[Reader] = Registry("trajectory format", "coloc_fg.readers")
writers: Registry[Writer] = Registry("trajectory writer format", "coloc_fg.writers")

for _name, _path in {
    "tum": "coloc_fg.io.tum:read_tum",
    "euroc": "coloc_fg.io.euroc:read_euroc",
    "biglog": "coloc_fg.io.biglog:read_biglog_trajectory",
    "quest-raw": "coloc_fg.io.quest_raw:read_quest_raw",
    "optitrack-csv": "coloc_fg.io.header_csv:read_optitrack_csv",
    "unity-csv": "coloc_fg.io.header_csv:read_unity_csv",
    "qtm-tsv": "coloc_fg.io.qtm_tsv:read_qtm_tsv",
    "rosbag": "coloc_fg.io.rosbag:read_rosbag",
}.items():
    readers.add_path(_name, _path)
writers.add_path("tum", "coloc_fg.io.tum:write_tum")
references: Registry[ReferenceReader] = Registry("reference kind", "coloc_fg.references")
references.add_path("mocap", "coloc_fg.io.references:read_mocap")
references.add_path("aruco_frames", "coloc_fg.aruco.frames:read_aruco_frames")
writers.add_path("biglog", "coloc_fg.io.biglog:write_biglog_trajectory")


def reader_options(fmt: str) -> list[str] | None:
    """The options the reader of ``fmt`` takes (None: any); the format's registry lookup
    raises for an unknown one."""
    reader = readers.get(fmt.partition(":")[0])
    params = inspect.signature(reader).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return None
    return [name for name in list(params)[1:] if name != "selector"]


def read_trajectory(path: str | Path, fmt: str, **options: Any) -> Trajectory:
    """Read ``path`` with the reader registered as ``fmt``.

    ``fmt`` may carry a selector after a colon: the stream, body or topic to read, as in
    ``biglog:mocap``, ``qtm-tsv:Head``, ``rosbag:/my_ur5e/endeffpos``, ``rosbag:/tf#tool0``.
    An option the reader does not take is an error naming the ones it does.
    """
    name, sep, selector = fmt.partition(":")
    reader = readers.get(name)
    if sep:
        if "selector" not in inspect.signature(reader).parameters:
            raise FormatError(path, f"format {name!r} takes no ':' selector (got {fmt!r})")
        options["selector"] = selector
    known = reader_options(name)
    unknown = sorted(set(options) - {"selector"} - set(known if known is not None else options))
    if unknown:
        raise FormatError(path, f"format {name!r} takes no option {unknown[0]!r}; its options: "
                          f"{', '.join(known or []) or 'none'}")
    return reader(path, **options)


def write_trajectory(path: str | Path, trajectory: Trajectory, fmt: str, **options: Any) -> None:
    """Write ``trajectory`` to ``path`` with the writer registered as ``fmt``."""
    writers.get(fmt)(path, trajectory, **options)
