"""The session's states and transitions."""

from dataclasses import replace

import numpy as np
import pytest

from coloc_fg.session import State, run_session
from coloc_fg.sim import HeadsetModel, MocapModel, SimConfig, simulate
from coloc_fg.strategies import make_strategy


def _user(**mocap):
    cfg = SimConfig(repetitions=1, headset=HeadsetModel(reloc_per_min=0),
                    mocap=MocapModel(dropout_fraction=0, **mocap))
    return simulate("patrol", cfg, seed=2).users[0]


def _run(user, tracked=None, mocap=None, **kw):
    return run_session(user.headset.track_T_eye,
                       user.headset.tracked if tracked is None else tracked,
                       user.reference if mocap is None else mocap, make_strategy("one_time"),
                       kw.pop("body_T_eye", user.truth.body_T_eye), **kw)


def test_start_waits_for_live_mocap_then_calibrates_and_tracks():
    user = _user(stream_start_s=2.0)
    res = _run(user)
    seq = [(e.source, e.target) for e in res.events]
    assert seq[:2] == [(State.START, State.CALIBRATE), (State.CALIBRATE, State.TRACK)]
    first_real = user.reference.arrival_stamps[user.reference.measured][0]
    assert res.events[0].t == pytest.approx(first_real, abs=0.011)
    assert res.events[0].t > 2.0  # placeholders do not count
    assert np.all(res.states[res.track_T_eye.stamps < 2.0] == State.START)


def test_headset_loss_longer_than_the_timeout_goes_to_error_and_back():
    user = _user()
    tracked = user.headset.tracked.copy()
    t = user.headset.track_T_eye.stamps
    tracked[(t >= 20.0) & (t < 21.0)] = False  # 1 s loss
    tracked[(t >= 30.0) & (t < 30.3)] = False  # 0.3 s: below the timeout
    res = _run(user, tracked=tracked, loss_timeout_s=0.5)
    err = [e for e in res.events if e.target == State.ERROR]
    assert len(err) == 1
    assert err[0].t == pytest.approx(20.51, abs=0.011)
    assert "headset untracked" in err[0].reason
    back = [e for e in res.events if e.source == State.ERROR]
    assert back[0].target == State.TRACK and back[0].t == pytest.approx(21.0, abs=0.011)


def test_mocap_loss_goes_to_error_and_recovery_realigns():
    user = _user()
    m = user.reference
    valid = m.valid.copy()
    valid[(m.capture_stamps >= 15.0) & (m.capture_stamps < 16.5)] = False
    poses = m.world_T_body.copy()
    poses[~valid] = np.nan
    stream = replace(m, valid=valid, world_T_body=poses)
    res = _run(user, mocap=stream, loss_timeout_s=0.5)
    err = [e for e in res.events if e.target == State.ERROR]
    assert len(err) == 1 and "no reference measurement" in err[0].reason
    assert 15.5 < err[0].t < 15.7
    back = next(e for e in res.events if e.source == State.ERROR)
    assert 16.5 < back.t < 16.7
    # tracking resumed with a new alignment (one_time aligns on entering TRACK)
    o = res.world_T_track.poses
    assert not np.allclose(o[back.frame], o[back.frame - 1])


def test_in_session_calibration():
    user = simulate("calibration", SimConfig(duration_s=70.0), seed=4).users[0]
    res = _run(user, body_T_eye=None, calibrate_s=40.0)
    track = next(e for e in res.events if e.target == State.TRACK)
    assert "calibrated in session" in track.reason
    assert track.t == pytest.approx(res.events[0].t + 40.0, abs=0.011)
    cal = res.calibration
    t_err, r_err = cal.errors(user.truth.body_T_eye)
    assert t_err < 0.005 and r_err < 0.3


def test_every_transition_is_recorded_with_time():
    user = simulate("line", SimConfig(repetitions=2), seed=1).users[0]
    res = run_session(user.headset.track_T_eye, user.headset.tracked, user.reference,
                      make_strategy("threshold", {"threshold_m": 0.03}), user.truth.body_T_eye)
    for e in res.events:
        assert isinstance(e.source, State) and isinstance(e.target, State)
        assert e.source != e.target
        assert res.track_T_eye.stamps[e.frame] == e.t
    # the recorded states follow the events
    for a, b in zip(res.events, res.events[1:], strict=False):
        assert a.target == b.source
    assert np.sum(res.states == State.CORRECT) == len(res.corrections()) > 0
