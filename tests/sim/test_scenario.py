"""Scenarios: users made on threads give exactly what one thread gives."""

import numpy as np
import pytest

from coloc_fg.errors import ConfigError
from coloc_fg.sim import SimConfig, simulate


def test_threads_do_not_change_the_result():
    cfg = SimConfig(n_users=3, cycles=1)
    serial = simulate("multi_user", cfg, seed=5, workers=1)
    threaded = simulate("multi_user", cfg, seed=5, workers=3)
    for a, b in zip(serial.users, threaded.users, strict=True):
        assert a.name == b.name
        np.testing.assert_array_equal(a.truth.world_T_eye.poses, b.truth.world_T_eye.poses)
        np.testing.assert_array_equal(a.truth.body_T_eye, b.truth.body_T_eye)
        np.testing.assert_array_equal(a.headset.track_T_rhand.poses,
                                      b.headset.track_T_rhand.poses)
        np.testing.assert_array_equal(a.reference.world_T_body, b.reference.world_T_body)
        np.testing.assert_array_equal(a.reference.arrival_stamps, b.reference.arrival_stamps)
    # and the users differ from one another
    assert not np.allclose(serial.users[0].headset.track_T_eye.poses,
                           serial.users[1].headset.track_T_eye.poses)


def test_one_user_of_a_run_is_what_the_whole_run_gives_it():
    cfg = SimConfig(n_users=3, cycles=1)
    whole = simulate("multi_user", cfg, seed=5)
    alone = simulate("multi_user", cfg, seed=5, users=[2])
    assert [u.name for u in alone.users] == ["user3"]
    a, b = alone.users[0], whole.users[2]
    np.testing.assert_array_equal(a.truth.world_T_eye.poses, b.truth.world_T_eye.poses)
    np.testing.assert_array_equal(a.headset.track_T_eye.poses, b.headset.track_T_eye.poses)
    np.testing.assert_array_equal(a.reference.world_T_body, b.reference.world_T_body)
    np.testing.assert_array_equal(alone.fistbump_stamps, whole.fistbump_stamps)


@pytest.mark.parametrize("users", [[3], [-1], []])
def test_a_user_the_run_does_not_have_is_refused(users):
    with pytest.raises(ConfigError, match="has users 0 to 2"):
        simulate("multi_user", SimConfig(n_users=3, cycles=1), seed=5, users=users)
