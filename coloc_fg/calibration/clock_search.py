"""The clock of a calibration recording found by the graph: its offset (and, on a long
recording, its drift) at the minimum of the solved graph's error, with their variances."""

from __future__ import annotations

import numpy as np

from ..clock import ClockModel
from ..drift import DriftModel
from .graph_model import BatchParams, Solution, User, solve_users

#: scans of further offsets (:func:`_scan`) one search may make, beside its rounds
_MAX_SCANS = 2


def _drift_step(users: list[User], params: BatchParams) -> float | None:
    """The drift [ppm] that moves the offset at the recordings' ends by two offset steps, or
    None if they are too short for the drift to be estimated (``drift_min_span_s``)."""
    span = min(u.span_s for u in users)
    return (1e6 * 2.0 * params.offset_step_s / (0.5 * span)
            if span >= params.drift_min_span_s else None)


def refined_clocks(users: list[User], clocks: list[ClockModel], params: BatchParams,
                   drift: DriftModel, shared: bool
                   ) -> tuple[list[ClockModel], list[np.ndarray]]:
    """The clocks at the minimum of the solved graph's error, and their covariances.

    A parabola through three offsets, from every fourth sample, with longer keyframes
    (``offset_keyframe_s``: a finer chain bends to absorb part of a timing error, which flattens
    the error's minimum); on a recording of at least ``drift_min_span_s`` a second one, least
    squares through five drifts about the same centre (a step moves the offset at the
    recording's ends by two offset steps: the error over the drift is flatter, and noisy where
    segments change), on every eighth sample and keyframes of ``drift_keyframe_s`` (a drift is a
    slow change of the offset; the offset is meant in the middle, so the two are nearly
    independent). A shared clock's parabola is that of the users' sum. A round moves the offset
    by at most two steps and the drift by at most three; while a round moves an offset or a
    drift by more than half a step (the start, from cross-correlation and no drift, can be a
    millisecond or two off, and a parabola is a poor guide that far out), another is probed
    about the new centre, up to ``offset_rounds``. Where the three offsets' parabola has no
    minimum (the start is further off than the error's parabolic bowl: a
    cross-correlation of noisy marker poses can be 5-25 ms off), the search first scans
    further offsets (:func:`_scan`), and the rounds start again from the lowest. The first
    round scans them too, and moves there if one of them is lower than the three: the start
    is where ``body_T_eye`` and the keyframes were solved, and the graph's error can have a
    dent there however far off it is (a headset camera's recording started 20 ms off, in
    ``tests/calibration/test_graph.py``).

    The (2, 2) covariance of (offset [s], drift [ppm]) is the inverse curvature of the error
    the estimate minimised (gtsam's error is half the whitened squares: a Gaussian's negative
    log-likelihood): that of the subset it was found on, not scaled up to every sample, for
    the estimate uses only the subset. The drift's variance is inf where it was not estimated
    or the curvature is not positive (the recording does not resolve it).
    """
    clocks = list(clocks)
    covs: list[np.ndarray] = [np.zeros((2, 2))] * len(users)
    done = [False] * len(users)  # a user's clock once a round moved it little
    rounds = scans = 0
    first = True  # the first round scans further offsets whatever its parabola
    while rounds < params.offset_rounds:
        found, found_covs, moved, summed, bowl = _round(users, clocks, params, drift, shared)
        if first or (not bowl and scans < _MAX_SCANS):
            best = _scan(users, clocks, params, drift, summed)
            first = False
            if not bowl or abs(best) > 1.5 * params.offset_step_s:
                clocks = [c.moved(best, 0.0) for c in clocks]
                done = [False] * len(users)
                scans += 1
                continue
            # (else the first round's bowl is the lowest: its parabola holds)
        rounds += 1
        for u in range(len(users)):
            if not done[u]:  # (a user already done keeps its clock: as if solved alone)
                clocks[u], covs[u] = found[u], found_covs[u]
                done[u] = moved[u] <= 0.5
        if all(done):
            break
    return clocks, covs


