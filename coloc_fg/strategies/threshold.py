"""``threshold``: the paper's dynamic alignment correction (the baseline).

Every frame, the residual between the displayed camera position and the newest position the
reference implies is checked; when it exceeds ``threshold_m`` the origin is re-aligned at once
(a jump). By default the residual is taken against the reference's *eye* position;
``compare_raw_body: true`` reproduces the published code, which compares the camera with the
raw rigid-body position, so the fixed body-to-eye offset counts as drift.

The residual is checked at every frame at which a new measurement has arrived: every 100 Hz
step while mocap streams, as published. During an occlusion there is none, and the
check waits (``check_stale: true`` compares against the last sample anyway: the camera then
walks away from a frozen reference and is pulled back to it again and again).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Frame, OriginUpdate, Strategy


class Threshold(Strategy):
    name = "threshold"

    @dataclass(frozen=True)
    class Params:
        threshold_m: float = 0.10  #: re-align when the position residual exceeds this [m]
        compare_raw_body: bool = False  #: residual against the raw body (published code)
        check_stale: bool = False  #: also check against an old sample when none is new
        level: bool = True

        def __post_init__(self) -> None:
            if not self.threshold_m > 0:
                raise ValueError(f"threshold_m must be > 0, got {self.threshold_m}")

    def residual(self, frame: Frame, world_T_track: np.ndarray) -> float:
        """Distance [m] from the displayed camera to the newest reference position (the eye,
        or the raw body)."""
        cam = world_T_track[:3, :3] @ frame.track_T_eye[:3, 3] + world_T_track[:3, 3]
        ref = frame.latest_world_T_body if self.params.compare_raw_body \
            else frame.latest_world_T_eye
        assert ref is not None
        return float(np.linalg.norm(cam - ref[:3, 3]))

    def step(self, frame: Frame, world_T_track) -> OriginUpdate:
        if frame.latest_world_T_eye is None or (len(frame.new_samples) == 0
                                                 and not self.params.check_stale):
            return OriginUpdate(world_T_track)
        r = self.residual(frame, world_T_track)
        if r > self.params.threshold_m:
            return OriginUpdate(self.align(frame), corrected=True,
                                reason=f"residual {r:.4f} m > {self.params.threshold_m} m")
        return OriginUpdate(world_T_track)
