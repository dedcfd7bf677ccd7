"""``gtsam_batch``: the whole recording at once: ``body_T_eye``, the clock offset and the
drifting alignment, with marginal covariances of the calibration.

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
from dataclasses import dataclass

import numpy as np

from .. import geometry as geo
from ..calibration import calibrate_pairs, estimate_clock_offset, pair_poses
from ..trajectory import Trajectory
from . import DriftModel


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
    robust: str = "huber"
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


def _run_medians(values: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Median of each run ``values[bounds[i]:bounds[i + 1]]`` (all runs at once)."""
    counts = np.diff(bounds)
    offsets = np.arange(counts.max())
    index = bounds[:-1, None] + offsets
    table = np.where(offsets < counts[:, None], values[np.minimum(index, len(values) - 1)],
                     np.nan)
    return np.nanmedian(table, axis=1)


def _build(a, b, stamps, params: BatchParams, drift: DriftModel, x0,
           init: dict[int, np.ndarray] | None = None, user: int = 0):
    """The graph of one user's paired samples; ``init`` optionally starts keyframes (by
    index) from a previous solution instead of their samples' medians."""
    import gtsam

    kx, ka = _keys(user)
    t0 = stamps[0]
    kidx = np.floor((stamps - t0) / params.keyframe_s).astype(int)
    used = np.unique(kidx)
    graph = gtsam.NonlinearFactorGraph()
    values = gtsam.Values()
    values.insert(kx, gtsam.Pose3(x0))
    est = (gtsam.noiseModel.mEstimator.Huber.Create(1.345) if params.robust == "huber"
           else gtsam.noiseModel.mEstimator.Cauchy.Create(1.0))
    sample_cov = _sample_covariance(params, x0)

    def factor(w: np.ndarray, bj: np.ndarray, key_a: int, noise):
        w_p, b_p = gtsam.Pose3(w), gtsam.Pose3(bj)

        def error(this, vals, jac):
            a_p = vals.atPose3(key_a)
            x_p = vals.atPose3(kx)
            ab = a_p.compose(b_p)
            t = ab.inverse().compose(w_p).compose(x_p)
            if jac is not None:
                jac[0] = -(b_p.compose(t)).inverse().AdjointMap()
                jac[1] = np.eye(6)
            return gtsam.Pose3.Logmap(t)

        return gtsam.CustomFactor(noise, [key_a, kx], error)

    lvl = np.radians(params.level_sigma_deg)
    # per keyframe (stamps are sorted, so each is one run of samples): the alignment its
    # samples imply with the initial offset, by medians (marker swaps do not count), to find
    # jumps and to start from; and where the eye was, for the drift's covariance. The yaw
    # comes first, then every sample's translation with that one yaw: a sample's yaw noise
    # swings its own translation by the lever of the eye's distance from the tracking origin
    # (metres), so translations and yaws taken from different samples would not agree
    first = np.searchsorted(kidx, used)
    bounds = np.r_[first, len(kidx)]
    eye_world = (a @ x0)[:, :3, 3]
    eye_track = b[:, :3, 3]
    yaw_all = np.unwrap(geo.yaw_of(a @ x0 @ geo.inverse(b)))
    med_yaw = _run_medians(yaw_all, bounds)
    per_sample_yaw = np.repeat(med_yaw, np.diff(bounds))
    trans = eye_world - np.einsum("nij,nj->ni", geo.rot_z(per_sample_yaw), eye_track)
    med_xyz = np.column_stack([_run_medians(trans[:, i], bounds) for i in range(3)])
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
    within = np.array([drift.variances(dt, ds)[:3] / 4.0 for dt, ds in
                       zip(span, path[bounds[1:] - 1] - path[first], strict=True)])
    for i in range(len(used)):
        cov = sample_cov + np.diag(np.r_[np.zeros(3), within[i]])
        noise = gtsam.noiseModel.Robust.Create(est, gtsam.noiseModel.Gaussian.Covariance(cov))
        for j in range(bounds[i], bounds[i + 1]):
            graph.add(factor(a[j], b[j], ka(i), noise))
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
    init = init or {}
    level_prior = gtsam.noiseModel.Diagonal.Sigmas(np.array([lvl, lvl, 10.0, 10.0, 10.0, 10.0]))
    tilt = np.radians(params.tilt_step_deg)
    for i, k in enumerate(used):
        values.insert(ka(i), gtsam.Pose3(init.get(int(k), means[i])))
        if i == 0 or jumps[i]:
            graph.add(gtsam.PriorFactorPose3(ka(i), gtsam.Pose3(means[i]), level_prior))
            continue
        dt = (k - used[i - 1]) * params.keyframe_s
        ds = float(walked[i] - walked[i - 1])
        cov = drift.covariance_tangent(dt, ds, cams[i], tilt)
        graph.add(gtsam.BetweenFactorPose3(ka(i - 1), ka(i), gtsam.Pose3(),
                                           gtsam.noiseModel.Gaussian.Covariance(cov)))
    return graph, values, used, int(jumps.sum())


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


