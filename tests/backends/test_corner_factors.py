"""Corner reprojection factors: their Jacobians against numerical ones, and the fixed-lag
backend on corners recovering the alignment, and the calibration's tilt and clock errors,
from a simulated headset camera."""

import dataclasses
import functools

import gtsam
import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.backends import DriftModel, make_backend
from coloc_fg.backends.adaptive import CORNER_SIGMA_RANGE_PX
from coloc_fg.backends.corner_factors import Capture, Unknown, corner_factor, reprojection
from coloc_fg.corners import CornerView
from coloc_fg.errors import ConfigError
from coloc_fg.factors import RobustLoss, robust_weights
from coloc_fg.sim import HeadsetModel, SimConfig, simulate
from coloc_fg.sim.camera import EYE_R_OPENCV, ArucoModel
from coloc_fg.sim.detection_model import DetectionModel
from coloc_fg.sim.room_cameras import RoomCameras

STILL = dict(pos_rw_per_sqrt_s=0.0, pos_rw_per_sqrt_m=0.0, yaw_rw_per_sqrt_s_deg=0.0,
             yaw_rw_per_sqrt_m_deg=0.0, noise_pos_m=0.0, noise_rot_deg=0.0, reloc_per_min=0.0)
#: a detector that finds every marker in view with its exact corners
EXACT = DetectionModel(sigma_at_side_px=(1e-9,) * 8, blur=0.0, wrong_angle_deg=1e3)


def _scene(seed=0):
    rng = np.random.default_rng(seed)
    world_T_track = geo.pose_from_xyz_yaw(rng.normal(0, 0.3, 3), rng.uniform(-np.pi, np.pi))
    track_T_eye = geo.make_pose(geo.euler_zyx(*rng.normal(0, 0.3, 3)), [0.1, 0.0, 1.6])
    eye_T_camera = geo.make_pose(EYE_R_OPENCV, [0.06, 0.0, 0.02])
    tilt = geo.exp(rng.normal(0, 0.01, 6))
    world_T_camera = world_T_track @ track_T_eye @ tilt @ eye_T_camera
    points = geo.transform_points(world_T_camera, rng.uniform([-1, -1, 1], [1, 1, 4], (6, 3)))
    capture = Capture(geo.inverse(track_T_eye), rng.normal(0, 1.0, 6),
                      geo.inverse(eye_T_camera), np.array([800.0, 790.0]))
    return world_T_track, tilt, capture, points, rng.normal(0, 0.2, (6, 2))


def _numerical(miss, pose, h=1e-6):
    """d miss / d xi (K, 2, 6) by central differences along gtsam's retraction."""
    cols = [(miss(gtsam.Pose3(pose).retract(step).matrix())
             - miss(gtsam.Pose3(pose).retract(-step).matrix())) / (2 * h)
            for step in np.eye(6) * h]
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("seed", range(4))
def test_the_jacobians_are_the_numerical_ones(seed):
    world_T_track, tilt, capture, points, seen = _scene(seed)
    dt, h = 0.004, 1e-6
    _, d_x, d_tilt, d_dt = reprojection(world_T_track, tilt, dt, capture, points, seen)
    num_x = _numerical(lambda x: reprojection(x, tilt, dt, capture, points, seen)[0],
                       world_T_track)
    num_tilt = _numerical(lambda t: reprojection(world_T_track, t, dt, capture, points,
                                                 seen)[0], tilt)
    num_dt = (reprojection(world_T_track, tilt, dt + h, capture, points, seen)[0]
              - reprojection(world_T_track, tilt, dt - h, capture, points, seen)[0]) / (2 * h)
    for jac, num in ((d_x, num_x), (d_tilt, num_tilt), (d_dt[..., 0], num_dt)):
        assert np.allclose(jac, num, rtol=0, atol=1e-6 * np.abs(num).max())


def _seen(world_T_track, tilt, dt, capture, points):
    """Where the camera sees the points (normalised), its eye moved on by ``dt``."""
    eye_T_track = capture.eye_T_track
    moved = geo.exp(-dt * capture.velocity)  # to first order in the translation, as modelled
    moved[:3, 3] = -dt * capture.velocity[3:]
    camera_T_world = capture.body_T_eye @ geo.inverse(tilt) @ moved @ eye_T_track \
        @ geo.inverse(world_T_track)
    p = geo.transform_points(camera_T_world, points)
    return p[:, :2] / p[:, 2:]


@pytest.mark.parametrize("dt", [0.0, 0.004])
def test_a_corner_where_it_was_seen_misses_by_nothing(dt):
    world_T_track, tilt, capture, points, _ = _scene()
    seen = _seen(world_T_track, tilt, dt, capture, points)
    assert np.allclose(reprojection(world_T_track, tilt, dt, capture, points, seen)[0], 0,
                       atol=1e-9)


