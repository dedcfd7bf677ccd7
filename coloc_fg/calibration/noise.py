"""The calibration graph's noise learnt from the recording itself: variance components by
restricted maximum likelihood (REML).

The graph weighs each factor by a covariance made of a few constants (:class:`BatchParams`):
the reference's position and rotation noise on the body, the headset's white rotation noise
(its position noise adds to the reference's at the eye and cannot be told apart from it: the
two are scaled together), and the SLAM drift between keyframes (the four sigmas of the drift
model scaled together). On simulated data they are known; a robot arm and a Quest Pro have
their own. Each factor type's constant is multiplied by ``exp(theta_k)``, and ``theta`` is
chosen to minimise the restricted (residual) likelihood of the solved graph,

    -2 log L_R = sum_f [r_f' S_f^-1 r_f + log det S_f] + log det (J' S^-1 J),

the first sum over every factor ``f`` at the solution, the last term the information of the
unknowns (from gtsam's elimination, its Bayes tree's determinant). It is the classical
variance-component estimate (Koch 1999; Foerstner 1979) written as a likelihood: unlike the
residuals' plain squares, it counts the degrees of freedom the unknowns take. The search is
Nelder-Mead over ``theta`` on every fourth sample with 0.1 s keyframes (longer ones hide
part of the drift inside a keyframe, where the model takes it as white noise: at four times
a Quest 2's drift 0.3 s keyframes found 40 % more position noise than there was), each
evaluation warm-started from the last solution.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..clock import ClockModel
from ..drift import DriftModel
from ..trajectory import Trajectory
from .graph_model import BatchParams, prepare_users, solve_users
from .pairing import pair_count
from .sample_factors import GraphPoint

#: what each component scales: BatchParams fields, and "drift" (the drift model's sigmas)
COMPONENTS: tuple[tuple[str, ...], ...] = (
    ("meas_pos_m", "headset_pos_m"), ("meas_rot_deg",), ("headset_rot_deg",), ("drift",))


@dataclass(frozen=True)
class NoiseFit:
    """The noise a recording's graph fits best, and how it was found."""

    params: BatchParams  #: the starting params with the fitted noise and drift
    scales: tuple[float, ...]  #: each of :data:`COMPONENTS` against the starting value
    evaluations: int  #: graph solves the search took
    restricted_nll: float  #: -2 log L_R at the fit (on the search's subset)

    def summary(self) -> dict[str, float]:
        """The fitted constants as plain numbers (for files and printing)."""
        return noise_summary(self.params)


def noise_summary(params: BatchParams) -> dict[str, float]:
    """The noise constants of ``params`` as plain numbers (what a calibration file holds)."""
    d = params.drift
    return {"meas_pos_m": params.meas_pos_m, "meas_rot_deg": params.meas_rot_deg,
            "headset_pos_m": params.headset_pos_m, "headset_rot_deg": params.headset_rot_deg,
            "drift_pos_per_sqrt_s_m": d.pos_rw_per_sqrt_s,
            "drift_pos_per_sqrt_m_m": d.pos_rw_per_sqrt_m,
            "drift_yaw_per_sqrt_s_deg": d.yaw_rw_per_sqrt_s_deg,
            "drift_yaw_per_sqrt_m_deg": d.yaw_rw_per_sqrt_m_deg}


def params_from_summary(summary: dict[str, float], params: BatchParams) -> BatchParams:
    """``params`` with the noise of a :meth:`NoiseFit.summary` (as a calibration file holds
    it); a name it does not know is an error naming it."""
    known = set(noise_summary(params))
    unknown = sorted(set(summary) - known)
    if unknown:
        raise ValueError(f"noise: unknown key(s) {', '.join(unknown)}; known: "
                         f"{', '.join(sorted(known))}")
    s = {**noise_summary(params), **summary}
    drift = dataclasses.replace(
        params.drift, pos_rw_per_sqrt_s=s["drift_pos_per_sqrt_s_m"],
        pos_rw_per_sqrt_m=s["drift_pos_per_sqrt_m_m"],
        yaw_rw_per_sqrt_s_deg=s["drift_yaw_per_sqrt_s_deg"],
        yaw_rw_per_sqrt_m_deg=s["drift_yaw_per_sqrt_m_deg"])
    return dataclasses.replace(params, meas_pos_m=s["meas_pos_m"],
                               meas_rot_deg=s["meas_rot_deg"],
                               headset_pos_m=s["headset_pos_m"],
                               headset_rot_deg=s["headset_rot_deg"], drift=drift)


