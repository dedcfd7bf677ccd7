"""The ``graph`` calibration: the whole recording at once in one factor graph: ``body_T_eye``,
the clock offset and the drifting alignment, with marginal covariances of the calibration.

The graph (gtsam):

- one unknown ``X = body_T_eye`` shared by the whole recording;
- a chain of keyframes ``A_k = world_T_track(t_k)`` every ``keyframe_s`` (a sample on a
  boundary starts the later one, whatever the rounding of its stamp moved by the clock
  offset: :func:`~coloc_fg.calibration.keyframes.keyframe_index`), linked by
  ``BetweenFactorPose3`` with the drift covariance (yaw coupled to translation about the eye,
  roll and pitch constant: both frames are gravity-aligned), the first one held level by a
  prior on roll and pitch; where the alignment the samples imply moves the eye by more than
  ``jump_m`` or turns by more than ``jump_deg`` within ``jump_window_s`` (a relocalisation, or
  a tracking loss, during which the reported position freezes), the chain is broken and a new
  segment starts, held level the same way;
- per mocap sample ``j`` a factor on ``(A_k(j), X)`` with error ``Log((A_k B_j)^-1 W_j X)``,
  ``W_j = world_T_body`` at its capture instant and ``B_j = track_T_eye`` interpolated there,
  robust (Huber or Cauchy) against marker swaps. Its Jacobians are analytic:
  ``-Ad((B_j T)^-1)`` for ``A`` and the identity for ``X`` (first order in the residual). Its
  covariance is what the noise is: the mocap's noise on the body carried to the eye by
  ``Ad(X^-1)`` (so the eye's translation error is correlated with the rotation error through
  the offset's lever; a diagonal model instead makes finer keyframes worse, not better), the
  headset's white noise, and the drift within the keyframe from the drift model.

gtsam's optimisers slow down badly with many Python factors on many keys (shared/notes), so the
samples' factors are evaluated on numpy stacks (:mod:`.sample_factors`: one gtsam
``JacobianFactor`` per keyframe at each linearisation), the graph is solved by Gauss-Newton on
its linearisation directly, and a recording with more than
``max_samples`` mocap samples uses an even subset (neighbouring samples 10 ms apart carry
nearly the same information; the cost grows with the factor count). The clock offset enters
through which headset pose each sample is paired with, so it is estimated by an alternating
scheme: start from cross-correlation (:func:`coloc_fg.calibration.estimate_clock_offset`, on
the 3 minutes of most head rotation of a longer recording), then minimise the solved graph's
error over the offset (a parabola through three offsets around it, from every fourth sample,
on longer keyframes; on a recording of 90 s or more over the clock's drift too: the clock is
a line, :class:`~coloc_fg.clock.ClockModel`; :mod:`.clock_search`), and solve there. Jumps
are first judged with the initial ``body_T_eye`` (loosely), then again with the solved one.
A known ``body_T_eye`` can be held (only the clock and the alignment estimated: a
calibration applied to another run). N users can share one graph (:func:`calibrate_users`),
and then one clock; users that share nothing are solved one by one (the same problem).
The graph itself (parameters, factors, solving at given clocks) is :mod:`.graph_model`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..clock import ClockModel, as_clock
from ..drift import DriftModel
from ..trajectory import Trajectory
from .clock_search import refined_clocks
from .graph_model import BatchParams, Solution, User, keys, prepare_users, solve_users
from .keyframes import keyframe_index
from .pairing import estimate_clock_offset
from .sample_factors import sample_error

__all__ = ["BatchParams", "BatchResult", "calibrate_graph", "calibrate_users", "sample_error"]


@dataclass(frozen=True)
class BatchResult:
    body_T_eye: np.ndarray
    clock: ClockModel  #: reference clock minus headset clock over the recording
    world_T_track: Trajectory  #: the alignment at the keyframes
    body_T_eye_cov: np.ndarray  #: (6, 6) marginal covariance (rx, ry, rz, tx, ty, tz)
    residual_rmse_m: float
    pairs: int
    error: float  #: this user's share of the graph's error at the solution
    segments: int  #: chain segments (1 + relocalisations found)
    #: (2, 2) covariance of the clock's (offset [s], drift [ppm]) from the curvature of the
    #: graph's error over them (zero where it was given, not estimated)
    clock_cov: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))

    @property
    def clock_offset_s(self) -> float:
        """The clock offset at the clock's epoch (the middle of the recording) [s]."""
        return self.clock.offset_s


