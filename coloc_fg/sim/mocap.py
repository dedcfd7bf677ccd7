"""Motion capture of a rigid body on the headset, as a client receives it over the network.

The rigid body sits at a fixed, unknown offset from the eye centre: ``world_T_eye =
world_T_body @ body_T_eye``. Each sample is captured at the mocap rate (with a random phase
against the headset's frames), carries its capture stamp on the mocap clock (the headset clock
plus ``clock_offset_s``, drifting by ``clock_drift_ppm``) and arrives at the client
``latency_ms`` later on the headset clock, with jitter, in order (TCP). Samples can be lost
to occlusion (bursts), be outliers (a marker swap), and before streaming starts the server
sends a placeholder value.

Defaults: 100 Hz, 70 ms latency (the paper's cross-correlation estimate, 7 frames at 100 Hz),
4 ms jitter, sub-millimetre noise (Qualisys' own figures are well below 1 mm), 2 % of the
samples lost in bursts of about 0.2 s, one outlier (marker swap) in 5000 samples.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .. import geometry as geo
from ..clock import ClockModel
from ..errors import ConfigError
from ..mocap import PLACEHOLDER_POSE, MocapStream
from ..trajectory import Trajectory
from .capture import arrival_times, capture_times

FloatArray = geo.FloatArray

@dataclass(frozen=True)
class MocapModel:
    """Parameters of the mocap model [m, s, ms, deg]; see the module docstring."""

    rate_hz: float = 100.0
    latency_ms: float = 70.0  #: mean transport latency, capture to arrival
    latency_jitter_ms: float = 4.0  #: sigma of the latency
    clock_offset_s: float = 0.0  #: mocap clock minus headset clock (at headset time 0)
    clock_drift_ppm: float = 0.0  #: its rate of change (a quartz's tolerance: tens of ppm)
    noise_pos_m: float = 0.0005
    noise_rot_deg: float = 0.1
    dropout_fraction: float = 0.02  #: fraction of samples lost to occlusion
    dropout_mean_s: float = 0.2  #: mean length of an occlusion burst
    outlier_rate: float = 0.0002  #: fraction of samples that are marker swaps (~1 a minute)
    outlier_pos_m: float = 0.05  #: sigma of an outlier's position error
    outlier_rot_deg: float = 15.0  #: sigma of an outlier's rotation error per axis
    stream_start_s: float = 1.0  #: before this (from the first frame) only placeholders arrive
    offset_pos_m: tuple[float, float, float] = (0.06, 0.0, -0.09)  #: mean eye position in body
    offset_pos_spread_m: float = 0.01  #: per-user sigma around that, per axis
    offset_rot_deg: float = 3.0  #: per-user sigma of the body-to-eye rotation, per axis

    def __post_init__(self) -> None:
        if not 1.0 <= self.rate_hz <= 2000.0:
            raise ConfigError(f"MocapModel.rate_hz must be in [1, 2000], got {self.rate_hz}")
        if not 0.0 <= self.dropout_fraction < 1.0:
            raise ConfigError(f"MocapModel.dropout_fraction must be in [0, 1), got "
                             f"{self.dropout_fraction}")
        if not 0.0 <= self.outlier_rate < 1.0:
            raise ConfigError(f"MocapModel.outlier_rate must be in [0, 1), got "
                             f"{self.outlier_rate}")
        for name, most in (("latency_ms", 10_000.0), ("latency_jitter_ms", 1000.0),
                           ("noise_pos_m", 0.1), ("noise_rot_deg", 10.0),
                           ("dropout_mean_s", 600.0), ("outlier_pos_m", 10.0),
                           ("outlier_rot_deg", 180.0), ("stream_start_s", 86_400.0),
                           ("offset_pos_spread_m", 1.0), ("offset_rot_deg", 180.0)):
            v = getattr(self, name)
            if not 0 <= v <= most:
                raise ConfigError(f"MocapModel.{name} must be in [0, {most:g}] (beyond, no "
                                  f"motion capture measures), got {v}")
        if not abs(self.clock_drift_ppm) <= 1000.0:
            raise ConfigError(f"MocapModel.clock_drift_ppm must be within 1000 ppm, got "
                              f"{self.clock_drift_ppm}")
        if not abs(self.clock_offset_s) <= 3600.0:
            raise ConfigError(f"MocapModel.clock_offset_s must be within an hour, got "
                              f"{self.clock_offset_s}")
        if not all(abs(v) <= 1.0 for v in self.offset_pos_m):
            raise ConfigError(f"MocapModel.offset_pos_m must be within 1 m of the eye, got "
                              f"{self.offset_pos_m}")

    @property
    def clock(self) -> ClockModel:
        """Mocap clock minus headset clock over the headset's time (epoch 0)."""
        return ClockModel(self.clock_offset_s, self.clock_drift_ppm, 0.0)

    def draw_offset(self, rng: np.random.Generator) -> FloatArray:
        """A user's ``body_T_eye`` (4, 4)."""
        rot = Rotation.from_rotvec(rng.normal(0, np.radians(self.offset_rot_deg), 3))
        pos = np.asarray(self.offset_pos_m) + rng.normal(0, self.offset_pos_spread_m, 3)
        return geo.make_pose(rot.as_matrix(), pos)