def scaled_params(params: BatchParams, drift: DriftModel, scales: np.ndarray) -> BatchParams:
    """``params`` with each component of :data:`COMPONENTS` multiplied by ``scales``."""
    changes: dict[str, object] = {}
    for names, s in zip(COMPONENTS, scales, strict=True):
        for name in names:
            if name == "drift":
                changes["drift"] = dataclasses.replace(
                    drift, pos_rw_per_sqrt_s=drift.pos_rw_per_sqrt_s * s,
                    pos_rw_per_sqrt_m=drift.pos_rw_per_sqrt_m * s,
                    yaw_rw_per_sqrt_s_deg=drift.yaw_rw_per_sqrt_s_deg * s,
                    yaw_rw_per_sqrt_m_deg=drift.yaw_rw_per_sqrt_m_deg * s)
            else:
                changes[name] = getattr(params, name) * s
    return dataclasses.replace(params, **changes)


#: a factor's whitened square ``s`` counts as ``c log(1 + s / c)`` with this ``c``: nearly
#: ``s`` for a sample of the model (6 on average for 6 degrees of freedom; 3 % less), while a
#: marker swap 30 sigmas off (s = 900) counts 230, not 900, and does not make every sample
#: look noisier. (A cap instead lets a search that starts far below the truth shrink the
#: noise without end: every square at the cap, only the determinants left to decide.)
ROBUST_SCALE = 100.0


def _gaussian_terms(point: GraphPoint) -> float:
    """Sum over the graph's factors of ``r' S^-1 r + log det S`` with each factor's Gaussian
    covariance (the robust loss's model underneath: gtsam applies Huber to the whitened
    norm of the whole residual, so its error is linear for most 6-D samples and would bias
    the noise low), each square softened for outliers (:data:`ROBUST_SCALE`)."""
    total = 0.0
    graph, values = point.graph, point.values
    others = graph.others
    for i in range(others.size()):
        factor = others.at(i)
        model = factor.noiseModel()
        if hasattr(model, "noise"):  # gtsam.noiseModel.Robust
            model = model.noise()
        white = model.whiten(factor.unwhitenedError(values))
        total += ROBUST_SCALE * float(np.log1p(float(white @ white) / ROBUST_SCALE))
        total -= 2.0 * float(np.sum(np.log(np.abs(np.diag(model.R())))))
    for i, samples in enumerate(graph.samples):
        squares = point.whitened_squares(i)
        total += float(np.sum(ROBUST_SCALE * np.log1p(squares / ROBUST_SCALE)))
        total -= 2.0 * samples.log_det_sqrt_info()
    return total


def fit_noise(recordings: list[tuple[Trajectory, Trajectory]], clocks: list[ClockModel],
              body_T_eye: list[np.ndarray], params: BatchParams | None = None,
              drift: DriftModel | None = None, max_evaluations: int = 200,
              stride: int = 4, keyframe_s: float = 0.1, max_samples: int = 1500) -> NoiseFit:
    """REML noise of the graph of these recordings (one or more users), at their current
    clocks and ``body_T_eye`` (solved with the starting noise; both stay free in every
    solve), on every ``stride``-th sample, or fewer so that no user has more than
    ``max_samples`` (four constants need no more, and each search step solves the graph).
    Scales are searched within 1/30 to 30 of the starting values."""
    from scipy.optimize import minimize

    params = params or BatchParams()
    drift = drift or params.drift
    users = prepare_users(recordings, clocks, params, None)
    for user, x in zip(users, body_T_eye, strict=True):
        user.x = np.asarray(x, dtype=float)
    samples = max(pair_count(h, m, c) for (h, m), c in zip(recordings, clocks, strict=True))
    stride = max(stride, int(np.ceil(samples / max_samples)))
    base = [u.params for u in users]
    state: dict[str, object] = {}
    bound = np.log(30.0)

    def objective(theta: np.ndarray) -> float:
        theta = np.clip(theta, -bound, bound)
        scales = np.exp(theta)
        for user, p in zip(users, base, strict=True):
            user.params = scaled_params(p, drift, scales)
        d = users[0].params.drift
        sol = solve_users(users, clocks, params, d, stride=stride, iterations=4,
                          keyframe_s=keyframe_s, start=state.get("solution"))  # type: ignore
        state["solution"] = sol
        info = sol.point.linearize().eliminateMultifrontal().logDeterminant()
        return float(_gaussian_terms(sol.point) + 2.0 * info)

    start = np.zeros(len(COMPONENTS))
    simplex = np.vstack([start, start + 0.7 * np.eye(len(COMPONENTS))])
    res = minimize(objective, start, method="Nelder-Mead",
                   options={"initial_simplex": simplex, "xatol": 0.1, "fatol": 2.0,
                            "maxfev": max_evaluations})
    scales = np.exp(np.clip(res.x, -bound, bound))
    return NoiseFit(scaled_params(params, drift, scales), tuple(float(s) for s in scales),
                    int(res.nfev), float(res.fun))
