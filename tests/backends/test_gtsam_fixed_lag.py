"""The fixed-lag backend when gtsam's smoother fails in its own bookkeeping: with corners a
new smoother takes over from the estimates and their marginals; with poses alone, or a second
failure as the new smoother starts, it is an error (any other failure:
tests/backends/test_contract.py)."""

import gtsam
import numpy as np
import pytest

from coloc_fg.backends import make_backend
from coloc_fg.backends.gtsam_fixed_lag import BOOKKEEPING
from coloc_fg.errors import ColocError

from .test_corner_factors import _replay, _session

#: gtsam's message (borglab/gtsam#2478; seen on configs/aruco.yaml's multi-user run 0 of seed
#: 0, user 2, with ``refine_tilt: false``)
MESSAGE = "Asking to remove variables from the variable index that are not unused"
CORNERS = {"factors": "corners"}


def _failing(monkeypatch, at: set[int]):
    """Every smoother's ``update`` fails with gtsam's bookkeeping message on the calls
    numbered in ``at`` (counted over all smoothers); the calls made are counted in the list
    returned."""
    update = gtsam.IncrementalFixedLagSmoother.update
    calls: list[int] = []

    def flaky(self, *args):
        calls.append(len(calls))
        if calls[-1] in at:
            raise ValueError(MESSAGE)
        return update(self, *args)

    monkeypatch.setattr(gtsam.IncrementalFixedLagSmoother, "update", flaky)
    return calls


def test_the_message_is_one_the_backend_restarts_on():
    assert any(text in MESSAGE for text in BOOKKEEPING)


def test_a_bookkeeping_failure_starts_a_new_smoother_and_the_session_goes_on(monkeypatch):
    """Noisy corners of a 60 s multi-user walk, the true calibration: the smoother fails once
    at its 301st update (45 s in). The backend warns, starts anew from its estimate and
    the session goes on. Against the run without the failure, flush by flush: the estimate
    at the restart within 0.5 mm (measured: 0.09 mm) and every later one within 1 mm (0.20);
    the errors after 5 s within 1 % mean and worst (1.0008, 1.0000); the tilt and the
    clock's correction where they are without it (within 1e-4 and 0.1 ms; 3e-6, 0.02 ms)."""
    user = _session(noise=True)
    plain = make_backend("gtsam_fixed_lag", CORNERS, None)
    plain_path = _estimates(plain)
    errors = _replay(plain, user, user.truth.body_T_eye, 0.0)
    _failing(monkeypatch, {300})
    backend = make_backend("gtsam_fixed_lag", CORNERS, None)
    path = _estimates(backend)
    with pytest.warns(UserWarning, match="fixed-lag smoother failed .*not unused.* started "
                                         "a new one from the estimate"):
        restarted = _replay(backend, user, user.truth.body_T_eye, 0.0)
    assert len(backend.restarts) == 1 and 40.0 < backend.restarts[0] < 50.0
    assert len(path) == len(plain_path) and len(restarted) == len(errors)
    apart = np.linalg.norm(np.array(path) - np.array(plain_path), axis=1)
    first = int(np.argmax(apart > 0))  # the same estimates until the restart
    assert first >= 300 and apart[first] < 0.0005 and apart[first:].max() < 0.001
    assert restarted.mean() < 1.01 * errors.mean()
    assert restarted.max() < 1.01 * errors.max()
    assert np.abs(backend.tilt - plain.tilt).max() < 1e-4
    assert abs(backend.dt - plain.dt) < 0.0001


def _estimates(backend) -> list[np.ndarray]:
    """Filled with the backend's estimated position [m] after each of its flushes."""
    flush, path = backend._flush, []

    def spy():
        flush()
        if backend.estimate() is not None:
            path.append(backend.estimate()[:3, 3])

    backend._flush = spy
    return path


def test_a_second_failure_at_the_restart_is_an_error(monkeypatch):
    user = _session(noise=True)
    _failing(monkeypatch, {300, 301})
    with pytest.warns(UserWarning), pytest.raises(ColocError) as info:
        _replay(make_backend("gtsam_fixed_lag", CORNERS, None), user,
                user.truth.body_T_eye, 0.0)
    assert str(info.value) == (f"gtsam_fixed_lag: the smoother failed ({MESSAGE}), and again "
                               f"when started anew ({MESSAGE})")


def test_with_poses_alone_the_failure_is_an_error(monkeypatch):
    """No session states, none remembered: the backend's error, as before."""
    user = _session(noise=True)
    _failing(monkeypatch, {100})
    backend = make_backend("gtsam_fixed_lag", {}, None)
    with pytest.raises(ColocError) as info:
        _replay(backend, user, user.truth.body_T_eye, 0.0)
    assert str(info.value) == (f"gtsam_fixed_lag: the smoother failed ({MESSAGE}); check the "
                               "backend's params")
    assert backend.restarts == []
