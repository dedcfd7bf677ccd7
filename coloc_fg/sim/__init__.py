"""Simulation of the paper's protocol: motions, headset SLAM, mocap, multi-user scenarios."""

from .headset import HeadsetModel, HeadsetRecording
from .mocap import PLACEHOLDER_POSE, MocapModel, MocapStream
from .motion import WalkParams
from .scenario import SCENARIOS, Scenario, SimConfig, SimUser, UserTruth, simulate

__all__ = [
    "HeadsetModel", "HeadsetRecording", "MocapModel", "MocapStream", "PLACEHOLDER_POSE",
    "SCENARIOS", "Scenario", "SimConfig", "SimUser", "UserTruth", "WalkParams", "simulate",
]
