"""The batch factor graph recovers body_T_eye, the clock offset and the drifting alignment."""

import numpy as np
import pytest

from coloc_fg.backends.gtsam_batch import calibrate_graph
from coloc_fg.calibration import calibrate, offset_error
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
    res = calibrate_graph(user.headset.track_T_eye, user.mocap.trajectory(), 0.0)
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
    res = calibrate_graph(user.headset.track_T_eye, user.mocap.trajectory())
    t_err, r_err = offset_error(res.body_T_eye, user.truth.body_T_eye)
    assert t_err < 0.0015 and r_err < 0.05
    assert res.clock_offset_s == pytest.approx(0.137, abs=0.001)
    # the marginal covariance is the right size: the error is within three sigmas
    sd = np.sqrt(np.trace(res.body_T_eye_cov[3:, 3:]))
    assert 0.0001 < sd < 0.002 and t_err < 3 * sd
    assert res.segments >= 1 + (len(user.headset.recovery_stamps) > 0)
    opencv = [calibrate(user.headset.track_T_eye, user.mocap.trajectory(), m,
                        clock_offset_s=res.clock_offset_s).errors(user.truth.body_T_eye)[0]
              for m in ("shah", "li", "tsai", "park", "horaud", "andreff", "daniilidis")]
    assert t_err < min(opencv)


def test_graph_is_a_calibration_method():
    user = simulate("calibration", SimConfig(duration_s=30.0), seed=5).users[0]
    res = calibrate(user.headset.track_T_eye, user.mocap.trajectory(), "graph")
    assert res.method == "graph" and res.pairs > 2000
    assert res.errors(user.truth.body_T_eye)[0] < 0.003


def test_n_users_in_one_graph():
    """Three users in one graph: without a shared unknown the joint solve is the separate
    ones (same estimate to 1e-6); with their headsets on one clock, one clock offset is
    estimated from all three, within 0.5 ms, and every body_T_eye within 1.5 mm."""
    from coloc_fg.backends.gtsam_batch import calibrate_users

    cfg = SimConfig(duration_s=30.0, mocap=MocapModel(clock_offset_s=0.137))
    users = [simulate("calibration", cfg, seed=s).users[0] for s in (1, 2, 3)]
    recordings = [(u.headset.track_T_eye, u.mocap.trajectory()) for u in users]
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
