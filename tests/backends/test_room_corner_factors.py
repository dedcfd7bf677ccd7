"""Corner reprojection factors on fixed cameras in the room that see a cube of markers on the
headset (``room_cameras``): their Jacobians against numerical ones, and the fixed-lag backend
on their corners recovering the alignment, and the cube's tilt and the clock's error."""

import functools

import gtsam
import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.backends import DriftModel, make_backend
from coloc_fg.backends.corner_factors import (
    Capture,
    Unknown,
    corner_factor,
    level_alignment,
    reprojection,
)
from coloc_fg.corners import CornerView
from coloc_fg.factors import RobustLoss
from coloc_fg.sim import HeadsetModel, SimConfig, simulate
from coloc_fg.sim.camera import ArucoModel
from coloc_fg.sim.room_cameras import RoomCameras
from coloc_fg.sim.scenario import room_rig

from .test_corner_factors import (
    BACKENDS,
    EXACT,
    EXACT_BACKENDS,
    STILL,
    _numerical,
    _replay,
    assert_the_corners_mend,
)


def _looking_at(position, target):
    z = (target - position) / np.linalg.norm(target - position)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return geo.make_pose(np.column_stack([x, np.cross(z, x), z]), position)


def _scene(seed=0):
    """A cube on a headset and eight fixed cameras around it, each seeing one corner."""
    rng = np.random.default_rng(seed)
    world_T_track = geo.pose_from_xyz_yaw(rng.normal(0, 0.3, 3), rng.uniform(-np.pi, np.pi))
    track_T_eye = geo.make_pose(geo.euler_zyx(*rng.normal(0, 0.3, 3)), [0.1, 0.0, 1.6])
    eye_T_cube = geo.make_pose(geo.euler_zyx(*rng.normal(0, 0.1, 3)), [-0.03, 0.0, 0.16])
    tilt = geo.exp(rng.normal(0, 0.01, 6))
    world_T_cube = world_T_track @ track_T_eye @ tilt @ eye_T_cube
    points = rng.uniform(-0.08, 0.08, (8, 3))
    centre = world_T_cube[:3, 3]
    cameras = np.array([geo.inverse(_looking_at(centre + rng.normal(0, 2, 3) + [0, 0, 3],
                                                centre)) for _ in points])
    capture = Capture(geo.inverse(track_T_eye), rng.normal(0, 1.0, 6),
                      geo.inverse(eye_T_cube), np.array([800.0, 790.0]))
    return world_T_track, tilt, capture, points, rng.normal(0, 0.2, (8, 2)), cameras


@pytest.mark.parametrize("seed", range(4))
def test_the_jacobians_are_the_numerical_ones(seed):
    world_T_track, tilt, capture, points, seen, cameras = _scene(seed)
    dt, h = 0.004, 1e-6

    def miss(x=world_T_track, t=tilt, d=dt):
        return reprojection(x, t, d, capture, points, seen, cameras)[0]

    _, d_x, d_tilt, d_dt = reprojection(world_T_track, tilt, dt, capture, points, seen,
                                        cameras)
    num_x = _numerical(lambda x: miss(x=x), world_T_track)
    num_tilt = _numerical(lambda t: miss(t=t), tilt)
    num_dt = (miss(d=dt + h) - miss(d=dt - h)) / (2 * h)
    for jac, num in ((d_x, num_x), (d_tilt, num_tilt), (d_dt[..., 0], num_dt)):
        assert np.allclose(jac, num, rtol=0, atol=1e-6 * np.abs(num).max())


