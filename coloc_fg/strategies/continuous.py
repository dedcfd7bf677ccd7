"""``continuous``: external tracking drives the pose every frame (Holojam-style).

Whenever a new mocap sample has arrived, the origin is re-aligned so the camera sits on that
sample's eye pose: what is displayed is the mocap pose, late by the transport latency and
carrying its noise; between samples the headset's own motion is added.
"""

from __future__ import annotations

from .base import Frame, OriginUpdate, Strategy


class Continuous(Strategy):
    name = "continuous"

    def step(self, frame: Frame, world_T_track) -> OriginUpdate:
        if len(frame.new_samples) == 0 or frame.latest_world_T_eye is None:
            return OriginUpdate(world_T_track)
        return OriginUpdate(self.align(frame))