@pytest.mark.parametrize("loss", list(RobustLoss))
def test_the_weights_are_gtsams(loss):
    norms = np.linspace(0.0, 20.0, 81)
    est = (gtsam.noiseModel.mEstimator.Huber.Create(1.345) if loss == RobustLoss.HUBER
           else gtsam.noiseModel.mEstimator.Cauchy.Create(1.0))
    assert np.allclose(robust_weights(loss, norms), [est.weight(n) for n in norms])


@pytest.mark.parametrize("loss", list(RobustLoss))
def test_the_factor_whitens_and_weighs_each_corner_on_every_key(loss):
    world_T_track, tilt, capture, points, _ = _scene()
    seen = _seen(world_T_track, tilt, 0.003, capture, points)
    seen += np.random.default_rng(1).normal(0, 0.2 / 800, seen.shape)  # 0.2 px
    seen[2] += 0.05  # one corner 40 px off: an outlier
    values = gtsam.Values()
    values.insert(0, gtsam.Pose3(world_T_track))
    values.insert(1, gtsam.Pose3(tilt))
    values.insert(2, np.array([0.003]))
    factor = corner_factor(0, CornerView(points, seen, capture.focal_px), capture,
                           Unknown(1), Unknown(2), 0.5, loss)
    assert list(factor.keys()) == [0, 1, 2]
    r, d_x, d_tilt, d_dt = reprojection(world_T_track, tilt, 0.003, capture, points, seen)
    root = np.sqrt(robust_weights(loss, np.linalg.norm(r / 0.5, axis=1)))
    assert root[2] < 0.3 and np.all(np.delete(root, 2) > 0.8)
    np.testing.assert_allclose(factor.unwhitenedError(values).reshape(-1, 2),
                               r / 0.5 * root[:, None])
    A = factor.linearize(values).jacobian()[0]
    assert A.shape == (2 * len(points), 13)
    np.testing.assert_allclose(A[:, :6], (d_x * (root / 0.5)[:, None, None]).reshape(-1, 6))
    np.testing.assert_allclose(A[:, 6:12],
                               (d_tilt * (root / 0.5)[:, None, None]).reshape(-1, 6))
    np.testing.assert_allclose(A[:, 12], (d_dt[..., 0] * (root / 0.5)[:, None]).ravel())
    # known values are not keys: the tilt and the clock as given
    view = CornerView(points, seen, capture.focal_px)
    assert list(corner_factor(0, view, capture, tilt, 0.003, 0.5, loss).keys()) == [0]
    held = corner_factor(0, view, capture, Unknown(1), 0.003, 0.5, loss)
    assert list(held.keys()) == [0, 1]
    np.testing.assert_allclose(held.unwhitenedError(values), factor.unwhitenedError(values))


@functools.cache  # the users are immutable; each serves several tests
def _session(noise: bool, seed=0, scenario="multi_user"):
    aruco = ArucoModel(**({} if noise else dict(detection=EXACT, latency_jitter_ms=0.0,
                                                exposure_ms=0.0)))
    cfg = SimConfig(duration_s=60.0, headset=HeadsetModel(**({} if noise else STILL)),
                    reference="aruco", aruco=aruco)
    return simulate(scenario, cfg, seed=seed, users=[0]).users[0]


def _replay(backend, user, body_T_eye, clock_offset_s):
    """Feed the backend frame by frame; the position errors [m] of its estimates after 5 s,
    against the truth at the newest measurement's instant."""
    hs, samples = user.headset, user.reference.samples(body_T_eye)
    backend.reset(body_T_eye, clock_offset_s)
    counts = np.searchsorted(samples.arrival_stamps, hs.track_T_eye.stamps, side="right")
    positions, stamps, prev = [], [], 0
    for k, count in enumerate(counts):
        backend.add_frame(float(hs.track_T_eye.stamps[k]), hs.track_T_eye.poses[k])
        for j in range(prev, count):
            corners = {"corners": samples.corners.view(j)} \
                if samples.corners is not None and backend.wants_corners() else {}
            backend.add_observation(float(samples.capture_stamps[j]), samples.world_T_body[j],
                                    **corners)
        prev = count
        est, last = backend.estimate(), backend.status().last_t
        if est is not None and last > 5.0:
            positions.append(est[:3, 3])
            stamps.append(last)
    if not stamps:
        return np.zeros(0)
    # the truth at every instant at once (one interpolation per frame took over half the time)
    truth = hs.world_T_track.interpolate(np.array(stamps)).poses[:, :3, 3]
    return np.linalg.norm(np.array(positions) - truth, axis=1)


