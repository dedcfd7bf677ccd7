import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from coloc_fg import geometry as geo

from .conftest import random_poses


def test_inverse_and_compose_are_exact(rng):
    poses = random_poses(rng, 50)
    np.testing.assert_allclose(geo.compose(poses, geo.inverse(poses)),
                               np.broadcast_to(np.eye(4), poses.shape), atol=1e-12)


def test_exp_log_round_trip_including_small_and_large_angles(rng):
    xi = rng.normal(0, 1, (100, 6))
    norms = np.linalg.norm(xi[:, :3], axis=1, keepdims=True)
    xi[:, :3] *= np.minimum(1.0, 3.0 / norms)  # log returns angles in [0, pi]
    xi = np.vstack([xi, np.zeros((1, 6)),
                    np.r_[1e-9, 0, 0, 1, 2, 3], np.r_[0, 0, 3.1, 1, 0, 0]])
    np.testing.assert_allclose(geo.log(geo.exp(xi)), xi, atol=1e-9)
    poses = random_poses(rng, 30)
    np.testing.assert_allclose(geo.exp(geo.log(poses)), poses, atol=1e-10)


def test_exp_known_case_matches_screw_motion():
    # a quarter turn about z with unit translation along x in the tangent space
    pose = geo.exp(np.array([0, 0, np.pi / 2, 1.0, 0, 0]))
    np.testing.assert_allclose(pose[:3, :3], Rotation.from_euler("z", 90, degrees=True)
                               .as_matrix(), atol=1e-12)
    # V @ (1,0,0) for theta = pi/2 about z: (sin t / t, (1 - cos t) / t, 0)
    t = np.pi / 2
    np.testing.assert_allclose(pose[:3, 3], [np.sin(t) / t, (1 - np.cos(t)) / t, 0], atol=1e-12)


def test_exp_matches_gtsam_ordering():
    gtsam = pytest.importorskip("gtsam")
    xi = np.array([0.1, -0.2, 0.3, 1.0, 2.0, -0.5])
    np.testing.assert_allclose(geo.exp(xi), gtsam.Pose3.Expmap(xi).matrix(), atol=1e-12)


def test_interpolation_endpoints_and_midpoint(rng):
    a, b = random_poses(rng, 2)
    np.testing.assert_allclose(geo.interpolate_pairs(a, b, 0.0), a, atol=1e-12)
    np.testing.assert_allclose(geo.interpolate_pairs(a, b, 1.0), b, atol=1e-12)
    mid = geo.interpolate_pairs(a, b, 0.5)
    rel_a = geo.rotation_angle(a[:3, :3].T @ mid[:3, :3])
    rel_b = geo.rotation_angle(mid[:3, :3].T @ b[:3, :3])
    assert rel_a == pytest.approx(rel_b, abs=1e-9)
    np.testing.assert_allclose(mid[:3, 3], (a[:3, 3] + b[:3, 3]) / 2)


def test_yaw_and_level():
    rot = Rotation.from_euler("ZYX", [0.7, 0.2, -0.1]).as_matrix()
    pose = geo.make_pose(rot, [1, 2, 3])
    assert geo.yaw_of(pose) == pytest.approx(0.7)
    roll, pitch = geo.roll_pitch_of(pose)
    assert (roll, pitch) == (pytest.approx(-0.1), pytest.approx(0.2))
    lev = geo.level(pose)
    np.testing.assert_allclose(lev[:3, :3], geo.rot_z(0.7), atol=1e-12)
    np.testing.assert_allclose(lev[:3, 3], [1, 2, 3])


def test_unity_round_trip_and_known_axes(rng):
    poses = random_poses(rng, 20)
    np.testing.assert_allclose(geo.internal_to_unity(geo.unity_to_internal(poses)), poses,
                               atol=1e-12)
    # Unity: x right, y up, z forward -> internal x forward, y left, z up
    p = geo.unity_to_internal(geo.make_pose(np.eye(3), [1.0, 2.0, 3.0]))
    np.testing.assert_allclose(p[:3, 3], [3.0, -1.0, 2.0])
    # a Unity camera yawed 90 degrees to its right (about +y, left-handed: z -> x) looks
    # along Unity +x = internal -y: internal yaw -90 degrees
    unity_yaw_right = Rotation.from_euler("y", 90, degrees=True).as_matrix()
    internal = geo.unity_to_internal(geo.make_pose(unity_yaw_right, np.zeros(3)))
    assert np.degrees(geo.yaw_of(internal)) == pytest.approx(-90.0)
    assert geo.is_rotation(internal[:3, :3])


