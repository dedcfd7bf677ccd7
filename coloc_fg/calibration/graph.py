"""The ``graph`` calibration: the whole recording at once in one factor graph: ``body_T_eye``,
the clock offset and the drifting alignment, with marginal covariances of the calibration.

The graph (gtsam):

- one unknown ``X = body_T_eye`` shared by the whole recording;
- a chain of keyframes ``A_k = world_T_track(t_k)`` every ``keyframe_s``, linked by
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
graph is solved by Gauss-Newton on ``graph.linearize`` directly, and a recording with more than
``max_samples`` mocap samples uses an even subset (neighbouring samples 10 ms apart carry
nearly the same information; the cost grows with the factor count). The clock offset enters
through which headset pose each sample is paired with, so it is estimated by an alternating
scheme: start from cross-correlation (:func:`coloc_fg.calibration.estimate_clock_offset`, on
the 3 minutes of most head rotation of a longer recording), then minimise the solved graph's
error over the offset (a parabola through three offsets around it, from every fourth sample,
on longer keyframes), and solve there. Jumps are first judged with the initial
``body_T_eye`` (loosely), then again with the solved one. N users can share one graph
(:func:`calibrate_users`), and then one clock offset.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..drift import DriftModel
from ..factors import RobustLoss, robust_noise
from ..trajectory import Trajectory
from .hand_eye import calibrate_pairs
from .keyframes import keyframes
from .pairing import estimate_clock_offset, pair_poses


@dataclass(frozen=True)
class BatchParams:
    # the noise is what the simulator's models say (mocap and headset noise, the drift within
    # a keyframe from the drift model), not tuned; with it finer keyframes are as good as
    # coarse ones or better (seeds 0-5 of 60 s calibration recordings: 0.35 mm at 0.05 s,
    # 0.38 mm at 0.3 s, experiments/batch_keyframes.py). A keyframe holds at least five
    # samples (longer recordings use a subset of their samples, then keyframes grow)
    keyframe_s: float = 0.05
    meas_pos_m: float = 0.0005  #: sigma of the mocap's position noise, on the body [m]
    meas_rot_deg: float = 0.1  #: ... of its rotation noise [deg]
    headset_pos_m: float = 0.0003  #: sigma of the headset's white position noise [m]
    headset_rot_deg: float = 0.02  #: ... rotation noise [deg]
    robust: RobustLoss = RobustLoss.HUBER
    level_sigma_deg: float = 0.01  #: roll and pitch of each segment's first alignment, sigma
    #: change of roll and pitch between keyframes: the tilt between two gravity-aligned
    #: frames does not drift, and letting it wander along a long chain (0.01 deg a step over
    #: hundreds of steps) absorbs what the samples say about body_T_eye
    tilt_step_deg: float = 1e-4
    max_iterations: int = 8
    tolerance: float = 1e-5  #: stop when the error falls by less than this fraction
    offset_step_s: float = 0.001  #: spacing of the offsets tried around the best [s]
    offset_keyframe_s: float = 0.3  #: keyframe length while the offset is searched [s]
    max_samples: int = 8000  #: longer recordings use an even subset of their samples
    jump_m: float = 0.02  #: the eye moved by the alignment within jump_window_s: a break [m]
    jump_deg: float = 0.5  #: ... or [deg]
    jump_window_s: float = 0.3  #: ... over this long
    first_pass_jump_scale: float = 2.5  #: looser while body_T_eye is still the initial guess
    #: the SLAM drift the graph assumes between keyframes (its own defaults, not the
    #: simulator's); a ``drift`` argument overrides it
    drift: DriftModel = field(default_factory=DriftModel)


@dataclass(frozen=True)
class BatchResult:
    body_T_eye: np.ndarray
    clock_offset_s: float
    world_T_track: Trajectory  #: the alignment at the keyframes
    body_T_eye_cov: np.ndarray  #: (6, 6) marginal covariance (rx, ry, rz, tx, ty, tz)
    residual_rmse_m: float
    pairs: int
    error: float  #: this user's share of the graph's error at the solution
    segments: int  #: chain segments (1 + relocalisations found)


def _keys(user: int = 0):
    """Keys of one user's ``body_T_eye`` and of its keyframes (users share one graph)."""
    import gtsam

    return gtsam.symbol("x", user), (lambda k: gtsam.symbol("a", (user << 32) + k))