@pytest.mark.parametrize("dt", [0.0, 0.004])
def test_a_corner_where_it_was_seen_misses_by_nothing(dt):
    world_T_track, tilt, capture, points, _, cameras = _scene()
    w, v = capture.velocity[:3], capture.velocity[3:]
    moved = geo.exp(np.r_[dt * w, 0.0, 0.0, 0.0])  # as modelled: to first order in v
    moved[:3, 3] = moved[:3, :3] @ (dt * v)
    world_T_cube = world_T_track @ geo.inverse(capture.eye_T_track) @ moved @ tilt \
        @ geo.inverse(capture.body_T_eye)
    p = np.einsum("kij,kj->ki", cameras[:, :3, :3],
                  geo.transform_points(world_T_cube, points)) + cameras[:, :3, 3]
    miss = reprojection(world_T_track, tilt, dt, capture, points, p[:, :2] / p[:, 2:],
                        cameras)[0]
    assert np.allclose(miss, 0, atol=1e-9)


def test_the_factor_on_refined_cameras_has_their_jacobians():
    """The factor on two of the cameras' corrections (the others as calibrated): each
    correction's Jacobian, on its own corners' rows only, is the numerical one of the factor's
    error (a sigma so wide the loss weighs every corner 1)."""
    world_T_track, tilt, capture, points, seen, cameras = _scene(1)
    view = CornerView(points, seen, capture.focal_px, cameras, np.arange(len(points)))
    rng = np.random.default_rng(2)
    values = gtsam.Values()
    values.insert(0, gtsam.Pose3(world_T_track))
    corrections = {0: geo.exp(rng.normal(0, 0.01, 6)), 3: geo.exp(rng.normal(0, 0.01, 6))}
    for c, correction in corrections.items():
        values.insert(10 + c, gtsam.Pose3(correction))
    factor = corner_factor(0, view, capture, tilt, 0.0, 1e4, RobustLoss.HUBER,
                           {c: Unknown(10 + c) for c in corrections})
    assert list(factor.keys()) == [0, 10, 13]
    A = factor.linearize(values).jacobian()[0]  # the factor's own error is whitened

    def error_at(c, pose):
        moved = gtsam.Values(values)
        moved.update(10 + c, gtsam.Pose3(pose))
        return factor.unwhitenedError(moved).reshape(-1, 2)

    for j, (c, correction) in enumerate(corrections.items()):
        num = _numerical(lambda k, c=c: error_at(c, k), correction).reshape(-1, 6)
        cols = A[:, 6 + 6 * j: 12 + 6 * j]
        assert np.allclose(cols, num, rtol=0, atol=1e-5 * np.abs(num).max())
        rows = np.repeat(np.arange(len(points)) == c, 2)
        assert np.abs(num[rows]).max() > 1e-2 and np.all(cols[~rows] == 0)
    # as calibrated, the miss is reprojection's
    plain = gtsam.Values()
    plain.insert(0, gtsam.Pose3(world_T_track))
    for c in corrections:
        plain.insert(10 + c, gtsam.Pose3())
    np.testing.assert_allclose(factor.unwhitenedError(plain) * 1e4,
                               reprojection(world_T_track, tilt, 0.0, capture, points, seen,
                                            cameras)[0].ravel())


@functools.cache  # the users are immutable; the noise-free one serves three tests
def _session(noise: bool, seed=0, scenario="multi_user"):
    """30 s of a user (each check below holds with a margin; 60 s took twice the time)."""
    exact = RoomCameras(pose_error_m=0.0, pose_error_deg=0.0)
    aruco = ArucoModel(setup="room_cameras", **({} if noise else dict(
        detection=EXACT, latency_jitter_ms=0.0, exposure_ms=0.0, room=exact)))
    cfg = SimConfig(duration_s=30.0, headset=HeadsetModel(**({} if noise else STILL)),
                    reference="aruco", aruco=aruco)
    return simulate(scenario, cfg, seed=seed, users=[0]).users[0]


