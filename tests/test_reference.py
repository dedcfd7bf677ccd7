"""The reference-source seam: a new kind of reference is a subclass, and the session, the
strategies and the metrics take it as they take mocap."""

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from coloc_fg.config import MetricsSpec
from coloc_fg.experiment.evaluate import session_metrics
from coloc_fg.mocap import MocapStream
from coloc_fg.reference import ReferenceStream
from coloc_fg.session import run_session
from coloc_fg.sim import HeadsetModel, SimConfig, simulate
from coloc_fg.strategies import Frame, OriginUpdate, Strategy


@dataclass(frozen=True)
class Sparse(ReferenceStream):
    """A reference that measures only every ``every``-th sample of another's."""

    body: str
    capture_stamps: np.ndarray
    arrival_stamps: np.ndarray
    world_T_body: np.ndarray
    base_measured: np.ndarray
    every: int

    kind: ClassVar[str] = "sparse"

    @property
    def measured(self) -> np.ndarray:
        return self.base_measured & (np.arange(len(self.base_measured)) % self.every == 0)


class Seen(Strategy):
    """Records the capture stamps of the measurements it is shown."""

    name = "seen"

    def __init__(self, params=None):
        super().__init__(params)
        self.captures: list[float] = []

    def step(self, frame: Frame, world_T_track) -> OriginUpdate:
        self.captures.extend(frame.new_samples.capture_stamps.tolist())
        return OriginUpdate(world_T_track)


@pytest.fixture(scope="module")
def user():
    cfg = SimConfig(repetitions=1, headset=HeadsetModel(reloc_per_min=0.0))
    return simulate("patrol", cfg, seed=6).users[0]


def test_a_new_reference_kind_runs_through_the_session(user):
    m: MocapStream = user.reference
    sparse = Sparse("body", m.capture_stamps, m.arrival_stamps, m.world_T_body, m.measured, 5)
    seen = Seen()
    res = run_session(user.headset.track_T_eye, user.headset.tracked, sparse, seen,
                      user.truth.body_T_eye, loss_timeout_s=1.0)
    kept = m.capture_stamps[sparse.measured]
    assert set(seen.captures) <= set(kept) and len(seen.captures) > 0.9 * len(kept) - 10
    metrics = session_metrics(res, user.truth.world_T_eye, MetricsSpec())
    assert metrics["ate_rmse"][0] < 0.2


def test_samples_trajectory_and_arrival(user):
    m = user.reference
    samples = m.samples(user.truth.body_T_eye)
    assert len(samples) == m.measured.sum()
    np.testing.assert_allclose(samples.world_T_eye, m.world_T_body[m.measured]
                               @ user.truth.body_T_eye)
    assert m.trajectory("arrival").stamps[0] == m.arrival_stamps[m.measured][0]
    later = m.with_arrival_stamps(m.arrival_stamps + 1.0)
    assert isinstance(later, MocapStream) and later.arrival_stamps[0] == m.arrival_stamps[0] + 1
    assert later.arrived_by(m.arrival_stamps[0] + 0.5) == 0
    with pytest.raises(ValueError, match="capture' or 'arrival"):
        m.trajectory("received")