def _sample_covariance(params: BatchParams, body_T_eye: np.ndarray) -> np.ndarray:
    """Covariance (6, 6) of a sample's residual, in the eye frame: the mocap's noise on the
    body, carried to the eye (its rotation noise moves the eye by the lever of the offset,
    correlated with the rotation), and the headset's own noise."""
    import gtsam

    body = np.diag([np.radians(params.meas_rot_deg) ** 2] * 3 + [params.meas_pos_m**2] * 3)
    ad = gtsam.Pose3(body_T_eye).inverse().AdjointMap()
    eye = np.diag([np.radians(params.headset_rot_deg) ** 2] * 3 + [params.headset_pos_m**2] * 3)
    return ad @ body @ ad.T + eye


def sample_error(a, x, w, b, jacobians=None):
    """The residual of one sample, ``Log((A B)^-1 W X)``, for gtsam Pose3s ``A`` (the
    alignment keyframe), ``X`` (``body_T_eye``), ``W`` (``world_T_body``) and ``B``
    (``track_T_eye``). With ``jacobians`` (a list of two), also its Jacobians with respect to
    ``A`` and ``X``: ``-Ad((B T)^-1)`` and the identity, ``T = (A B)^-1 W X``, first order in
    the residual (exact where it is zero)."""
    t = a.compose(b).inverse().compose(w).compose(x)
    if jacobians is not None:
        jacobians[0] = -(b.compose(t)).inverse().AdjointMap()
        jacobians[1] = np.eye(6)
    return type(t).Logmap(t)  # gtsam.Pose3.Logmap, without importing gtsam here


def _build(a, b, stamps, params: BatchParams, drift: DriftModel, x0,
           init: dict[int, np.ndarray] | None = None, user: int = 0):
    """The graph of one user's paired samples; ``init`` optionally starts keyframes (by
    index) from a previous solution instead of their samples' medians."""
    import gtsam

    kx, ka = _keys(user)
    graph = gtsam.NonlinearFactorGraph()
    values = gtsam.Values()
    values.insert(kx, gtsam.Pose3(x0))
    sample_cov = _sample_covariance(params, x0)

    def factor(w: np.ndarray, bj: np.ndarray, key_a: int, noise):
        w_p, b_p = gtsam.Pose3(w), gtsam.Pose3(bj)

        def error(this, vals, jac):
            return sample_error(vals.atPose3(key_a), vals.atPose3(kx), w_p, b_p, jac)

        return gtsam.CustomFactor(noise, [key_a, kx], error)

    kf = keyframes(a, b, stamps, params, drift, x0)
    for i in range(len(kf.used)):
        noise = robust_noise(params.robust, sample_cov + np.diag(np.r_[np.zeros(3),
                                                                      kf.within[i]]))
        for j in range(kf.bounds[i], kf.bounds[i + 1]):
            graph.add(factor(a[j], b[j], ka(i), noise))
    init = init or {}
    lvl = np.radians(params.level_sigma_deg)
    level_prior = gtsam.noiseModel.Diagonal.Sigmas(np.array([lvl, lvl, 10.0, 10.0, 10.0, 10.0]))
    tilt = np.radians(params.tilt_step_deg)
    for i, k in enumerate(kf.used):
        values.insert(ka(i), gtsam.Pose3(init.get(int(k), kf.means[i])))
        if i == 0 or kf.jumps[i]:
            graph.add(gtsam.PriorFactorPose3(ka(i), gtsam.Pose3(kf.means[i]), level_prior))
            continue
        dt = (k - kf.used[i - 1]) * params.keyframe_s
        ds = float(kf.walked[i] - kf.walked[i - 1])
        cov = drift.covariance_tangent(dt, ds, kf.cams[i], tilt)
        graph.add(gtsam.BetweenFactorPose3(ka(i - 1), ka(i), gtsam.Pose3(),
                                           gtsam.noiseModel.Gaussian.Covariance(cov)))
    return graph, values, kf.used, int(kf.jumps.sum())


