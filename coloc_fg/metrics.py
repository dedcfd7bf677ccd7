"""Trajectory metrics: ATE and RPE (equal to evo's where evo has them), latency, correction
steps, jitter, and the multi-user contact errors.

Alignment modes for ATE (``est`` is moved onto ``ref``):

``none``    no alignment: the error of the trajectories as given (the co-location error).
``se3``     rigid Umeyama alignment of the positions (evo ``--align``).
``sim3``    Umeyama with scale (evo ``--align --correct_scale``).
``posyaw``  position + yaw only, roll and pitch kept: the paper's level-floor alignment.
``origin``  the first matched pose of ``est`` is put on the first of ``ref`` (evo
            ``--align_origin``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from . import geometry as geo
from .errors import AssociationError, TrajectoryError
from .trajectory import Trajectory, associate

AlignMode = Literal["none", "se3", "sim3", "posyaw", "origin"]
ALIGN_MODES: tuple[str, ...] = ("none", "se3", "sim3", "posyaw", "origin")
FloatArray = geo.FloatArray


# --- alignment ----------------------------------------------------------------------------


def umeyama(
    src: FloatArray, dst: FloatArray, with_scale: bool = False
) -> tuple[FloatArray, FloatArray, float]:
    """Least-squares ``dst ~ s R src + t`` for point sets (N, 3) (Umeyama 1991)."""
    if len(src) < 3:
        raise AssociationError(f"alignment needs at least 3 matched positions, got {len(src)}")
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    xs, xd = src - mu_s, dst - mu_d
    cov = xd.T @ xs / len(src)
    u, d, vt = np.linalg.svd(cov)
    s_mat = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s_mat[2, 2] = -1.0
    rot = u @ s_mat @ vt
    scale = float(np.trace(np.diag(d) @ s_mat) / np.mean(np.sum(xs**2, axis=1))) \
        if with_scale else 1.0
    trans = mu_d - scale * rot @ mu_s
    return rot, trans, scale


def posyaw_alignment(src: FloatArray, dst: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Least-squares ``dst ~ Rz(yaw) src + t``: rotation about +Z only (closed form)."""
    if len(src) < 2:
        raise AssociationError(f"alignment needs at least 2 matched positions, got {len(src)}")
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - mu_s, dst - mu_d
    yaw = np.arctan2(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]),
                     np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]))
    rot = geo.rot_z(yaw)
    return rot, mu_d - rot @ mu_s


def alignment_transform(ref: Trajectory, est: Trajectory, align: str) -> tuple[FloatArray, float]:
    """The (4, 4) transform and scale that move matched ``est`` onto ``ref``."""
    if align == "none":
        return np.eye(4), 1.0
    if align in ("se3", "sim3"):
        rot, trans, scale = umeyama(est.positions, ref.positions, with_scale=align == "sim3")
        return geo.make_pose(rot, trans), scale
    if align == "posyaw":
        rot, trans = posyaw_alignment(est.positions, ref.positions)
        return geo.make_pose(rot, trans), 1.0
    if align == "origin":
        return ref.poses[0] @ geo.inverse(est.poses[0]), 1.0
    raise AssociationError(f"unknown alignment {align!r}; known: {', '.join(ALIGN_MODES)}")


def apply_alignment(traj: Trajectory, transform: FloatArray, scale: float = 1.0) -> Trajectory:
    """``transform`` applied to every pose, positions scaled by ``scale`` first (Sim(3))."""
    poses = np.array(traj.poses)
    poses[:, :3, 3] *= scale
    return traj.replace(poses=transform @ poses)


# --- ATE ----------------------------------------------------------------------------------


def _stats(values: FloatArray) -> dict[str, float]:
    return {
        "rmse": float(np.sqrt(np.mean(values**2))),
        "mean": float(np.mean(values)),
        "median": float(np.median(values)),
        "std": float(np.std(values)),
        "min": float(np.min(values)),
        "max": float(np.max(values)),
    }


@dataclass(frozen=True)
class AteResult:
    """Absolute trajectory error of ``est`` against ``ref``, after alignment."""

    rmse_m: float
    mean_m: float
    median_m: float
    std_m: float
    min_m: float
    max_m: float
    rot_rmse_deg: float
    rot_mean_deg: float
    rot_median_deg: float
    rot_max_deg: float
    matched: int
    align: str
    scale: float
    transform: FloatArray = field(repr=False)
    stamps: FloatArray = field(repr=False)
    errors_m: FloatArray = field(repr=False)
    errors_deg: FloatArray = field(repr=False)

    def summary(self) -> dict[str, float | int | str]:
        """The JSON-able figures (no arrays)."""
        out: dict[str, float | int | str] = {}
        for k, v in self.__dict__.items():
            if isinstance(v, np.ndarray):
                continue
            out[k] = v
        return out


