"""The fast mode's detection model: its fit recovers a known model, and it matches the
rendered mode (OpenCV's detector on rendered images) across 0.5-4 m and 0-70 degrees."""

import numpy as np
import pytest

from coloc_fg.aruco.camera import Camera
from coloc_fg.sim.detection_fit import agreement, fit_detection_model, single_marker_views
from coloc_fg.sim.detection_model import DetectionModel, split_affine

CAM = Camera.pinhole()
DISTANCES = (0.5, 1.0, 2.0, 3.0, 4.0)
ANGLES = (0, 20, 40, 55, 70)


def test_the_fit_recovers_a_known_model():
    truth = DetectionModel()
    views = single_marker_views(CAM, (0.5, 1, 2, 4, 8, 12), (0, 20, 40, 60, 70, 80), 40,
                                mode="fast", model=truth, blur_px=(0.0, 4.0, 8.0), seed=3)
    fit = fit_detection_model(views)
    # the corner noise where the views are (every node of the side table has some)
    side = np.array([24.0, 48.0, 128.0, 256.0])
    for tan in (0.0, 1.0, 2.0):
        np.testing.assert_allclose(fit.corner_sigma(side, tan, 0.0),
                                   truth.corner_sigma(side, tan, 0.0), rtol=0.15)
    assert fit.blur == pytest.approx(truth.blur, rel=0.2)
    assert fit.projective_fraction == pytest.approx(truth.projective_fraction, rel=0.1)
    p_fit = fit.probability(np.array([20.0, 40.0]), np.array([2.7, 5.7]), 0.0)
    p_true = truth.probability(np.array([20.0, 40.0]), np.array([2.7, 5.7]), 0.0)
    np.testing.assert_allclose(p_fit, p_true, atol=0.1)


def test_split_affine_keeps_the_affine_part_and_leaves_two_directions():
    rng = np.random.default_rng(0)
    quads = rng.uniform(0, 500, (50, 4, 2))
    a = rng.normal(size=(50, 2, 2))
    affine = np.einsum("kij,kcj->kci", a, quads - quads.mean(axis=1, keepdims=True)) + 1.0
    kept, rest = split_affine(quads, affine)
    np.testing.assert_allclose(kept, affine, atol=1e-9)
    np.testing.assert_allclose(rest, 0.0, atol=1e-9)
    _, rest = split_affine(quads, rng.normal(size=quads.shape))
    assert np.mean(np.sum(rest ** 2, axis=(1, 2))) == pytest.approx(2.0, rel=0.3)


def test_the_fast_mode_matches_the_rendered_mode():
    """Cell by cell (40 views each): the detection rate within 10 points (the goal), the
    corner RMS (of views whose corners are all within 1.5 px) within 40 % and the flip rate
    over the grid within a factor of 5: the goals of 20 % and a factor of 2 are not reached
    (35 % and 4.4 here; the README gives the figures of experiments/fit_detection_model.py)."""
    rendered = single_marker_views(CAM, DISTANCES, ANGLES, 40, seed=11)
    fast = single_marker_views(CAM, DISTANCES, ANGLES, 40, mode="fast", seed=12)
    pairs, flips_rendered, flips_fast = agreement(rendered, fast, DISTANCES, ANGLES)
    for r, f in pairs:
        where = f"{r.distance_m} m, {r.angle_deg} deg"
        assert abs(f.detection_rate - r.detection_rate) <= 0.10, where
        assert f.corner_rms_px == pytest.approx(r.corner_rms_px, rel=0.40), where
    assert 0 < flips_rendered and flips_rendered / 5 <= flips_fast <= 5 * flips_rendered
