"""The built-in reference kind of recordings: ``mocap``, a trajectory file of the rigid body."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..mocap import MocapStream
from . import read_trajectory


def read_mocap(path: str | Path, format: str, latency_ms: float = 0.0,
               **options: Any) -> MocapStream:
    """Every sample of the body's trajectory in ``path`` (read as ``format``, with the reader's
    ``options``), arriving ``latency_ms`` after its capture (both on the mocap's clock)."""
    traj = read_trajectory(path, format, **options)
    return MocapStream.of_trajectory(traj, traj.stamps + latency_ms / 1000.0)
