"""``one_time``: align once when tracking starts, then rely on the headset alone."""

from __future__ import annotations

from .base import Frame, OriginUpdate, Strategy


class OneTime(Strategy):
    """Align once on entering TRACK (again only if tracking restarts after ERROR)."""

    name = "one_time"

    def step(self, frame: Frame, world_T_track) -> OriginUpdate:
        return OriginUpdate(world_T_track)