def _miscalibrated(user, tilt_deg: float):
    """The camera's offset turned by ``tilt_deg`` about the camera's x axis (a pitch)."""
    turn = np.eye(4)
    turn[:3, :3] = geo.exp(np.r_[np.radians(tilt_deg), 0, 0, 0, 0, 0])[:3, :3]
    return turn @ user.truth.body_T_eye


BACKENDS = ["gtsam_fixed_lag", "filterpy_kf"]


@pytest.mark.parametrize("name", BACKENDS)
def test_noise_free_corners_recover_the_alignment_and_mend_the_calibration(name):
    """A still alignment, exact corners: the corners put it within 1 mm (worst; 0.3 mm on
    average) although the calibration is 0.2 degrees and 5 ms off, and mend both, where the
    poses on the same calibration are off by more than 3 mm on average (measured: 0.22 mm on
    average with either backend, 0.92 mm at worst with the graph's, 0.99 with the filter's)."""
    user = _session(noise=False)
    backend = assert_the_corners_mend(name, user, _miscalibrated(user, 0.2), 0.0003)
    assert backend.corners_added > 10_000


def assert_the_corners_mend(name, user, body_T_eye, mean_m):
    """The corners on the calibration ``body_T_eye`` and a clock 5 ms off put a still
    alignment within 1 mm (worst) and ``mean_m`` on average, and mend the offset to 0.01
    degrees and the clock to 0.2 ms, where the poses on the same calibration are off by more
    than 3 mm on average; the backend ``name`` on the corners."""
    backend = make_backend(name, {"factors": "corners"}, DriftModel())
    err = _replay(backend, user, body_T_eye, 0.005)
    assert err.max() < 0.001 and err.mean() < mean_m
    s = backend.status()
    mended = geo.inverse(s.body_T_eye) @ user.truth.body_T_eye
    assert np.degrees(geo.rotation_angle(mended)) < 0.01
    assert abs(s.clock_offset_s) < 0.0002
    poses = _replay(make_backend(name, {}, DriftModel()), user, body_T_eye, 0.005)
    assert poses.mean() > 0.003
    return backend


#: the backends with the corners and the noise held (gtsam_fixed_lag: a state per image)
EXACT_BACKENDS = [("gtsam_fixed_lag", {"keyframe_s": 0.005}), ("filterpy_kf", {})]


@pytest.mark.parametrize("name, params", EXACT_BACKENDS)
def test_noise_free_corners_with_the_truth_are_exact(name, params):
    user = _session(noise=False)
    backend = make_backend(name, {"factors": "corners", "adaptive": False, **params},
                           DriftModel())
    assert _replay(backend, user, user.truth.body_T_eye, 0.0).max() < 2e-5


@pytest.mark.parametrize("name", BACKENDS)
@pytest.mark.parametrize("seed", range(2))
def test_noisy_corners_are_as_close_as_poses(name, seed):
    """Detector noise, SLAM drift and jitter, the true calibration: the corners' mean and
    95th-percentile errors within 10 % of the poses' (or below them), with either backend
    (measured, corners over poses: the graph 0.90-0.92 and 0.92-0.95, the filter 0.74-0.90
    and 0.69-0.87)."""
    user = _session(noise=True, seed=seed)
    errors = [_replay(make_backend(name, params, None), user,
                      user.truth.body_T_eye, 0.0)
              for params in ({}, {"factors": "corners", "corner_sigma_px": 1.0})]
    poses, corners = errors
    assert corners.mean() < 1.1 * poses.mean()
    assert np.percentile(corners, 95) < 1.1 * np.percentile(poses, 95)


@functools.cache  # the users are immutable; each serves both backends
def _pixels_only(setup: str, seed: int):
    """A still headset without jitter, the detector's noise only (the room cameras exactly
    calibrated)."""
    exact = RoomCameras(pose_error_m=0.0, pose_error_deg=0.0)
    cfg = SimConfig(duration_s=60.0, headset=HeadsetModel(**STILL), reference="aruco",
                    aruco=ArucoModel(setup=setup, latency_jitter_ms=0.0, exposure_ms=0.0,
                                     room=exact))
    return simulate("multi_user", cfg, seed=seed, users=[0]).users[0]


@pytest.mark.parametrize("setup, least", [("headset_camera", 1.5), ("room_cameras", 1.1)])
@pytest.mark.parametrize("backend", ["gtsam_fixed_lag", "filterpy_kf"])
@pytest.mark.parametrize("seed", range(2))
def test_poses_weighed_by_their_pnp_covariance_win_where_only_the_pixels_are_noisy(
        setup, least, backend, seed):
    """A still headset without jitter, the true calibration (the room cameras' too), the
    detector's noise only: each pose weighed by its own covariance (``pose_noise: pnp``; a
    fused pose by its cameras' corners) is at least ``least`` times closer than every pose
    weighed alike (the learned noise), mean and 95th percentile (measured: 2.4-4.4x with the
    headset camera, 1.2-1.7x with the room cameras). On the paper's protocol it is not
    better (``configs/sweeps/pose_noise.yaml``, the README)."""
    user = _pixels_only(setup, seed)
    learned, pnp = (_replay(make_backend(backend, params, None), user, user.truth.body_T_eye,
                            0.0) for params in ({}, {"pose_noise": "pnp"}))
    assert least * pnp.mean() < learned.mean()
    assert least * np.percentile(pnp, 95) < np.percentile(learned, 95)


