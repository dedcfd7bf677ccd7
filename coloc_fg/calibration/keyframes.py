"""The keyframes of the batch graph: which paired samples each holds, and what they say (the
alignment they imply, where the eye was, how far it walked, the drift within the keyframe,
and where a relocalisation or tracking loss starts a new segment)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .. import geometry as geo
from ..drift import DriftModel


class KeyframeParams(Protocol):
    keyframe_s: float  #: keyframe length [s]
    jump_m: float  #: the eye moved by the alignment within jump_window_s: a break [m]
    jump_deg: float  #: ... or [deg]
    jump_window_s: float  #: ... over this long


def keyframe_index(stamps: np.ndarray, keyframe_s: float) -> np.ndarray:
    """The keyframe each sample falls in. A sample on a keyframe's boundary (to within a
    millionth of a keyframe) starts the later one: the samples' stamps on the headset clock
    are the reference's moved by the clock offset, and rounding there must not move a sample
    between keyframes (the clock search would see the graph's error jump with it)."""
    return np.floor((stamps - stamps[0]) / keyframe_s + 1e-6).astype(int)


def run_medians(values: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Median of each run ``values[bounds[i]:bounds[i + 1]]`` (all runs at once)."""
    counts = np.diff(bounds)
    offsets = np.arange(counts.max())
    index = bounds[:-1, None] + offsets
    table = np.where(offsets < counts[:, None], values[np.minimum(index, len(values) - 1)],
                     np.nan)
    return np.nanmedian(table, axis=1)


@dataclass(frozen=True)
class Keyframes:
    """One user's keyframes: which samples each holds, and what its samples say."""

    used: np.ndarray  #: keyframe indices that hold samples
    bounds: np.ndarray  #: keyframe i holds samples bounds[i]:bounds[i + 1]
    means: np.ndarray  #: (K, 4, 4) the alignment the samples imply (medians)
    cams: np.ndarray  #: (K, 3) where the eye was in the track frame (mean)
    walked: np.ndarray  #: (K,) path length of the eye at the keyframe [m]
    within: np.ndarray  #: (K, 3) variance of the drift within the keyframe [m^2]
    jumps: np.ndarray  #: (K,) bool: a new segment starts here


def keyframes(a, b, stamps, params: KeyframeParams, drift: DriftModel, x0) -> Keyframes:
    """Per keyframe (stamps are sorted, so each is one run of samples): the alignment its
    samples imply with the initial offset, by medians (marker swaps do not count), to find
    jumps and to start from; and where the eye was, for the drift's covariance."""
    kidx = keyframe_index(stamps, params.keyframe_s)
    used = np.unique(kidx)
    # the yaw comes first, then every sample's translation with that one yaw: a sample's yaw
    # noise swings its own translation by the lever of the eye's distance from the tracking
    # origin (metres), so translations and yaws taken from different samples would not agree
    first = np.searchsorted(kidx, used)
    bounds = np.r_[first, len(kidx)]
    eye_world = (a @ x0)[:, :3, 3]
    eye_track = b[:, :3, 3]
    yaw_all = np.unwrap(geo.yaw_of(a @ x0 @ geo.inverse(b)))
    med_yaw = run_medians(yaw_all, bounds)
    per_sample_yaw = np.repeat(med_yaw, np.diff(bounds))
    trans = eye_world - np.einsum("nij,nj->ni", geo.rot_z(per_sample_yaw), eye_track)
    med_xyz = np.column_stack([run_medians(trans[:, i], bounds) for i in range(3)])
    means = geo.pose_from_xyz_yaw(med_xyz, med_yaw)
    cams = np.add.reduceat(eye_track, first, axis=0) / np.diff(bounds)[:, None]
    # the distance the eye walked (the drift grows with it): path length along the samples,
    # at each keyframe's mean instant; the chord between keyframes would miss the sway
    path = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(eye_track, axis=0), axis=1))]
    walked = np.add.reduceat(path, first) / np.diff(bounds)
    # the samples of a keyframe share its one alignment, which drifts within it: the mean
    # squared deviation of a random walk from its value at the window's middle is a quarter
    # of its variance over the window
    span = np.maximum(stamps[bounds[1:] - 1] - stamps[first], 1e-3)
    within = drift.variances(span, path[bounds[1:] - 1] - path[first])[:3].T / 4.0
    # a jump: where the eye would appear moves, between a keyframe's alignment and that of
    # the keyframe jump_window_s before it (short keyframes would see a tracking loss, where
    # the reported position freezes while the user walks on, only as centimetres a step).
    # Every keyframe of a loss is so cut loose, and a jump cuts a window's worth
    times = used * params.keyframe_s
    back = np.maximum(np.searchsorted(times, times - params.jump_window_s, side="right") - 1, 0)
    back = np.minimum(back, np.maximum(np.arange(len(used)) - 1, 0))
    moved = np.linalg.norm(geo.transform_points(means, cams)
                           - geo.transform_points(means[back], cams), axis=1)
    jumps = (moved > params.jump_m) | (np.degrees(np.abs(med_yaw - med_yaw[back]))
                                       > params.jump_deg)
    jumps[0] = False
    return Keyframes(used, bounds, means, cams, walked, within, jumps)