def calibrate_users(recordings: list[tuple[Trajectory, Trajectory]],
                    clock_offset_s: float | None = None, shared_clock_offset: bool = False,
                    params: BatchParams | None = None, drift: DriftModel | None = None,
                    refine_offset: bool = True) -> list[BatchResult]:
    """:func:`calibrate_graph` for N users ``(track_T_eye, world_T_body)`` in one graph.

    With ``shared_clock_offset`` the users' headsets share one clock against the mocap's
    (synchronised to one host, or simulated with one mocap model): one offset is estimated
    from all of them, which pins it down better than any one user's recording can. Otherwise
    every user has its own, and the joint solve gives what separate ones would.
    """
    import gtsam

    if not recordings:
        raise ValueError("calibrate_users needs at least one recording")
    params = params or BatchParams()
    drift = drift or DriftModel()
    if clock_offset_s is not None:
        offsets = [clock_offset_s] * len(recordings)
    else:
        offsets = [estimate_clock_offset(h, m, max_span_s=180.0) for h, m in recordings]
        if shared_clock_offset:
            offsets = [float(np.mean(offsets))] * len(recordings)
    users = []
    for (headset, mocap), offset in zip(recordings, offsets, strict=True):
        stamps, a, b = pair_poses(headset, mocap, offset)
        sub = slice(None, None, max(1, len(a) // 3000))  # the initial guess needs no more
        x0, _ = calibrate_pairs(a[sub], b[sub], "paper")
        stride = max(1, int(np.ceil(len(stamps) / params.max_samples)))
        # keep about five samples per keyframe, so that a keyframe's median ignores a swap
        rate = (len(stamps) - 1) / max(stamps[-1] - stamps[0], 1e-9)
        users.append(_User(headset, mocap, x0, stride, dataclasses.replace(
            params, keyframe_s=max(params.keyframe_s, 5.0 * stride / rate))))

    def solve_at(offsets: list[float], stride: int = 1, start: _Solution | None = None,
                 iterations: int | None = None, loose: bool = False,
                 keyframe_s: float | None = None) -> _Solution:
        """Solve all users with their samples paired at ``offsets``, starting from the
        solution ``start`` if given; ``loose`` judges jumps with the looser thresholds;
        ``keyframe_s`` replaces the keyframe length (if longer)."""
        graph, values, parts, subgraphs, counts = (gtsam.NonlinearFactorGraph(),
                                                   gtsam.Values(), [], [], [])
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
        values, err = _solve(graph, values, iterations or params.max_iterations,
                             params.tolerance)
        # one user's share is the whole (no second pass over the factors)
        shares = [err / counts[0]] if len(users) == 1 else [
            g.error(values) / n for g, n in zip(subgraphs, counts, strict=True)]
        return _Solution(shares, graph, values, parts)

    # first pass: jumps judged with the initial body_T_eye, whose error makes the alignment
    # the samples imply wobble with the head's rotation, so with looser thresholds
    first = solve_at(offsets, loose=True)
    for u, user in enumerate(users):
        user.x = first.values.atPose3(_keys(u)[0]).matrix()
    if refine_offset and clock_offset_s is None:
        # the offset's parabola through three offsets, from every fourth sample, with longer
        # keyframes (``offset_keyframe_s``: a finer chain bends to absorb part of a timing
        # error, which flattens the error's minimum); a shared offset's parabola is that of
        # the users' sum. The minimum moves the offset by at most two steps
        h = params.offset_step_s
        probes = [solve_at([d + k * h for d in offsets], stride=4, iterations=4,
                           keyframe_s=params.offset_keyframe_s) for k in (-1.0, 0.0, 1.0)]
        errs = np.array([pr.per_user_error for pr in probes])  # (3, users)
        if shared_clock_offset:
            errs = errs.sum(axis=1, keepdims=True).repeat(len(users), axis=1)
        for u in range(len(users)):
            c2, c1, _ = np.polyfit([-h, 0.0, h], errs[:, u], 2)
            if c2 > 0:
                offsets[u] += float(np.clip(-c1 / (2 * c2), -2 * h, 2 * h))
    best = solve_at(offsets, start=first)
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
