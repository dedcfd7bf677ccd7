"""The SLAM model's statistics match its parameters."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.sim import HeadsetModel, SimConfig, simulate

QUIET = dict(noise_pos_m=0.0, noise_rot_deg=0.0, reloc_per_min=0.0)


def _run(seed=0, duration=600.0, **model):
    return simulate("patrol", SimConfig(duration_s=duration, headset=HeadsetModel(**model)),
                    seed=seed).users[0]


def test_yaw_drift_is_the_configured_random_walk():
    """Normalised yaw increments of the (observable) tracking frame have unit variance."""
    model = HeadsetModel(**QUIET)
    user = _run(**QUIET)
    truth = user.truth.world_T_eye
    yaw = np.unwrap(user.headset.world_T_track.yaw)
    dt = np.diff(truth.stamps)
    ds = np.linalg.norm(np.diff(truth.positions, axis=0), axis=1)
    sd = np.sqrt(np.radians(model.yaw_rw_per_sqrt_s_deg) ** 2 * dt
                 + np.radians(model.yaw_rw_per_sqrt_m_deg) ** 2 * ds)
    z = np.diff(yaw) / sd
    assert np.var(z) == pytest.approx(1.0, rel=0.03)
    assert abs(np.mean(z)) < 0.02


@pytest.mark.parametrize(("per_s", "per_m"), [(0.002, 0.0), (0.0, 0.006), (0.001, 0.004)])
def test_position_drift_is_the_configured_random_walk(per_s, per_m):
    """Reported motion minus the truth's motion rotated by the yaw error is the position
    random walk: time- and distance-driven parts recovered separately."""
    user = _run(pos_rw_per_sqrt_s=per_s, pos_rw_per_sqrt_m=per_m, **QUIET)
    truth = user.truth.world_T_eye
    hs = user.headset
    track0 = hs.world_T_track.poses[0]
    ideal = geo.inverse(track0) @ truth.poses
    psi = np.unwrap(hs.world_T_track.yaw) - hs.world_T_track.yaw[0]
    d_ideal = np.diff(ideal[:, :3, 3], axis=0)
    d_rep = np.diff(hs.track_T_eye.positions, axis=0)
    resid = d_rep - np.einsum("nij,nj->ni", geo.rot_z(-psi[1:]), d_ideal)
    dt = np.diff(truth.stamps)
    ds = np.linalg.norm(d_ideal, axis=1)
    sd = np.sqrt(per_s**2 * dt + per_m**2 * ds)
    z = resid[:, :2] / sd[:, None]
    assert np.var(z) == pytest.approx(1.0, rel=0.03)
    zz = resid[:, 2] / (sd * 0.3)
    assert np.var(zz) == pytest.approx(1.0, rel=0.05)


def test_white_noise_matches_and_drift_off_gives_a_rigid_copy():
    none = dict(pos_rw_per_sqrt_s=0.0, pos_rw_per_sqrt_m=0.0, yaw_rw_per_sqrt_s_deg=0.0,
                yaw_rw_per_sqrt_m_deg=0.0, reloc_per_min=0.0)
    user = _run(duration=120.0, noise_pos_m=0.0, noise_rot_deg=0.0, **none)
    # no drift, no noise: the tracking frame is one fixed level transform
    wt = user.headset.world_T_track.poses
    np.testing.assert_allclose(wt, np.broadcast_to(wt[0], wt.shape), atol=1e-9)
    roll, pitch = geo.roll_pitch_of(wt[0])
    assert abs(roll) < 1e-12 and abs(pitch) < 1e-12
    user = _run(duration=120.0, noise_pos_m=0.001, noise_rot_deg=0.2, **none)
    truth_in_track = geo.inverse(wt[0]) @ user.truth.world_T_eye.poses
    err = user.headset.track_T_eye.positions - truth_in_track[:, :3, 3]
    assert np.std(err) == pytest.approx(0.001, rel=0.05)
    ang = geo.rotation_angle(np.swapaxes(truth_in_track[:, :3, :3], 1, 2)
                             @ user.headset.track_T_eye.rotations)
    # the angle of a 3-D isotropic normal rotation vector: RMS = sigma * sqrt(3)
    assert np.degrees(np.sqrt(np.mean(ang**2))) == pytest.approx(0.2 * np.sqrt(3), rel=0.05)


def test_relocalisations_lose_tracking_then_jump():
    user = _run(duration=1200.0, reloc_per_min=2.0, noise_pos_m=0.0, noise_rot_deg=0.0)
    hs = user.headset
    n = len(hs.recovery_stamps)
    assert n == pytest.approx(40, abs=3 * np.sqrt(40))  # Poisson, 2/min over 20 min
    lost_s = np.sum(~hs.tracked) / 100.0
    assert lost_s == pytest.approx(n * 0.6, rel=0.25)  # uniform 0.2-1.0 s each
    # the position is frozen while lost
    frozen = ~hs.tracked[1:] & ~hs.tracked[:-1]
    assert np.all(np.diff(hs.track_T_eye.positions, axis=0)[frozen] == 0)
    # and the tracking frame jumps at each recovery by about the configured amount
    yaw = np.unwrap(hs.world_T_track.yaw)
    k = np.searchsorted(hs.world_T_track.stamps, hs.recovery_stamps)
    jumps = np.degrees(yaw[k] - yaw[k - 1])
    assert np.std(jumps) == pytest.approx(1.5, rel=0.35)


def test_controllers_are_in_the_same_drifting_frame():
    user = _run(duration=120.0)
    hs = user.headset
    world_T_rhand = hs.world_T_track.poses @ hs.track_T_rhand.poses
    err = np.linalg.norm(world_T_rhand[:, :3, 3] - user.truth.world_T_rhand.positions, axis=1)
    assert np.median(err) < 0.005


def test_same_seed_same_data_other_seed_other_data():
    a, b, c = _run(seed=3, duration=30.0), _run(seed=3, duration=30.0), _run(seed=4,
                                                                             duration=30.0)
    np.testing.assert_array_equal(a.headset.track_T_eye.poses, b.headset.track_T_eye.poses)
    np.testing.assert_array_equal(a.reference.world_T_body, b.reference.world_T_body)
    assert not np.allclose(a.headset.track_T_eye.poses, c.headset.track_T_eye.poses)


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="HeadsetModel.noise_pos_m"):
        HeadsetModel(noise_pos_m=-1.0)
    with pytest.raises(ValueError, match="loss_s"):
        HeadsetModel(loss_s=(1.0, 0.5))
