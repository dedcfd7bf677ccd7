"""The project's exceptions: one root, one subclass per concern.

The CLI prints any :class:`ColocError` as one line and exits with status 2.
"""

from __future__ import annotations


class ColocError(Exception):
    """Root of every error coloc-fg raises on purpose."""


class TrajectoryError(ColocError, ValueError):
    """A trajectory was built from inconsistent data, or an operation does not fit it."""


class FrameError(TrajectoryError):
    """Two transforms were composed whose frame names do not chain."""


class FormatError(ColocError, ValueError):
    """A file does not have the format it was read as.

    The message names the file, the line (1-based) where known, and what was expected.
    """

    def __init__(self, path: object, message: str, line: int | None = None):
        self.path = str(path)
        self.line = line
        self.message = message
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")

    def __reduce__(self):  # pickled back from a worker process as it was raised
        return type(self), (self.path, self.message, self.line)


class AssociationError(ColocError, ValueError):
    """Two trajectories could not be matched in time."""


class CalibrationError(ColocError, ValueError):
    """A calibration's inputs cannot give a trustworthy result (the message says why, with
    numbers)."""


class ConfigError(ColocError, ValueError):
    """A configuration value is missing, of the wrong type, or out of range."""


class OutputError(ColocError):
    """A results folder cannot be used: it is not coloc-fg's, or would be overwritten."""


class RegistryError(ColocError, KeyError):
    """An unknown name was asked of a registry; the message lists what exists."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])
