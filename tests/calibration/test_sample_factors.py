"""The calibration graph's sample factors, evaluated on numpy stacks, against what gtsam makes
of one robust CustomFactor per sample (``SampleFactors.as_custom_factors``, on
``sample_error``): the same error, the same linear system, the same step, the same marginal
covariance."""

import gtsam
import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.calibration.graph_model import _solve, keys
from coloc_fg.calibration.sample_factors import CalibrationGraph, SampleFactors, adjoint
from coloc_fg.factors import RobustLoss, robust_loss, robust_noise


def test_the_adjoint_is_gtsams():
    rng = np.random.default_rng(0)
    poses = geo.exp(rng.normal(0, 1.0, (5, 6)))
    want = np.array([gtsam.Pose3(p).AdjointMap() for p in poses])
    np.testing.assert_allclose(adjoint(poses), want, rtol=0, atol=1e-14)


@pytest.mark.parametrize("loss", list(RobustLoss))
def test_the_loss_is_gtsams(loss):
    est = robust_noise(loss, np.ones(6)).robust()
    norms = np.array([0.0, 0.3, 1.0, 1.345, 2.0, 30.0])
    np.testing.assert_allclose(robust_loss(loss, norms), [est.loss(n) for n in norms],
                               rtol=1e-15, atol=0)


def _problem(loss, seed=1, keyframes=4, per=5):
    """Random keyframes, ``body_T_eye`` and samples, some of them far off (outliers, in the
    loss's outer range), as the new factors and as gtsam's CustomFactors."""
    rng = np.random.default_rng(seed)
    kx, ka = keys(0)
    x = geo.exp(rng.normal(0, [0.3, 0.3, 0.3, 0.1, 0.1, 0.1]))
    a = geo.exp(rng.normal(0, [0.1, 0.1, 1.0, 1.0, 1.0, 0.1], (keyframes, 6)))
    b = geo.exp(rng.normal(0, 1.0, (keyframes * per, 6)))
    noise = rng.normal(0, 0.001, (keyframes * per, 6))
    noise[::7] *= 40.0  # outliers
    w = np.repeat(a, per, axis=0) @ b @ geo.exp(noise) @ geo.inverse(x)
    covs = [np.diag(rng.uniform(1e-5, 4e-5, 6)) for _ in range(keyframes)]
    sqrt_info = np.array([gtsam.noiseModel.Gaussian.Covariance(c).R() for c in covs])
    bounds = np.arange(0, keyframes * per + 1, per)
    mine = CalibrationGraph(gtsam.NonlinearFactorGraph(), [SampleFactors(
        kx, np.array([ka(i) for i in range(keyframes)]), bounds, w, b, sqrt_info, loss)])
    theirs = mine.samples[0].as_custom_factors()
    values = gtsam.Values()
    values.insert(kx, gtsam.Pose3(x @ geo.exp(rng.normal(0, 0.0003, 6))))
    for i in range(keyframes):
        values.insert(ka(i), gtsam.Pose3(a[i] @ geo.exp(rng.normal(0, 0.0003, 6))))
    # a prior on the first keyframe, so that the system is well posed
    prior = gtsam.PriorFactorPose3(ka(0), gtsam.Pose3(a[0]),
                                   gtsam.noiseModel.Isotropic.Sigma(6, 0.01))
    mine.others.add(prior)
    theirs.add(prior)
    return mine, theirs, values, (kx, ka)


@pytest.mark.parametrize("loss", list(RobustLoss))
def test_error_system_step_and_marginals_are_gtsams(loss):
    mine, theirs, values, (kx, ka) = _problem(loss)
    assert mine.error(values) == pytest.approx(theirs.error(values), rel=1e-12)
    # some samples are in the loss's outer range, or the test would not tell the losses apart
    white = np.concatenate([np.linalg.norm(
        np.einsum("nij,nj->ni", s._per_sample(s.sqrt_info), s.errors(values)[0]), axis=1)
        for s in mine.samples])
    assert (white > 1.345).sum() >= 2 and (white < 1.0).sum() >= 2
    lin_mine, lin_theirs = mine.linearize(values), theirs.linearize(values)
    h_mine, g_mine = lin_mine.hessian()
    h_theirs, g_theirs = lin_theirs.hessian()
    scale = np.abs(h_theirs).max()
    np.testing.assert_allclose(h_mine, h_theirs, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(g_mine, g_theirs, rtol=0, atol=1e-12 * np.abs(g_theirs).max())
    step_mine, step_theirs = lin_mine.optimize(), lin_theirs.optimize()
    for key in [kx] + [ka(i) for i in range(4)]:
        np.testing.assert_allclose(step_mine.at(key), step_theirs.at(key), rtol=0, atol=1e-12)
    cov_mine = gtsam.Marginals(lin_mine, values).marginalCovariance(kx)
    cov_theirs = gtsam.Marginals(theirs, values).marginalCovariance(kx)
    np.testing.assert_allclose(cov_mine, cov_theirs, rtol=1e-9, atol=0)


def test_the_keyframes_poses_come_out_of_gtsam_as_they_went_in():
    """``keyframe_poses`` copies every keyframe's pose out in one call, bit for bit what
    ``atPose3`` gives one by one, among other users' poses and values of other types; a
    keyframe the values lack is a KeyError that names it."""
    mine, _, values, (kx, ka) = _problem(RobustLoss.HUBER)
    samples = mine.samples[0]
    values.insert(keys(1)[1](0), gtsam.Pose3())  # another user's keyframe
    values.insert(gtsam.symbol("c", 0), 0.25)  # not a pose
    want = np.array([values.atPose3(int(k)).matrix() for k in samples.keys_a])
    assert np.array_equal(samples.keyframe_poses(values), want)
    values.erase(ka(2))
    with pytest.raises(KeyError, match=f"no pose for 1 keyframe.*{ka(2)}"):
        samples.keyframe_poses(values)
    with pytest.raises(KeyError, match=f"no pose for 4 keyframe.*{ka(0)}"):
        samples.keyframe_poses(gtsam.Values())


@pytest.mark.parametrize("loss", list(RobustLoss))
def test_the_solve_ends_where_gauss_newton_on_the_graph_does(loss):
    """``_solve`` (which works each estimate's sample errors out once, for its error and its
    linearisation) ends on the estimate and error of Gauss-Newton steps taken with the
    graph's own ``error`` and ``linearize``, bit for bit."""
    mine, _, values, (kx, ka) = _problem(loss)
    point, err = _solve(mine, values, 5, 1e-12)
    v, prev = values, mine.error(values)
    for _ in range(5):
        v = v.retract(mine.linearize(v).optimize())
        e = mine.error(v)
        if abs(prev - e) <= 1e-12 * max(prev, 1.0):
            break
        prev = e
    assert err == e and point.error() == e
    for key in [kx] + [ka(i) for i in range(4)]:
        assert np.array_equal(point.values.atPose3(key).matrix(), v.atPose3(key).matrix())
    assert not np.array_equal(v.atPose3(kx).matrix(), values.atPose3(kx).matrix())
