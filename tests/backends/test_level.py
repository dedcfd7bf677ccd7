"""LevelFilter: a marker pose weighed by the covariance its corners give it (``pose_noise:
pnp``)."""

import numpy as np
import pytest

from coloc_fg import geometry as geo


def _pnp_scene(seed):
    """A headset camera 2-4 m from two markers; the eye, the camera's offset from it and the
    corners (4 per marker) in the world."""
    from coloc_fg.sim.camera import EYE_R_OPENCV

    rng = np.random.default_rng(seed)
    track_T_eye = geo.make_pose(geo.euler_zyx(rng.uniform(-np.pi, np.pi), *rng.normal(0, 0.1, 2)),
                                [0.3, -0.2, 1.6])
    camera_T_eye = geo.inverse(geo.make_pose(EYE_R_OPENCV, [0.06, 0.0, 0.02]))
    world_T_track = geo.pose_from_xyz_yaw([1.0, 2.0, 0.0], 0.7)
    world_T_camera = world_T_track @ track_T_eye @ geo.inverse(camera_T_eye)
    square = np.array([[-0.1, 0.1, 0], [0.1, 0.1, 0], [0.1, -0.1, 0], [-0.1, -0.1, 0]])
    centres = [[-0.6, 0.1, rng.uniform(2, 4)], [0.5, -0.2, rng.uniform(2, 4)]]
    in_camera = np.concatenate([square + c for c in centres])
    return track_T_eye, camera_T_eye, world_T_camera, geo.transform_points(world_T_camera,
                                                                            in_camera)


@pytest.mark.parametrize("seed", range(2))
def test_a_pnp_measurement_is_as_uncertain_as_its_covariance_says(seed):
    """Corners with pixel noise, solved by OpenCV's PnP, turned into the level alignment:
    the scatter of 2000 draws is the covariance ``pose_noise: pnp`` gives it (each sigma
    within 5 %, the mean squared Mahalanobis distance within 0.25 of the 4 it should be;
    measured: 3 % and 0.11)."""
    import cv2

    from coloc_fg.backends import make_backend
    from coloc_fg.corners import CornerView

    sigma_px, focal = 0.5, np.array([800.0, 800.0])
    track_T_eye, camera_T_eye, world_T_camera, points = _pnp_scene(seed)
    backend = make_backend("filterpy_kf", {"pose_noise": "pnp", "corner_sigma_px": sigma_px})
    backend.reset(camera_T_eye)
    backend.add_frame(0.0, track_T_eye)
    backend.add_frame(0.01, track_T_eye)
    exact = geo.transform_points(geo.inverse(world_T_camera), points)
    seen = exact[:, :2] / exact[:, 2:]
    K = np.diag([focal[0], focal[1], 1.0])
    rng = np.random.default_rng(100 + seed)
    rvec0 = cv2.Rodrigues(geo.inverse(world_T_camera)[:3, :3])[0]
    tvec0 = geo.inverse(world_T_camera)[:3, 3].reshape(3, 1)
    draws = []
    for _ in range(2000):
        noisy = seen * focal + rng.normal(0, sigma_px, seen.shape)
        ok, rvec, tvec = cv2.solvePnP(points, noisy, K, None, rvec0.copy(), tvec0.copy(),
                                      useExtrinsicGuess=True, flags=cv2.SOLVEPNP_ITERATIVE)
        assert ok
        camera_T_world = geo.make_pose(cv2.Rodrigues(rvec)[0], tvec.ravel())
        m = backend.measurements.measure(0.005, geo.inverse(camera_T_world),
                                         CornerView(points, noisy / focal, focal))
        draws.append(np.r_[m.xyz, m.yaw])
    draws = np.array(draws)
    cov = backend.measurement_covariance(m)
    spread = np.cov(draws.T)
    np.testing.assert_allclose(np.sqrt(np.diag(spread)), np.sqrt(np.diag(cov)), rtol=0.05)
    miss = draws - draws.mean(axis=0)
    d2 = np.einsum("ki,ij,kj->k", miss, np.linalg.inv(cov), miss)
    assert abs(d2.mean() - 4.0) < 0.25
    # the learned noise, alike for every pose, is what the default weighs it by
    learned = make_backend("filterpy_kf")
    learned.reset(camera_T_eye)
    learned.add_frame(0.0, track_T_eye)
    learned.add_frame(0.01, track_T_eye)
    alike = [learned.measurement_covariance(learned.measurements.measure(0.005, world_T_camera,
                                                                          corners))
             for corners in (None, CornerView(points, seen, focal))]
    np.testing.assert_array_equal(*alike)
    assert alike[0][0, 0] < cov[0, 0] / 10
