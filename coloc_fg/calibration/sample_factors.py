"""The calibration graph's sample factors, all of one user's at once.

Each paired sample ``j`` has the error ``Log((A_k B_j)^-1 W_j X)`` on its alignment keyframe
``A_k`` and ``X = body_T_eye`` (:func:`sample_error`: one of them, on gtsam poses), whitened by
its keyframe's covariance and weighed by the robust loss as gtsam's robust noise model weighs
it: the loss of the whitened error's norm, and in the linearisation the error and its Jacobians
scaled by the square root of the loss's weight there. Its Jacobians are ``-Ad((B_j T)^-1)`` for
``A`` and the identity for ``X``.

They are evaluated on numpy stacks of every sample, and linearised into one gtsam
``JacobianFactor`` per keyframe (its samples' rows stacked): the same Gauss-Newton system as
one Python ``CustomFactor`` per sample, without a call into Python for every sample at every
linearisation (the notes in shared/ measured those factors as the cost of such graphs).
:class:`CalibrationGraph` puts them together with the graph's gtsam factors (the chain and
the priors) behind the two calls a solver makes: ``error`` and ``linearize``. A solver that
asks both at each estimate takes :meth:`CalibrationGraph.at` (a :class:`GraphPoint`), where
the two share the samples' errors, worked out once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import geometry as geo
from ..factors import RobustLoss, robust_loss, robust_noise, robust_weights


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


def adjoint(poses: np.ndarray) -> np.ndarray:
    """The adjoint maps (..., 6, 6) of poses (..., 4, 4) in gtsam's tangent order
    (rotation first): ``[[R, 0], [[p] R, R]]``."""
    rot, p = poses[..., :3, :3], poses[..., :3, 3]
    out = np.zeros((*poses.shape[:-2], 6, 6))
    out[..., :3, :3] = rot
    out[..., 3:, 3:] = rot
    out[..., 3:, :3] = geo.skew(p) @ rot
    return out


@dataclass(frozen=True)
class SampleFactors:
    """One user's samples: keyframe ``i`` holds samples ``bounds[i]:bounds[i + 1]``, whose
    errors are whitened by ``sqrt_info[i]`` (upper triangular, ``R' R`` the inverse of the
    keyframe's covariance, as gtsam's Gaussian model whitens)."""

    key_x: int  #: gtsam key of body_T_eye
    keys_a: np.ndarray  #: (K,) gtsam keys of the keyframes
    bounds: np.ndarray  #: (K + 1,)
    world_T_body: np.ndarray  #: (N, 4, 4) W_j
    track_T_eye: np.ndarray  #: (N, 4, 4) B_j
    sqrt_info: np.ndarray  #: (K, 6, 6)
    robust: RobustLoss

    @property
    def counts(self) -> np.ndarray:
        return np.diff(self.bounds)

    def _per_sample(self, per_keyframe: np.ndarray) -> np.ndarray:
        return np.repeat(per_keyframe, self.counts, axis=0)

    def keyframe_poses(self, values) -> np.ndarray:
        """The keyframes' poses ``A_k`` (K, 4, 4) at ``values`` (gtsam ``Values``), copied
        out of gtsam in one call (``extractPose3``, row-major rotations), not one per
        keyframe."""
        import gtsam

        poses = gtsam.utilities.allPose3s(values)
        # gtsam's keys are unsigned, its poses in their order, as extractPose3's rows
        keys = np.asarray(poses.keys()).astype(np.uint64)
        want = np.asarray(self.keys_a).astype(np.uint64)
        at = np.minimum(np.searchsorted(keys, want), max(len(keys) - 1, 0))
        if len(keys) == 0 or not np.array_equal(keys[at], want):
            missing = want if len(keys) == 0 else want[keys[at] != want]
            raise KeyError(f"the values hold no pose for {len(missing)} keyframe(s), the "
                           f"first key {int(missing[0])}")
        rows = gtsam.utilities.extractPose3(poses)[at]
        out = np.zeros((len(at), 4, 4))
        out[:, :3, :3] = rows[:, :9].reshape(-1, 3, 3)
        out[:, :3, 3] = rows[:, 9:]
        out[:, 3, 3] = 1.0
        return out

    def errors(self, values) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per sample at ``values`` (gtsam ``Values``): the error (N, 6), ``T`` (N, 4, 4)
        and its whitened error (N, 6)."""
        a = self.keyframe_poses(values)
        x = values.atPose3(self.key_x).matrix()
        t = geo.inverse(self._per_sample(a) @ self.track_T_eye) @ self.world_T_body @ x
        r = geo.log(t)
        white = np.einsum("nij,nj->ni", self._per_sample(self.sqrt_info), r)
        return r, t, white

    def loss(self, values, errors: tuple | None = None) -> float:
        """The samples' share of the graph's error (gtsam's: the robust loss of each whitened
        norm); ``errors``: theirs at ``values`` (:meth:`errors`), if worked out already."""
        _, _, white = self.errors(values) if errors is None else errors
        return float(np.sum(robust_loss(self.robust, np.linalg.norm(white, axis=1))))

    def whitened_squares(self, values, errors: tuple | None = None) -> np.ndarray:
        """Each sample's squared whitened error under its Gaussian (no robust loss);
        ``errors`` as for :meth:`loss`."""
        _, _, white = self.errors(values) if errors is None else errors
        return np.einsum("ni,ni->n", white, white)

    def log_det_sqrt_info(self) -> float:
        """The sum over the samples of ``log |det R|`` of their whitening."""
        per = np.sum(np.log(np.abs(np.diagonal(self.sqrt_info, axis1=1, axis2=2))), axis=1)
        return float(np.sum(per * self.counts))

    def linearize(self, values, errors: tuple | None = None) -> list:
        """One gtsam ``JacobianFactor`` per keyframe on ``(A_k, X)`` (unit noise: the rows are
        whitened and weighed), what gtsam makes of a robust factor per sample; ``errors`` as
        for :meth:`loss`."""
        import gtsam

        _, t, white = self.errors(values) if errors is None else errors
        scale = np.sqrt(robust_weights(self.robust, np.linalg.norm(white, axis=1)))
        sqrt_info = self._per_sample(self.sqrt_info) * scale[:, None, None]
        d_a = -sqrt_info @ adjoint(geo.inverse(self.track_T_eye @ t))
        rhs = -white * scale[:, None]
        factors = []
        for i, key in enumerate(self.keys_a):
            s = slice(self.bounds[i], self.bounds[i + 1])
            rows = 6 * (s.stop - s.start)
            factors.append(gtsam.JacobianFactor(
                int(key), d_a[s].reshape(rows, 6), self.key_x, sqrt_info[s].reshape(rows, 6),
                rhs[s].reshape(rows), gtsam.noiseModel.Unit.Create(rows)))
        return factors

    def as_custom_factors(self):
        """The same samples as gtsam ``CustomFactor`` s, one per sample (:func:`sample_error`),
        each with a robust model of its keyframe's covariance: what this class replaces, the
        reference its tests and ``benchmarks/calibration_graph.py`` hold it to."""
        import gtsam

        graph = gtsam.NonlinearFactorGraph()
        for i, key in enumerate(self.keys_a):
            info = self.sqrt_info[i].T @ self.sqrt_info[i]
            noise = robust_noise(self.robust, np.linalg.inv(info))
            for j in range(self.bounds[i], self.bounds[i + 1]):
                w_p, b_p = gtsam.Pose3(self.world_T_body[j]), gtsam.Pose3(self.track_T_eye[j])

                def error(this, vals, jac, w_p=w_p, b_p=b_p, key=int(key)):
                    return sample_error(vals.atPose3(key), vals.atPose3(self.key_x), w_p,
                                        b_p, jac)

                graph.add(gtsam.CustomFactor(noise, [int(key), self.key_x], error))
        return graph