def _solve(graph, values, max_iterations: int, tolerance: float):
    prev = graph.error(values)
    err = prev
    for _ in range(max_iterations):
        delta = graph.linearize(values).optimize()
        values = values.retract(delta)
        err = graph.error(values)
        if abs(prev - err) <= tolerance * max(prev, 1.0):
            break
        prev = err
    return values, err


def calibrate_graph(track_T_eye: Trajectory, world_T_body: Trajectory,
                    clock_offset_s: float | None = None, params: BatchParams | None = None,
                    drift: DriftModel | None = None, refine_offset: bool = True
                    ) -> BatchResult:
    """Joint calibration of ``body_T_eye``, the clock offset and the drifting alignment."""
    return calibrate_users([(track_T_eye, world_T_body)], clock_offset_s, params=params,
                           drift=drift, refine_offset=refine_offset)[0]


@dataclass
class _User:
    """One user's recording and where its estimate stands."""

    track_T_eye: Trajectory
    world_T_body: Trajectory
    x: np.ndarray
    stride: int
    params: BatchParams


@dataclass
class _Solution:
    per_user_error: list[float]  #: each user's share of the graph's error, per sample
    graph: object
    values: object
    users: list[tuple]  #: per user: (keyframe indices used, (stamps, a, b), breaks)


