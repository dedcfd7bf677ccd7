"""Adaptive noise: the drift and measurement noise a backend's own measurements show.

The built-in backends weigh each level measurement (:class:`~.level.Measurement`) against a
drift model and a measurement sigma. Both are guesses (a Quest 2's, :mod:`coloc_fg.drift`);
:class:`NoiseEstimator` re-estimates them online from the measurements themselves, over the
last ``window_s``, by covariance matching on their differences (the variogram of a random walk
seen through white noise; Mehra 1972, "Approaches to adaptive filtering", IEEE TAC 17(5),
covariance matching; the same two components that an Allan-variance analysis separates,
IEEE Std 952). For two measurements ``j`` and ``k`` of the alignment, ``dt`` apart while the
eye walked ``ds``, the model says

    E[(yaw_k - yaw_j)^2]  = 2 r_yaw + s_yaw v_yaw(dt, ds)
    E[|e_jk|^2] / 2       = 2 r_pos + s_pos v_pos(dt, ds) + r_yaw |dc|^2 / 4
                            + s_yaw sum_i v_yaw,i |c_i - m|^2 / 2

with ``v_*`` the assumed drift model's variances, ``r_*`` the measurement variances and
``s_*`` how much more (or less) the drift varies than assumed. ``e_jk`` compares the two
alignments where they matter, at the eye (at ``m``, midway between the two eye positions
``c_j``, ``c_k`` in the track frame, ``|dc| = |c_k - c_j|`` horizontally): a yaw error of a
measurement turns its alignment about its own eye, and SLAM's yaw drift turns the map about
the eye of the moment (:meth:`coloc_fg.drift.DriftModel.lever`; the sum runs over the steps
between the two, ``v_yaw,i`` each step's variance, ``c_i`` the eye then).
Pairs are taken at lags from one measurement to half the window, so short lags fix the
measurement noise and long ones the drift. The fit is one non-negative least squares over both
channels (the position's ``|dc|`` terms see the yaw's components too, which matters when the
yaw drift is too small to show in the yaw alone), weighted by the predicted variance of each
squared difference and started from the medians of each lag (robust), in three reweighted
rounds that drop pairs beyond 25 times their prediction (a marker swap). One scale per channel
(position, yaw) keeps the assumed model's balance of time and distance, which a window in which
the user walks at one pace cannot separate.

A relocalisation or a new calibration moves every later measurement: :meth:`restart` forgets
the history (the current estimate stays until the next fit).

A marker measurement's corners (``corner_noise: learned``) have a pixel sigma of their own,
:class:`CornerSigmaEstimator`: the robust scale of their misses at the backend's estimate
before each image is fused, over the last ``window_s`` (the median of the misses' absolute
pixel coordinates over the standard normal's, 0.6745: a run-off corner weighs no more than
any other miss beyond the median). Those misses are what the corner factors weigh: the
detector's noise, the headset's jitter and the calibration's error, less what the session's
corrections mend, plus the estimate's own error, which for an alignment fused from
thousands of corners is small against a corner's.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from ..drift import DriftModel
from ..geometry import FloatArray

#: medians of chi-square with 1 and 2 degrees of freedom (per-axis mean of the latter: / 2)
_MEDIAN_CHI2_1 = 0.4549364
_MEDIAN_CHI2_2_HALF = math.log(2.0)
#: the estimates are held inside these bounds (sigma ratios, sigmas)
SCALE_RANGE = (1 / 8, 64.0)
MEAS_POS_RANGE_M = (1e-4, 0.5)
MEAS_YAW_RANGE_DEG = (0.005, 45.0)
MAX_PAIRS_PER_LAG = 2000
#: a corner's learned sigma is held inside these [px]
CORNER_SIGMA_RANGE_PX = (0.05, 20.0)
#: the median of a standard normal's absolute value
_MEDIAN_ABS_NORMAL = 0.6744897501960817


@dataclass(frozen=True)
class NoiseEstimate:
    """The noise a backend uses now."""

    drift: DriftModel
    meas_pos_m: float  #: sigma of one measurement's eye position [m]
    meas_yaw_deg: float  #: sigma of one measurement's yaw [deg]
    scale_pos: float = 1.0  #: position drift's sigma relative to the assumed model's
    scale_yaw: float = 1.0  #: yaw drift's sigma relative to the assumed model's


class _FloatRows:
    """Rows of ``width`` floats, appended one at a time and dropped from the front, held in
    one array: a fit reads them (:meth:`array`) without converting a list of a window's
    thousands of rows each time, which took nearly as long as the fit itself. Indexed and
    cut like the list it stands in for."""

    def __init__(self, width: int):
        self._a = np.empty((1024, width))
        self._lo = self._hi = 0

    def append(self, row: tuple[float, ...]) -> None:
        if self._hi == len(self._a):  # full: move the rows to the front, or grow
            n = self._hi - self._lo
            a = self._a if 2 * n <= len(self._a) else np.empty((2 * len(self._a),
                                                                 self._a.shape[1]))
            a[:n] = self._a[self._lo:self._hi]
            self._a, self._lo, self._hi = a, 0, n
        self._a[self._hi] = row
        self._hi += 1

    def __len__(self) -> int:
        return self._hi - self._lo

    def __getitem__(self, i: int) -> FloatArray:
        return self._a[self._lo + i if i >= 0 else self._hi + i]

    def __delitem__(self, index: slice) -> None:  # ``del rows[:cut]`` only
        self._lo += index.stop

    def clear(self) -> None:
        self._lo = self._hi = 0

    def array(self) -> FloatArray:
        """The rows (N, width), a view."""
        return self._a[self._lo:self._hi]


class _WindowedFit:
    """Rows that start with their time, kept over the last ``window_s``: a fit is due
    ``min_span_s`` after the first row, then every ``every_s``."""

    def __init__(self, window_s: float, every_s: float, min_span_s: float,
                 rows: list[tuple] | _FloatRows | None = None):
        self.window_s = window_s
        self.every_s = every_s
        self.min_span_s = min_span_s
        self.fits = 0
        self._rows = rows if rows is not None else []
        self._next: float | None = None

    def restart(self) -> None:
        """Forget the history: measurements from before a jump or a new calibration."""
        self._rows.clear()
        self._next = None

    def _due(self, t: float, row: tuple) -> bool:
        """Keep ``row`` (of time ``t``); is a fit due? If so, the rows older than the window
        are dropped and the next fit is due ``every_s`` on."""
        self._rows.append(row)
        if self._next is None:
            self._next = t + self.min_span_s
        if t < self._next:
            return False
        self._next = t + self.every_s
        cut = 0
        while self._rows[cut][0] < t - self.window_s:
            cut += 1
        del self._rows[:cut]
        return True


class NoiseEstimator(_WindowedFit):
    """Collects a backend's measurements; :meth:`add` returns a new :class:`NoiseEstimate`
    when it has re-fitted one (every ``every_s``, once ``min_span_s`` of history is there),
    else None. ``prior`` is the assumed noise (scales 1) and the start."""

    def __init__(self, prior: NoiseEstimate, window_s: float = 120.0, every_s: float = 5.0,
                 min_span_s: float = 20.0):
        super().__init__(window_s, every_s, min_span_s, _FloatRows(7))
        self.prior = prior
        self.current = prior
        self._walked = 0.0

    def add(self, t: float, xyz: FloatArray, yaw: float, distance_m: float,
            cam_xyz: FloatArray) -> NoiseEstimate | None:
        """One measurement (as :class:`~.level.Measurement` holds it)."""
        self._walked += distance_m
        if self._rows:
            yaw = self._rows[-1][4] + math.remainder(yaw - self._rows[-1][4], math.tau)
        if not self._due(t, (t, self._walked, float(xyz[0]), float(xyz[1]), yaw,
                             float(cam_xyz[0]), float(cam_xyz[1]))):
            return None
        if t - self._rows[0][0] < 0.5 * self.min_span_s or len(self._rows) < 50:
            return None
        self.current = fit_noise(self._rows.array(), self.prior)
        self.fits += 1
        return self.current


class CornerSigmaEstimator(_WindowedFit):
    """Collects the misses [px] of marker corners at a backend's estimate; :meth:`add`
    returns a new pixel sigma (per axis) when it has re-estimated one (every ``every_s``,
    once ``min_span_s`` of history is there, if the window holds ``min_corners`` corners),
    else None (module docstring)."""

    def __init__(self, start_px: float, window_s: float = 120.0, every_s: float = 5.0,
                 min_span_s: float = 10.0, min_corners: int = 200):
        super().__init__(window_s, every_s, min_span_s)
        self.sigma_px = start_px
        self.min_corners = min_corners

    def add(self, t: float, misses_px: FloatArray) -> float | None:
        """The misses (K, 2) [px] of one image's corners at the estimate, at time ``t``."""
        if not self._due(t, (t, np.abs(np.asarray(misses_px, float)).ravel())):
            return None
        values = np.concatenate([m for _, m in self._rows])
        if len(values) < 2 * self.min_corners:
            return None
        self.sigma_px = float(np.clip(np.median(values) / _MEDIAN_ABS_NORMAL,
                                      *CORNER_SIGMA_RANGE_PX))
        self.fits += 1
        return self.sigma_px


