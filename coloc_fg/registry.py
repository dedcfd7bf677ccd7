"""Named extension points: built-ins by import path, third-party ones by entry point.

A :class:`Registry` maps names to objects (a reader, a strategy class, a backend class).
Built-in entries are registered as ``"module:attribute"`` strings and imported only when
asked for, so ``import coloc_fg`` stays light. Third-party packages add entries through the
entry-point group the registry is named after, e.g. in their ``pyproject.toml``::

    [project.entry-points."coloc_fg.strategies"]
    my_strategy = "my_package.module:MyStrategy"

An unknown name raises :class:`~coloc_fg.errors.RegistryError` listing every known name.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from importlib.metadata import entry_points
from typing import Generic, TypeVar

from .errors import RegistryError

T = TypeVar("T")


class Registry(Generic[T]):
    """Names to objects, from built-in import paths, explicit registration and entry points."""

    def __init__(self, kind: str, group: str):
        self.kind = kind
        self.group = group
        self._paths: dict[str, str] = {}
        self._objects: dict[str, T] = {}
        self._entry_points_read = False

    def add_path(self, name: str, path: str) -> None:
        """Register ``"module:attribute"`` under ``name`` (imported on first use)."""
        self._paths[name] = path

    def register(self, name: str) -> Callable[[T], T]:
        """Decorator: register the decorated object under ``name``."""

        def deco(obj: T) -> T:
            self._objects[name] = obj
            return obj

        return deco

    def add(self, name: str, obj: T) -> None:
        self._objects[name] = obj

    def _read_entry_points(self) -> None:
        if self._entry_points_read:
            return
        self._entry_points_read = True
        for ep in entry_points(group=self.group):
            self._paths.setdefault(ep.name, ep.value)

    def names(self) -> list[str]:
        self._read_entry_points()
        return sorted(set(self._paths) | set(self._objects))

    def get(self, name: str) -> T:
        self._read_entry_points()
        if name in self._objects:
            return self._objects[name]
        if name not in self._paths:
            known = ", ".join(self.names()) or "none"
            raise RegistryError(f"unknown {self.kind} {name!r}; known: {known}")
        module_name, _, attr = self._paths[name].partition(":")
        try:
            obj = getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError) as exc:
            raise RegistryError(
                f"{self.kind} {name!r} is registered as {self._paths[name]!r} but could not "
                f"be loaded: {exc}"
            ) from exc
        self._objects[name] = obj
        return obj

    def __contains__(self, name: str) -> bool:
        return name in self.names()
