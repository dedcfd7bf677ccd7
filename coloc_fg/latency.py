"""Latency by cross-correlation: how far one trajectory's motion lags another's.

The paper measured the mocap's latency behind the virtual camera this way (7 frames at 100 Hz,
~70 ms); the calibration estimates the clock offset between mocap and headset with it, and the
experiments measure how far a displayed pose lags the true head. :func:`delay_by_regression`
is the cheap first-order measure for two trajectories on the same stamps (a remote user's
rendering behind what that user displays).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from . import geometry as geo
from .errors import TrajectoryError
from .trajectory import Trajectory

FloatArray = geo.FloatArray
MIN_SAMPLES = 10


@dataclass(frozen=True)
class LatencyResult:
    """How far ``delayed`` lags ``reference``: ``delayed(t) ~ reference(t - latency_s)``."""

    latency_s: float
    lag_frames: int
    frame_s: float
    correlation: float

    @property
    def latency_ms(self) -> float:
        return self.latency_s * 1000.0


def _angular_velocity(rotations: FloatArray, dt: FloatArray) -> FloatArray:
    """Body-frame angular velocity [rad/s] between consecutive rotations (N-1, 3)."""
    rel = np.swapaxes(rotations[:-1], 1, 2) @ rotations[1:]
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(rel).as_rotvec() / dt[:, None]


def _clean_for_latency(traj: Trajectory, max_rate_rad_s: float) -> Trajectory:
    """Drop repeated stamps and samples whose rotation spikes (marker swaps, outliers)."""
    src = traj.deduplicated()
    if len(src) < 3:
        return src
    rate = np.linalg.norm(_angular_velocity(src.rotations, np.diff(src.stamps)), axis=1)
    bad = np.zeros(len(src), dtype=bool)
    bad[1:-1] = (rate[:-1] > max_rate_rad_s) & (rate[1:] > max_rate_rad_s)
    return src[~bad]


def _latency_signal(traj: Trajectory, grid: FloatArray, kind: str, cutoff_hz: float,
                    max_gap_s: float) -> tuple[FloatArray, np.ndarray]:
    """(n, d) low-passed signal on ``grid`` and (n,) mask of grid points away from gaps."""
    from scipy.signal import butter, sosfiltfilt

    dt = grid[1] - grid[0]
    sampled = traj.interpolate(grid)
    if kind == "angular_velocity":
        sig = _angular_velocity(sampled.rotations, np.full(len(grid) - 1, dt))
        sig = np.vstack([sig, sig[-1:]])
    elif kind == "velocity":
        sig = np.diff(sampled.positions, axis=0) / dt
        sig = np.vstack([sig, sig[-1:]])
    else:  # speed
        sig = np.linalg.norm(np.diff(sampled.positions, axis=0), axis=1)[:, None] / dt
        sig = np.vstack([sig, sig[-1:]])
    idx = np.clip(np.searchsorted(traj.stamps, grid, side="right"), 1, len(traj) - 1)
    # a gap: longer than max_gap_s, or than one missing sample of a slower trajectory (a 15 Hz
    # camera's every interval would be a gap of 50 ms)
    spacing = np.diff(traj.stamps)
    nominal = float(np.median(spacing)) if len(spacing) else 0.0
    gap = (traj.stamps[idx] - traj.stamps[idx - 1]) > max(max_gap_s, 1.5 * nominal)
    # a gap spoils the filtered signal around it: widen by the filter's support
    widen = int(np.ceil(1.0 / cutoff_hz / dt))
    bad = np.convolve(gap.astype(float), np.ones(2 * widen + 1), mode="same") > 0
    sos = butter(4, cutoff_hz, fs=1.0 / dt, output="sos")
    sig = sosfiltfilt(sos, sig, axis=0)
    return sig - sig[~bad].mean(axis=0) if np.any(~bad) else sig, ~bad


def _fourier_shifter(x: FloatArray, max_shift_s: float, dt: float
                     ) -> Callable[[float], FloatArray]:
    """``shift(s)`` = x(t + s) for |s| <= ``max_shift_s``: a band-limited (all-pass) shift,
    zero-padded against wrap-around, with the spectrum computed once. Whole frames are an
    exact index shift (what the Fourier shift gives then, without the transforms)."""
    n = len(x)
    n_fft = 1 << int(np.ceil(np.log2(n + 2 * max_shift_s / dt + 64)))
    freqs = np.fft.rfftfreq(n_fft, dt)
    spec = np.fft.rfft(x, n=n_fft, axis=0)

    def shift(shift_s: float) -> FloatArray:
        frames = shift_s / dt
        k = int(round(frames))
        if abs(frames - k) < 1e-9:
            out = np.zeros_like(x)
            if k >= 0:
                out[:n - k] = x[k:]
            else:
                out[-k:] = x[:n + k]
            return out
        phase = np.exp(2j * np.pi * freqs * shift_s)[:, None]
        return np.fft.irfft(spec * phase, n=n_fft, axis=0)[:n]

    return shift


def estimate_latency(
    reference: Trajectory,
    delayed: Trajectory,
    rate_hz: float = 100.0,
    max_lag_s: float = 0.5,
    subframe: bool = True,
    signal: Literal["angular_velocity", "speed", "velocity"] = "angular_velocity",
    cutoff_hz: float = 4.0,
    max_gap_s: float = 0.05,
    max_rate_rad_s: float = 20.0,
) -> LatencyResult:
    """Latency of ``delayed`` behind ``reference`` by cross-correlating their motion.

    Neither trajectory needs to be in the other's frame, nor on the same body of a rigid
    rig: the default signal is the angular velocity in each body's own frame, which is the
    same for rigidly attached bodies up to one fixed rotation (fitted at every lag by the
    Kabsch method), whatever world frame each is expressed in. ``speed`` (the norm of the
    linear velocity) is the alternative for trajectories without meaningful rotation, and
    ``velocity`` compares the velocity vectors, for two trajectories of the same point in the
    same frame (a displayed pose against the truth): unlike positions, velocities are blind
    to a constant offset and nearly so to a small yaw error.

    Both are resampled at ``rate_hz`` over their common span and low-passed at
    ``cutoff_hz``. Samples that spike faster than ``max_rate_rad_s`` (marker swaps) are
    dropped first, and stretches near gaps longer than ``max_gap_s`` (dropouts), or than 1.5
    of a trajectory's median sample interval (a missing sample of a slower one), are left
    out of the comparison. The integer lag (frames of ``1 / rate_hz``, as the paper reports: 7
    frames at 100 Hz) minimises the squared difference within ``max_lag_s``; ``subframe``
    refines it continuously, shifting by a Fourier phase ramp: an all-pass shift, unlike
    linear interpolation, which damps noise at half-frame shifts and biases the result
    towards them.
    """
    if signal not in ("angular_velocity", "speed", "velocity"):
        raise TrajectoryError(f"unknown latency signal {signal!r}: use 'angular_velocity', "
                              "'speed' or 'velocity'")
    for traj in (reference, delayed):
        if len(traj) < MIN_SAMPLES:
            raise TrajectoryError(f"{traj.name} has {len(traj)} samples; latency estimation "
                                  f"needs at least {MIN_SAMPLES} of each trajectory")
    ref = _clean_for_latency(reference, max_rate_rad_s)
    dly = _clean_for_latency(delayed, max_rate_rad_s)
    t0 = max(ref.stamps[0], dly.stamps[0])
    t1 = min(ref.stamps[-1], dly.stamps[-1])
    frame_s = 1.0 / rate_hz
    max_lag = int(round(max_lag_s * rate_hz))
    if t1 - t0 < 4 * max_lag_s + 2.0:
        raise TrajectoryError(
            f"{reference.name} and {delayed.name} overlap for {max(t1 - t0, 0):.3f} s; "
            f"latency estimation up to {max_lag_s} s needs at least {4 * max_lag_s + 2:.3f} s"
        )
    grid = t0 + np.arange(int(np.floor((t1 - t0) / frame_s))) * frame_s
    grid = grid[grid <= t1]  # rounding must not step past the common span
    a, ok_a = _latency_signal(ref, grid, signal, cutoff_hz, max_gap_s)
    b, ok_b = _latency_signal(dly, grid, signal, cutoff_hz, max_gap_s)
    inner = np.zeros(len(grid), dtype=bool)
    inner[max_lag + 1: len(grid) - max_lag - 1] = True
    shifted = _fourier_shifter(b, (max_lag + 1) * frame_s, frame_s)

    def cost(lag_s: float) -> tuple[float, float]:
        k = int(round(lag_s / frame_s))
        use = inner & ok_a & np.roll(ok_b, -k)
        if use.sum() < 10:
            return np.inf, 0.0
        bs = shifted(lag_s)[use]
        aa = a[use]
        if signal == "angular_velocity":
            u, _, vt = np.linalg.svd(bs.T @ aa)
            d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
            bs = bs @ (u @ d @ vt)
        resid = float(np.mean(np.sum((aa - bs) ** 2, axis=1)))
        corr = float(np.sum(aa * bs) / np.sqrt(np.sum(aa**2) * np.sum(bs**2) + 1e-300))
        return resid, corr

    lags = np.arange(-max_lag, max_lag + 1)
    results = [cost(k * frame_s) for k in lags]
    best = int(lags[int(np.argmin([r[0] for r in results]))])
    latency = best * frame_s
    if subframe:
        from scipy.optimize import minimize_scalar

        res = minimize_scalar(lambda s: cost(s)[0], bounds=(latency - frame_s,
                              latency + frame_s), method="bounded", options={"xatol": 1e-6})
        latency = float(res.x)
    return LatencyResult(latency_s=latency, lag_frames=best, frame_s=frame_s,
                         correlation=results[best + max_lag][1])


def delay_by_regression(reference: Trajectory, delayed: Trajectory,
                        cutoff_hz: float = 4.0) -> float:
    """How far ``delayed`` lags ``reference`` [s], both sampled at the same uniform stamps: the
    delay d that best explains their difference as motion, ``delayed - reference ~ -d v``
    (least squares, v the reference's velocity low-passed at ``cutoff_hz``). To first order
    ``reference(t - d) = reference(t) - d v(t)``; it needs no search over lags, so it is the
    cheap measure for many renderings of one motion (the lag of a remote user's rendering)."""
    from scipy.signal import butter, sosfiltfilt

    if len(reference) != len(delayed) or not np.array_equal(reference.stamps, delayed.stamps):
        raise TrajectoryError(f"{reference.name} and {delayed.name} must share their stamps")
    if len(reference) < 4 * MIN_SAMPLES:
        raise TrajectoryError(f"a delay needs at least {4 * MIN_SAMPLES} samples, "
                              f"got {len(reference)}")
    rate = reference.rate_hz()
    v = np.gradient(reference.positions, reference.stamps, axis=0)
    v = sosfiltfilt(butter(4, min(cutoff_hz, 0.4 * rate), fs=rate, output="sos"), v, axis=0)
    power = float(np.sum(v * v))
    if power == 0.0:
        raise TrajectoryError(f"{reference.name} does not move: no delay can be measured")
    return -float(np.sum((delayed.positions - reference.positions) * v)) / power
