"""Dataclasses from plain data: every value checked, errors naming the key path."""

import enum
from dataclasses import dataclass, field
from typing import Literal

import pytest

from coloc_fg.errors import ConfigError
from coloc_fg.params import build_dataclass, to_plain


class Colour(enum.StrEnum):
    RED = "red"
    BLUE = "blue"


@dataclass(frozen=True)
class Inner:
    size_m: float = 1.0


@dataclass(frozen=True)
class File:
    path: str
    format: str
    options: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Outer:
    colour: Colour = Colour.RED
    choice: Colour | Literal["none"] = "none"
    inner: Inner = field(default_factory=Inner)
    names: list[str] = field(default_factory=list)
    file: File | None = None


def test_values_are_converted_and_round_trip():
    obj = build_dataclass(Outer, {"colour": "blue", "choice": "red", "inner": {"size_m": 2},
                                  "names": ["a"]})
    assert obj.colour is Colour.BLUE and obj.choice is Colour.RED and obj.inner.size_m == 2.0
    assert to_plain(obj) == {"colour": "blue", "choice": "red", "inner": {"size_m": 2.0},
                             "names": ["a"], "file": None}
    assert build_dataclass(Outer, to_plain(obj)) == obj


@pytest.mark.parametrize(("data", "message"), [
    ({"colour": "green"}, "x.colour: expected one of 'red', 'blue', got 'green'"),
    ({"choice": "green"}, "x.choice: expected one of 'red', 'blue', 'none', got 'green'"),
    ({"inner": {"size_m": "big"}}, "x.inner.size_m: expected a number, got 'big'"),
    ({"inner": {"size": 1}}, "x.inner.size: unknown key; expected one of size_m"),
    ({"names": "a"}, "x.names: expected a list, got 'a'"),
    # a mapping without the keys a value needs (found by tests/test_config_fuzz.py)
    ({"file": {}}, "x.file.path: missing; x.file needs path, format"),
    ({"file": {"path": "a.csv"}}, "x.file.format: missing; x.file needs path, format"),
])
def test_errors_name_the_key_path(data, message):
    with pytest.raises(ConfigError) as info:
        build_dataclass(Outer, data, "x")
    assert str(info.value) == message