def test_unity_quaternion_round_trip(rng):
    poses = random_poses(rng, 20)
    pos, quat = geo.internal_to_unity_pos_quat(poses)
    np.testing.assert_allclose(geo.unity_pos_quat_to_internal(pos, quat), poses, atol=1e-12)


def test_qualisys_units_round_trip_and_known_case(rng):
    p = geo.qualisys_to_internal([1000.0, -2000.0, 1500.0], [0, 0, 0, 1])
    np.testing.assert_allclose(p[:3, 3], [1.0, -2.0, 1.5])
    poses = random_poses(rng, 10)
    pos_mm, quat = geo.internal_to_qualisys(poses)
    np.testing.assert_allclose(geo.qualisys_to_internal(pos_mm, quat), poses, atol=1e-12)


def test_plugin_mapping_equals_basis_change_through_unity(rng):
    """QTM (Y-up setup) -> Unity by the plug-in's sign flips, then Unity -> internal, equals
    the direct QTM-Y-up -> internal change of basis."""
    poses_qtm = random_poses(rng, 10)
    pos_mm, quat = geo.to_pos_quat_xyzw(poses_qtm)
    pos_mm = pos_mm * 1000
    u_pos, u_quat = geo.qtm_plugin_to_unity(pos_mm, quat)
    via_unity = geo.unity_pos_quat_to_internal(u_pos, u_quat)
    np.testing.assert_allclose(via_unity, geo.qtm_yup_to_internal(pos_mm, quat), atol=1e-12)
    back_pos, back_quat = geo.unity_to_qtm_plugin(u_pos, u_quat)
    np.testing.assert_allclose(back_pos, pos_mm)
    np.testing.assert_allclose(back_quat, quat)
    # the published known case: (x, y, z) mm -> (-x, y, z) / 1000 m
    p, q = geo.qtm_plugin_to_unity([100.0, 200.0, 300.0], [0.1, 0.2, 0.3, 0.9])
    np.testing.assert_allclose(p, [-0.1, 0.2, 0.3])
    np.testing.assert_allclose(q, [-0.1, 0.2, 0.3, -0.9])


def test_orthonormalize_and_is_rotation(rng):
    rot = random_poses(rng, 5)[:, :3, :3]
    noisy = rot + rng.normal(0, 1e-4, rot.shape)
    assert not np.all(geo.is_rotation(noisy, atol=1e-8))
    fixed = geo.orthonormalize(noisy)
    assert np.all(geo.is_rotation(fixed, atol=1e-10))
    assert not geo.is_rotation(np.diag([1.0, 1.0, -1.0]))


def test_euler_zyx_equals_scipy(rng):
    angles = rng.uniform(-3, 3, (50, 3))
    np.testing.assert_allclose(geo.euler_zyx(angles[:, 0], angles[:, 1], angles[:, 2]),
                               Rotation.from_euler("ZYX", angles).as_matrix(), atol=1e-12)


def test_scalar_yaw_helpers_agree_with_the_stacked_ones():
    rng = np.random.default_rng(4)
    poses = geo.exp(rng.normal(0, 1.0, (20, 6)))
    np.testing.assert_allclose([geo.heading(p) for p in poses], geo.yaw_of(poses))
    angles = rng.uniform(-20, 20, 50)
    wrapped = geo.wrap_angle(angles)
    assert np.all((wrapped >= -np.pi) & (wrapped < np.pi))
    np.testing.assert_allclose(np.exp(1j * wrapped), np.exp(1j * angles))
    assert isinstance(geo.wrap_angle(7.0), float)
    v = rng.normal(0, 1, 3)
    np.testing.assert_allclose(geo.rotate_z(0.4, v), geo.rot_z(0.4) @ v)
