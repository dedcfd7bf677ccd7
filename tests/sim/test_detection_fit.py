"""The fast mode's detection model: its fit recovers a known model, and it matches the
rendered mode (OpenCV's detector on rendered images) across 0.5-4 m and 0-70 degrees."""

from pathlib import Path

import numpy as np
import pytest

from coloc_fg.aruco.camera import Camera
from coloc_fg.errors import FormatError
from coloc_fg.sim.detection_fit import (
    CellStats,
    agreement,
    cell_stats,
    fit_detection_model,
    load_cell_stats,
    save_cell_stats,
    single_marker_views,
)
from coloc_fg.sim.detection_model import DetectionModel, split_affine

CAM = Camera.pinhole()
#: the rendered mode's figures per cell, 200 views each (the file says what made it)
RENDERED_CELLS = Path(__file__).resolve().parents[1] / "data" / "rendered_detection_cells.csv"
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
    over the grid within a factor of 5 (35 % and 4.4x here). At 40 views a cell sampling
    noise is most of that: the goals of 20 % and a factor of 2 need about 200 a cell to be
    seen (the README gives the figures of experiments/fit_detection_model.py)."""
    rendered = single_marker_views(CAM, DISTANCES, ANGLES, 40, seed=11)
    fast = single_marker_views(CAM, DISTANCES, ANGLES, 40, mode="fast", seed=12)
    pairs, flips_rendered, flips_fast = agreement(rendered, fast, DISTANCES, ANGLES)
    for r, f in pairs:
        where = f"{r.distance_m} m, {r.angle_deg} deg"
        assert abs(f.detection_rate - r.detection_rate) <= 0.10, where
        assert f.corner_rms_px == pytest.approx(r.corner_rms_px, rel=0.40), where
    assert 0 < flips_rendered and flips_rendered / 5 <= flips_fast <= 5 * flips_rendered


def test_the_fast_mode_meets_the_goals_against_many_rendered_views():
    """Against the rendered mode's figures from 200 views a cell (stored: rendering them
    takes minutes), the fast mode's from as many meet the goals: the corner RMS within 20 %
    in every cell, the detection rate within 10 points, the flip rate over the grid within a
    factor of 2 (measured: 17 %, 7 points, 1.67x; the README gives other samples' figures,
    which come as close to the goals)."""
    fast = single_marker_views(CAM, DISTANCES, ANGLES, 200, mode="fast", seed=2)
    pairs, flips_rendered, flips_fast = agreement(load_cell_stats(RENDERED_CELLS), fast,
                                                  DISTANCES, ANGLES)
    for r, f in pairs:
        where = f"{r.distance_m} m, {r.angle_deg} deg"
        assert r.detected >= 190, where
        assert abs(f.detection_rate - r.detection_rate) <= 0.10, where
        assert f.corner_rms_px == pytest.approx(r.corner_rms_px, rel=0.20), where
    assert 0 < flips_rendered and flips_rendered / 2 <= flips_fast <= 2 * flips_rendered


def test_cell_figures_are_read_back_as_written_and_bad_files_name_the_line(tmp_path):
    cells = cell_stats(single_marker_views(CAM, (1.0, 4.0), (0, 70), 5, mode="fast", seed=4),
                       (1.0, 4.0), (0, 70))
    path = tmp_path / "cells.csv"
    save_cell_stats(path, cells, "made here\nfor the test")
    assert load_cell_stats(path) == cells
    with pytest.raises(ValueError, match="not those of distances"):
        agreement(cells, cells, (1.0, 4.0), (0, 20))
    empty = CellStats(40.0, 0.0, 0.0, np.nan, np.nan, np.nan, 0)  # nothing detected
    with pytest.raises(ValueError, match=r"the cell at 40.0 m, 0.0 deg has no figures"):
        save_cell_stats(tmp_path / "empty.csv", [*cells, empty])
    text = path.read_text().splitlines()
    for lines, message in (
            (text[:3] + ["1.0,0.0,0.5"], r"cells.csv:4: 3 fields; expected 7"),
            (text[:3] + ["1.0,0.0,1.5,0.1,0.0,0.0,5"], r"cells.csv:4: rates must be in"),
            (text[:3] + ["1.0,0.0,x,0.1,0.0,0.0,5"], r"cells.csv:4: field 3 \('x'\)"),
            (text[:2] + ["distance_m,angle"], r"cells.csv:3: expected the header"),
            (text[:3], r"cells.csv: no cells after the header")):
        path.write_text("\n".join(lines) + "\n")
        with pytest.raises(FormatError, match=message):
            load_cell_stats(path)