def _prepare(recordings: list[tuple[Trajectory, Trajectory]], offsets: list[float],
             params: BatchParams) -> list[_User]:
    """Each user's initial ``body_T_eye`` (the paper's method on a subset of the pairs), the
    subset stride of a long recording, and its keyframe length."""
    users = []
    for (headset, reference), offset in zip(recordings, offsets, strict=True):
        stamps, a, b = pair_poses(headset, reference, offset)
        sub = slice(None, None, max(1, len(a) // 3000))  # the initial guess needs no more
        x0, _ = calibrate_pairs(a[sub], b[sub], "paper")
        stride = max(1, int(np.ceil(len(stamps) / params.max_samples)))
        # keep about five samples per keyframe, so that a keyframe's median ignores a swap
        rate = (len(stamps) - 1) / max(stamps[-1] - stamps[0], 1e-9)
        users.append(_User(headset, reference, x0, stride, dataclasses.replace(
            params, keyframe_s=max(params.keyframe_s, 5.0 * stride / rate))))
    return users


def _solve_at(users: list[_User], offsets: list[float], params: BatchParams,
              drift: DriftModel, stride: int = 1, start: _Solution | None = None,
              iterations: int | None = None, loose: bool = False,
              keyframe_s: float | None = None) -> _Solution:
    """Solve all users with their samples paired at ``offsets``, starting from the solution
    ``start`` if given; ``loose`` judges jumps with the looser thresholds; ``keyframe_s``
    replaces the keyframe length (if longer)."""
    import gtsam

    graph, values, parts, subgraphs, counts = (gtsam.NonlinearFactorGraph(), gtsam.Values(),
                                               [], [], [])
    for u, (user, d) in enumerate(zip(users, offsets, strict=True)):
        p = user.params
        if loose:
            p = dataclasses.replace(p, jump_m=p.jump_m * p.first_pass_jump_scale,
                                    jump_deg=p.jump_deg * p.first_pass_jump_scale)
        if keyframe_s is not None:
            p = dataclasses.replace(p, keyframe_s=max(p.keyframe_s, keyframe_s))
        st, aa, bb = pair_poses(user.track_T_eye, user.world_T_body, d)
        step = stride * user.stride
        st, aa, bb = st[::step], aa[::step], bb[::step]
        init = None
        if start is not None:
            _, ka = _keys(u)
            init = {int(k): start.values.atPose3(ka(i)).matrix()
                    for i, k in enumerate(start.users[u][0])}
        g, v, used, breaks = _build(aa, bb, st, p, drift, user.x, init, user=u)
        graph.push_back(g)
        values.insert(v)
        parts.append((used, (st, aa, bb), breaks))
        subgraphs.append(g)
        counts.append(len(aa))
    values, err = _solve(graph, values, iterations or params.max_iterations, params.tolerance)
    # one user's share is the whole (no second pass over the factors)
    shares = [err / counts[0]] if len(users) == 1 else [
        g.error(values) / n for g, n in zip(subgraphs, counts, strict=True)]
    return _Solution(shares, graph, values, parts)


def _refined_offsets(users: list[_User], offsets: list[float], params: BatchParams,
                     drift: DriftModel, shared: bool) -> list[float]:
    """The offsets at the minimum of the solved graph's error: a parabola through three
    offsets, from every fourth sample, with longer keyframes (``offset_keyframe_s``: a finer
    chain bends to absorb part of a timing error, which flattens the error's minimum); a
    shared offset's parabola is that of the users' sum. Moves each by at most two steps."""
    h = params.offset_step_s
    probes = [_solve_at(users, [d + k * h for d in offsets], params, drift, stride=4,
                        iterations=4, keyframe_s=params.offset_keyframe_s)
              for k in (-1.0, 0.0, 1.0)]
    errs = np.array([pr.per_user_error for pr in probes])  # (3, users)
    if shared:
        errs = errs.sum(axis=1, keepdims=True).repeat(len(users), axis=1)
    out = list(offsets)
    for u in range(len(users)):
        c2, c1, _ = np.polyfit([-h, 0.0, h], errs[:, u], 2)
        if c2 > 0:
            out[u] += float(np.clip(-c1 / (2 * c2), -2 * h, 2 * h))
    return out


def _results(users: list[_User], offsets: list[float], best: _Solution) -> list[BatchResult]:
    import gtsam

    marginals = gtsam.Marginals(best.graph, best.values)
    results = []
    for u, (used, (st, aa, bb), breaks) in enumerate(best.users):
        kx, ka = _keys(u)
        x = best.values.atPose3(kx).matrix()
        zs = np.array([best.values.atPose3(ka(i)).matrix() for i in range(len(used))])
        keyframe_s = users[u].params.keyframe_s
        kidx = np.floor((st - st[0]) / keyframe_s).astype(int)
        remap = {k: i for i, k in enumerate(used)}
        z_per = zs[[remap[k] for k in kidx]]
        resid = np.linalg.norm((aa @ x)[:, :3, 3] - (z_per @ bb)[:, :3, 3], axis=1)
        results.append(BatchResult(
            x, float(offsets[u]), Trajectory(st[0] + used * keyframe_s, zs, "world", "track"),
            marginals.marginalCovariance(kx), float(np.sqrt(np.mean(resid**2))), len(aa),
            float(best.per_user_error[u] * len(aa)), 1 + int(breaks)))
    return results


def calibrate_users(recordings: list[tuple[Trajectory, Trajectory]],
                    clock_offset_s: float | None = None, shared_clock_offset: bool = False,
                    params: BatchParams | None = None, drift: DriftModel | None = None,
                    refine_offset: bool = True) -> list[BatchResult]:
    """:func:`calibrate_graph` for N users ``(track_T_eye, world_T_body)`` in one graph.

    With ``shared_clock_offset`` the users' headsets share one clock against the reference's
    (synchronised to one host, or simulated with one mocap model): one offset is estimated
    from all of them, which pins it down better than any one user's recording can. Otherwise
    every user has its own, and the joint solve gives what separate ones would.
    """
    if not recordings:
        raise ValueError("calibrate_users needs at least one recording")
    params = params or BatchParams()
    drift = drift or params.drift
    if clock_offset_s is not None:
        offsets = [clock_offset_s] * len(recordings)
    else:
        offsets = [estimate_clock_offset(h, m, max_span_s=180.0) for h, m in recordings]
        if shared_clock_offset:
            offsets = [float(np.mean(offsets))] * len(recordings)
    users = _prepare(recordings, offsets, params)
    # first pass: jumps judged with the initial body_T_eye, whose error makes the alignment
    # the samples imply wobble with the head's rotation, so with looser thresholds
    first = _solve_at(users, offsets, params, drift, loose=True)
    for u, user in enumerate(users):
        user.x = first.values.atPose3(_keys(u)[0]).matrix()
    if refine_offset and clock_offset_s is None:
        offsets = _refined_offsets(users, offsets, params, drift, shared_clock_offset)
    return _results(users, offsets, _solve_at(users, offsets, params, drift, start=first))