def _dropout_mask(n: int, dt: float, fraction: float, mean_s: float,
                  rng: np.random.Generator) -> np.ndarray:
    """True where seen: alternating exponential runs of seen and lost samples."""
    if fraction <= 0 or n == 0:
        return np.ones(n, dtype=bool)
    mean_lost = max(mean_s / dt, 1.0)
    mean_seen = mean_lost * (1 - fraction) / fraction
    n_runs = int(2 * n / (mean_lost + mean_seen)) + 10
    seen_len = np.ceil(rng.exponential(max(mean_seen - 0.5, 0.5), n_runs)).astype(int)
    lost_len = np.ceil(rng.exponential(max(mean_lost - 0.5, 0.5), n_runs)).astype(int)
    first_seen = rng.uniform() > fraction
    lengths = np.column_stack([seen_len, lost_len] if first_seen else [lost_len, seen_len])
    values = np.tile([first_seen, not first_seen], n_runs)
    mask = np.repeat(values, lengths.ravel())
    while len(mask) < n:  # pragma: no cover - the runs above cover n with margin
        mask = np.concatenate([mask, np.ones(n, dtype=bool)])
    return mask[:n]


def simulate_mocap(
    stamps: FloatArray,
    world_T_eye: Trajectory | Callable[[FloatArray], FloatArray],
    body_T_eye: FloatArray,
    model: MocapModel,
    rng: np.random.Generator,
    body: str = "body",
) -> MocapStream:
    """Mocap samples of the body carrying ``body_T_eye`` over the span of ``stamps``.

    ``world_T_eye`` is the eye's truth: a trajectory (interpolated at the capture times) or a
    function from capture times to poses (the simulator's own motion model).
    """
    t0 = stamps[0]
    capture = capture_times(t0, stamps[-1], model.rate_hz, rng)
    n = len(capture)
    eye = (world_T_eye.interpolate(capture).poses if isinstance(world_T_eye, Trajectory)
           else world_T_eye(capture))
    truth = eye @ geo.inverse(body_T_eye)
    noise = geo.make_pose(
        Rotation.from_rotvec(rng.normal(0, np.radians(model.noise_rot_deg), (n, 3))).as_matrix(),
        rng.normal(0, model.noise_pos_m, (n, 3)),
    )
    poses = truth @ noise
    outlier = rng.uniform(size=n) < model.outlier_rate
    k = int(outlier.sum())
    if k:
        swap = geo.make_pose(
            Rotation.from_rotvec(rng.normal(0, np.radians(model.outlier_rot_deg), (k, 3)))
            .as_matrix(), rng.normal(0, model.outlier_pos_m, (k, 3)))
        poses[outlier] = poses[outlier] @ swap
    valid = _dropout_mask(n, 1.0 / model.rate_hz, model.dropout_fraction, model.dropout_mean_s,
                          rng)
    placeholder = capture < t0 + model.stream_start_s
    poses[placeholder] = PLACEHOLDER_POSE
    valid |= placeholder  # the placeholder always arrives
    outlier &= valid & ~placeholder
    poses[~valid] = np.nan
    arrival = arrival_times(capture, model.latency_ms, model.latency_jitter_ms, rng)
    return MocapStream(body, capture + model.clock.offset_at(capture), arrival, poses, valid,
                       placeholder, outlier)