def calibrate_graph(track_T_eye: Trajectory, world_T_body: Trajectory,
                    clock_offset_s: ClockModel | float | None = None,
                    params: BatchParams | None = None, drift: DriftModel | None = None,
                    refine_offset: bool = True, body_T_eye: np.ndarray | None = None
                    ) -> BatchResult:
    """Joint calibration of ``body_T_eye``, the clock (offset, and its drift on a long
    recording) and the drifting alignment; with ``body_T_eye`` given, that is held and only
    the clock and the alignment are estimated (a calibration applied to another run)."""
    return calibrate_users([(track_T_eye, world_T_body)], clock_offset_s, params=params,
                           drift=drift, refine_offset=refine_offset,
                           body_T_eye=None if body_T_eye is None else [body_T_eye])[0]


def _results(users: list[User], clocks: list[ClockModel], covs: list[np.ndarray],
             best: Solution) -> list[BatchResult]:
    import gtsam

    marginals = gtsam.Marginals(best.point.linearize(), best.values)
    results = []
    for u, (used, (st, aa, bb), breaks) in enumerate(best.users):
        kx = keys(u)[0]
        x = best.values.atPose3(kx).matrix()
        zs = best.graph.samples[u].keyframe_poses(best.values)
        keyframe_s = users[u].params.keyframe_s
        kidx = keyframe_index(st, keyframe_s)
        remap = {k: i for i, k in enumerate(used)}
        z_per = zs[[remap[k] for k in kidx]]
        resid = np.linalg.norm((aa @ x)[:, :3, 3] - (z_per @ bb)[:, :3, 3], axis=1)
        results.append(BatchResult(
            x, clocks[u], Trajectory(st[0] + used * keyframe_s, zs, "world", "track"),
            marginals.marginalCovariance(kx), float(np.sqrt(np.mean(resid**2))), len(aa),
            float(best.per_user_error[u] * len(aa)), 1 + int(breaks), covs[u]))
    return results


def calibrate_users(recordings: list[tuple[Trajectory, Trajectory]],
                    clock_offset_s: ClockModel | float | None = None,
                    shared_clock_offset: bool = False, params: BatchParams | None = None,
                    drift: DriftModel | None = None, refine_offset: bool = True,
                    body_T_eye: list[np.ndarray] | None = None,
                    start_drift_ppm: float = 0.0) -> list[BatchResult]:
    """:func:`calibrate_graph` for N users ``(track_T_eye, world_T_body)`` in one graph.

    With ``shared_clock_offset`` the users' headsets share one clock against the reference's
    (synchronised to one host, or simulated with one mocap model): one clock is estimated
    from all of them, which pins it down better than any one user's recording can. Otherwise
    every user has its own, and the joint solve gives what separate ones would. A given
    ``clock_offset_s`` (a number or a :class:`~coloc_fg.clock.ClockModel`) is used as it is;
    ``body_T_eye`` (one per user) holds the users' calibrations; ``start_drift_ppm`` is
    the clock drift the search starts from (and keeps where the recording does not resolve
    one: ``clock_cov[1, 1]`` is then inf).
    """
    if not recordings:
        raise ValueError("calibrate_users needs at least one recording")
    if len(recordings) > 1 and not shared_clock_offset:
        # nothing is shared: one graph per user is the same problem, and gives exactly what
        # a separate calibration gives (a joint solve stops on the whole graph's error)
        return [calibrate_users([rec], clock_offset_s, False, params, drift, refine_offset,
                                None if body_T_eye is None else [body_T_eye[u]],
                                start_drift_ppm)[0] for u, rec in enumerate(recordings)]
    params = params or BatchParams()
    drift = drift or params.drift
    # each clock's offset is meant in the middle of its recording (a shared one: of all)
    mids = [0.5 * (h.stamps[0] + h.stamps[-1]) for h, _ in recordings]
    if shared_clock_offset:
        mids = [float(np.mean(mids))] * len(recordings)
    if clock_offset_s is not None:
        clocks = [as_clock(clock_offset_s)] * len(recordings)
    else:
        found = [estimate_clock_offset(h, m, max_span_s=180.0) for h, m in recordings]
        if shared_clock_offset:
            found = [float(np.mean(found))] * len(recordings)
        clocks = [ClockModel(f, start_drift_ppm, mid) for f, mid in zip(found, mids, strict=True)]
    users = prepare_users(recordings, clocks, params, body_T_eye)
    # first pass: jumps judged with the initial body_T_eye, whose error makes the alignment
    # the samples imply wobble with the head's rotation, so with looser thresholds
    first = solve_users(users, clocks, params, drift, loose=True)
    for u, user in enumerate(users):
        user.x = first.values.atPose3(keys(u)[0]).matrix()
    covs = [np.zeros((2, 2))] * len(users)
    if refine_offset and clock_offset_s is None:
        clocks, covs = refined_clocks(users, clocks, params, drift, shared_clock_offset)
    return _results(users, clocks, covs, solve_users(users, clocks, params, drift, start=first))
