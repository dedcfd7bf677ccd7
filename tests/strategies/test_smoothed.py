"""The smoothed strategy: far better co-location than threshold, and no visible jump."""

import dataclasses

import numpy as np
import pytest

from coloc_fg.backends import Backend, BackendStatus
from coloc_fg.backends.adaptive import NoiseEstimate
from coloc_fg.backends.measurements import LevelMeasurements
from coloc_fg.drift import DriftModel
from coloc_fg.errors import ConfigError
from coloc_fg.metrics import correction_steps
from coloc_fg.session import run_session
from coloc_fg.sim import HeadsetModel, SimConfig, WalkParams, simulate
from coloc_fg.strategies import make_strategy
from coloc_fg.strategies import smoothed as smoothed_module


@pytest.fixture(scope="module")
def user():
    """The paper protocol's settings (configs/paper.yaml), three laps of the patrol."""
    cfg = SimConfig(repetitions=3, walk=WalkParams(speed_mps=0.6),
                    headset=HeadsetModel(reloc_per_min=0.05))
    return simulate("patrol", cfg, seed=1).users[0]


def _run(user, name, params=None):
    res = run_session(user.headset.track_T_eye, user.headset.tracked, user.reference,
                      make_strategy(name, params), user.truth.body_T_eye)
    act = res.active
    err = np.linalg.norm(res.displayed.positions[act]
                         - user.truth.world_T_eye.positions[act], axis=1)
    steps = correction_steps(res.world_T_track[act], res.track_T_eye[act])
    return res, float(np.sqrt(np.mean(err**2))), steps


@pytest.mark.parametrize("backend", ["gtsam_fixed_lag", "filterpy_kf"])
def test_smoothed_beats_threshold_threefold_without_jumps(user, backend):
    _, ate_threshold, _ = _run(user, "threshold")
    res, ate_smoothed, steps = _run(user, "smoothed", {"backend": backend})
    assert ate_smoothed < ate_threshold / 3
    assert steps.jumps == 0 and not res.corrections()


@pytest.mark.parametrize("follow_drift", [False, True])
def test_corrections_stay_within_the_budget(user, follow_drift):
    """The budget as set; following the drift, at most the gain's detection threshold
    (0.14 / 0.1 times it)."""
    params = {"max_translation_mps": 0.005, "translation_gain": 0.1, "rotation_gain": 0.1,
              "follow_drift": follow_drift}
    res, _, steps = _run(user, "smoothed", params)
    act = res.active
    cam = res.track_T_eye.poses[act]
    speed = np.linalg.norm(np.diff(cam[:, :3, 3], axis=0), axis=1) * 100.0  # m/s at 100 Hz
    budget = (0.005 + 0.1 * speed) / 100.0 * (1.4 if follow_drift else 1.0)  # per frame
    assert np.all(steps.translation_m <= budget + 1e-9)


class _Seen:
    """A backend stand-in that has seen a drift ``scale`` times a Quest 2's."""

    def __init__(self, scale):
        d = DriftModel()
        self.noise = NoiseEstimate(dataclasses.replace(
            d, pos_rw_per_sqrt_s=scale * d.pos_rw_per_sqrt_s,
            pos_rw_per_sqrt_m=scale * d.pos_rw_per_sqrt_m,
            yaw_rw_per_sqrt_s_deg=scale * d.yaw_rw_per_sqrt_s_deg,
            yaw_rw_per_sqrt_m_deg=scale * d.yaw_rw_per_sqrt_m_deg), 0.001, 0.15)
        self.asked = 0

    def status(self):
        self.asked += 1
        return BackendStatus(noise=self.noise)


@pytest.mark.parametrize(("scale", "follow", "factors"), [
    (1.0, True, (1.0, 1.0)), (0.25, True, (1.0, 1.0)), (1.2, True, (1.2, 1.2)),
    (4.0, True, (1.4, 2.0)), (4.0, False, (1.0, 1.0))])
def test_the_budget_follows_the_drift_up_to_the_detection_thresholds(scale, follow, factors):
    strategy = make_strategy("smoothed", {"follow_drift": follow})
    strategy.backend, strategy.budget, strategy.budget_checked = _Seen(scale), (1.0, 1.0), None
    assert strategy._budget(10.0) == pytest.approx(factors)
    strategy._budget(10.5)  # asked once a second
    assert strategy.backend.asked == (1 if follow else 0)


def test_without_motion_gating_the_budget_is_the_floor(user):
    res, _, steps = _run(user, "smoothed", {"while_moving": False,
                                            "max_translation_mps": 0.02})
    assert steps.max_translation_m <= 0.02 / 100.0 + 1e-9