def _pairs(t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Index pairs (j, k) at lags 1, 2, 4, ... up to half the history, at most
    ``MAX_PAIRS_PER_LAG`` a lag; and the lag group of each pair."""
    n = len(t)
    js, ks, groups = [], [], []
    lag = 1
    while lag <= n // 2:
        stride = max(1, lag // 4, (n - lag) // MAX_PAIRS_PER_LAG)
        j = np.arange(0, n - lag, stride)
        js.append(j)
        ks.append(j + lag)
        groups.append(np.full(len(j), len(groups)))
        lag *= 2
    return np.concatenate(js), np.concatenate(ks), np.concatenate(groups)


def _levels(y: FloatArray, groups: FloatArray, median_factor: float) -> FloatArray:
    """Each pair's robust level: its lag group's median of ``y`` over ``median_factor`` (the
    median of the chi-square it follows, relative to its mean)."""
    level = np.empty(len(y))
    for g in np.unique(groups):
        sel = groups == g
        level[sel] = np.median(y[sel]) / median_factor
    return level


def _robust_start(level: FloatArray, design: FloatArray, groups: FloatArray) -> FloatArray:
    """Non-negative ``theta`` of ``E[y] = design @ theta`` from each lag group's robust
    ``level`` and mean design row."""
    rows, target = [], []
    for g in np.unique(groups):
        sel = groups == g
        rows.append(design[sel].mean(axis=0))
        target.append(level[sel][0])
    rows_a, target_a = np.array(rows), np.array(target)
    w = 1.0 / np.maximum(target_a, 1e-18)
    return _nnls(rows_a * w[:, None], target_a * w)


def _nnls(a: FloatArray, b: FloatArray) -> FloatArray:
    """scipy's NNLS on columns scaled to unit norm (they span orders of magnitude)."""
    norm = np.linalg.norm(a, axis=0)
    norm[norm == 0] = 1.0
    return nnls(a / norm, b)[0] / norm


def _reweighted(y: FloatArray, design: FloatArray, theta: FloatArray, level: FloatArray,
                rounds: int = 3) -> FloatArray:
    """Non-negative ``theta`` of ``E[y] = design @ theta``, each ``y`` weighted by its
    predicted variance (a squared Gaussian's: its prediction squared) and left out beyond 25
    times its prediction, in ``rounds`` rounds from ``theta``. A prediction is never taken
    below a tenth of the pair's robust ``level`` (nor, for leaving it out, below it): a poor
    start must not weigh or leave out the pairs that would mend it."""
    for _ in range(rounds):
        pred = design @ theta
        keep = y <= 25.0 * np.maximum(pred, level)
        w = 1.0 / np.maximum(pred[keep], 0.1 * level[keep] + 1e-30)
        theta = _nnls(design[keep] * w[:, None], y[keep] * w)
    return theta


def fit_noise(rows: FloatArray, prior: NoiseEstimate) -> NoiseEstimate:
    """The noise of a window of measurements, rows of (t, walked, x, y, unwrapped yaw, eye x,
    eye y) as :class:`NoiseEstimator` keeps them; see the module docstring."""
    t, walked, xy, yaw, cam = rows[:, 0], rows[:, 1], rows[:, 2:4], rows[:, 4], rows[:, 5:7]
    j, k, groups = _pairs(t)
    dt, ds = t[k] - t[j], walked[k] - walked[j]
    d = prior.drift
    v_yaw, v_pos = d.yaw_variance(dt, ds), d.position_variance(dt, ds)
    # unknowns (r_yaw, s_yaw, r_pos, s_pos); yaw rows, then position rows
    n = len(j)
    zeros = np.zeros(n)
    yaw_y, yaw_a = (yaw[k] - yaw[j]) ** 2, np.c_[np.full(n, 2.0), v_yaw, zeros, zeros]
    yaw_level = _levels(yaw_y, groups, _MEDIAN_CHI2_1)
    start_yaw = _robust_start(yaw_level, yaw_a[:, :2], groups)
    mid = 0.5 * (cam[j] + cam[k])
    dc2 = np.sum((cam[k] - cam[j]) ** 2, axis=1)
    # the yaw drift between the two, each step's about the eye of its moment: per axis,
    # sum_i v_i |c_i - mid|^2 / 2, from running sums of v_i, v_i c_i and v_i |c_i|^2
    step = np.r_[0.0, d.yaw_variance(np.diff(t), np.diff(walked))]
    sums = np.cumsum(np.c_[step, step[:, None] * cam, step * np.sum(cam**2, axis=1)], axis=0)
    between = sums[k] - sums[j]
    turned = np.maximum(0.5 * (between[:, 3] - 2.0 * np.sum(mid * between[:, 1:3], axis=1)
                               + np.sum(mid**2, axis=1) * between[:, 0]), 0.0)

    def eye(i: FloatArray) -> FloatArray:
        c, s = np.cos(yaw[i]), np.sin(yaw[i])
        return np.c_[c * mid[:, 0] - s * mid[:, 1], s * mid[:, 0] + c * mid[:, 1]] + xy[i]

    pos_y = 0.5 * np.sum((eye(j) - eye(k)) ** 2, axis=1)
    pos_a = np.c_[dc2 / 4.0, turned, np.full(n, 2.0), v_pos]
    pos_level = _levels(pos_y, groups, _MEDIAN_CHI2_2_HALF)
    known = pos_a[:, :2] @ start_yaw
    start_pos = _robust_start(np.maximum(pos_level - known, 0.0), pos_a[:, 2:], groups)
    r_yaw, s_yaw, r_pos, s_pos = _reweighted(
        np.r_[yaw_y, pos_y], np.r_[yaw_a, pos_a], np.r_[start_yaw, start_pos],
        np.r_[yaw_level, pos_level])
    scale_pos = float(np.clip(math.sqrt(s_pos), *SCALE_RANGE))
    scale_yaw = float(np.clip(math.sqrt(s_yaw), *SCALE_RANGE))
    drift = dataclasses.replace(
        d, pos_rw_per_sqrt_s=d.pos_rw_per_sqrt_s * scale_pos,
        pos_rw_per_sqrt_m=d.pos_rw_per_sqrt_m * scale_pos,
        yaw_rw_per_sqrt_s_deg=d.yaw_rw_per_sqrt_s_deg * scale_yaw,
        yaw_rw_per_sqrt_m_deg=d.yaw_rw_per_sqrt_m_deg * scale_yaw)
    return NoiseEstimate(drift, float(np.clip(math.sqrt(r_pos), *MEAS_POS_RANGE_M)),
                         float(np.clip(math.degrees(math.sqrt(r_yaw)), *MEAS_YAW_RANGE_DEG)),
                         scale_pos, scale_yaw)
