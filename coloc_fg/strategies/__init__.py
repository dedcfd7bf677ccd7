"""Alignment strategies: how the XR origin is chosen, frame by frame.

A strategy sees, at each headset frame, only what a client would have at that instant
(:class:`Frame`): the headset's own eye pose ``track_T_eye`` and whether it is tracked, and
the reference's measurements that have *arrived* by then (never a later one). It returns the
XR origin ``world_T_track`` to apply; the eye is displayed at ``world_T_track @ track_T_eye``.

Write one by subclassing :class:`Strategy` (a ``Params`` dataclass for its settings,
:meth:`Strategy.start` when tracking starts, :meth:`Strategy.step` every frame) and register
it, in a package of your own, under the entry-point group ``coloc_fg.strategies``::

    [project.entry-points."coloc_fg.strategies"]
    my_strategy = "my_package.module:MyStrategy"

Then ``strategies: [{name: my_strategy, params: {...}}]`` in an experiment config selects it.
"""

from __future__ import annotations

from typing import Any

from ..registry import Registry
from .base import Frame, OriginUpdate, SessionContext, Strategy

registry: Registry[type[Strategy]] = Registry("strategy", "coloc_fg.strategies")
registry.add_path("one_time", "coloc_fg.strategies.one_time:OneTime")
registry.add_path("continuous", "coloc_fg.strategies.continuous:Continuous")
registry.add_path("threshold", "coloc_fg.strategies.threshold:Threshold")
registry.add_path("smoothed", "coloc_fg.strategies.smoothed:Smoothed")


def make_strategy(name: str, params: dict[str, Any] | None = None, key: str = "params"
                  ) -> Strategy:
    """The strategy registered as ``name`` with its params validated (errors name ``key``)."""
    cls = registry.get(name)
    return cls(cls.build_params(params, key))


__all__ = ["Frame", "OriginUpdate", "SessionContext", "Strategy", "make_strategy", "registry"]
