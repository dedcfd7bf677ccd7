"""Building blocks shared by the factor-graph estimators (the online fixed-lag backend and the
batch calibration graph). gtsam is imported inside the functions: importing this module stays
light, and gtsam types never leave the estimators."""

from __future__ import annotations

import enum

import numpy as np


class RobustLoss(enum.StrEnum):
    """The M-estimator that keeps marker swaps from pulling an estimate."""

    HUBER = "huber"  #: quadratic within 1.345 sigma, linear beyond
    CAUCHY = "cauchy"  #: redescending: far outliers lose nearly all weight


#: the losses' scales (in sigmas of the whitened error's norm)
_SCALE = {RobustLoss.HUBER: 1.345, RobustLoss.CAUCHY: 1.0}


def robust_weights(loss: RobustLoss, whitened_norm: np.ndarray) -> np.ndarray:
    """The weights gtsam's M-estimator for ``loss`` gives errors of these whitened norms
    (what its robust noise model scales an error and its Jacobian by the square root of):
    for factors that whiten and weigh several errors themselves."""
    k = _SCALE[RobustLoss(loss)]
    n = np.asarray(whitened_norm, dtype=float)
    if loss == RobustLoss.HUBER:
        return np.where(n <= k, 1.0, k / np.maximum(n, k))
    return 1.0 / (1.0 + (n / k) ** 2)


def robust_loss(loss: RobustLoss, whitened_norm: np.ndarray) -> np.ndarray:
    """What gtsam's M-estimator for ``loss`` counts errors of these whitened norms as (a
    factor's share of the graph's error; a Gaussian's is half the square)."""
    k = _SCALE[RobustLoss(loss)]
    n = np.abs(np.asarray(whitened_norm, dtype=float))
    if loss == RobustLoss.HUBER:
        return np.where(n <= k, 0.5 * n * n, k * (n - 0.5 * k))
    return k * k * np.log1p(n * n / (k * k)) * 0.5


def robust_noise(loss: RobustLoss, covariance_or_sigmas: np.ndarray):
    """A gtsam robust noise model: ``loss`` on a Gaussian of the given covariance (a matrix)
    or sigmas (a vector)."""
    import gtsam

    k = _SCALE[RobustLoss(loss)]
    est = (gtsam.noiseModel.mEstimator.Huber.Create(k) if loss == RobustLoss.HUBER
           else gtsam.noiseModel.mEstimator.Cauchy.Create(k))
    m = np.asarray(covariance_or_sigmas, dtype=float)
    base = (gtsam.noiseModel.Gaussian.Covariance(m) if m.ndim == 2
            else gtsam.noiseModel.Diagonal.Sigmas(m))
    return gtsam.noiseModel.Robust.Create(est, base)