def _scan(users: list[User], clocks: list[ClockModel], params: BatchParams,
          drift: DriftModel, errors: np.ndarray) -> float:
    """How far to move the clocks: to the lowest error of offsets at doubling distances on
    both sides, ``2h, 4h, ...`` up to ``offset_reach_s``, and of ``-h, 0, +h`` (``errors``:
    the errors there). Both sides, every distance: far from its minimum the error can be
    bumpy (on the simulated marker recordings a walk downhill from the start stopped in a
    dent). The users share their clock (or are one): they move together, by their summed
    error."""
    h = params.offset_step_s
    offsets, found = [-h, 0.0, h], list(errors)
    step = 2.0 * h
    while step <= params.offset_reach_s:
        for d in (-step, step):
            probe = solve_users(users, [c.moved(d, 0.0) for c in clocks], params, drift,
                                stride=4, iterations=4, keyframe_s=params.offset_keyframe_s)
            offsets.append(d)
            found.append(float(_errors([probe], shared=True, total=False)[0, 0]))
        step *= 2.0
    return offsets[int(np.argmin(found))]


def _round(users: list[User], clocks: list[ClockModel], params: BatchParams,
           drift: DriftModel, shared: bool
           ) -> tuple[list[ClockModel], list[np.ndarray], list[float], np.ndarray, bool]:
    """One round of :func:`refined_clocks`: the clocks, covariances, and each user's larger
    move of its offset and its drift, in steps; the three offsets' errors (summed over the
    users), and whether they make a bowl (a parabola with a minimum)."""
    h = params.offset_step_s
    h_ppm = _drift_step(users, params)
    steps = [(i, 0.0, 4, params.offset_keyframe_s) for i in (-1.0, 0.0, 1.0)]
    if h_ppm is not None:  # a drift is a slow change: fewer samples and longer keyframes do
        kf = max(params.offset_keyframe_s, params.drift_keyframe_s)
        steps += [(0.0, j, 8, kf) for j in (-2.0, -1.0, 0.0, 1.0, 2.0)]
    probes = [solve_users(users, [c.moved(i * h, j * (h_ppm or 0.0)) for c in clocks], params,
                          drift, stride=stride, iterations=4, keyframe_s=kf_s)
              for i, j, stride, kf_s in steps]
    shares = _errors(probes, shared, total=False)  # per sample: where the minimum is
    totals = _errors(probes, shared, total=True)  # the likelihood: how sharp it is
    out, covs, moved = [], [], []
    for u, clock in enumerate(clocks):
        d_offset, _ = _parabola(np.array([-h, 0.0, h]), shares[:3, u], 2 * h)
        _, var_offset = _parabola(np.array([-h, 0.0, h]), totals[:3, u], 2 * h)
        d_ppm, var_ppm = 0.0, np.inf
        if h_ppm is not None:
            x = h_ppm * np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
            d_ppm, _ = _parabola(x, shares[3:8, u], 3 * h_ppm)
            _, var_ppm = _parabola(x, totals[3:8, u], 3 * h_ppm)
        out.append(clock.moved(d_offset, d_ppm))
        covs.append(np.diag([var_offset, var_ppm]))
        moved.append(max(abs(d_offset) / h, abs(d_ppm) / (h_ppm or 1.0)))
    summed = _errors(probes[:3], shared=True, total=False)[:, 0]
    bowl = not np.isinf(_parabola(np.array([-h, 0.0, h]), summed, 2 * h)[1])
    return out, covs, moved, summed, bowl


def _errors(probes: list[Solution], shared: bool, total: bool) -> np.ndarray:
    """Each user's error per sample in each probe (probes, users), or with ``total`` its
    whole error (a likelihood's); a shared clock's is the users' sum."""
    errs = np.array([pr.per_user_error for pr in probes])
    if total:
        errs = errs * np.array([[len(part[1][0]) for part in pr.users] for pr in probes])
    return errs.sum(axis=1, keepdims=True).repeat(errs.shape[1], axis=1) if shared else errs


def _parabola(x: np.ndarray, errors: np.ndarray, limit: float) -> tuple[float, float]:
    """The minimum of the least-squares parabola through ``errors`` at ``x`` (clipped to
    ``limit``) and the variance its curvature implies (inf if it has none)."""
    c2, c1, _ = np.polyfit(x, errors, 2)
    if c2 <= 0:
        return 0.0, float("inf")
    return float(np.clip(-c1 / (2 * c2), -limit, limit)), float(1.0 / (2.0 * c2))