def test_the_stream_keeps_each_corner_with_the_camera_that_saw_it():
    """Exact corners, exactly calibrated cameras: every corner a pose rests on is where its
    camera sees the cube's point, and the pose's markers are the corners' (four each)."""
    user = _session(noise=False)
    ref = user.reference
    corners = ref.corners
    assert corners is not None and corners.cameras.shape == (4, 4, 4)
    measured = np.flatnonzero(ref.measured)
    assert len(measured) > 0.8 * len(ref.measured)  # most image sets give a pose
    for k in measured[::50]:
        view = corners.view(k)
        assert len(view.points_xyz) == 4 * ref.markers[k]
        p = np.einsum("kij,kj->ki", view.camera_T_world[:, :3, :3],
                      geo.transform_points(ref.world_T_body[k], view.points_xyz)) \
            + view.camera_T_world[:, :3, 3]
        assert np.abs(p[:, :2] / p[:, 2:] - view.normalised).max() * 800 < 0.01
    assert set(np.unique(corners.camera)) == {0, 1, 2, 3}
    assert all(corners.view(k) is None for k in np.flatnonzero(~ref.measured))


@pytest.mark.parametrize("name, params", EXACT_BACKENDS)
def test_noise_free_corners_with_the_truth_are_exact(name, params):
    user = _session(noise=False)
    backend = make_backend(name, {"factors": "corners", "adaptive": False, **params},
                           DriftModel())
    assert _replay(backend, user, user.truth.body_T_eye, 0.0).max() < 2e-5
    assert backend.corners_added > 10_000


@pytest.mark.parametrize("name", BACKENDS)
def test_noise_free_corners_recover_the_alignment_and_mend_the_calibration(name):
    """A still alignment, exact corners: with the cube's offset turned 0.5 degrees about the
    eye (in roll and pitch, what the tilt corrects) and the clock 5 ms off, the corners put
    the alignment within 1 mm (worst; 0.1 mm on average) and mend both, where the poses on
    the same calibration are off by more than 3 mm on average (measured, 30 s: 0.10 and 0.03
    mm with the graph, 0.06 and 0.02 with the filter; the poses 4.4 and 5.3 mm)."""
    user = _session(noise=False)
    turn = geo.exp(np.radians([0.3, 0.4, 0.0]).tolist() + [0.0, 0.0, 0.0])
    assert_the_corners_mend(name, user, user.truth.body_T_eye @ turn, 0.0001)


@pytest.mark.parametrize("name", BACKENDS)
@pytest.mark.parametrize("seed", range(2))
def test_noisy_corners_are_closer_than_the_poses(name, seed):
    """Detector noise, the cameras' calibration error (1 mm / 0.05 degrees), SLAM drift and
    jitter, the true offset: the corners, the cameras refined, at least 1.5x closer than the
    poses, mean and 95th percentile (measured: the graph 3.1-3.5x and 2.4-3.5x, the filter
    3.4-3.8x and 3.4-3.7x)."""
    user = _session(noise=True, seed=seed)
    poses, corners = (_replay(make_backend(name, params, None), user,
                              user.truth.body_T_eye, 0.0)
                      for params in ({}, {"factors": "corners", "corner_sigma_px": 1.0}))
    assert 1.5 * corners.mean() < poses.mean()
    assert 1.5 * np.percentile(corners, 95) < np.percentile(poses, 95)


@functools.cache  # the user is immutable; it serves both backends
def _cameras_off():
    """Exact corners, a still headset, the cameras 2 mm / 0.1 degrees off, 30 s; the user and
    the rig (the cameras' true and calibrated poses)."""
    off = RoomCameras(pose_error_m=0.002, pose_error_deg=0.1)
    aruco = ArucoModel(setup="room_cameras", detection=EXACT, latency_jitter_ms=0.0,
                       exposure_ms=0.0, room=off)
    cfg = SimConfig(duration_s=30.0, headset=HeadsetModel(**STILL), reference="aruco",
                    aruco=aruco)
    return simulate("multi_user", cfg, seed=0, users=[0]).users[0], room_rig(aruco, 0)