def ate(
    ref: Trajectory,
    est: Trajectory,
    align: str = "none",
    t_max_diff: float = 0.01,
    t_offset: float = 0.0,
    association: Literal["nearest", "interpolate"] = "nearest",
) -> AteResult:
    """Translation and rotation ATE of ``est`` against ``ref``.

    Association as :func:`coloc_fg.trajectory.associate`; with ``nearest`` and the default
    arguments the figures equal evo's ``evo_ape`` (translation part, and ``angle_deg`` for
    the rotation).
    """
    r, e = associate(ref, est, max_diff=t_max_diff, offset=t_offset, method=association)
    transform, scale = alignment_transform(r, e, align)
    e = apply_alignment(e, transform, scale)
    trans_err = np.linalg.norm(e.positions - r.positions, axis=1)
    rel_rot = np.swapaxes(r.rotations, 1, 2) @ e.rotations
    rot_err = np.degrees(geo.rotation_angle(rel_rot))
    t, rstat = _stats(trans_err), _stats(rot_err)
    return AteResult(
        rmse_m=t["rmse"], mean_m=t["mean"], median_m=t["median"], std_m=t["std"],
        min_m=t["min"], max_m=t["max"],
        rot_rmse_deg=rstat["rmse"], rot_mean_deg=rstat["mean"],
        rot_median_deg=rstat["median"], rot_max_deg=rstat["max"],
        matched=len(r), align=align, scale=scale, transform=transform,
        stamps=r.stamps, errors_m=trans_err, errors_deg=rot_err,
    )


# --- RPE ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class RpeResult:
    """Relative error over segments of ``delta_m`` travelled (rpg_trajectory_evaluation)."""

    delta_m: float
    pairs: int
    trans_rmse_m: float
    trans_mean_m: float
    trans_median_m: float
    trans_max_m: float
    rot_mean_deg: float
    rot_median_deg: float
    rot_max_deg: float
    trans_errors_m: FloatArray = field(repr=False)
    rot_errors_deg: FloatArray = field(repr=False)


def rpe_by_distance(
    ref: Trajectory,
    est: Trajectory,
    delta_m: float,
    t_max_diff: float = 0.01,
    t_offset: float = 0.0,
) -> RpeResult:
    """Relative pose error over every segment of ``delta_m`` [m] of the reference path.

    As rpg_trajectory_evaluation does: for each start sample i, the end sample j is the first
    whose distance along the reference path from i is at least ``delta_m``; the error is
    ``(ref_i^-1 ref_j)^-1 (est_i^-1 est_j)``. Needs no global alignment.
    """
    if not delta_m > 0:
        raise TrajectoryError(f"delta_m must be positive, got {delta_m}")
    r, e = associate(ref, est, max_diff=t_max_diff, offset=t_offset)
    dist = r.distances()
    j = np.searchsorted(dist, dist + delta_m, side="left")
    i = np.flatnonzero(j < len(r))
    j = j[i]
    if not len(i):
        raise TrajectoryError(
            f"the reference path ({dist[-1]:.3f} m) is shorter than one segment of "
            f"{delta_m} m"
        )
    rel_ref = geo.inverse(r.poses[i]) @ r.poses[j]
    rel_est = geo.inverse(e.poses[i]) @ e.poses[j]
    err = geo.inverse(rel_ref) @ rel_est
    te = np.linalg.norm(err[:, :3, 3], axis=1)
    re = np.degrees(geo.rotation_angle(err))
    return RpeResult(
        delta_m=delta_m, pairs=len(i), trans_rmse_m=float(np.sqrt(np.mean(te**2))),
        trans_mean_m=float(te.mean()), trans_median_m=float(np.median(te)),
        trans_max_m=float(te.max()), rot_mean_deg=float(re.mean()),
        rot_median_deg=float(np.median(re)), rot_max_deg=float(re.max()),
        trans_errors_m=te, rot_errors_deg=re,
    )


