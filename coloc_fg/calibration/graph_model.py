"""The model of the whole-recording calibration graph (:mod:`coloc_fg.calibration.graph`):
its parameters, its factors, and the graph of N users solved at given clocks."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..clock import ClockModel
from ..drift import DriftModel
from ..factors import RobustLoss
from ..trajectory import Trajectory
from .hand_eye import calibrate_pairs
from .keyframes import Keyframes, keyframes
from .pairing import pair_poses
from .sample_factors import CalibrationGraph, GraphPoint, SampleFactors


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
    offset_rounds: int = 3  #: rounds of that search at most (one more while it moves far)
    #: where three offsets' parabola has no minimum (a start far from it), the search
    #: scans offsets at doubling distances up to this far [s] (:mod:`.clock_search`)
    offset_reach_s: float = 0.1
    #: the clock's drift (ppm) is estimated too on recordings at least this long [s]: over a
    #: shorter one a quartz's 20 ppm moves the offset by less than the search resolves
    drift_min_span_s: float = 90.0
    drift_keyframe_s: float = 1.0  #: keyframe length while the drift is searched [s]
    offset_keyframe_s: float = 0.3  #: keyframe length while the offset is searched [s]
    max_samples: int = 8000  #: longer recordings use an even subset of their samples
    jump_m: float = 0.02  #: the eye moved by the alignment within jump_window_s: a break [m]
    jump_deg: float = 0.5  #: ... or [deg]
    jump_window_s: float = 0.3  #: ... over this long
    first_pass_jump_scale: float = 2.5  #: looser while body_T_eye is still the initial guess
    #: the SLAM drift the graph assumes between keyframes (its own defaults, not the
    #: simulator's); a ``drift`` argument overrides it
    drift: DriftModel = field(default_factory=DriftModel)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in _COUNTS:
                if isinstance(value, bool) or not isinstance(value, int | np.integer) \
                        or value < 1:
                    raise ValueError(f"BatchParams.{f.name} must be a whole number >= 1, got "
                                     f"{value!r}")
            elif f.name in _NON_NEGATIVE:
                _check_number(f.name, value, 0.0)
            elif f.name not in ("robust", "drift"):
                _check_number(f.name, value, None)
        if not isinstance(self.robust, RobustLoss):
            raise ValueError(f"BatchParams.robust must be a RobustLoss, got {self.robust!r}")
        if not isinstance(self.drift, DriftModel):
            raise ValueError(f"BatchParams.drift must be a DriftModel, got {self.drift!r}")


_COUNTS = ("max_iterations", "offset_rounds", "max_samples")
_NON_NEGATIVE = ("drift_min_span_s",)


def _check_number(name: str, value: object, minimum: float | None) -> None:
    """A finite number above 0 (``minimum`` None) or at least ``minimum``."""
    ok = isinstance(value, int | float | np.integer | np.floating) \
        and not isinstance(value, bool) \
        and np.isfinite(value) and (value > 0 if minimum is None else value >= minimum)
    if not ok:
        bound = "> 0" if minimum is None else f">= {minimum:g}"
        raise ValueError(f"BatchParams.{name} must be a finite number {bound}, got {value!r}")


def keys(user: int = 0):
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


def _build(a, b, stamps, params: BatchParams, drift: DriftModel, x0,
           init: dict[int, np.ndarray] | None = None, user: int = 0, fixed: bool = False):
    """The graph of one user's paired samples; ``init`` optionally starts keyframes (by
    index) from a previous solution instead of their samples' medians; ``fixed`` holds
    ``body_T_eye`` at ``x0`` (a known calibration, only the clock and the alignment
    estimated)."""
    import gtsam

    kx, ka = keys(user)
    graph = gtsam.NonlinearFactorGraph()
    values = gtsam.Values()
    values.insert(kx, gtsam.Pose3(x0))
    if fixed:
        graph.add(gtsam.PriorFactorPose3(kx, gtsam.Pose3(x0),
                                         gtsam.noiseModel.Isotropic.Sigma(6, 1e-7)))
    kf = keyframes(a, b, stamps, params, drift, x0)
    # each keyframe's sample covariance: the samples' own and the drift within the keyframe
    within = np.zeros((len(kf.used), 6, 6))
    within[:, [3, 4, 5], [3, 4, 5]] = kf.within
    sqrt_info = np.array([gtsam.noiseModel.Gaussian.Covariance(cov).R()
                          for cov in _sample_covariance(params, x0) + within])
    samples = SampleFactors(kx, np.array([ka(i) for i in range(len(kf.used))], dtype=np.int64),
                            kf.bounds, np.asarray(a), np.asarray(b), sqrt_info, params.robust)
    init = init or {}
    for i, k in enumerate(kf.used):
        values.insert(ka(i), gtsam.Pose3(init.get(int(k), kf.means[i])))
    add_chain(graph, kf, params, drift, ka)
    return CalibrationGraph(graph, [samples]), values, kf.used, int(kf.jumps.sum())


def add_chain(graph, kf: Keyframes, params: BatchParams, drift: DriftModel, key) -> None:
    """The keyframes' alignments as a chain in ``graph`` (gtsam ``NonlinearFactorGraph``), in
    keyframe order: a level prior (roll and pitch within ``level_sigma_deg``) at the mean of
    a segment's first keyframe (the first, and after a jump), elsewhere a between factor of
    the drift from the keyframe before (``drift``, and ``tilt_step_deg`` of roll and pitch).
    ``key(i)``: keyframe ``i``'s gtsam key."""
    import gtsam

    lvl = np.radians(params.level_sigma_deg)
    level_prior = gtsam.noiseModel.Diagonal.Sigmas(np.array([lvl, lvl, 10.0, 10.0, 10.0, 10.0]))
    # the drift from keyframe i - 1 to i in row i (row 0's is not used)
    covs = drift.covariances_tangent(np.diff(kf.used, prepend=kf.used[0]) * params.keyframe_s,
                                     np.diff(kf.walked, prepend=kf.walked[0]), kf.cams,
                                     np.radians(params.tilt_step_deg))
    for i in range(len(kf.used)):
        if i == 0 or kf.jumps[i]:
            graph.add(gtsam.PriorFactorPose3(key(i), gtsam.Pose3(kf.means[i]), level_prior))
        else:
            graph.add(gtsam.BetweenFactorPose3(key(i - 1), key(i), gtsam.Pose3(),
                                               gtsam.noiseModel.Gaussian.Covariance(covs[i])))