@pytest.mark.parametrize("name", BACKENDS)
def test_the_corners_mend_the_cameras_calibration(name):
    """Exact corners, a still headset, the cameras' room poses calibrated 2 mm / 0.1 degrees
    off (sigma per axis): refining the cameras (``refine_cameras``, the default) puts the
    alignment at least 3x closer than the corners on the cameras as calibrated (measured,
    30 s: 2.8 vs 12.9 mm on average with the graph, 2.7 vs 12.9 with the filter) and takes
    the cameras' rotation errors down by at least half on average (measured: 0.16 to 0.027
    degrees with the graph, to 0.023 with the filter)."""
    user, rig = _cameras_off()
    refined = make_backend(name, {"factors": "corners"}, DriftModel())
    as_calibrated = make_backend(name, {"factors": "corners", "refine_cameras": False},
                                 DriftModel())
    err, held = (_replay(b, user, user.truth.body_T_eye, 0.0)
                 for b in (refined, as_calibrated))
    assert 3 * err.mean() < held.mean() and err.max() < held.max()
    assert as_calibrated.camera_corrections == {}
    assert sorted(refined.camera_corrections) == [0, 1, 2, 3]
    before, after = [], []
    for c, correction in refined.camera_corrections.items():
        calibrated = geo.inverse(rig.calibrated_world_T_camera[c])
        true = geo.inverse(rig.world_T_camera[c])
        before.append(geo.rotation_angle(true @ geo.inverse(calibrated)))
        after.append(geo.rotation_angle(true @ geo.inverse(correction @ calibrated)))
    assert np.mean(after) < 0.5 * np.mean(before)


def test_the_corners_level_alignment_is_where_they_were_seen():
    """Exact corners of a level alignment: two Gauss-Newton steps from 2 cm and 1 degree
    off put it back within a micrometre (and a micro-degree)."""
    world_T_track, _, capture, points, _, cameras = _scene(3)
    world_T_track = geo.pose_from_xyz_yaw(world_T_track[:3, 3], geo.heading(world_T_track))
    world_T_cube = world_T_track @ geo.inverse(capture.eye_T_track) \
        @ geo.inverse(capture.body_T_eye)
    p = np.einsum("kij,kj->ki", cameras[:, :3, :3],
                  geo.transform_points(world_T_cube, points)) + cameras[:, :3, 3]
    view = CornerView(points, p[:, :2] / p[:, 2:], capture.focal_px, cameras,
                      np.arange(len(points)))
    start = world_T_track @ geo.make_pose(geo.rot_z(np.radians(1.0)), [0.02, -0.01, 0.01])
    xyz, yaw = level_alignment(start, np.eye(4), 0.0, capture, view)
    assert np.abs(xyz - world_T_track[:3, 3]).max() < 1e-6
    assert abs(geo.wrap_angle(yaw - geo.heading(world_T_track))) < np.radians(1e-6)


@functools.cache  # the user is immutable; it serves both backends
def _gate_session():
    off = RoomCameras(pose_error_m=0.003, pose_error_deg=0.15)
    cfg = SimConfig(duration_s=60.0, reference="aruco",
                    aruco=ArucoModel(setup="room_cameras", room=off))
    return simulate("multi_user", cfg, seed=0, users=[0]).users[0]


@pytest.mark.parametrize("name", BACKENDS)
def test_the_corners_are_gated_on_the_cameras_as_refined(name):
    """The cameras 3 mm / 0.15 degrees off: the fused pose rests on them as calibrated, the
    refined corners on them as refined. Gated by the corners' own level alignment, the
    corners reject fewer measurements than the poses' gate does on the same session (measured:
    57 against 93 with the graph, 57 against 152 with the filter; the graph's corners gated by
    the fused pose, 179, and 68 false relocalisations in a 115 s multi-user run of
    configs/aruco_room_cameras.yaml)."""
    user = _gate_session()
    poses, corners = (make_backend(name, params, None)
                      for params in ({}, {"factors": "corners"}))
    for backend in (poses, corners):
        _replay(backend, user, user.truth.body_T_eye, 0.0)
    assert corners.rejected < poses.rejected and corners.jumps == []
