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
warm-started), and solve there. Jumps are first judged with the initial ``body_T_eye``
(loosely), then again with the solved one.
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
    # coarse ones or better (seeds 0-5 of 60 s calibration recordings: 0.36 mm at 0.05 s,
    # 0.38 mm at 0.3 s). A keyframe holds at least five samples (longer recordings use a
    # subset of their samples, then keyframes grow)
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
    max_samples: int = 8000  #: longer recordings use an even subset of their samples
    jump_m: float = 0.02  #: eye moved by consecutive keyframes' alignments: a break [m]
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
    error: float  #: the graph's total error at the solution
    segments: int  #: chain segments (1 + relocalisations found)


def _keys():
    import gtsam

    return gtsam.symbol("x", 0), (lambda k: gtsam.symbol("a", k))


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
           init: dict[int, np.ndarray] | None = None):
    """The graph of the paired samples; ``init`` optionally starts keyframes (by index)
    from a previous solution instead of their samples' medians."""
    import gtsam

    kx, ka = _keys()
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
    import gtsam

    params = params or BatchParams()
    drift = drift or DriftModel()
    offset = clock_offset_s if clock_offset_s is not None else \
        estimate_clock_offset(track_T_eye, world_T_body, max_span_s=180.0)
    stamps, a, b = pair_poses(track_T_eye, world_T_body, offset)
    sub = slice(None, None, max(1, len(a) // 3000))  # the initial guess needs no more
    x0, _ = calibrate_pairs(a[sub], b[sub], "paper")
    state = {"x": x0}

    n_pairs = len(stamps)
    base_stride = max(1, int(np.ceil(n_pairs / params.max_samples)))
    # keep about five samples per keyframe, so that a keyframe's median ignores a swap
    rate = (n_pairs - 1) / max(stamps[-1] - stamps[0], 1e-9)
    keyframe_s = max(params.keyframe_s, 5.0 * base_stride / rate)
    params = dataclasses.replace(params, keyframe_s=keyframe_s)

    def solve_at(d: float, stride: int = 1, start=None, iterations: int | None = None):
        """Solve with the samples paired at clock offset ``d``, starting from the solution
        ``start`` (a previous return value) if given."""
        st, aa, bb = pair_poses(track_T_eye, world_T_body, d)
        step = stride * base_stride
        st, aa, bb = st[::step], aa[::step], bb[::step]
        init = None
        if start is not None:
            init = {int(k): start[2].atPose3(ka(i)).matrix() for i, k in enumerate(start[3])}
        graph, values, used, breaks = _build(aa, bb, st, params, drift, state["x"], init)
        values, err = _solve(graph, values, iterations or params.max_iterations,
                             params.tolerance)
        return err / len(aa), graph, values, used, (st, aa, bb), breaks

    kx, ka = _keys()
    # first pass: jumps judged with the initial body_T_eye, whose error makes the alignment
    # the samples imply wobble with the head's rotation, so with looser thresholds
    tight = params
    params = dataclasses.replace(params, jump_m=params.jump_m * params.first_pass_jump_scale,
                                 jump_deg=params.jump_deg * params.first_pass_jump_scale)
    first = solve_at(offset)
    state["x"] = first[2].atPose3(kx).matrix()
    params = tight
    best = solve_at(offset, start=first)
    if refine_offset and clock_offset_s is None:
        # the offset's parabola through three offsets, from every fourth sample, two
        # Gauss-Newton steps from the solution at the best offset (its minimum, not its
        # value, matters, and offsets a millisecond apart barely move the solution), then
        # one full solve there
        h = params.offset_step_s
        ds = offset + h * np.array([-1.0, 0.0, 1.0])
        errs = [solve_at(d, stride=4, start=best, iterations=2)[0] for d in ds]
        c2, c1, _ = np.polyfit(ds - offset, errs, 2)
        if c2 > 0:
            step = float(np.clip(-c1 / (2 * c2), -2 * h, 2 * h))
            candidate = solve_at(offset + step, start=best)
            if candidate[0] <= best[0]:
                offset, best = offset + step, candidate
    _, graph, values, used, (st, aa, bb), breaks = best
    x = values.atPose3(kx).matrix()
    zs = np.array([values.atPose3(ka(i)).matrix() for i in range(len(used))])
    cov = gtsam.Marginals(graph, values).marginalCovariance(kx)
    kidx = np.floor((st - st[0]) / params.keyframe_s).astype(int)
    remap = {k: i for i, k in enumerate(used)}
    z_per = zs[[remap[k] for k in kidx]]
    resid = np.linalg.norm((aa @ x)[:, :3, 3] - (z_per @ bb)[:, :3, 3], axis=1)
    return BatchResult(x, float(offset),
                       Trajectory(st[0] + used * params.keyframe_s, zs, "world", "track"),
                       cov, float(np.sqrt(np.mean(resid**2))), len(aa), float(graph.error(values)),
                       1 + int(breaks))
