"""How people walk in the simulation [m, s, rad]: speeds and turns of the paths, and the
human motion on top of them (bob, sway, look-around)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WalkParams:
    """How people walk [m, s, rad]. Defaults are typical of guided walking in VR studies."""

    speed_mps: float = 1.0  #: cruising speed of forward walking
    sidestep_speed_mps: float = 0.6  #: cruising speed walking sideways (the circle)
    ramp_s: float = 1.2  #: time to reach cruising speed (raised-cosine ramp)
    turn_rate_rad_s: float = 1.6  #: mean yaw rate of turns on the spot (~90 deg/s)
    step_length_m: float = 0.65  #: one step; step frequency = speed / step length
    bob_m: float = 0.02  #: vertical bob amplitude at cruising speed
    sway_m: float = 0.015  #: lateral sway amplitude at cruising speed
    look_yaw_rad: float = np.radians(6.0)  #: amplitude of slow look-around in yaw
    look_pitch_rad: float = np.radians(4.0)  #: amplitude of slow look-around in pitch
    pitch_down_rad: float = np.radians(8.0)  #: mean downward pitch (looking ahead at the floor)
    roll_rad: float = np.radians(1.5)  #: roll with each step
    look_roll_rad: float = 0.0  #: amplitude of slow head roll (used by the calibration motion)
    neck_to_eye_m: tuple[float, float, float] = (0.09, 0.0, 0.11)  #: eye in the neck frame

    def __post_init__(self) -> None:
        ranges = {"speed_mps": (0.05, 5.0), "sidestep_speed_mps": (0.05, 5.0),
                  "ramp_s": (0.05, 10.0), "turn_rate_rad_s": (0.1, 20.0),
                  "step_length_m": (0.1, 2.0), "bob_m": (0.0, 0.3), "sway_m": (0.0, 0.3),
                  "look_yaw_rad": (0.0, np.pi / 2), "look_pitch_rad": (0.0, np.pi / 2),
                  "pitch_down_rad": (-np.pi / 2, np.pi / 2), "roll_rad": (0.0, np.pi / 4),
                  "look_roll_rad": (0.0, np.pi / 4)}
        for name, (lo, hi) in ranges.items():
            value = getattr(self, name)
            if not lo <= value <= hi:
                raise ValueError(f"{name} must be in [{lo:g}, {hi:g}], got {value}")
        if not all(abs(v) <= 0.5 for v in self.neck_to_eye_m):
            raise ValueError(f"neck_to_eye_m must be within 0.5 m, got {self.neck_to_eye_m}")


#: The calibration recording's look-around: wide head rotations, for a well-posed calibration.
CALIBRATION_LOOK = {"look_yaw_rad": np.radians(45.0), "look_pitch_rad": np.radians(25.0),
                    "look_roll_rad": np.radians(15.0)}
