"""Strategies: registry, no look-ahead, and each one's defining behaviour."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.alignment import tilt_deg
from coloc_fg.errors import RegistryError
from coloc_fg.latency import estimate_latency
from coloc_fg.metrics import jitter
from coloc_fg.mocap import MocapStream
from coloc_fg.session import State, run_session
from coloc_fg.sim import MocapModel, SimConfig, simulate
from coloc_fg.strategies import Frame, OriginUpdate, Strategy, make_strategy, registry
from coloc_fg.strategies.threshold import Threshold
from coloc_fg.trajectory import Trajectory


@pytest.fixture(scope="module")
def patrol():
    return simulate("patrol", SimConfig(repetitions=2), seed=5).users[0]


def _run(user, strategy, **kw):
    return run_session(user.headset.track_T_eye, user.headset.tracked, user.reference, strategy,
                       user.truth.body_T_eye, **kw)


def test_registry_lists_builtins_and_rejects_unknown_names():
    assert {"one_time", "continuous", "threshold"} <= set(registry.names())
    with pytest.raises(RegistryError, match="unknown strategy 'nope'; known: .*threshold"):
        make_strategy("nope")


def test_third_party_strategy_is_found_through_its_entry_point(monkeypatch):
    from importlib.metadata import EntryPoint

    import coloc_fg.registry as reg

    ep = EntryPoint("plugin_hold", "coloc_fg.strategies.one_time:OneTime",
                    "coloc_fg.strategies")
    monkeypatch.setattr(reg, "entry_points", lambda group: [ep] if group == ep.group else [])
    monkeypatch.setattr(registry, "_entry_points_read", False)
    assert "plugin_hold" in registry.names()
    assert make_strategy("plugin_hold").name == "one_time"


class Recorder(Strategy):
    """Checks what the session shows it: nothing that has not arrived yet."""

    name = "recorder"

    def __init__(self, params=None):
        super().__init__(params)
        self.seen_arrivals: list[float] = []
        self.violations = 0

    def step(self, frame: Frame, world_T_track) -> OriginUpdate:
        arr = frame.new_samples.arrival_stamps
        self.violations += int(np.sum(arr > frame.t))
        if frame.latest_arrival_t is not None and frame.latest_arrival_t > frame.t:
            self.violations += 1
        self.seen_arrivals.extend(arr.tolist())
        return OriginUpdate(world_T_track)


def test_a_strategy_never_sees_a_sample_before_it_arrives(patrol):
    rec = Recorder()
    res = _run(patrol, rec)
    assert rec.violations == 0
    seen = np.array(rec.seen_arrivals)
    assert np.all(np.diff(seen) >= 0)  # in order, each once
    first_track = res.events[[e.target for e in res.events].index(State.TRACK)].frame
    m = patrol.reference
    expected = m.arrival_stamps[m.measured]
    t = res.track_T_eye.stamps
    # this fixture never enters ERROR (where steps pause), so every sample that arrived
    # after tracking started was shown exactly once
    assert not np.any(res.states == State.ERROR)
    shown_window = (expected > t[first_track]) & (expected <= t[-1])
    assert len(seen) == shown_window.sum()


def test_threshold_corrects_exactly_when_the_residual_crosses(patrol):
    strat = make_strategy("threshold", {"threshold_m": 0.05})
    res = _run(patrol, strat)
    o = res.world_T_track.poses
    cams = res.track_T_eye.poses
    rec = res.received_world_T_eye
    m = patrol.reference
    meas_arrival = m.arrival_stamps[m.measured]
    t = res.track_T_eye.stamps
    n_meas = np.searchsorted(meas_arrival, t, side="right")
    new = np.r_[False, np.diff(n_meas) > 0]
    corrected = res.states == State.CORRECT
    checked = (res.states == State.TRACK) | corrected
    checked[1:] &= (res.states[:-1] == State.TRACK) | (res.states[:-1] == State.CORRECT)
    checked &= new
    checked[0] = False
    # residual with the origin of the previous frame, against the newest sample
    k = np.flatnonzero(checked)
    cam_world = np.einsum("nij,nj->ni", o[k - 1, :3, :3], cams[k, :3, 3]) + o[k - 1, :3, 3]
    resid = np.linalg.norm(cam_world - rec[k, :3, 3], axis=1)
    assert corrected.sum() > 3
    np.testing.assert_array_equal(corrected[k], resid > 0.05)
    # and a correction puts the camera on the newest mocap eye position
    kc = np.flatnonzero(corrected)
    shown = res.displayed.poses[kc, :3, 3]
    np.testing.assert_allclose(shown, rec[kc, :3, 3], atol=1e-9)


def test_threshold_on_the_raw_body_counts_the_offset_as_drift(patrol):
    strat = make_strategy("threshold", {"compare_raw_body": True})
    res = _run(patrol, strat)
    offset = np.linalg.norm(patrol.truth.body_T_eye[:3, 3])
    assert offset > 0.1  # this user's body sits more than the threshold from the eye
    assert len(res.corrections()) > 10 * len(_run(patrol, make_strategy("threshold"))
                                             .corrections())


def test_threshold_params_are_validated():
    from coloc_fg.errors import ConfigError

    with pytest.raises(ConfigError, match="threshold_m must be > 0"):
        make_strategy("threshold", {"threshold_m": 0.0})
    with pytest.raises(ConfigError, match="unknown key"):
        make_strategy("threshold", {"treshold_m": 0.1})
    assert isinstance(make_strategy("threshold"), Threshold)


def test_continuous_shows_the_mocap_latency_and_its_jitter(patrol):
    cont = _run(patrol, make_strategy("continuous"))
    once = _run(patrol, make_strategy("one_time"))
    truth = patrol.truth.world_T_eye[cont.active]
    lag = estimate_latency(truth, cont.displayed[cont.active], signal="velocity")
    true_latency = np.mean(patrol.reference.arrival_stamps - patrol.reference.capture_stamps)
    assert lag.latency_s == pytest.approx(true_latency, abs=0.005)
    lag_once = estimate_latency(truth, once.displayed[once.active], signal="velocity")
    assert abs(lag_once.latency_s) < 0.005
    assert jitter(cont.displayed[cont.active]) > 2 * jitter(once.displayed[once.active])


def test_one_time_aligns_once_and_then_holds(patrol):
    res = _run(patrol, make_strategy("one_time"))
    o = res.world_T_track.poses[res.active]
    starts = [e for e in res.events if e.target == State.TRACK and e.source != State.CORRECT]
    changes = np.flatnonzero(np.any(np.abs(np.diff(o, axis=0)) > 0, axis=(1, 2)))
    assert len(changes) == len(starts) - 1  # only where tracking (re)started


def test_full_6dof_alignment_is_available(patrol):
    res = _run(patrol, make_strategy("one_time", {"level": False}))

    # 6-DoF takes the mocap's pitch and roll too: their noise (0.1 deg per axis) tilts the
    # whole tracking space, for good, from that instant
    assert tilt_deg(res.world_T_track.poses[res.active][0]) > 0.05
    level = _run(patrol, make_strategy("one_time"))
    assert tilt_deg(level.world_T_track.poses[level.active][0]) < 1e-9


def test_zero_latency_noise_free_continuous_shows_the_truth():
    cfg = SimConfig(repetitions=1, mocap=MocapModel(latency_ms=0, latency_jitter_ms=0,
                                                    noise_pos_m=0, noise_rot_deg=0,
                                                    outlier_rate=0, dropout_fraction=0))
    user = simulate("line", cfg, seed=0).users[0]
    # sample the mocap exactly at the headset frames
    stamps = user.headset.track_T_eye.stamps
    body = user.truth.world_T_eye.poses @ geo.inverse(user.truth.body_T_eye)
    n = len(stamps)
    stream = MocapStream("b", stamps, stamps, body, np.ones(n, bool), np.zeros(n, bool),
                         np.zeros(n, bool))
    res = run_session(user.headset.track_T_eye, user.headset.tracked, stream,
                      make_strategy("continuous"), user.truth.body_T_eye)
    shown = res.displayed[res.active]
    truth: Trajectory = user.truth.world_T_eye[res.active]
    assert np.max(np.linalg.norm(shown.positions - truth.positions, axis=1)) < 1e-9
