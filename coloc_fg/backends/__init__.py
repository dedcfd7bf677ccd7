"""Estimator backends: the drifting alignment ``world_T_track`` of one headset, online.

A backend (:class:`Backend`: reset, add a frame, add an observation, estimate) is fed every
headset frame and every reference measurement as it arrives, and answers with its estimate of
the alignment at any frame. The built-in ones (:class:`~.level.LevelFilter` subclasses) pair
each measurement with the headset's own pose at its capture instant, so latency does not bias
them, and fuse these with the SLAM drift model (:class:`coloc_fg.drift.DriftModel`):

- ``gtsam_fixed_lag``: a chain of keyframes in gtsam's incremental fixed-lag smoother;
- ``filterpy_kf``: filterpy's linear Kalman filter on (x, y, z, yaw).

``body_T_eye`` and the clock offset come from the calibration (:meth:`Backend.reset`), or,
with ``self_calibrate``, the backend estimates them itself (:mod:`.self_calibration`).

Backends register under the entry-point group ``coloc_fg.backends``; ``backend: NAME`` in the
``smoothed`` strategy's params selects one, and an unknown name lists the installed ones.
"""

from __future__ import annotations

from typing import Any

from ..drift import DriftModel
from ..params import build_dataclass
from ..registry import Registry
from .base import Backend, BackendStatus

registry: Registry[type[Backend]] = Registry("estimator backend", "coloc_fg.backends")
registry.add_path("filterpy_kf", "coloc_fg.backends.filterpy_kf:FilterpyKf")
registry.add_path("gtsam_fixed_lag", "coloc_fg.backends.gtsam_fixed_lag:GtsamFixedLag")


def make_backend(name: str, params: dict[str, Any] | None = None,
                 drift: DriftModel | None = None, key: str = "backend_params") -> Backend:
    """The backend registered as ``name`` with its params checked (errors name ``key``)."""
    cls = registry.get(name)
    return cls(build_dataclass(cls.Params, params or {}, key), drift)


__all__ = ["Backend", "BackendStatus", "DriftModel", "make_backend", "registry"]
