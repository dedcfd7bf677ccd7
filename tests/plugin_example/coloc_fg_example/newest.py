"""An estimator backend: the level alignment the newest measurement implies, unfiltered (built
from coloc-fg's helper that pairs each measurement with the headset pose at its capture)."""

from dataclasses import dataclass

from coloc_fg.backends import Backend, BackendStatus
from coloc_fg.backends.measurements import LevelMeasurements
from coloc_fg.geometry import pose_from_xyz_yaw


class Newest(Backend):
    name = "newest"

    @dataclass(frozen=True)
    class Params:
        pass

    def __init__(self, params=None, drift=None):
        super().__init__(params, drift)
        self.measurements = LevelMeasurements()
        self.current = None
        self.last_t = None

    def reset(self, body_T_eye, clock_offset_s=0.0):
        self.measurements.calibrate(body_T_eye, clock_offset_s)

    def add_frame(self, t, track_T_eye):
        self.measurements.add_frame(t, track_T_eye)

    def add_observation(self, capture_t, world_T_body):
        m = self.measurements.measure(capture_t, world_T_body)
        if m is not None:
            self.current, self.last_t = pose_from_xyz_yaw(m.xyz, m.yaw), m.t

    def estimate(self):
        return self.current

    def status(self):
        return BackendStatus(last_t=self.last_t)
