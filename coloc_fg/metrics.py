"""Trajectory metrics: ATE and RPE (equal to evo's where evo has them), correction steps,
jitter, and the multi-user contact errors. (Latency by cross-correlation is
:mod:`coloc_fg.latency`; the alignments ATE can apply are :class:`coloc_fg.alignment.AlignMode`.)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from . import geometry as geo
from .alignment import AlignMode, alignment_transform, apply_alignment
from .errors import TrajectoryError
from .trajectory import Trajectory, associate

FloatArray = geo.FloatArray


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
    align: AlignMode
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
    align: AlignMode | str = AlignMode.NONE,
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
    return ate_paired(r, e, align)


def ate_paired(ref: Trajectory, est: Trajectory, align: AlignMode | str = AlignMode.NONE
               ) -> AteResult:
    """:func:`ate` of two trajectories already paired sample by sample (``ref[i]`` and
    ``est[i]`` are one instant): no time association."""
    if len(ref) != len(est) or not len(ref):
        raise TrajectoryError(f"ate_paired needs two trajectories of the same, non-zero length "
                              f"({ref.name}: {len(ref)}, {est.name}: {len(est)})")
    align = AlignMode(align)
    transform, scale = alignment_transform(ref, est, align)
    if align != AlignMode.NONE:
        est = apply_alignment(est, transform, scale)
    trans_err = np.linalg.norm(est.positions - ref.positions, axis=1)
    rel_rot = np.swapaxes(ref.rotations, 1, 2) @ est.rotations
    rot_err = np.degrees(geo.rotation_angle(rel_rot))
    t, rstat = _stats(trans_err), _stats(rot_err)
    return AteResult(
        rmse_m=t["rmse"], mean_m=t["mean"], median_m=t["median"], std_m=t["std"],
        min_m=t["min"], max_m=t["max"],
        rot_rmse_deg=rstat["rmse"], rot_mean_deg=rstat["mean"],
        rot_median_deg=rstat["median"], rot_max_deg=rstat["max"],
        matched=len(ref), align=align, scale=scale, transform=transform,
        stamps=ref.stamps, errors_m=trans_err, errors_deg=rot_err,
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


# --- corrections, jitter, contacts ----------------------------------------------------------


@dataclass(frozen=True)
class CorrectionSteps:
    """Per-frame steps of the displayed pose caused by changing the XR origin."""

    max_translation_m: float
    max_rotation_deg: float
    jumps: int
    translation_m: FloatArray = field(repr=False)
    rotation_deg: FloatArray = field(repr=False)


def correction_steps(
    world_T_track: Trajectory,
    track_T_eye: Trajectory,
    threshold_translation_m: float = 0.01,
    threshold_rotation_deg: float = 1.0,
) -> CorrectionSteps:
    """How far each change of the applied XR origin moves the displayed eye, frame to frame.

    At frame k the eye is displayed at ``O_k @ C_k`` (``O = world_T_track``,
    ``C = track_T_eye``); had the origin not changed it would be at ``O_{k-1} @ C_k``. The step
    is the distance [m] and angle [deg] between the two. A *jump* is a step above either
    perceptibility threshold (defaults: 1 cm, 1 degree per frame; a blink hides 4-9 cm and
    2-5 degrees, Langbehn et al. 2018).
    """
    if world_T_track.child != track_T_eye.parent:
        raise TrajectoryError(f"correction_steps needs world_T_track and track_T_eye, got "
                              f"{world_T_track.name} and {track_T_eye.name}")
    if not np.array_equal(world_T_track.stamps, track_T_eye.stamps):
        raise TrajectoryError("correction_steps needs the origin and eye at the same stamps")
    if len(world_T_track) < 2:
        return CorrectionSteps(0.0, 0.0, 0, np.zeros(0), np.zeros(0))
    o, c = world_T_track.poses, track_T_eye.poses
    eye_now = o[1:] @ c[1:]
    eye_kept = o[:-1] @ c[1:]
    trans = np.linalg.norm(eye_now[:, :3, 3] - eye_kept[:, :3, 3], axis=1)
    rot = np.degrees(geo.rotation_angle(o[1:, :3, :3] @ np.swapaxes(o[:-1, :3, :3], 1, 2)))
    jumps = int(np.sum((trans > threshold_translation_m) | (rot > threshold_rotation_deg)))
    return CorrectionSteps(float(trans.max()), float(rot.max()), jumps, trans, rot)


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


def rms(values: np.ndarray) -> float:
    """Root mean square of ``values`` (NaN if there are none)."""
    return float(np.sqrt(np.mean(np.square(values)))) if len(values) else float("nan")


def relative_vector_error(
    true_a: FloatArray, true_b: FloatArray, seen_a: FloatArray, seen_b: FloatArray
) -> FloatArray:
    """|| (seen_b - seen_a) - (true_b - true_a) || [m] per row of (K, 3) positions.

    For fist bumps: a = one user's head (or right hand), b = the other's, *seen* as displayed.
    """
    return np.linalg.norm((np.asarray(seen_b) - seen_a) - (np.asarray(true_b) - true_a),
                          axis=-1)
