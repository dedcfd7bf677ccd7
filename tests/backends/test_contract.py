"""One contract for every backend: recover the simulator's drifting alignment, and, knowing
no calibration, its body_T_eye and clock offset too."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.backends import Backend, DriftModel, make_backend, registry
from coloc_fg.calibration import offset_error
from coloc_fg.calibration.graph import calibrate_graph
from coloc_fg.errors import ColocError, RegistryError
from coloc_fg.sim import HeadsetModel, MocapModel, SimConfig, simulate

BACKENDS = ["filterpy_kf", "gtsam_fixed_lag"]
QUIET_HEADSET = dict(noise_pos_m=0.0, noise_rot_deg=0.0, reloc_per_min=0.0)
QUIET_MOCAP = dict(noise_pos_m=0.0, noise_rot_deg=0.0, outlier_rate=0.0, dropout_fraction=0.0,
                   latency_jitter_ms=0.0)


def _replay(backend: Backend, user, stride: int = 1):
    """Feed a backend frame by frame with the samples that have arrived; return per-frame
    estimates (NaN before the first)."""
    hs, m = user.headset, user.reference
    backend.reset(user.truth.body_T_eye, 0.0)
    meas = np.flatnonzero(m.measured)
    arr = m.arrival_stamps[meas]
    counts = np.searchsorted(arr, hs.track_T_eye.stamps, side="right")
    out = np.full((len(counts), 4, 4), np.nan)
    when = np.full(len(counts), np.nan)
    prev = 0
    for k, cnt in enumerate(counts):
        backend.add_frame(float(hs.track_T_eye.stamps[k]), hs.track_T_eye.poses[k])
        for j in meas[prev:cnt]:
            backend.add_observation(float(m.capture_stamps[j]), m.world_T_body[j])
        prev = cnt
        est = backend.estimate()
        if est is not None:
            out[k] = est
            when[k] = backend.status().last_t
    return out, when


def _errors(replayed, user, start_s=5.0):
    """Errors against the truth at the instant of the newest measurement: what happened since
    (the ~70 ms of latency) no estimator can know, and the SLAM model's position random walk
    moves the alignment by ~1 mm per frame."""
    est, when = replayed
    ok = np.isfinite(est[:, 0, 0]) & (np.nan_to_num(when) > start_s)
    truth = user.headset.world_T_track.interpolate(when[ok]).poses
    est = est[ok]
    pos = np.linalg.norm(est[:, :3, 3] - truth[:, :3, 3], axis=1)
    yaw = np.degrees(np.abs(np.angle(np.exp(1j * (geo.yaw_of(est) - geo.yaw_of(truth))))))
    return pos, yaw


def _sim(seed=0, duration=120.0, headset=None, mocap=None):
    cfg = SimConfig(duration_s=duration, headset=HeadsetModel(**(headset or {})),
                    mocap=MocapModel(**(mocap or {})))
    return simulate("patrol", cfg, seed=seed).users[0]


def test_drift_defaults_are_the_simulators():
    assert HeadsetModel().drift == DriftModel()


@pytest.mark.parametrize("name", BACKENDS)
def test_noise_free_tracking_of_the_drift_is_tight(name):
    user = _sim(headset=QUIET_HEADSET, mocap=QUIET_MOCAP)
    # a state per sample: within one 0.1 s keyframe the alignment moves by ~2 mm
    extra = {"keyframe_s": 0.005} if name == "gtsam_fixed_lag" else {}
    backend = make_backend(name, {"meas_pos_m": 0.0005, "meas_yaw_deg": 0.05, **extra},
                           HeadsetModel(**QUIET_HEADSET).drift)
    pos, yaw = _errors(_replay(backend, user), user)
    # the alignment drifts by centimetres over the run; the estimate follows within 1.5 mm
    # (95 %): a filter must weigh each exact measurement against the drift it allows
    drift = np.linalg.norm(user.headset.world_T_track.positions[-1]
                           - user.headset.world_T_track.positions[0])
    assert drift > 0.01
    assert np.percentile(pos, 95) < 0.0015 and np.percentile(yaw, 95) < 0.02
    assert backend.status().jumps == ()


@pytest.mark.parametrize("name", BACKENDS)
def test_with_default_noise_within_stated_tolerance(name):
    """Default noise, outliers, dropouts and latency jitter: RMS 3 mm and 0.1 degrees."""
    user = _sim(headset={"reloc_per_min": 0.0})
    backend = make_backend(name)
    pos, yaw = _errors(_replay(backend, user), user)
    assert np.sqrt(np.mean(pos**2)) < 0.003
    assert np.sqrt(np.mean(yaw**2)) < 0.1


@pytest.mark.parametrize("name", BACKENDS)
def test_marker_swaps_are_rejected(name):
    user = _sim(headset={"reloc_per_min": 0.0}, mocap={"outlier_rate": 0.01})
    assert user.reference.outlier.sum() > 50
    backend = make_backend(name)
    pos, _ = _errors(_replay(backend, user), user)
    # 1 % of samples are swaps of ~5 cm / 15 degrees: the estimate stays within ~noise
    assert np.sqrt(np.mean(pos**2)) < 0.003 and np.max(pos) < 0.015
    assert backend.status().rejected >= 0.5 * user.reference.outlier.sum()
    assert backend.status().jumps == ()


@pytest.mark.parametrize("name", BACKENDS)
def test_relocalisation_is_detected_within_a_second(name):
    user = _sim(seed=3, duration=300.0, headset={"reloc_per_min": 1.0, "jump_pos_m": 0.1,
                                                 "jump_yaw_deg": 3.0})
    recoveries = user.headset.recovery_stamps
    assert len(recoveries) >= 2
    backend = make_backend(name)
    est = _replay(backend, user)
    checked = 0
    for t in recoveries:
        # a jump large enough to see (> 5 sigma of a measurement) is found within 1 s
        k = np.searchsorted(user.headset.world_T_track.stamps, t)
        step = np.linalg.norm(user.headset.world_T_track.positions[k]
                              - user.headset.world_T_track.positions[k - 1])
        if step > 0.02:
            jumps = backend.status().jumps
            assert any(t <= j <= t + 1.0 for j in jumps), (t, jumps)
            checked += 1
    assert checked >= 2
    pos, _ = _errors(est, user)
    assert np.median(pos) < 0.003


def test_registry_and_entry_point(monkeypatch):
    from importlib.metadata import EntryPoint

    import coloc_fg.registry as reg

    assert set(BACKENDS) <= set(registry.names())
    with pytest.raises(RegistryError, match="unknown estimator backend 'x'; known: .*gtsam"):
        make_backend("x")
    ep = EntryPoint("lab_kf", "coloc_fg.backends.filterpy_kf:FilterpyKf", "coloc_fg.backends")
    monkeypatch.setattr(reg, "entry_points", lambda group: [ep] if group == ep.group else [])
    monkeypatch.setattr(registry, "_entry_points_read", False)
    assert make_backend("lab_kf").name == "filterpy_kf"


CALIBRATING = ["filterpy_kf", "gtsam_fixed_lag", "graph"]


def _calibrated(name: str, user, drift: DriftModel):
    """body_T_eye, clock offset and the alignment errors (m, deg) a backend ends with, started
    knowing neither (identity, 0): online backends with ``self_calibrate``, the batch graph
    on the whole recording."""
    if name == "graph":
        res = calibrate_graph(user.headset.track_T_eye, user.reference.trajectory(), drift=drift)
        truth = user.headset.world_T_track.interpolate(res.world_T_track.stamps).poses
        est = res.world_T_track.poses
        pos = np.linalg.norm(est[:, :3, 3] - truth[:, :3, 3], axis=1)
        yaw = np.degrees(np.abs(np.angle(np.exp(1j * (geo.yaw_of(est) - geo.yaw_of(truth))))))
        return res.body_T_eye, res.clock_offset_s, pos, yaw
    backend = make_backend(name, {"self_calibrate": True}, drift)
    backend.reset = lambda body_T_eye, offset, reset=backend.reset: reset(np.eye(4), 0.0)
    replayed = _replay(backend, user)
    status = backend.status()
    assert status.calibrations >= 4 and not status.calibration_failures
    # the errors after the last re-calibration (every 10 s, from up to 60 s of history)
    pos, yaw = _errors(replayed, user, start_s=52.0)
    return status.body_T_eye, status.clock_offset_s, pos, yaw


@pytest.mark.parametrize("name", CALIBRATING)
@pytest.mark.parametrize("quiet", [True, False], ids=["noise-free", "default-noise"])
def test_every_backend_recovers_body_T_eye_latency_and_drift(name, quiet):
    """60 s of calibration motion with the SLAM drift on, the mocap clock 137 ms ahead, no
    calibration given. Noise-free: body_T_eye within 1 mm and 0.01 degrees (not exact: a
    keyframe's one state cannot follow the drift within it), clock offset within 0.5 ms,
    alignment RMS 2 mm. Default noise (outliers, dropouts, jitter): 1.5 mm, 0.05 degrees,
    1 ms, alignment RMS 3 mm."""
    headset = {**QUIET_HEADSET} if quiet else {"reloc_per_min": 0.0}
    mocap = {**(QUIET_MOCAP if quiet else {}), "clock_offset_s": 0.137}
    cfg = SimConfig(duration_s=60.0, headset=HeadsetModel(**headset),
                    mocap=MocapModel(**mocap))
    user = simulate("calibration", cfg, seed=1).users[0]
    body_T_eye, offset, pos, yaw = _calibrated(name, user,
                                               cfg.headset.drift)
    t_err, r_err = offset_error(body_T_eye, user.truth.body_T_eye)
    tol = (0.001, 0.01, 0.0005, 0.002) if quiet else (0.0015, 0.05, 0.001, 0.003)
    assert t_err < tol[0] and r_err < tol[1]
    assert abs(offset - 0.137) < tol[2]
    assert len(pos) > 10 and np.sqrt(np.mean(pos**2)) < tol[3]
    assert np.sqrt(np.mean(yaw**2)) < 0.1


def test_a_failing_smoother_is_one_line_naming_the_backend(monkeypatch):
    """gtsam's message of an ill-posed system spans lines; the error says its first sentence
    on one (found by tests/test_config_fuzz.py: a drift of 1e9 degrees per metre)."""
    import gtsam

    def fail(*_):
        raise RuntimeError("\nIndeterminate linear system detected while working near "
                           "variable\n0 (Symbol: 0).\n\nThrown when a linear system is "
                           "ill-posed.")

    monkeypatch.setattr(gtsam.IncrementalFixedLagSmoother, "update", fail)
    user = _sim(duration=5.0)
    with pytest.raises(ColocError) as info:
        _replay(make_backend("gtsam_fixed_lag"), user)
    assert str(info.value) == ("gtsam_fixed_lag: the smoother failed (Indeterminate linear "
                               "system detected while working near variable 0 (Symbol: 0)); "
                               "check the backend's params")
