"""The recorded sessions a config names: files with their reader format and options, and
references of any kind, each checked when the config loads (an unknown format, kind or option
names its key path)."""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Any

from .errors import ColocError
from .io import reader_options
from .io import references as reference_kinds


def _check_reader_options(fmt: str, options: dict[str, Any]) -> None:
    """``fmt`` is a known format and ``options`` are options its reader takes."""
    try:
        known = reader_options(fmt)
    except ColocError as exc:
        raise ValueError(f"format: {exc}") from None
    unknown = sorted(set(options) - set(known if known is not None else options))
    if unknown:
        raise ValueError(f"options: format {fmt.partition(':')[0]!r} takes no option "
                         f"{unknown[0]!r}; its options: {', '.join(known or []) or 'none'}")


@dataclass(frozen=True)
class FileSpec:
    """A recorded file: its path (relative to the config file) and reader format."""

    path: str
    format: str
    options: dict[str, Any] = field(default_factory=dict)  #: extra reader arguments

    def __post_init__(self) -> None:
        _check_reader_options(self.format, self.options)


@dataclass(frozen=True)
class ReferenceSpec:
    """A recorded reference read by a reference kind: ``mocap`` (built in: a trajectory file
    of the body, ``options: {format: ..., latency_ms: ...}``) or one a package registers under
    the entry-point group ``coloc_fg.references``. Its stamps are as recorded, on the
    reference's clock."""

    kind: str
    path: str  #: relative to the config file
    options: dict[str, Any] = field(default_factory=dict)  #: the kind's reader arguments

    def __post_init__(self) -> None:
        if self.kind not in reference_kinds:
            raise ValueError(f"kind: unknown reference kind {self.kind!r}; known: "
                             f"{', '.join(reference_kinds.names())}")
        params = inspect.signature(reference_kinds.get(self.kind)).parameters
        named = {n: p for n, p in list(params.items())[1:]
                 if p.kind is not inspect.Parameter.VAR_KEYWORD}
        missing = [n for n, p in named.items()
                   if p.default is inspect.Parameter.empty and n not in self.options]
        if missing:
            raise ValueError(f"options: reference kind {self.kind!r} needs {missing[0]!r}")
        extra = {k: v for k, v in self.options.items() if k not in named}
        if len(named) + 1 < len(params):  # **options: passed on to the format's reader
            if "format" in named:
                _check_reader_options(self.options["format"], extra)
        elif extra:
            raise ValueError(f"options: reference kind {self.kind!r} takes no option "
                             f"{sorted(extra)[0]!r}; its options: {', '.join(named) or 'none'}")


@dataclass(frozen=True)
class RecordingSpec:
    """One user's recorded session: what the headset tracked and what the reference saw.

    The reference is either ``mocap`` (a trajectory file of the body, capture stamps; arrival
    stamps come from ``mocap_arrival``, the same stream stamped when it was received, e.g. a
    bag's record time, or are capture + ``latency_ms``) or ``reference`` (any reference kind,
    :class:`ReferenceSpec`). ``calibration_headset`` with ``calibration_mocap`` or
    ``calibration_reference`` name a separate calibration recording of the same rig; without
    them the session's own data is calibrated.
    """

    name: str
    headset: FileSpec
    mocap: FileSpec | None = None
    mocap_arrival: FileSpec | None = None
    latency_ms: float = 0.0
    reference: ReferenceSpec | None = None
    calibration_headset: FileSpec | None = None
    calibration_mocap: FileSpec | None = None
    calibration_reference: ReferenceSpec | None = None

    def __post_init__(self) -> None:
        if (self.mocap is None) == (self.reference is None):
            raise ValueError("give the reference as either mocap or reference (one of them)")
        if self.mocap_arrival is not None and self.mocap is None:
            raise ValueError("mocap_arrival goes with mocap")
        calibration_refs = sum(r is not None for r in (self.calibration_mocap,
                                                       self.calibration_reference))
        if calibration_refs > 1 or (self.calibration_headset is None) != (calibration_refs == 0):
            raise ValueError("give calibration_headset with one of calibration_mocap or "
                             "calibration_reference, or none of them")
        if self.latency_ms < 0:
            raise ValueError(f"latency_ms must be >= 0, got {self.latency_ms}")

    def files(self) -> dict[str, FileSpec | ReferenceSpec]:
        """The recording's files by key (each has a ``path``)."""
        keys = ("headset", "mocap", "mocap_arrival", "reference", "calibration_headset",
                "calibration_mocap", "calibration_reference")
        return {k: getattr(self, k) for k in keys if getattr(self, k) is not None}
