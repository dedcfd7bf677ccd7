"""Reading and writing trajectories: one module per format family, selected by name.

``read_trajectory(path, "tum")`` returns a :class:`~coloc_fg.trajectory.Trajectory` in the
internal frame convention (right-handed, Z up, metres, seconds); conversion of units,
handedness and axes happens inside each reader. Readers raise
:class:`~coloc_fg.errors.FormatError` naming the file and line on malformed input.

Third-party formats register under the entry-point group ``coloc_fg.readers`` (and
``coloc_fg.writers``) as functions ``read(path, **options) -> Trajectory`` and
``write(path, trajectory, **options)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

from ..registry import Registry
from ..trajectory import Trajectory


class Reader(Protocol):
    def __call__(self, path: str | Path, **options: Any) -> Trajectory: ...


class Writer(Protocol):
    def __call__(self, path: str | Path, trajectory: Trajectory, **options: Any) -> None: ...


readers: Registry[Reader] = Registry("trajectory format", "coloc_fg.readers")
writers: Registry[Writer] = Registry("trajectory writer format", "coloc_fg.writers")

readers.add_path("tum", "coloc_fg.io.tum:read_tum")
readers.add_path("euroc", "coloc_fg.io.euroc:read_euroc")
writers.add_path("tum", "coloc_fg.io.tum:write_tum")


def read_trajectory(path: str | Path, fmt: str, **options: Any) -> Trajectory:
    """Read ``path`` with the reader registered as ``fmt``."""
    return readers.get(fmt)(path, **options)


def write_trajectory(path: str | Path, trajectory: Trajectory, fmt: str, **options: Any) -> None:
    """Write ``trajectory`` to ``path`` with the writer registered as ``fmt``."""
    writers.get(fmt)(path, trajectory, **options)
