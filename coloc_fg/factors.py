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


def robust_noise(loss: RobustLoss, covariance_or_sigmas: np.ndarray):
    """A gtsam robust noise model: ``loss`` on a Gaussian of the given covariance (a matrix)
    or sigmas (a vector)."""
    import gtsam

    est = (gtsam.noiseModel.mEstimator.Huber.Create(1.345) if loss == RobustLoss.HUBER
           else gtsam.noiseModel.mEstimator.Cauchy.Create(1.0))
    m = np.asarray(covariance_or_sigmas, dtype=float)
    base = (gtsam.noiseModel.Gaussian.Covariance(m) if m.ndim == 2
            else gtsam.noiseModel.Diagonal.Sigmas(m))
    return gtsam.noiseModel.Robust.Create(est, base)
