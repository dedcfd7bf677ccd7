"""Pairing the two recordings of a calibration: the headset's own pose at each reference
sample's instant, and the clock offset between them."""

from __future__ import annotations

import numpy as np

from .. import geometry as geo
from ..clock import ClockModel, as_clock
from ..errors import AssociationError
from ..latency import estimate_latency
from ..trajectory import Trajectory

FloatArray = geo.FloatArray


def pair_poses(
    track_T_eye: Trajectory, world_T_body: Trajectory, clock: ClockModel | float = 0.0,
    max_gap_s: float = 0.1, step: int = 1,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Pairs (A_i, B_i) at the reference samples' instants on the headset clock.

    The headset is interpolated at each capture stamp mapped onto its clock (``clock``: a
    :class:`~coloc_fg.clock.ClockModel`, or a constant offset [s]); reference samples
    outside the headset's span, or inside a gap of it longer than ``max_gap_s``, are dropped.
    ``step``: every ``step``-th pair only, as slicing the pairs would give them, without
    interpolating the others. Returns (stamps on the headset clock, A (N, 4, 4), B (N, 4, 4)).
    """
    if not (isinstance(step, int | np.integer) and step >= 1):
        raise ValueError(f"pair_poses: step must be an integer >= 1, got {step!r}")
    src = track_T_eye.deduplicated()
    t, inside = paired(src, world_T_body.stamps, clock, max_gap_s)
    if inside.sum() < 3:
        raise AssociationError(
            f"only {int(inside.sum())} of {len(world_T_body)} samples of {world_T_body.name} "
            f"fall inside the headset recording {track_T_eye.name} (clock offset "
            f"{as_clock(clock).offset_s} s); pairing needs at least 3"
        )
    keep = np.flatnonzero(inside)[::step]
    b = src.interpolate(t[keep]).poses
    return t[keep], world_T_body.poses[keep], b


def pair_count(track_T_eye: Trajectory, world_T_body: Trajectory,
               clock: ClockModel | float = 0.0, max_gap_s: float = 0.1) -> int:
    """How many pairs :func:`pair_poses` makes, without interpolating them."""
    return int(paired(track_T_eye.deduplicated(), world_T_body.stamps, clock, max_gap_s)[1].sum())


def paired(track_T_eye: Trajectory, reference_stamps: FloatArray,
           clock: ClockModel | float = 0.0, max_gap_s: float = 0.1
           ) -> tuple[FloatArray, np.ndarray]:
    """The reference stamps on the headset clock, and which of them :func:`pair_poses` pairs:
    inside the span of ``track_T_eye`` (its stamps unique: :meth:`Trajectory.deduplicated`),
    not in a gap of it longer than ``max_gap_s``."""
    src = track_T_eye
    t = as_clock(clock).to_headset(np.asarray(reference_stamps, float))
    inside = (t >= src.stamps[0]) & (t <= src.stamps[-1])
    idx = np.clip(np.searchsorted(src.stamps, t, side="right"), 1, len(src) - 1)
    inside &= (src.stamps[idx] - src.stamps[idx - 1]) <= max_gap_s
    return t, inside


def estimate_clock_offset(track_T_eye: Trajectory, world_T_body: Trajectory,
                          max_offset_s: float = 0.5, max_span_s: float | None = None) -> float:
    """Reference clock minus headset clock [s], by cross-correlating the two motions.

    With ``max_span_s``, a longer recording is cut to the window of that length in which the
    headset turns most (the signal is its angular velocity), which costs a fraction of the
    whole and is as good for a constant offset.
    """
    if max_span_s is not None and track_T_eye.duration > max_span_s:
        stamps = track_T_eye.stamps
        turned = np.r_[0.0, np.cumsum(geo.rotation_angle(
            np.swapaxes(track_T_eye.rotations[:-1], 1, 2) @ track_T_eye.rotations[1:]))]
        end = np.searchsorted(stamps, stamps + max_span_s, side="right") - 1
        start = int(np.argmax(turned[end] - turned))
        t0, t1 = stamps[start], stamps[end[start]]
        track_T_eye = track_T_eye[(stamps >= t0) & (stamps <= t1)]
        ref = world_T_body.stamps
        world_T_body = world_T_body[(ref >= t0 - max_offset_s) & (ref <= t1 + max_offset_s)]
    return estimate_latency(track_T_eye, world_T_body, max_lag_s=max_offset_s).latency_s