def _solve(graph: CalibrationGraph, values, max_iterations: int, tolerance: float
           ) -> tuple[GraphPoint, float]:
    """Gauss-Newton from ``values``: the graph at the estimate it ends on, and its error."""
    point = graph.at(values)
    prev = point.error()
    err = prev
    for _ in range(max_iterations):
        point = graph.at(point.values.retract(point.linearize().optimize()))
        err = point.error()
        if abs(prev - err) <= tolerance * max(prev, 1.0):
            break
        prev = err
    return point, err


@dataclass
class User:
    """One user's recording and where its estimate stands."""

    track_T_eye: Trajectory
    world_T_body: Trajectory
    x: np.ndarray
    stride: int
    params: BatchParams
    fixed: bool  #: x is a known calibration, held
    span_s: float  #: how long the paired samples last [s]


@dataclass
class Solution:
    per_user_error: list[float]  #: each user's share of the graph's error, per sample
    point: GraphPoint  #: the graph at its solution
    users: list[tuple]  #: per user: (keyframe indices used, (stamps, a, b), breaks)

    @property
    def graph(self) -> CalibrationGraph:
        return self.point.graph

    @property
    def values(self):
        """The solution (gtsam ``Values``)."""
        return self.point.values


def prepare_users(recordings: list[tuple[Trajectory, Trajectory]], offsets: list[ClockModel],
             params: BatchParams, known: list[np.ndarray] | None) -> list[User]:
    """Each user's initial ``body_T_eye`` (the paper's method on a subset of the pairs, or
    the ``known`` one), the subset stride of a long recording, and its keyframe length."""
    users = []
    for u, ((headset, reference), offset) in enumerate(zip(recordings, offsets, strict=True)):
        stamps, a, b = pair_poses(headset, reference, offset)
        if known is not None:
            x0 = np.asarray(known[u], dtype=float)
        else:
            sub = slice(None, None, max(1, len(a) // 3000))  # the initial guess needs no more
            x0, _ = calibrate_pairs(a[sub], b[sub], "paper")
        stride = max(1, int(np.ceil(len(stamps) / params.max_samples)))
        # keep about five samples per keyframe, so that a keyframe's median ignores a swap
        rate = (len(stamps) - 1) / max(stamps[-1] - stamps[0], 1e-9)
        users.append(User(headset, reference, x0, stride, dataclasses.replace(
            params, keyframe_s=max(params.keyframe_s, 5.0 * stride / rate)),
            known is not None, float(stamps[-1] - stamps[0])))
    return users


def solve_users(users: list[User], offsets: list[ClockModel], params: BatchParams,
              drift: DriftModel, stride: int = 1, start: Solution | None = None,
              iterations: int | None = None, loose: bool = False,
              keyframe_s: float | None = None) -> Solution:
    """Solve all users with their samples paired at ``offsets``, starting from the solution
    ``start`` if given; ``loose`` judges jumps with the looser thresholds; ``keyframe_s``
    replaces the keyframe length (if longer)."""
    import gtsam

    values, parts, subgraphs, counts = gtsam.Values(), [], [], []
    for u, (user, d) in enumerate(zip(users, offsets, strict=True)):
        p = user.params
        if loose:
            p = dataclasses.replace(p, jump_m=p.jump_m * p.first_pass_jump_scale,
                                    jump_deg=p.jump_deg * p.first_pass_jump_scale)
        if keyframe_s is not None:
            p = dataclasses.replace(p, keyframe_s=max(p.keyframe_s, keyframe_s))
        st, aa, bb = pair_poses(user.track_T_eye, user.world_T_body, d,
                                step=stride * user.stride)
        init = None
        if start is not None:
            init = dict(zip((int(k) for k in start.users[u][0]),
                            start.graph.samples[u].keyframe_poses(start.values), strict=True))
        g, v, used, breaks = _build(aa, bb, st, p, drift, user.x, init, user=u,
                                    fixed=user.fixed)
        values.insert(v)
        parts.append((used, (st, aa, bb), breaks))
        subgraphs.append(g)
        counts.append(len(aa))
    graph = subgraphs[0] if len(subgraphs) == 1 else CalibrationGraph.joined(subgraphs)
    point, err = _solve(graph, values, iterations or params.max_iterations, params.tolerance)
    # one user's share is the whole; each of more users' is its subgraph's error at the
    # solution, from the samples' errors the solution's point holds (one per user, in order)
    shares = [err / counts[0]] if len(users) == 1 else [
        GraphPoint(g, point.values, (e,)).error() / n
        for g, e, n in zip(subgraphs, point.sample_errors, counts, strict=True)]
    return Solution(shares, point, parts)
