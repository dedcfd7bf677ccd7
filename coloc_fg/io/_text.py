"""Shared line-oriented parsing for the text formats: numbered rows of floats."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

from ..errors import FormatError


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


def parse_floats(path: str | Path, line: int, fields: list[str], what: str) -> list[float]:
    """Fields as finite floats, or a :class:`FormatError` naming the field."""
    out = []
    for i, f in enumerate(fields):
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


def check_quaternion(path: str | Path, line: int, q: list[float]) -> None:
    norm = math.sqrt(sum(v * v for v in q))
    if norm < 1e-6:
        raise FormatError(path, "quaternion has zero norm; expected a rotation", line=line)


def check_sorted(path: str | Path, lines: list[int], stamps: list[float]) -> None:
    for k in range(1, len(stamps)):
        if stamps[k] < stamps[k - 1]:
            raise FormatError(
                path,
                f"timestamp {stamps[k]!r} is earlier than the previous one "
                f"({stamps[k - 1]!r}, line {lines[k - 1]}); expected sorted stamps",
                line=lines[k],
            )