# --- latency ------------------------------------------------------------------------------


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
    gap = (traj.stamps[idx] - traj.stamps[idx - 1]) > max_gap_s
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
    dropped first, and stretches near gaps longer than ``max_gap_s`` (dropouts) are left out
    of the comparison. The integer lag (frames of ``1 / rate_hz``, as the paper reports: 7
    frames at 100 Hz) minimises the squared difference within ``max_lag_s``; ``subframe``
    refines it continuously, shifting by a Fourier phase ramp: an all-pass shift, unlike
    linear interpolation, which damps noise at half-frame shifts and biases the result
    towards them.
    """
    if signal not in ("angular_velocity", "speed", "velocity"):
        raise TrajectoryError(f"unknown latency signal {signal!r}: use 'angular_velocity', "
                              "'speed' or 'velocity'")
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


# --- corrections, jitter, contacts ----------------------------------------------------------


@dataclass(frozen=True)
class StepResult:
    """Per-frame steps of the displayed pose caused by changing the XR origin."""

    max_translation_m: float
    max_rotation_deg: float
    jumps: int
    translation_m: FloatArray = field(repr=False)
    rotation_deg: FloatArray = field(repr=False)


def correction_steps(
    world_T_origin: Trajectory,
    origin_T_eye: Trajectory,
    threshold_translation_m: float = 0.01,
    threshold_rotation_deg: float = 1.0,
) -> StepResult:
    """How far each change of the applied origin moves the displayed eye, frame to frame.

    At frame k the eye is displayed at ``O_k @ C_k``; had the origin not changed it would be
    at ``O_{k-1} @ C_k``. The step is the distance [m] and angle [deg] between the two. A
    *jump* is a step above either perceptibility threshold (defaults: 1 cm, 1 degree per
    frame; a blink hides 4-9 cm and 2-5 degrees, Langbehn et al. 2018).
    """
    if not np.array_equal(world_T_origin.stamps, origin_T_eye.stamps):
        raise TrajectoryError("correction_steps needs the origin and eye at the same stamps")
    if len(world_T_origin) < 2:
        return StepResult(0.0, 0.0, 0, np.zeros(0), np.zeros(0))
    o, c = world_T_origin.poses, origin_T_eye.poses
    eye_now = o[1:] @ c[1:]
    eye_kept = o[:-1] @ c[1:]
    trans = np.linalg.norm(eye_now[:, :3, 3] - eye_kept[:, :3, 3], axis=1)
    rot = np.degrees(geo.rotation_angle(o[1:, :3, :3] @ np.swapaxes(o[:-1, :3, :3], 1, 2)))
    jumps = int(np.sum((trans > threshold_translation_m) | (rot > threshold_rotation_deg)))
    return StepResult(float(trans.max()), float(rot.max()), jumps, trans, rot)


def jitter(traj: Trajectory, cutoff_hz: float = 10.0, order: int = 4) -> float:
    """RMS [m] of the displayed position above ``cutoff_hz``: high-frequency shake.

    Head motion while walking lies below ~6 Hz (step frequency ~2 Hz and harmonics), so
    what passes a ``cutoff_hz`` high-pass Butterworth filter (zero phase) is noise and
    correction artefacts. Samples are taken as uniformly spaced at the median rate.
    """
    from scipy.signal import butter, sosfiltfilt

    rate = traj.rate_hz()
    if cutoff_hz >= rate / 2:
        raise TrajectoryError(
            f"jitter cutoff {cutoff_hz} Hz must be below half the rate ({rate / 2:.1f} Hz)"
        )
    sos = butter(order, cutoff_hz, btype="highpass", fs=rate, output="sos")
    if len(traj) <= 3 * (2 * len(sos) + 1):
        raise TrajectoryError(f"jitter needs more than {3 * (2 * len(sos) + 1)} samples")
    high = sosfiltfilt(sos, traj.positions, axis=0)
    return float(np.sqrt(np.mean(np.sum(high**2, axis=1))))


def relative_vector_error(
    true_a: FloatArray, true_b: FloatArray, seen_a: FloatArray, seen_b: FloatArray
) -> FloatArray:
    """|| (seen_b - seen_a) - (true_b - true_a) || [m] per row of (K, 3) positions.

    For fist bumps: a = one user's head (or right hand), b = the other's, *seen* as displayed.
    """
    return np.linalg.norm((np.asarray(seen_b) - seen_a) - (np.asarray(true_b) - true_a),
                          axis=-1)
