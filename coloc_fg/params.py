"""Dataclasses from plain data (YAML-like mappings, lists, numbers), every value checked.

:func:`build_dataclass` makes an instance of a (frozen) dataclass from a mapping, converting
and checking each value against the field's type hint: numbers, booleans, strings, enums (by
value), literals, lists, tuples, mappings, nested dataclasses and unions of these. An unknown
key, a wrong type or a value its ``__post_init__`` refuses is a
:class:`~coloc_fg.errors.ConfigError` that names the key path (``scenarios[1].runs``).
:func:`to_plain` turns such objects back into plain data. The experiment config, strategy and
backend parameters all use these; only :mod:`coloc_fg.config` touches YAML.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Any, Literal, TypeVar

from .errors import ConfigError

T = TypeVar("T")


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _choices(types_: tuple[Any, ...]) -> list[Any] | None:
    """The values a union of enums and literals admits (None if it has other members)."""
    out: list[Any] = []
    for tp in types_:
        if isinstance(tp, type) and issubclass(tp, enum.Enum):
            out += [m.value for m in tp]
        elif typing.get_origin(tp) is Literal:
            out += list(typing.get_args(tp))
        else:
            return None
    return out


def _convert(value: Any, tp: Any, path: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        choices = _choices(args)
        if choices is not None and value not in choices:
            raise ConfigError(f"{path}: expected one of {', '.join(map(repr, choices))}, "
                              f"got {value!r}")
        errors = []
        for arg in (a for a in args if a is not type(None)):
            try:
                return _convert(value, arg, path)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if len(errors) == 1 else
                          f"{path}: expected {_type_name(tp)}, got {value!r}")
    if origin is Literal:
        if value not in args:
            raise ConfigError(f"{path}: expected one of {', '.join(map(repr, args))}, "
                              f"got {value!r}")
        return value
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(value)
        except ValueError:
            known = ", ".join(repr(m.value) for m in tp)
            raise ConfigError(f"{path}: expected one of {known}, got {value!r}") from None
    if dataclasses.is_dataclass(tp):
        return build_dataclass(tp, value, path)  # type: ignore[arg-type]
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{path}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{path}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{path}: expected a finite number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{path}: expected a string, got {value!r}")
        return value
    if origin in (list, tuple, Sequence):
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            raise ConfigError(f"{path}: expected a list, got {value!r}")
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(f"{path}: expected a list of {len(args)} values, got "
                                  f"{len(value)}")
            return tuple(_convert(v, a, f"{path}[{i}]")
                         for i, (v, a) in enumerate(zip(value, args, strict=True)))
        item = args[0] if args else Any
        items = [_convert(v, item, f"{path}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin in (dict, Mapping):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{path}: expected a mapping, got {value!r}")
        return dict(value)
    raise ConfigError(f"{path}: cannot check values of type {_type_name(tp)}")


def build_dataclass(cls: type[T], data: Any, path: str = "") -> T:
    """An instance of dataclass ``cls`` from a mapping, every value checked."""
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path or 'config'}: expected a mapping, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}  # type: ignore[arg-type]
    prefix = f"{path}." if path else ""
    unknown = [k for k in data if k not in fields]
    if unknown:
        raise ConfigError(f"{prefix}{unknown[0]}: unknown key; expected one of "
                          f"{', '.join(sorted(fields))}")
    required = [n for n, f in fields.items() if f.default is dataclasses.MISSING
                and f.default_factory is dataclasses.MISSING]
    missing = [n for n in required if n not in data]
    if missing:
        raise ConfigError(f"{prefix}{missing[0]}: missing; {path or 'the config'} needs "
                          f"{', '.join(required)}")
    kwargs = {name: _convert(value, hints[name], f"{prefix}{name}")
              for name, value in data.items()}
    try:
        return cls(**kwargs)
    except (ConfigError, ValueError) as exc:
        message = str(exc)
        # "field: ..." from __post_init__ names a key below this one: join the paths
        head, sep, rest = message.partition(": ")
        if sep and head in fields:
            raise ConfigError(f"{prefix}{head}: {rest}") from None
        raise ConfigError(f"{path}: {message}" if path else message) from None


def to_plain(obj: Any) -> Any:
    """Dataclasses, tuples and numpy scalars as plain YAML-able values."""
    if isinstance(obj, enum.Enum):
        return to_plain(obj.value)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_plain(v) for k, v in obj.items()}
    if hasattr(obj, "item") and callable(obj.item):
        return obj.item()
    return obj
