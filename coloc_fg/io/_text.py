"""Shared parsing for the readers: numbered rows of floats, and the checks every pose value
passes (:func:`check_values`).

Bounds: a stamp beyond +-1e11 s (the year 5138; nanoseconds read as seconds, say) and a
position beyond +-1e7 m (10,000 km: farther than anything is tracked from its frame's origin)
are input errors, not poses. A quaternion must have unit norm within 1e-3 (what files
written with six or more decimals give); ``normalize=True`` (the readers' ``normalize``
option, off by default) accepts any finite, non-zero quaternion and normalises it.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from ..errors import FormatError

MAX_STAMP_S = 1e11
MAX_POSITION_M = 1e7
QUATERNION_NORM_TOLERANCE = 1e-3


def read_text(path: str | Path) -> str:
    """The file's text, with a :class:`FormatError` for a missing or non-text file."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise FormatError(p, "no such file") from None
    except IsADirectoryError:
        raise FormatError(p, "is a directory, expected a file") from None
    except OSError as exc:
        raise FormatError(p, f"cannot be read: {exc.strerror}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise FormatError(p, "is not UTF-8 text", line=line) from None


def numbered_rows(
    path: str | Path, text: str, delimiter: str | None, comment: str = "#"
) -> Iterator[tuple[int, list[str]]]:
    """(1-based line number, fields) of each non-blank, non-comment line."""
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith(comment):
            continue
        fields = line.split(delimiter) if delimiter else line.split()
        yield number, [f.strip() for f in fields]


def parse_floats(path: str | Path, line: int, fields: list[str], what: str,
                 first: int = 1) -> list[float]:
    """Fields as finite floats, or a :class:`FormatError` naming the field (``first``: the
    number of ``fields[0]`` on its line)."""
    out = []
    for i, f in enumerate(fields, start=first - 1):
        try:
            v = float(f)
        except ValueError:
            raise FormatError(path, f"field {i + 1} ({f!r}) is not a number; expected "
                              f"{what}", line=line) from None
        if not math.isfinite(v):
            raise FormatError(path, f"field {i + 1} ({f!r}) is not finite; expected {what}",
                              line=line)
        out.append(v)
    return out


def check_values(path: str | Path, lines: Sequence[int] | None, stamps: np.ndarray,
                 positions_m: np.ndarray, quat_xyzw: np.ndarray | None = None,
                 normalize: bool = False, what: str = "", unit: str = "line") -> None:
    """Check every row's stamp [s], position [m] and quaternion against the bounds above;
    the error names the file and the row's line (``lines[i]``; or, with ``unit`` "message",
    the message number)."""
    stamps = np.asarray(stamps, dtype=float)
    pos = np.asarray(positions_m, dtype=float).reshape(len(stamps), 3)
    prefix = f"{what} " if what else ""

    def fail(i: int, message: str) -> None:
        where = lines[i] if lines is not None else i + 1
        if unit == "line":
            raise FormatError(path, prefix + message, line=where)
        raise FormatError(path, f"{unit} {where}: {prefix}{message}")

    bad = ~(np.abs(stamps) <= MAX_STAMP_S)
    if bad.any():
        i = int(np.argmax(bad))
        fail(i, f"stamp {float(stamps[i])!r} s is not finite or beyond +-{MAX_STAMP_S:g} s; "
             "expected seconds")
    bad = ~np.all(np.abs(pos) <= MAX_POSITION_M, axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        fail(i, f"position {pos[i].tolist()} m is not finite or beyond +-{MAX_POSITION_M:g} m; "
             "expected a position in a tracking frame")
    if quat_xyzw is None:
        return
    q = np.asarray(quat_xyzw, dtype=float).reshape(len(stamps), 4)
    finite = np.all(np.isfinite(q), axis=1) & np.all(np.abs(q) <= 1e150, axis=1)
    norm = np.linalg.norm(np.where(finite[:, None], q, 0.0), axis=1)
    bad = ~finite | (norm < 1e-6)
    if bad.any():
        i = int(np.argmax(bad))
        fail(i, f"quaternion {q[i].tolist()} is zero, not finite or absurdly large; expected "
             "a rotation")
    if not normalize:
        bad = np.abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE
        if bad.any():
            i = int(np.argmax(bad))
            fail(i, f"quaternion norm {norm[i]:.6g} differs from 1 by more than "
                 f"{QUATERNION_NORM_TOLERANCE:g}; expected a unit quaternion (the reader option "
                 "normalize: true accepts it)")


def check_sorted(path: str | Path, lines: list[int], stamps: list[float]) -> None:
    for k in range(1, len(stamps)):
        if stamps[k] < stamps[k - 1]:
            raise FormatError(
                path,
                f"timestamp {stamps[k]!r} is earlier than the previous one "
                f"({stamps[k - 1]!r}, line {lines[k - 1]}); expected sorted stamps",
                line=lines[k],
            )