@dataclass
class CalibrationGraph:
    """The calibration graph: gtsam's factors (``others``: the chains and the priors) and each
    user's :class:`SampleFactors`; ``error`` and ``linearize`` as a gtsam graph's."""

    others: object  #: gtsam.NonlinearFactorGraph
    samples: list[SampleFactors] = field(default_factory=list)

    @classmethod
    def joined(cls, parts: list[CalibrationGraph]) -> CalibrationGraph:
        import gtsam

        others = gtsam.NonlinearFactorGraph()
        for part in parts:
            others.push_back(part.others)
        return cls(others, [s for part in parts for s in part.samples])

    def at(self, values) -> GraphPoint:
        """The graph at ``values``, whose error and linearisation share the samples' errors."""
        return GraphPoint(self, values, tuple(s.errors(values) for s in self.samples))

    def error(self, values) -> float:
        return self.at(values).error()

    def linearize(self, values):
        """The gtsam ``GaussianFactorGraph`` at ``values``."""
        return self.at(values).linearize()


@dataclass(frozen=True, eq=False)
class GraphPoint:
    """A :class:`CalibrationGraph` at one estimate (gtsam ``Values``), each user's samples'
    errors (:meth:`SampleFactors.errors`) worked out once for all that is asked of it there:
    a Gauss-Newton solve asks the error at each estimate it reaches, then its linearisation."""

    graph: CalibrationGraph
    values: object
    sample_errors: tuple  #: per :class:`SampleFactors` of the graph, its ``errors(values)``

    def error(self) -> float:
        """The graph's error, as a gtsam graph's ``error``."""
        return float(self.graph.others.error(self.values)) + sum(
            s.loss(self.values, e)
            for s, e in zip(self.graph.samples, self.sample_errors, strict=True))

    def linearize(self):
        """The gtsam ``GaussianFactorGraph`` here."""
        linear = self.graph.others.linearize(self.values)
        for s, e in zip(self.graph.samples, self.sample_errors, strict=True):
            for factor in s.linearize(self.values, e):
                linear.push_back(factor)
        return linear

    def whitened_squares(self, i: int) -> np.ndarray:
        """The squared whitened errors of the graph's ``i``-th samples here
        (:meth:`SampleFactors.whitened_squares`)."""
        return self.graph.samples[i].whitened_squares(self.values, self.sample_errors[i])
