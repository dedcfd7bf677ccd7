"""The batch factor graph recovers body_T_eye, the clock offset and the drifting alignment."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.calibration import calibrate, offset_error
from coloc_fg.calibration.graph import (
    BatchParams,
    calibrate_graph,
    calibrate_users,
    sample_error,
)
from coloc_fg.sim import HeadsetModel, MocapModel, SimConfig, simulate

NOISE_FREE = SimConfig(
    duration_s=30.0,
    headset=HeadsetModel(noise_pos_m=0, noise_rot_deg=0, reloc_per_min=0),
    mocap=MocapModel(noise_pos_m=0, noise_rot_deg=0, outlier_rate=0, dropout_fraction=0,
                     latency_jitter_ms=0),
)


def test_noise_free_with_drift():
    """Drift on (the SLAM model's random walks), no noise: the drifting chain absorbs it.
    Not exact: within a keyframe (0.05 s) the alignment still moves, which the keyframe's
    one state cannot follow; stated tolerance 1 mm, 0.01 degrees."""
    user = simulate("calibration", NOISE_FREE, seed=2).users[0]
    res = calibrate_graph(user.headset.track_T_eye, user.reference.trajectory(), 0.0)
    t_err, r_err = offset_error(res.body_T_eye, user.truth.body_T_eye)
    assert t_err < 1e-3 and r_err < 1e-2
    # the chain follows the drift to the keyframe's resolution
    truth = user.headset.world_T_track.interpolate(res.world_T_track.stamps).positions
    assert np.max(np.linalg.norm(res.world_T_track.positions - truth, axis=1)) < 0.003


@pytest.mark.parametrize("seed", [1, 2])
def test_with_default_noise_and_a_clock_offset(seed):
    """60 s of the default simulation (noise, outliers, dropouts, relocalisations) with the
    mocap clock 137 ms ahead: body_T_eye within the stated 1.5 mm and 0.05 degrees, the clock
    offset within 1 ms, and better than every OpenCV method in translation on these
    recordings."""
    cfg = SimConfig(duration_s=60.0, mocap=MocapModel(clock_offset_s=0.137))
    user = simulate("calibration", cfg, seed=seed).users[0]
    res = calibrate_graph(user.headset.track_T_eye, user.reference.trajectory())
    t_err, r_err = offset_error(res.body_T_eye, user.truth.body_T_eye)
    assert t_err < 0.0015 and r_err < 0.05
    assert res.clock_offset_s == pytest.approx(0.137, abs=0.001)
    # the marginal covariance is the right size: the error is within three sigmas
    sd = np.sqrt(np.trace(res.body_T_eye_cov[3:, 3:]))
    assert 0.0001 < sd < 0.002 and t_err < 3 * sd
    assert res.segments >= 1 + (len(user.headset.recovery_stamps) > 0)
    opencv = [calibrate(user.headset.track_T_eye, user.reference.trajectory(), m,
                        clock_offset_s=res.clock_offset_s).errors(user.truth.body_T_eye)[0]
              for m in ("shah", "li", "tsai", "park", "horaud", "andreff", "daniilidis")]
    assert t_err < min(opencv)


def test_graph_is_a_calibration_method():
    user = simulate("calibration", SimConfig(duration_s=30.0), seed=5).users[0]
    res = calibrate(user.headset.track_T_eye, user.reference.trajectory(), "graph")
    assert res.method == "graph" and res.pairs > 2000
    assert res.errors(user.truth.body_T_eye)[0] < 0.003


def test_n_users_in_one_graph():
    """Three users in one graph: without a shared unknown the joint solve is the separate
    ones (the same estimate to 1e-6); with their headsets on one clock, one clock offset is
    estimated from all three, within 0.5 ms, and every body_T_eye within 1.5 mm."""
    cfg = SimConfig(duration_s=30.0, mocap=MocapModel(clock_offset_s=0.137))
    users = [simulate("calibration", cfg, seed=s).users[0] for s in (1, 2, 3)]
    recordings = [(u.headset.track_T_eye, u.reference.trajectory()) for u in users]
    joint = calibrate_users(recordings)
    for rec, res in zip(recordings, joint, strict=True):
        alone = calibrate_graph(*rec)
        np.testing.assert_allclose(res.body_T_eye, alone.body_T_eye, atol=1e-6)
        assert res.clock_offset_s == pytest.approx(alone.clock_offset_s, abs=1e-9)
    shared = calibrate_users(recordings, shared_clock_offset=True)
    assert len({r.clock_offset_s for r in shared}) == 1
    assert shared[0].clock_offset_s == pytest.approx(0.137, abs=0.0005)
    for user, res in zip(users, shared, strict=True):
        assert offset_error(res.body_T_eye, user.truth.body_T_eye)[0] < 0.0015
        assert res.world_T_track.parent == "world" and len(res.world_T_track) > 100
    with pytest.raises(ValueError, match="at least one"):
        calibrate_users([])


def _numerical_jacobian(f, pose, eps=1e-6):
    """Central differences of ``f`` along gtsam's own retraction of ``pose``."""
    cols = []
    for i in range(6):
        d = np.zeros(6)
        d[i] = eps
        cols.append((f(pose.retract(d)) - f(pose.retract(-d))) / (2 * eps))
    return np.column_stack(cols)


@pytest.mark.parametrize("residual", [0.0, 1e-3])
def test_sample_factor_jacobians_match_numerical_derivatives(residual):
    """The analytic Jacobians of a sample's factor (w.r.t. the alignment keyframe A and
    body_T_eye X) against central differences: equal to 1e-7 where the residual is zero,
    within 1e-3 at a residual of 1e-3 (they are first order in it, by design)."""
    import gtsam

    rng = np.random.default_rng(3)
    a, x, b = (gtsam.Pose3(geo.exp(rng.normal(0, [0.3, 0.3, 1.0, 1.0, 1.0, 1.0])))
               for _ in range(3))
    # W such that the residual is exactly ``residual`` in every component
    err = gtsam.Pose3(geo.exp(np.full(6, residual)))
    w = a.compose(b).compose(err).compose(x.inverse())
    jac = [None, None]
    value = sample_error(a, x, w, b, jac)
    np.testing.assert_allclose(value, np.full(6, residual), atol=1e-9)
    num_a = _numerical_jacobian(lambda p: sample_error(p, x, w, b), a)
    num_x = _numerical_jacobian(lambda p: sample_error(a, p, w, b), x)
    tol = 1e-7 if residual == 0 else 1e-3
    np.testing.assert_allclose(jac[0], num_a, atol=tol * max(1.0, np.abs(num_a).max()))
    np.testing.assert_allclose(jac[1], num_x, atol=tol)
    # a wrong Jacobian would be far off: the adjoint is not the identity here
    assert np.abs(jac[0] + np.eye(6)).max() > 0.1


@pytest.mark.parametrize("start_ms", [-25.0, 20.0])
def test_a_clock_search_started_far_off_finds_the_clock(monkeypatch, start_ms):
    """A headset camera's 60 s calibration recording, the search started 20-25 ms off (as a
    cross-correlation of noisy marker poses can be), where the three offsets' parabola can be
    no bowl, or a dent at the start (20 ms late: the error lower there than a step to either
    side): the scan of further offsets finds the clock within 1 ms and
    ``eye_T_camera`` within 2 mm / 0.2 degrees; with the scan reaching no further than the
    three offsets (``offset_reach_s`` below its first step) the clock stays more than 5 ms
    off."""
    from coloc_fg.calibration import graph
    from coloc_fg.calibration.graph_model import BatchParams
    from coloc_fg.sim.camera import ArucoModel

    cfg = SimConfig(duration_s=60.0, reference="aruco", aruco=ArucoModel(clock_offset_s=0.3))
    user = simulate("calibration", cfg, seed=3).users[0]
    monkeypatch.setattr(graph, "estimate_clock_offset",
                        lambda *a, **k: 0.3 + start_ms / 1000.0)
    recording = (user.headset.track_T_eye, user.reference.trajectory())
    res = calibrate_graph(*recording)
    t_err, r_err = offset_error(res.body_T_eye, user.truth.body_T_eye)
    assert res.clock_offset_s == pytest.approx(0.3, abs=0.001)
    assert t_err < 0.002 and r_err < 0.2
    stuck = calibrate_graph(*recording, params=BatchParams(offset_reach_s=0.001))
    assert abs(stuck.clock_offset_s - 0.3) > 0.005


@pytest.mark.parametrize(("change", "message"), [
    ({"keyframe_s": 0.0}, r"BatchParams.keyframe_s must be a finite number > 0, got 0.0"),
    ({"meas_rot_deg": float("nan")}, r"BatchParams.meas_rot_deg must be a finite number > 0"),
    ({"drift_min_span_s": -1.0}, r"BatchParams.drift_min_span_s must be a finite number >= 0"),
    ({"max_iterations": 0}, r"BatchParams.max_iterations must be a whole number >= 1, got 0"),
    ({"offset_rounds": 2.5}, r"BatchParams.offset_rounds must be a whole number >= 1"),
    ({"robust": "huber"}, r"BatchParams.robust must be a RobustLoss, got 'huber'"),
])
def test_bad_batch_params_name_the_field(change, message):
    with pytest.raises(ValueError, match=message):
        BatchParams(**change)
    assert BatchParams(drift_min_span_s=0.0, max_samples=np.int64(100)).max_samples == 100