def test_a_gap_longer_than_the_lag_keeps_the_session_states():
    """No image for 5 s (the lag is 2 s): the tilt and the clock stay in the smoother and
    the alignment picks up after the gap."""
    user = _session(noise=True)
    ref = user.reference
    gap = (ref.arrival_stamps > 20.0) & (ref.arrival_stamps < 25.0)
    blind = dataclasses.replace(ref, world_T_body=np.where(gap[:, None, None], np.nan,
                                                           ref.world_T_body))
    user = dataclasses.replace(user, reference=blind)
    backend = make_backend("gtsam_fixed_lag", {"factors": "corners"}, None)
    err = _replay(backend, user, user.truth.body_T_eye, 0.0)
    assert backend.tilt is not None and backend.dt is not None
    assert np.percentile(err, 95) < 0.01


@pytest.mark.parametrize("name", BACKENDS)
def test_mocap_measurements_still_enter_as_poses(name):
    cfg = SimConfig(duration_s=20.0)
    user = simulate("patrol", cfg, seed=0).users[0]
    assert user.reference.samples(user.truth.body_T_eye).corners is None
    backend = make_backend(name, {"factors": "corners"}, None)
    assert np.percentile(_replay(backend, user, user.truth.body_T_eye, 0.0), 95) < 0.005
    assert backend.corners_added == 0


@pytest.mark.parametrize("params, message", [
    ({"factors": "edges"}, "factors: expected one of 'pose', 'corners'"),
    ({"corner_sigma_px": 0.0}, "corner_sigma_px"),
    ({"pose_noise": "corners"}, "pose_noise: expected one of 'learned', 'pnp'"),
    ({"tilt_sigma_deg": 20.0}, "tilt_sigma_deg"),
    ({"clock_sigma_ms": -1.0}, "clock_sigma_ms"),
    ({"camera_sigma_m": 0.0}, "camera_sigma_m"),
    ({"camera_sigma_deg": 11.0}, "camera_sigma_deg"),
    ({"factors": "corners", "self_calibrate": True}, "do not go together"),
    ({"corner_noise": "guessed"}, "corner_noise: expected one of 'fixed', 'learned'"),
    ({"corner_noise": "learned"}, "corner_noise 'learned' needs the corners"),
])
@pytest.mark.parametrize("name", BACKENDS)
def test_bad_corner_settings_are_refused(name, params, message):
    with pytest.raises(ConfigError, match=message):
        make_backend(name, params)


#: a detector whose corners are off by 0.5 px per axis, each on its own, wherever they are
HALF_PX = DetectionModel(sigma_at_side_px=(0.5,) * 8, angle_gain=(1.0,) * 7, blur=0.0,
                         wrong_angle_deg=1e3, projective_fraction=0.25)


@functools.cache  # the user is immutable; it serves both backends
def _half_px_session():
    cfg = SimConfig(duration_s=60.0, headset=HeadsetModel(**STILL), reference="aruco",
                    aruco=ArucoModel(detection=HALF_PX, latency_jitter_ms=0.0,
                                     exposure_ms=0.0))
    return simulate("multi_user", cfg, seed=0, users=[0]).users[0]


@pytest.mark.parametrize("name", BACKENDS)
def test_the_corners_sigma_learned_is_the_detectors(name):
    """``corner_noise: learned``, a still headset without jitter, the true calibration: the
    sigma learned from the corners' misses is the detector's, 0.5 px, within 2 % (measured:
    0.4997 px with the graph, 0.4995 with the filter); with exact corners it is the floor,
    and the alignment is exact (within 20 um)."""
    user = _half_px_session()
    backend = make_backend(name, {"factors": "corners", "corner_noise": "learned"}, None)
    _replay(backend, user, user.truth.body_T_eye, 0.0)
    assert backend.corner_sigma.fits > 5
    assert abs(backend.status().corner_sigma_px / 0.5 - 1.0) < 0.02
    exact = _session(noise=False)
    params = dict(EXACT_BACKENDS)[name]
    backend = make_backend(name, {"factors": "corners", "corner_noise": "learned",
                                  "adaptive": False, **params}, DriftModel())
    assert _replay(backend, exact, exact.truth.body_T_eye, 0.0).max() < 2e-5
    assert backend.status().corner_sigma_px == CORNER_SIGMA_RANGE_PX[0]