def test_params_and_backend_names_are_checked_when_made():
    """Before any session starts: the strategy's own params, the backend's name and the
    backend's params, each error naming its key path."""
    with pytest.raises(ConfigError, match="max_translation_mps must be >= 0"):
        make_strategy("smoothed", {"max_translation_mps": -1})
    with pytest.raises(ConfigError, match=r"^p\.backend: unknown estimator backend 'nope'; "
                       "known: filterpy_kf, gtsam_fixed_lag"):
        make_strategy("smoothed", {"backend": "nope"}, "p")
    with pytest.raises(ConfigError, match=r"^p\.backend_params\.keyframe_s: expected a number"):
        make_strategy("smoothed", {"backend_params": {"keyframe_s": "x"}}, "p")
    with pytest.raises(ConfigError, match=r"^p\.backend_params\.lag: unknown key"):
        make_strategy("smoothed", {"backend": "filterpy_kf", "backend_params": {"lag": 1}}, "p")
    # the resolved params carry every backend default
    strat = make_strategy("smoothed", {"backend": "filterpy_kf"})
    assert strat.params.backend_params["gate_sigma"] == 5.0


def test_after_a_relocalisation_the_error_comes_back_down():
    cfg = SimConfig(repetitions=3, walk=WalkParams(speed_mps=0.6),
                    headset=HeadsetModel(reloc_per_min=1.0, jump_pos_m=0.05))
    user = simulate("patrol", cfg, seed=4).users[0]
    res = run_session(user.headset.track_T_eye, user.headset.tracked, user.reference,
                      make_strategy("smoothed"), user.truth.body_T_eye)
    err = np.linalg.norm(res.displayed.positions - user.truth.world_T_eye.positions, axis=1)
    t = res.track_T_eye.stamps
    assert len(user.headset.recovery_stamps) >= 1
    for rec in user.headset.recovery_stamps:
        later = (t > rec + 3.0) & (t < rec + 4.0)
        if later.any():
            assert np.median(err[later]) < 0.02, rec  # caught up within ~3 s


@pytest.mark.parametrize(("max_head_speed_mps", "largest_step_m"),
                         [(3.0, (0.0, 0.005)), (1e9, (0.01, 1.0))])
def test_a_relocalisation_earns_no_correction_budget(max_head_speed_mps, largest_step_m):
    """At a relocalisation the reported pose jumps by centimetres in one frame: that is not
    head motion that could hide a correction. Counting it as such (no speed limit) lets the
    origin step by centimetres in that frame."""
    cfg = SimConfig(duration_s=90.0, walk=WalkParams(speed_mps=0.6),
                    headset=HeadsetModel(reloc_per_min=3.0, jump_pos_m=0.15, loss_s=(0.2, 0.3)))
    user = simulate("patrol", cfg, seed=2).users[0]
    assert len(user.headset.recovery_stamps) >= 2
    res, _, steps = _run(user, "smoothed", {"max_head_speed_mps": max_head_speed_mps})
    assert largest_step_m[0] < steps.max_translation_m < largest_step_m[1]


@pytest.fixture(scope="module")
def marker_user():
    """30 s of a patrol seen by the headset camera (the fast mode)."""
    return simulate("patrol", SimConfig(duration_s=30.0, reference="aruco"), seed=0).users[0]


def test_a_backend_that_wants_corners_is_given_them(marker_user):
    strategy = make_strategy("smoothed", {"backend_params": {"factors": "corners"}})
    res = run_session(marker_user.headset.track_T_eye, marker_user.headset.tracked,
                      marker_user.reference, strategy, marker_user.truth.body_T_eye)
    assert strategy.backend.corners_added > 10 * marker_user.reference.measured.sum()
    act = res.active
    err = np.linalg.norm(res.displayed.positions[act]
                         - marker_user.truth.world_T_eye.positions[act], axis=1)
    assert np.sqrt(np.mean(err[act.sum() // 3:] ** 2)) < 0.01


class _PosesOnly(Backend):
    """A backend written before corners: ``add_observation`` without them."""

    def __init__(self):
        super().__init__()
        self.measurements, self.current, self.observed = LevelMeasurements(), None, 0

    def reset(self, body_T_eye, clock=0.0):
        self.measurements.calibrate(body_T_eye, clock)

    def add_frame(self, t, track_T_eye):
        self.measurements.add_frame(t, track_T_eye)

    def add_observation(self, capture_t, world_T_body):
        self.observed += 1
        m = self.measurements.measure(capture_t, world_T_body)
        if m is not None:
            self.current = np.eye(4)
            self.current[:3, 3] = m.xyz

    def estimate(self):
        return self.current


def test_a_backend_that_wants_no_corners_is_called_as_before(marker_user, monkeypatch):
    backend = _PosesOnly()
    monkeypatch.setattr(smoothed_module, "make_backend", lambda *args, **kwargs: backend)
    run_session(marker_user.headset.track_T_eye, marker_user.headset.tracked,
                marker_user.reference, make_strategy("smoothed"), marker_user.truth.body_T_eye)
    assert backend.observed > 0.5 * marker_user.reference.measured.sum()
