"""Simulation of the paper's protocol: motions, headset SLAM, mocap, multi-user scenarios."""

from ..mocap import PLACEHOLDER_POSE, MocapStream
from .headset import HeadsetModel, HeadsetRecording
from .mocap import MocapModel
from .scenario import SCENARIOS, Scenario, SimConfig, SimUser, UserTruth, simulate
from .walk import WalkParams

__all__ = [
    "HeadsetModel", "HeadsetRecording", "MocapModel", "MocapStream", "PLACEHOLDER_POSE",
    "SCENARIOS", "Scenario", "SimConfig", "SimUser", "UserTruth", "WalkParams", "simulate",
]
